"""Is the robot's belief calibrated? Where the true target falls in it, at every decision.

Run: ``python -m benchmarks.belief_calibration --seeds 601-640 [--spread-m 300]``.

At each decision of the robot alone (the default settings), the probability integral transform
of the true target's distance from the belief's mean: the share of the belief nearer the mean
than the target is. For a calibrated belief it is uniform on [0, 1], each tenth holding 10% of
the decisions; an over-confident belief (too narrow, the target outside it) piles up in the top
tenth, an under-confident one in the bottom. The same over the decisions on a concentrated
belief (spread at most ``--spread-m``), with the mean share of the belief within 100 m of the
target there and how often less than 1% of it was.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from harps.cli.arguments import OneLineParser, positive_float, seed_range
from harps.core.domain.dynamics import TARGET_X, TARGET_Y
from harps.core.domain.model import target_moments
from harps.core.domain.scenario import load_scenario
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import target_spread
from harps.core.pomdp.belief import ParticleBelief

NEAR_M = 100.0
"""The radius about the true target whose share of the belief a concentrated decision reports."""


class Placement(NamedTuple):
    """Where the true target fell in the belief at one decision."""

    pit: float
    """Share of the belief nearer the belief's mean than the target."""
    spread_m: float
    """The belief's spread (``target_spread``)."""
    near: float
    """Share of the belief within :data:`NEAR_M` of the target."""


def placement(belief: ParticleBelief, x: float, y: float) -> Placement:
    """Where a target at (``x``, ``y``) falls in ``belief``."""
    w = belief.weights
    tx, ty = belief.states[:, TARGET_X], belief.states[:, TARGET_Y]
    (mx, my), _ = target_moments(belief)
    from_mean = np.hypot(tx - mx, ty - my)
    pit = float(w[from_mean <= np.hypot(x - mx, y - my)].sum())
    near = float(w[np.hypot(tx - x, ty - y) <= NEAR_M].sum())
    return Placement(pit, target_spread(belief), near)


def placements(seed: int, config: SessionConfig | None = None) -> list[Placement]:
    """The true target's placement in the belief at every decision of one trial (``config``: the
    robot alone at the defaults unless given)."""
    session = Session(load_scenario("default"), config or SessionConfig(human="none"), seed=seed)
    out = []
    while not session.finished:
        if session.action_end is None:  # a decision is next; the world stands at this second
            x, y, _ = session.world.target
            out.append(placement(session.belief, x, y))
        session.step()
    return out


def tenths(pits: np.ndarray) -> np.ndarray:
    """The share of ``pits`` in each tenth of [0, 1]."""
    counts, _ = np.histogram(pits, bins=10, range=(0.0, 1.0))
    shares: np.ndarray = counts / max(1, len(pits))
    return shares


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seeds", type=seed_range, default=range(601, 641), help="first-last (default 601-640, tuning seeds)"
    )
    parser.add_argument("--spread-m", type=positive_float, default=300.0, help="a concentrated belief's spread at most")
    args = parser.parse_args()
    found = [p for seed in args.seeds for p in placements(seed)]
    pits = np.array([p.pit for p in found])
    print(f"{len(found)} decisions; the share in each tenth: {np.round(tenths(pits), 3).tolist()}")
    close = [p for p in found if p.spread_m <= args.spread_m]
    if close:
        near = np.array([p.near for p in close])
        print(
            f"{len(close)} on a belief of spread {args.spread_m:g} m or less:"
            f" {np.round(tenths(np.array([p.pit for p in close])), 3).tolist()};"
            f" within {NEAR_M:g} m of the target a mean {near.mean():.2f} of the belief, and less than 1% of"
            f" it in {int((near < 0.01).sum())} of them"
        )


if __name__ == "__main__":
    main()
