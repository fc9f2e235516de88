"""The calibration benchmark: where a true target falls in a belief."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.belief_calibration import placement, placements, tenths
from harps.core.domain.dynamics import STATE_DIM, TARGET_X
from harps.core.mission.session import SessionConfig
from harps.core.pomdp.belief import ParticleBelief


def line_belief() -> ParticleBelief:
    """A hundred equally weighted targets at x = 0, 1, ..., 99 m on the line y = 0 (mean 49.5)."""
    states = np.zeros((100, STATE_DIM))
    states[:, TARGET_X] = np.arange(100.0)
    return ParticleBelief(states, np.full(100, 0.01))


@pytest.mark.parametrize(("x", "pit", "near"), [(49.5, 0.0, 1.0), (74.5, 0.5, 1.0), (200.0, 1.0, 0.0)])
def test_a_target_s_placement_is_the_share_nearer_the_mean(x: float, pit: float, near: float) -> None:
    """At the mean nothing is nearer it; 25 m off, half the line is; far off, all of it is."""
    found = placement(line_belief(), x, 0.0)
    assert found.pit == pytest.approx(pit)
    assert found.near == pytest.approx(near)
    assert found.spread_m == pytest.approx(float(np.sqrt(np.var(np.arange(100.0)))))


def test_the_tenths_share_out_every_decision() -> None:
    shares = tenths(np.array([0.05, 0.15, 0.15, 0.95, 1.0]))
    assert shares.tolist() == [0.2, 0.4, 0, 0, 0, 0, 0, 0, 0, 0.4]
    assert tenths(np.array([])).sum() == 0.0


def test_every_decision_of_a_trial_is_placed() -> None:
    found = placements(1, SessionConfig(human="none").with_budget(simulations=40, particles=300))
    assert len(found) > 5
    assert all(0.0 <= p.pit <= 1.0 and 0.0 <= p.near <= 1.0 and p.spread_m >= 0.0 for p in found)
