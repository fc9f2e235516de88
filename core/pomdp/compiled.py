"""Typed first-class compiled functions: how a problem's numba code plugs into the generic core.

The planner and the filter are compiled once, generically, and call a problem's model functions
through function pointers of a fixed signature. Passing numba dispatchers directly would
specialise (and re-compile) the planner for every model function object and defeat numba's
on-disk cache; a first-class function type is keyed only by its signature, so the generic
kernels are compiled once per parameter type and cached across runs.

A model provides plain ``@numba.njit(cache=CACHE_KERNELS)`` functions (``harps.core.CACHE_KERNELS``
is False where no folder is writable, where numba refuses a cached kernel) with these signatures, where
``params`` is the model's own tuple of scalars and arrays and states are float64 vectors.
``gen`` receives ``next_state`` as a copy of ``state`` and changes what moves; it must not
raise (compiled callbacks cannot carry Python exceptions):

==============  =========================================================  ===================
name            arguments                                                  returns
==============  =========================================================  ===================
``gen``         params, state, action, rng, next_state (written)           (obs, reward,
                                                                           terminal, duration)
``obs_prob``    params, state, action, next_state, obs                     probability
``legal``       params, state, mask (written: True = legal)                number of legal
``rollout``     params, state, legal mask, rng                             action
``leaf_value``  params, state                                              value estimate
``exogenous``   params, state, rng, active                                 nothing
==============  =========================================================  ===================

``exogenous`` lets a model draw, once per simulation, the randomness that no action changes
(HARPS: where the target will drive), into scratch arrays of its ``params`` that ``gen`` then
reads: called with ``active`` True for each particle the planner simulates from, and with
False when the search ends, after which ``gen`` draws that randomness afresh as usual. Every
action simulated from the particle then meets the same future, which compares actions on common
random numbers. A model's kernels therefore serve one search at a time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import numba

# Importing this module registers numba's first-class function machinery; without it numba
# cannot unbox a function-typed argument passed from Python.
import numba.experimental.function_type as _function_type
import numpy as np
from numba import types
from numba.core.typing.templates import Signature

from harps.core.pomdp.default_kernels import no_exogenous

# numba.typeof is unannotated: typed once here, so the calls below are checked.
_typeof = cast(Callable[[object], types.Type], numba.typeof)

STATE = types.float64[::1]
MASK = types.boolean[::1]
RNG = _typeof(np.random.default_rng(0))
GEN_RESULT = types.Tuple((types.int64, types.float64, types.boolean, types.float64))  # type: ignore[no-untyped-call]


def gen_signature(params_type: types.Type) -> Signature:
    """Signature of a generative step: ``(obs, reward, terminal, duration)``."""
    return GEN_RESULT(params_type, STATE, types.int64, RNG, STATE)


def obs_prob_signature(params_type: types.Type) -> Signature:
    """Signature of an observation likelihood ``p(obs | state, action, next_state)``."""
    return types.float64(params_type, STATE, types.int64, STATE, types.int64)


def legal_signature(params_type: types.Type) -> Signature:
    """Signature of the legal-action function, which fills a mask and returns its count."""
    return types.int64(params_type, STATE, MASK)


def rollout_signature(params_type: types.Type) -> Signature:
    """Signature of a rollout policy choosing an action given the legal mask."""
    return types.int64(params_type, STATE, MASK, RNG)


def exogenous_signature(params_type: types.Type) -> Signature:
    """Signature of the exogenous-noise hook (see the module docstring)."""
    return types.void(params_type, STATE, RNG, types.boolean)


def leaf_value_signature(params_type: types.Type) -> Signature:
    """Signature of a leaf value estimate used where the search depth runs out."""
    return types.float64(params_type, STATE)


class CompiledFunction:
    """A numba dispatcher fixed to one signature, passable to jitted code as a function pointer.

    numba types the object by ``_numba_type_`` without inspecting it (a cheap call), and asks
    ``__wrapper_address__`` for the pointer when it unboxes the argument.
    """

    def __init__(self, dispatcher: Any, signature: Signature) -> None:
        self.dispatcher = dispatcher
        self.signature = signature
        self._numba_type_ = types.FunctionType(signature)
        self._address: int | None = None

    def __wrapper_address__(self) -> int:
        if self._address is None:
            self._address = _function_type._get_wrapper_address(self.dispatcher, self.signature)  # type: ignore[no-untyped-call]
        return self._address

    def compile(self) -> None:
        """Compile (or load from numba's cache) now rather than at first use."""
        self.__wrapper_address__()

    def __call__(self, *args: Any) -> Any:
        """Call the function from Python (compiled code calls it through its address instead)."""
        return self.dispatcher(*args)

    def __repr__(self) -> str:
        return f"CompiledFunction({self.dispatcher.py_func.__qualname__}, {self.signature})"


@dataclass(frozen=True)
class ModelKernels:
    """The compiled functions and parameters of one model version, as the generic kernels use them."""

    params: tuple[Any, ...]
    """The model's parameter tuple, passed unchanged to every function."""
    gen: CompiledFunction
    """One generative step from (state, action)."""
    obs_prob: CompiledFunction
    """Observation likelihood for the filter."""
    legal: CompiledFunction
    """Legal actions in a state."""
    rollout: CompiledFunction
    """Default rollout policy of the model (the planner may use another)."""
    leaf_value: CompiledFunction
    """Value estimate where the search stops at maximum depth."""
    exogenous: CompiledFunction
    """Draws (or forgets) a simulation's action-independent randomness (see the module docstring)."""

    @classmethod
    def build(
        cls,
        params: tuple[Any, ...],
        gen: Any,
        obs_prob: Any,
        legal: Any,
        rollout: Any,
        leaf_value: Any,
        exogenous: Any = None,
    ) -> ModelKernels:
        """Fix each dispatcher to the signature implied by the type of ``params`` (``exogenous``:
        None for a model without action-independent randomness to share)."""
        ptype = _typeof(params)
        return cls(
            params=params,
            gen=CompiledFunction(gen, gen_signature(ptype)),
            obs_prob=CompiledFunction(obs_prob, obs_prob_signature(ptype)),
            legal=CompiledFunction(legal, legal_signature(ptype)),
            rollout=CompiledFunction(rollout, rollout_signature(ptype)),
            leaf_value=CompiledFunction(leaf_value, leaf_value_signature(ptype)),
            exogenous=CompiledFunction(no_exogenous if exogenous is None else exogenous, exogenous_signature(ptype)),
        )

    def with_policy(self, rollout: Any | None = None, leaf_value: Any | None = None) -> ModelKernels:
        """The same model with another rollout policy and/or leaf value estimate."""
        ptype = _typeof(self.params)
        return ModelKernels(
            params=self.params,
            gen=self.gen,
            obs_prob=self.obs_prob,
            legal=self.legal,
            rollout=self.rollout if rollout is None else CompiledFunction(rollout, rollout_signature(ptype)),
            leaf_value=(
                self.leaf_value if leaf_value is None else CompiledFunction(leaf_value, leaf_value_signature(ptype))
            ),
            exogenous=self.exogenous,
        )

    def compile(self) -> None:
        """Compile or load every function now (JIT warm-up outside any timed region)."""
        for fn in (self.gen, self.obs_prob, self.legal, self.rollout, self.leaf_value, self.exogenous):
            fn.compile()
