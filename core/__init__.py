"""The HARPS decision core: models, beliefs, planner and session loop. Never imports Textual."""
