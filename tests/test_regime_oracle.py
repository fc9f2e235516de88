"""The regime oracle: the clairvoyant decides exactly where the belief is in the regime asked for."""

from __future__ import annotations

import pytest

from benchmarks.regime_oracle import oracle_session
from harps.core.domain.predictive import target_spread
from harps.core.mission.events import Decision
from harps.core.mission.session import SessionConfig

SMALL = SessionConfig(human="none").with_budget(simulations=40, particles=300)


@pytest.mark.parametrize("regime", ["close", "spread"])
def test_the_clairvoyant_decides_exactly_in_the_regime(regime: str) -> None:
    """Seed 2 with a 300 m border: every decision on a belief in the regime is the clairvoyant's,
    every other one the planner's. With the planner on the spread beliefs both kinds occur; with
    the clairvoyant on them the trial may end before the belief ever concentrates."""
    session = oracle_session(2, regime, 300.0, SMALL)  # type: ignore[arg-type]
    sources: dict[bool, set[str]] = {True: set(), False: set()}
    while not session.finished:
        expected = None
        if session.action_end is None:
            close = target_spread(session.belief) <= 300.0
            expected = close if regime == "close" else not close
        for event in session.step():
            if isinstance(event, Decision):
                assert expected is not None
                sources[expected].add(event.source)
    assert sources[True] == {"clairvoyant"}
    assert sources[False] == {"search"} if regime == "close" else sources[False] <= {"search"}


def test_the_clairvoyant_on_every_spread_belief_finds_the_target() -> None:
    """Deciding wherever the belief is spread, the clairvoyant finds each of seeds 1-3's targets,
    and the planner takes the trial to a capture."""
    for seed in (1, 2, 3):
        session = oracle_session(seed, "spread", 150.0, SMALL)
        session.run()
        assert session.summary()["captured"]
