site_name: HARPS
site_description: An online POMDP planner and terminal operator console for human-assisted drone search
docs_dir: docs
site_dir: site

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # harps is imported from the environment mkdocs runs in (the folders are mapped onto the
          # package by pyproject.toml's package-dir, which the source tree alone does not show).
          paths: []
          options:
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences

nav:
  - Home: index.md
  - Operator guide: operator-guide.md
  - Scripted trials: scripted-trials.md
  - Replay: replay.md
  - Studies: studies.md
  - Logs and analysis:
      - logs-and-analysis.md
      - Log topics: topics.md
  - Scenario file reference: scenarios.md
  - Command line: command-line.md
  - Results:
      - results/index.md
  - Benchmarks: benchmarks.md
  - Decision quality: decision-quality.md
  - Decisions:
      - decisions/index.md
      - "001 Re-plan when each action ends": decisions/001-replan-when-each-action-ends.md
      - "002 A root sweep over a one-action tree": decisions/002-root-sweep-one-action-tree.md
      - "003 Greedy rollouts": decisions/003-greedy-rollouts.md
      - "004 The planning budget": decisions/004-planning-budget.md
      - "005 The close search": decisions/005-close-search.md
      - "006 No default move": decisions/006-no-default-move.md
      - "007 The sighting tie-break": decisions/007-sighting-tie-break.md
      - "008 The planning discount": decisions/008-planning-discount.md
      - "009 Backups per problem": decisions/009-backups-per-problem.md
      - "010 Top-5 questions, the search asks": decisions/010-top-k-questions.md
      - "011 The answer window": decisions/011-answer-window.md
      - "012 Reading which landmark a statement names": decisions/012-named-landmark.md
      - "013 The nearest landmark by its outline": decisions/013-nearest-landmark-by-outline.md
      - "014 Hot kernels without reference counting": decisions/014-refcount-free-kernels.md
      - "015 The console's repaint budget": decisions/015-console-repaint-budget.md
      - "016 No question about what was just said": decisions/016-no-question-about-what-was-just-said.md
  - Reliability: reliability.md
  - Architecture: architecture.md
  - Development: development.md
  - API reference:
      - reference/index.md
      - harps.core.pomdp.generative: reference/pomdp-generative.md
      - harps.core.pomdp.belief: reference/pomdp-belief.md
      - harps.core.pomdp.pomcp: reference/pomdp-pomcp.md
      - harps.core.domain.scenario: reference/domain-scenario.md
      - harps.core.mission.session: reference/mission-session.md
      - harps.core.mission.trial: reference/mission-trial.md
      - harps.analysis.session_log: reference/analysis-session-log.md
      - harps.analysis.statistics: reference/analysis-statistics.md
