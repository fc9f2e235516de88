"""The decorator for the hot, allocation-free compiled loops of the planner and the filter.

Numba reference-counts every array it passes on, and a tuple of arrays (``MotionParams`` has
eight) counts each member. When a kernel hands arrays through two levels of calls, inlined or
not, the counting is left inside the per-particle or per-second loop (numba issue #2345), where
it cost several times the dynamics themselves (decision record 014).

:func:`refcount_free` compiles a kernel without the runtime's reference counting
(numba's ``_nrt=False``). That is safe for kernels that only read and write arrays their
caller owns, and numba enforces it: a kernel that would allocate (``np.empty``, a slice copy)
fails to compile with "NRT required but not enabled" instead of leaking. Compiled so, the filter
and the planner run several times faster with bit-identical results (decision record 014).

``_nrt`` is a private numba option (present since numba 0.19); ``pyproject.toml`` pins numba's
range, and the test suite compiles every kernel that uses it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import njit

from harps.core.pomdp.kernel_cache import cache_kernels

CACHE_KERNELS = cache_kernels()


def refcount_free(func: Callable[..., Any]) -> Any:
    """``njit(cache=CACHE_KERNELS, nogil=True)`` without reference counting, for kernels that never allocate."""
    return njit(cache=CACHE_KERNELS, nogil=True, _nrt=False)(func)  # type: ignore[call-overload]  # _nrt is private
