"""The compiled inner loop of POMCP: simulations over an array-backed search tree.

The tree is a struct of arrays. Belief nodes (``v_*``) hang below action nodes (``q_*``): an
expanded belief node owns one contiguous block of ``n_actions`` action nodes, starting at
``v_first_q``; an action node keeps its child belief nodes, one per observation seen, as a
linked list (``q_child`` -> ``v_sibling`` ...). Node 0 is the root. ``sizes`` holds the
number of belief and action nodes in use. One call runs up to ``n_sims`` simulations and
returns early, before a simulation that might not fit, when the arrays are nearly full; the
caller grows them and calls again. Splitting a search over several calls changes nothing in
its result: the random stream and the tree carry over.

Backups are Monte Carlo (the simulation's return, as in Silver & Veness) or, with
``max_backup``, Bellman-style: below the first tree step the return continues from the best
action value of the child node instead of the sampled continuation (as MaxUCT). Mean backups
average in the exploration of bad actions deep in the tree, which at small budgets makes
information gathering look worse than it is (Tiger); max backups remove that pessimism at the
price of an optimistic bias on noisy values (RockSample at small budgets).

Model functions are first-class function arguments (see :mod:`harps.core.pomdp.compiled`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()

# Indices into the ``stats`` array the kernel accumulates into.
STAT_SIMS, STAT_STEPS, STAT_TREE_DEPTH, STAT_DEPTH = 0, 1, 2, 3
N_STATS = 4


@njit(cache=CACHE_KERNELS, nogil=True)
def _select_ucb(
    node: int,
    n_actions: int,
    mask: np.ndarray,
    v_visits: np.ndarray,
    v_first_q: np.ndarray,
    q_visits: np.ndarray,
    q_value: np.ndarray,
    exploration: float,
    rng: np.random.Generator,
) -> int:
    """UCB1 over the legal actions of ``node``; untried actions first; ties broken at random."""
    return _ucb(v_first_q[node], n_actions, mask, v_visits[node], q_visits, q_value, exploration, rng)


@njit(cache=CACHE_KERNELS, nogil=True)
def _ucb(
    first: int,
    n_actions: int,
    mask: np.ndarray,
    visits: int,
    q_visits: np.ndarray,
    q_value: np.ndarray,
    exploration: float,
    rng: np.random.Generator,
) -> int:
    """UCB1 over the actions in ``mask`` of the block at ``first``, ``visits`` the block's count."""
    chosen = -1
    ties = 0
    for a in range(n_actions):
        if mask[a] and q_visits[first + a] == 0:
            ties += 1
            if rng.random() * ties < 1.0:
                chosen = a
    if chosen >= 0:
        return chosen
    log_n = np.log(max(visits, 1))
    best = -np.inf
    for a in range(n_actions):
        if not mask[a]:
            continue
        q = first + a
        score = q_value[q] + exploration * np.sqrt(log_n / q_visits[q])
        if score > best:
            best = score
            chosen = a
            ties = 1
        elif score == best:
            ties += 1
            if rng.random() * ties < 1.0:
                chosen = a
    if chosen < 0:  # every score NaN (a model returned NaN): stay inside the node's block
        for a in range(n_actions):
            if mask[a]:
                return a
    return chosen


@njit(cache=CACHE_KERNELS, nogil=True)
def _sweep_action(
    start: int,
    n_groups: int,
    root_group: np.ndarray,
    n_actions: int,
    mask: np.ndarray,
    group_mask: np.ndarray,
    first: int,
    q_visits: np.ndarray,
    q_value: np.ndarray,
    exploration: float,
    rng: np.random.Generator,
) -> int:
    """The root action of the first group from ``start`` on with a legal action (UCB1 within the
    group), or -1 when no group is left."""
    for g in range(start, n_groups):
        visits = 0
        legal_here = False
        for a in range(n_actions):
            group_mask[a] = mask[a] and root_group[a] == g
            if group_mask[a]:
                legal_here = True
                visits += q_visits[first + a]
        if legal_here:
            return _ucb(first, n_actions, group_mask, visits, q_visits, q_value, exploration, rng)
    return -1


@njit(cache=CACHE_KERNELS, nogil=True)
def _best_value(node: int, n_actions: int, v_first_q: np.ndarray, q_visits: np.ndarray, q_value: np.ndarray) -> float:
    """The highest value among the tried actions of an expanded node."""
    first = v_first_q[node]
    best = -np.inf
    for a in range(n_actions):
        if q_visits[first + a] > 0 and q_value[first + a] > best:
            best = q_value[first + a]
    return best


@njit(cache=CACHE_KERNELS, nogil=True)
def _rollout(
    gen: Callable[..., Any],
    legal: Callable[..., Any],
    rollout: Callable[..., Any],
    leaf: Callable[..., Any],
    params: Any,
    state: np.ndarray,
    spare: np.ndarray,
    mask: np.ndarray,
    depth: int,
    max_depth: int,
    log_gamma: float,
    rng: np.random.Generator,
    stats: np.ndarray,
) -> float:
    """Discounted return of the rollout policy from ``state`` at ``depth`` until terminal or max depth."""
    total = 0.0
    discount = 1.0
    cur = state
    nxt = spare
    d = depth
    while d < max_depth:
        if legal(params, cur, mask) == 0:
            if d > stats[STAT_DEPTH]:
                stats[STAT_DEPTH] = d
            return total
        a = rollout(params, cur, mask, rng)
        nxt[:] = cur
        _o, r, terminal, duration = gen(params, cur, a, rng, nxt)
        stats[STAT_STEPS] += 1
        gain: float = discount * r
        total += gain
        discount *= np.exp(log_gamma * duration)
        d += 1
        if terminal:
            if d > stats[STAT_DEPTH]:
                stats[STAT_DEPTH] = d
            return total
        cur, nxt = nxt, cur
    if d > stats[STAT_DEPTH]:
        stats[STAT_DEPTH] = d
    tail: float = discount * leaf(params, cur)
    return total + tail


@njit(cache=CACHE_KERNELS, nogil=True)
def release_exogenous(exogenous: Callable[..., Any], params: Any, state: np.ndarray, rng: np.random.Generator) -> None:
    """The search is over: the model forgets the shared randomness of its last particle."""
    exogenous(params, state, rng, False)


# Complex by design: the whole search is one compiled hot loop; split into calls, every simulation pays their overhead.
@njit(cache=CACHE_KERNELS, nogil=True)
def search(  # noqa: C901
    gen: Callable[..., Any],
    legal: Callable[..., Any],
    rollout: Callable[..., Any],
    leaf: Callable[..., Any],
    exogenous: Callable[..., Any],
    params: Any,
    root_states: np.ndarray,
    root_cumulative: np.ndarray,
    n_actions: int,
    v_visits: np.ndarray,
    v_first_q: np.ndarray,
    v_obs: np.ndarray,
    v_sibling: np.ndarray,
    q_visits: np.ndarray,
    q_value: np.ndarray,
    q_child: np.ndarray,
    sizes: np.ndarray,
    n_sims: int,
    max_depth: int,
    log_gamma: float,
    exploration: float,
    max_backup: bool,
    rng: np.random.Generator,
    stats: np.ndarray,
    root_legal: np.ndarray,
    root_group: np.ndarray,
    n_groups: int,
    sweep: bool,
    sweep_state: np.ndarray,
    tree_depth: int,
    sweep_returns: np.ndarray,
) -> int:
    """Run up to ``n_sims`` POMCP simulations from root particles; return how many ran.

    ``root_legal`` accumulates the actions legal in at least one root state simulated here.
    With ``sweep``, each root particle is simulated once under every group of root actions
    (``root_group[a]``: the group of action ``a``; UCB picks the action within the group), so
    the groups are compared on the same particles: common random numbers for the decision that
    matters. Without it, UCB1 picks among all root actions as usual. ``sweep_state`` holds the
    sweep's particle and next group between calls, so a search split into batches sweeps whole,
    and the number of particles swept so far. Row ``i`` of ``sweep_returns`` receives the return
    of the ``i``-th particle swept under each group (left as it was for a group it could not
    take): the paired samples behind a comparison of two groups. The search stops early when the
    rows run out, as when the tree is full; with no rows at all it records nothing.
    The tree grows at most ``tree_depth`` levels; below that every simulation rolls out.
    """
    dim = root_states.shape[1]
    cur = np.empty(dim)
    nxt = np.empty(dim)
    mask = np.zeros(n_actions, dtype=np.bool_)
    path_v = np.empty(max_depth, dtype=np.int64)
    path_q = np.empty(max_depth, dtype=np.int64)
    path_r = np.empty(max_depth)
    path_discount = np.empty(max_depth)
    group_mask = np.zeros(n_actions, dtype=np.bool_)
    total_weight = root_cumulative[-1]
    last = root_states.shape[0] - 1
    particle = sweep_state[0]
    next_group = sweep_state[1]  # the group a sweep simulates next; n_groups: draw a new particle first
    rows = sweep_state[2]
    record = sweep and sweep_returns.shape[0] > 0
    done = 0
    while done < n_sims:
        # One simulation adds at most one belief node and expands at most one node.
        if sizes[0] + 1 > v_visits.shape[0] or sizes[1] + n_actions > q_visits.shape[0]:
            break
        fresh = not sweep or next_group >= n_groups
        if record and fresh:
            if rows >= sweep_returns.shape[0]:
                break
            rows += 1
        if fresh:
            i = np.searchsorted(root_cumulative, rng.random() * total_weight, side="right")
            particle = min(i, last)
            next_group = 0
        cur[:] = root_states[particle]
        if fresh:  # the action-independent future of this particle, shared by the actions tried from it
            exogenous(params, cur, rng, True)
        node = 0
        depth = 0
        leaf_node = 0
        tail = 0.0
        swept = False
        while True:
            if depth >= max_depth:
                tail = leaf(params, cur)
                break
            if depth > 0 and (v_visits[node] == 0 or depth >= tree_depth):
                tail = _rollout(
                    gen, legal, rollout, leaf, params, cur, nxt, mask, depth, max_depth, log_gamma, rng, stats
                )
                break
            if legal(params, cur, mask) == 0:
                break
            if depth == 0:
                for a in range(n_actions):
                    root_legal[a] |= mask[a]
            if v_first_q[node] < 0:
                first = sizes[1]
                v_first_q[node] = first
                for a in range(n_actions):
                    q_visits[first + a] = 0
                    q_value[first + a] = 0.0
                    q_child[first + a] = -1
                sizes[1] += n_actions
            if depth == 0 and sweep:
                a = _sweep_action(
                    next_group, n_groups, root_group, n_actions, mask, group_mask, v_first_q[0], q_visits, q_value,
                    exploration, rng,
                )  # fmt: skip
                if a < 0:  # no group left with a legal action: the sweep of this particle is over
                    next_group = n_groups
                    swept = True
                    break
                next_group = root_group[a] + 1
            else:
                a = _select_ucb(node, n_actions, mask, v_visits, v_first_q, q_visits, q_value, exploration, rng)
            nxt[:] = cur
            o, r, terminal, duration = gen(params, cur, a, rng, nxt)
            stats[STAT_STEPS] += 1
            q = v_first_q[node] + a
            path_v[depth] = node
            path_q[depth] = q
            path_r[depth] = r
            path_discount[depth] = np.exp(log_gamma * duration)
            depth += 1
            if terminal:
                leaf_node = -1
                break
            child = q_child[q]
            while child >= 0 and v_obs[child] != o:
                child = v_sibling[child]
            if child < 0:
                child = sizes[0]
                sizes[0] += 1
                v_visits[child] = 0
                v_first_q[child] = -1
                v_obs[child] = o
                v_sibling[child] = q_child[q]
                q_child[q] = child
            node = child
            leaf_node = child
            cur, nxt = nxt, cur
        if swept:
            continue
        if depth > stats[STAT_TREE_DEPTH]:
            stats[STAT_TREE_DEPTH] = depth
        if depth > stats[STAT_DEPTH]:
            stats[STAT_DEPTH] = depth
        if leaf_node >= 0:  # the node where the descent stopped (not yet counted on the path)
            v_visits[leaf_node] += 1
        value = tail
        for j in range(depth - 1, -1, -1):
            if max_backup and j < depth - 1:
                value = _best_value(path_v[j + 1], n_actions, v_first_q, q_visits, q_value)
            value = path_r[j] + path_discount[j] * value
            q = path_q[j]
            q_visits[q] += 1
            q_value[q] += (value - q_value[q]) / q_visits[q]
            v_visits[path_v[j]] += 1
        if record and depth > 0:
            sweep_returns[rows - 1, root_group[path_q[0] - v_first_q[0]]] = value
        stats[STAT_SIMS] += 1
        done += 1
    sweep_state[0] = particle
    sweep_state[1] = next_group
    sweep_state[2] = rows
    return done


@njit(cache=CACHE_KERNELS, nogil=True)
def copy_subtree(
    v_visits: np.ndarray,
    v_first_q: np.ndarray,
    v_obs: np.ndarray,
    v_sibling: np.ndarray,
    q_visits: np.ndarray,
    q_value: np.ndarray,
    q_child: np.ndarray,
    root: int,
    n_actions: int,
    nv_visits: np.ndarray,
    nv_first_q: np.ndarray,
    nv_obs: np.ndarray,
    nv_sibling: np.ndarray,
    nq_visits: np.ndarray,
    nq_value: np.ndarray,
    nq_child: np.ndarray,
) -> tuple[int, int]:
    """Copy the subtree below belief node ``root`` into the (empty) ``nv_*``/``nq_*`` arrays.

    ``root`` becomes node 0. Nodes are numbered in breadth-first order and child lists keep
    their order, so a search continued on the copy is the one it would have been on the
    original. Returns the numbers of belief and action nodes copied.
    """
    queue = np.empty(v_visits.shape[0], dtype=np.int64)  # old ids, in new-id order
    queue[0] = root
    nv_sibling[0] = -1
    n_v = 1
    n_q = 0
    head = 0
    while head < n_v:
        old = queue[head]
        new = head
        head += 1
        nv_visits[new] = v_visits[old]
        nv_obs[new] = v_obs[old]
        first = v_first_q[old]
        if first < 0:
            nv_first_q[new] = -1
            continue
        nfirst = n_q
        nv_first_q[new] = nfirst
        n_q += n_actions
        for a in range(n_actions):
            nq_visits[nfirst + a] = q_visits[first + a]
            nq_value[nfirst + a] = q_value[first + a]
            nq_child[nfirst + a] = -1
            child = q_child[first + a]
            previous = -1
            while child >= 0:
                queue[n_v] = child
                nv_sibling[n_v] = -1
                if previous < 0:
                    nq_child[nfirst + a] = n_v
                else:
                    nv_sibling[previous] = n_v
                previous = n_v
                n_v += 1
                child = v_sibling[child]
    return n_v, n_q


@njit(cache=CACHE_KERNELS, nogil=True)
def find_child(
    v_first_q: np.ndarray,
    v_obs: np.ndarray,
    v_sibling: np.ndarray,
    q_child: np.ndarray,
    node: int,
    action: int,
    obs: int,
) -> int:
    """The belief node reached from ``node`` by ``action`` then ``obs``, or -1."""
    first = v_first_q[node]
    if first < 0:
        return -1
    child = q_child[first + action]
    while child >= 0 and v_obs[child] != obs:
        child = v_sibling[child]
    found: int = child
    return found
