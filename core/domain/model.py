"""The HARPS POMDP: fly to an intersection and perhaps ask the operator a question.

Actions are ``move_slot * (1 + K) + question_slot``: ``move_slot`` indexes the drone's
destinations from its current node (neighbours, then neighbours of neighbours; see
:func:`harps.core.domain.roadmap.drone_moves`), ``question_slot`` 0 asks nothing and 1..K ask one of the K
questions offered for this decision (the top K by expected information gain; see
:mod:`harps.core.planning.questions`). The action space therefore has a fixed size however many sketches
exist, which is what keeps planning from collapsing as sketches multiply (the paper's H2).

Observations are ``reading + 3 * answer``: the highest drone reading over the flight (none,
detected, captured) and the operator's answer (yes, no, null; null when nothing was asked).
The answer is about the target where it was when the question was asked (the start of the
action); the reading is about the whole flight. Reward: capture +100 (terminal, discounted to
the second it happens), a question -1; discount per simulated second.

A model is immutable: a new sketch or a new set of offered questions is a new model with a
higher version, and the planner drops statistics of the old one (``POMCP.set_model``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from harps.core.domain.codebook import Codebook, Question, SemanticParams, state_truth
from harps.core.domain.dynamics import (
    DRONE_NODE,
    DRONE_X,
    DRONE_Y,
    FOOT,
    GOAL_X,
    GOAL_Y,
    MODE,
    SPEED,
    STATE_DIM,
    TARGET_X,
    TARGET_Y,
    TIME,
    ZONES_CAPTURED,
    ZONES_DETECTED,
    ZONES_NONE,
    MotionParams,
    motion_params,
    sample_road_targets,
    simulate_target,
    speed_factor,
    start_drone,
)
from harps.core.domain.flight import SensorParams, fly, no_record, sensor_params
from harps.core.domain.roadmap import RoadMap
from harps.core.domain.scenario import Scenario
from harps.core.domain.sensors import (
    NULL,
    ZONE_CAPTURED,
    HumanSensor,
    answer_probability,
    flight_reading_probability,
    sample_answer,
    sample_flight_reading,
)
from harps.core.pomdp.belief import ParticleBelief
from harps.core.pomdp.compiled import ModelKernels
from harps.core.pomdp.default_kernels import zero_leaf_value
from harps.core.pomdp.generative import GenerativeModel
from harps.core.pomdp.kernel import refcount_free
from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()

N_READINGS = 3


def target_moments(belief: ParticleBelief) -> tuple[np.ndarray, np.ndarray]:
    """The weighted mean (2,) and covariance (2, 2) of the belief's target positions."""
    xy = belief.states[:, [TARGET_X, TARGET_Y]]
    mean = belief.weights @ xy
    centred = xy - mean
    return mean, (centred * belief.weights[:, None]).T @ centred


def observation(reading: int, answer: int) -> int:
    """The observation index of a (reading, answer) pair."""
    return int(reading) + N_READINGS * int(answer)


def split_observation(obs: int) -> tuple[int, int]:
    """(reading, answer) of an observation index."""
    return int(obs) % N_READINGS, int(obs) // N_READINGS


class HarpsParams(NamedTuple):
    """Everything the compiled HARPS functions read."""

    motion: MotionParams
    """Target dynamics as the robot models them (sketch metadata, not the true terrain)."""
    sensor: SensorParams
    """The view cone."""
    semantic: SemanticParams
    """The codebook's likelihood models and questions."""
    moves: np.ndarray
    """(n, W) drone destinations per node, -1 padded."""
    offered: np.ndarray
    """(K,) question ids offered in question slots 1..K; -1 where fewer are offered."""
    slots: int
    """1 + K: question slots per move."""
    drone_speed_mean: float
    """Mean flight speed of a macro-action, m/s."""
    drone_speed_sd: float
    """Its standard deviation."""
    drone_min_speed: float
    """Flight speeds are drawn no lower than this."""
    flight_time: float
    """The mission's flight time, s."""
    capture_reward: float
    """Reward of a capture (discounted to the second it happens)."""
    question_reward: float
    """Reward of an action that asks a question."""
    no_question_reward: float
    """Reward of an action that asks nothing."""
    log_discount: float
    """log of the discount per simulated second."""
    assumed_accuracy: float
    """The operator's accuracy as the robot assumes it."""
    assumed_availability: float
    """The operator's availability as the robot assumes it."""
    record: np.ndarray
    """Empty: the planner keeps no per-second flight rows."""
    path: np.ndarray
    """(PATH_SECONDS + 1, STATE_DIM) scratch: the target's path drawn for the particle being
    simulated (see :func:`_exogenous`), shared by every action tried from it."""
    path_state: np.ndarray
    """(2,) scratch: rows of ``path`` in use (0: none, the target moves by the dynamics), and its start time."""


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def draw_drone_speed(p: HarpsParams, rng: np.random.Generator) -> float:
    """A macro-action's flight speed."""
    return max(p.drone_min_speed, p.drone_speed_mean + p.drone_speed_sd * rng.standard_normal())


@refcount_free
def _gen(
    p: HarpsParams, s: np.ndarray, a: int, rng: np.random.Generator, sp: np.ndarray
) -> tuple[int, float, bool, float]:
    move = a // p.slots
    q = a % p.slots
    dest = p.moves[int(s[DRONE_NODE]), move]
    reward = p.no_question_reward
    answer = NULL
    if q > 0:
        reward = p.question_reward
        question = p.offered[q - 1]
        if question >= 0:
            answer = sample_answer(
                state_truth(p.semantic, question, s), p.assumed_accuracy, p.assumed_availability, rng
            )
    if dest < 0:  # an illegal move slot: the planner never takes it; stay put for a second
        sp[TIME] += 1.0
        return N_READINGS * answer, reward, sp[TIME] >= p.flight_time, 1.0
    captured, timed_out, elapsed, _steps = fly(
        p.motion, p.sensor, p.flight_time, p.motion.nodes, sp, dest, draw_drone_speed(p, rng), rng, p.record,
        p.path, p.path_state[1], int(p.path_state[0]),
    )  # fmt: skip
    if captured:
        return (
            ZONE_CAPTURED + N_READINGS * answer,
            reward + p.capture_reward * np.exp(p.log_discount * elapsed),
            True,
            elapsed,
        )
    reading = sample_flight_reading(sp[ZONES_NONE], sp[ZONES_DETECTED], sp[ZONES_CAPTURED], p.sensor.accuracy, rng)
    return reading + N_READINGS * answer, reward, timed_out, max(elapsed, 1e-6)


PATH_SECONDS = 200
"""How far ahead the planner draws a simulated target's path (about its search horizon); a
simulation that runs longer moves the target by the dynamics from there on."""


@refcount_free
def _exogenous(p: HarpsParams, s: np.ndarray, rng: np.random.Generator, active: bool) -> None:
    """Draw the path of the target of ``s`` for the next :data:`PATH_SECONDS` (or forget it).

    Where the target drives does not depend on the drone, so every action the planner tries from
    one particle can meet the same future target: the actions are compared on common random
    numbers, and their values separate far sooner than on independent futures.
    """
    if not active:
        p.path_state[0] = 0.0
        return
    rows = min(p.path.shape[0], int(p.flight_time - s[TIME]) + 2)
    simulate_target(p.motion, s, rng, p.path, rows)
    p.path_state[0] = float(rows)
    p.path_state[1] = s[TIME]


@refcount_free
def answer_likelihood(p: HarpsParams, s: np.ndarray, q: int, answer: int) -> float:
    """``P(answer | s)`` for question slot ``q`` (slot 0: only Null is possible)."""
    if q == 0 or p.offered[q - 1] < 0:
        return 1.0 if answer == NULL else 0.0
    return answer_probability(
        answer, state_truth(p.semantic, p.offered[q - 1], s), p.assumed_accuracy, p.assumed_availability
    )


@refcount_free
def _obs_prob(p: HarpsParams, s: np.ndarray, a: int, sp: np.ndarray, o: int) -> float:
    reading = o % N_READINGS
    answer = o // N_READINGS
    pa: float = answer_likelihood(p, s, a % p.slots, answer)
    if pa == 0.0:
        return 0.0
    return pa * flight_reading_probability(
        reading, sp[ZONES_NONE], sp[ZONES_DETECTED], sp[ZONES_CAPTURED], p.sensor.accuracy
    )


@refcount_free
def _legal(p: HarpsParams, s: np.ndarray, mask: np.ndarray) -> int:
    node = int(s[DRONE_NODE])
    count = 0
    for a in range(mask.shape[0]):
        move = a // p.slots
        q = a % p.slots
        ok = p.moves[node, move] >= 0 and (q == 0 or p.offered[q - 1] >= 0)
        mask[a] = ok
        count += int(ok)
    return count


@refcount_free
def random_move_rollout(p: HarpsParams, s: np.ndarray, mask: np.ndarray, rng: np.random.Generator) -> int:
    """Rollout policy: a random destination, no question (questions only cost in a rollout)."""
    node = int(s[DRONE_NODE])
    count = 0
    for m in range(p.moves.shape[1]):
        if p.moves[node, m] >= 0:
            count += 1
    k = min(int(rng.random() * count), count - 1)
    return k * p.slots


_GREEDY_EXPLORE = 0.25  # the chance a greedy rollout step is random: it keeps the rollouts' spread


@njit(cache=CACHE_KERNELS, nogil=True, inline="always")
def _nearest_target_move(p: HarpsParams, s: np.ndarray) -> tuple[int, int]:
    """(the move slot ending nearest the simulated target, the number of moves) from the drone's node."""
    node = int(s[DRONE_NODE])
    count = 0
    best = 0
    best_d = np.inf
    for m in range(p.moves.shape[1]):
        dest = p.moves[node, m]
        if dest < 0:
            continue
        count += 1
        dx = p.motion.nodes[dest, 0] - s[TARGET_X]
        dy = p.motion.nodes[dest, 1] - s[TARGET_Y]
        d = dx * dx + dy * dy
        if d < best_d:
            best_d = d
            best = m
    return best, count


@refcount_free
def toward_target_rollout(p: HarpsParams, s: np.ndarray, mask: np.ndarray, rng: np.random.Generator) -> int:
    """Rollout policy: usually the move ending nearest the simulated target, sometimes a random one; no question.

    A rollout knows its sampled state, so flying at the target estimates the value of a belief
    node far better than a random walk does (capture needs the target ahead within 75 m).
    """
    best, count = _nearest_target_move(p, s)
    if rng.random() < _GREEDY_EXPLORE:
        k = min(int(rng.random() * count), count - 1)
        return k * p.slots
    return best * p.slots


ROLLOUT_POLICIES: dict[str, Any] = {"greedy": toward_target_rollout, "random": random_move_rollout}
"""The rollout policies a mission may plan with, by name."""


@dataclass(frozen=True)
class ActionParts:
    """What an action does, in words and ids."""

    destination: int
    """Node the drone flies to."""
    question: Question | None
    """The question asked, or None."""
    question_id: int | None
    """The question's index in the codebook's questions, or None."""


class HarpsModel(GenerativeModel):
    """The HARPS POMDP for one scenario, codebook and set of offered questions (see the module docstring).

    ``roads``, ``motion`` and ``semantic`` let a new version share what did not change (the road
    map always; the dynamics and the likelihood models while the codebook is the same).
    ``start_node`` is the trial's start (a scenario may draw it per trial); by default the scenario's,
    or node 0 when the scenario draws it.
    """

    name = "harps"
    state_dim = STATE_DIM
    observation_names = tuple(f"{r}/{a}" for a in ("yes", "no", "null") for r in ("none", "detected", "captured"))

    def __init__(
        self,
        scenario: Scenario,
        codebook: Codebook | None = None,
        offered: tuple[int, ...] = (),
        *,
        questions_enabled: bool = True,
        version: int = 0,
        roads: RoadMap | None = None,
        motion: MotionParams | None = None,
        semantic: SemanticParams | None = None,
        start_node: int | None = None,
    ) -> None:
        self.scenario = sc = scenario
        self.codebook = codebook or Codebook()
        self.questions_enabled = questions_enabled
        self.version = version
        self.top_k = sc.questions.top_k if questions_enabled else 0
        self.questions = self.codebook.questions()
        offered = tuple(int(q) for q in offered)
        if len(offered) > self.top_k:
            raise ValueError(f"harps: {len(offered)} questions offered but only {self.top_k} slots")
        for q in offered:
            if not 0 <= q < len(self.questions):
                raise ValueError(f"harps: question {q} does not exist (0..{len(self.questions) - 1})")
        self.offered = offered
        self.roads = roads or RoadMap.of(sc)
        self.start_node = int(start_node if start_node is not None else sc.drone.start_node or 0)
        """Where the drone started this trial: the robot knows it (the initial belief keeps the
        target at least ``target.min_start_distance_m`` from it)."""
        self.moves = self.roads.moves
        self.slots = 1 + self.top_k
        self.n_actions = self.moves.shape[1] * self.slots
        self.action_groups = np.arange(self.n_actions, dtype=np.int64) // self.slots  # the move of each action
        self.discount = sc.reward.discount_per_s
        self.reward_range = (min(sc.reward.question, sc.reward.no_question), sc.reward.capture)
        self.human = HumanSensor.assumed(sc.human)
        """The operator as the robot models it (the scenario's assumed accuracy and availability)."""
        if motion is None:
            regions = [s for s in self.codebook.sketches if s.speed_factor is not None]
            motion = motion_params(
                self.roads,
                sc.target,
                sc.area,
                [s.vertices for s in regions],
                [float(s.speed_factor) for s in regions if s.speed_factor is not None],
            )
        self.motion = motion
        self.sensor = sensor_params(sc.sensor)
        slots = np.full(self.top_k, -1, dtype=np.int64)
        slots[: len(offered)] = offered
        d = sc.drone
        self.params = HarpsParams(
            motion=self.motion,
            sensor=self.sensor,
            semantic=self.codebook.semantic_params() if semantic is None else semantic,
            moves=self.moves,
            offered=slots,
            slots=int(self.slots),
            drone_speed_mean=float(d.speed_mean),
            drone_speed_sd=float(d.speed_sd),
            drone_min_speed=float(d.min_speed),
            flight_time=float(d.flight_time_s),
            capture_reward=float(sc.reward.capture),
            question_reward=float(sc.reward.question),
            no_question_reward=float(sc.reward.no_question),
            log_discount=float(np.log(sc.reward.discount_per_s)),
            assumed_accuracy=self.human.accuracy,
            assumed_availability=self.human.availability,
            record=no_record(),
            path=np.zeros((PATH_SECONDS + 1, STATE_DIM)),
            path_state=np.zeros(2),
        )
        self._kernels = ModelKernels.build(
            self.params, _gen, _obs_prob, _legal, random_move_rollout, zero_leaf_value, _exogenous
        )

    @property
    def kernels(self) -> ModelKernels:
        return self._kernels

    def with_offered(self, offered: tuple[int, ...]) -> HarpsModel:
        """The same model offering other questions (a new version)."""
        return HarpsModel(
            self.scenario,
            self.codebook,
            offered,
            questions_enabled=self.questions_enabled,
            version=self.version + 1,
            roads=self.roads,
            motion=self.motion,
            semantic=self.params.semantic,
            start_node=self.start_node,
        )

    def with_codebook(self, codebook: Codebook) -> HarpsModel:
        """The model after the codebook changed (a new version, no questions offered yet)."""
        return HarpsModel(
            self.scenario,
            codebook,
            (),
            questions_enabled=self.questions_enabled,
            version=self.version + 1,
            roads=self.roads,
            start_node=self.start_node,
        )

    def action(self, move_slot: int, question_slot: int = 0) -> int:
        """The action index of a (move slot, question slot) pair."""
        return int(move_slot) * self.slots + int(question_slot)

    def flight_to(self, node: int, destination: int) -> int:
        """The action that flies from ``node`` to ``destination`` and asks nothing."""
        slots = np.flatnonzero(self.moves[int(node)] == int(destination))
        if len(slots) == 0:
            raise ValueError(f"harps: node {destination} is not a move from node {node}")
        return self.action(int(slots[0]))

    def parts(self, action: int, node: int) -> ActionParts:
        """Destination and question of ``action`` taken at ``node``."""
        a = self.check_action(action)
        dest = int(self.moves[int(node), a // self.slots])
        q = a % self.slots
        qid = self.offered[q - 1] if 0 < q <= len(self.offered) else None
        return ActionParts(dest, None if qid is None else self.questions[qid], qid)

    def describe(self, action: int, node: int) -> str:
        """The action in words, e.g. ``fly to 12, ask "Is the target North of Pond?"``."""
        p = self.parts(action, node)
        text = f"fly to {p.destination}"
        return text if p.question is None else f'{text}, ask "{p.question.render()}"'

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        node = self.start_node
        states = sample_road_targets(
            self.motion,
            n,
            rng,
            avoid=self.scenario.roads.nodes[node],
            min_distance=self.scenario.target.min_start_distance_m,
        )
        start_drone(states, node, self.roads)
        return states

    def prior_targets(self, predicted: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Fresh targets from the dynamics prior (4 in 5 on roads, the rest walking anywhere), same drone and time.

        The belief's recovery when every particle contradicts the evidence (see
        :func:`harps.core.pomdp.belief.posterior`): one candidate per row of ``predicted``.
        """
        n = len(predicted)
        fresh = sample_road_targets(self.motion, n, rng)
        walkers = rng.random(n) < 0.2
        k = int(walkers.sum())
        if k:
            sc = self.scenario
            t = sc.target
            fresh[walkers, TARGET_X] = rng.uniform(0.0, sc.area.width, k)
            fresh[walkers, TARGET_Y] = rng.uniform(0.0, sc.area.height, k)
            fresh[walkers, MODE] = FOOT
            fresh[walkers, SPEED] = np.maximum(t.min_speed, rng.normal(t.foot_speed_mean, t.foot_speed_sd, k))
            fresh[walkers, GOAL_X] = fresh[walkers, TARGET_X]
            fresh[walkers, GOAL_Y] = fresh[walkers, TARGET_Y]
        keep = [TIME, DRONE_NODE, DRONE_X, DRONE_Y, ZONES_NONE, ZONES_DETECTED, ZONES_CAPTURED]
        fresh[:, keep] = predicted[0, keep]
        return fresh

    def reinvigorate(
        self, predicted: np.ndarray, action: int, observation: int, rng: np.random.Generator
    ) -> np.ndarray:
        """:meth:`prior_targets` (the HARPS prior does not depend on the action or the observation)."""
        return self.prior_targets(predicted, rng)

    def densest_move(self, belief: ParticleBelief, node: int, radius_m: float) -> int:
        """The destination from ``node`` ending nearest the intersection with the most belief
        within ``radius_m`` (ties: the lower node id): a simple belief follower's move."""
        goal = self.roads.nodes[int(np.argmax(self.node_mass(belief, radius_m)))]
        moves = self.roads.destinations(node)
        distances = np.hypot(*(self.roads.nodes[moves] - goal).T)
        return int(moves[int(np.argmin(distances))])

    def heuristic_action(self, belief: ParticleBelief, node: int) -> int:
        """The belief heuristic's action at ``node``: fly toward the intersection with the most
        belief within the detection range (:meth:`densest_move`), asking nothing."""
        return self.flight_to(node, self.densest_move(belief, node, self.scenario.sensor.detect_m))

    def node_mass(self, belief: ParticleBelief, radius_m: float) -> np.ndarray:
        """The belief within ``radius_m`` of each intersection, (n,)."""
        xy = belief.states[:, [TARGET_X, TARGET_Y]]
        nodes = self.roads.nodes
        d2 = ((xy[:, None, :] - nodes[None, :, :]) ** 2).sum(axis=2)  # (particles, nodes)
        mass: np.ndarray = (belief.weights[:, None] * (d2 <= radius_m**2)).sum(axis=0)
        return mass

    def speed_factor_at(self, x: float, y: float) -> float:
        """The modelled walking speed factor at a point."""
        return float(speed_factor(self.motion, float(x), float(y)))
