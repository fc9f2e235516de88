"""The refcount-free kernels: allocation refused at compile time, no reference leaked or lost."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from numba import njit
from numba.core.errors import NumbaError

from harps.core.domain.target_filter import predict_and_weigh
from harps.core.pomdp.kernel import refcount_free
from harps.core.studies.bench import bench_model


@refcount_free
def _allocates_a_buffer(n):
    buffer = np.zeros(n)
    return buffer.sum()


@refcount_free
def _copies_a_slice(a, b):
    a[:] = b  # may overlap: numba copies the source first


@refcount_free
def _sums_rows(states, out):
    for i in range(states.shape[0]):
        row = states[i]
        out[i] = row.sum()


def test_a_kernel_that_allocates_does_not_compile() -> None:
    # Both compile with numba's defaults: the missing reference counting is what refuses them.
    assert njit(_allocates_a_buffer.py_func)(3) == 0.0
    njit(_copies_a_slice.py_func)(np.zeros(3), np.ones(3))
    with pytest.raises(NumbaError):
        _allocates_a_buffer(3)
    with pytest.raises(NumbaError, match="NRT required but not enabled"):
        _copies_a_slice(np.zeros(3), np.ones(3))


def test_row_views_work_without_reference_counting() -> None:
    states = np.arange(12.0).reshape(4, 3)
    out = np.empty(4)
    _sums_rows(states, out)
    np.testing.assert_array_equal(out, states.sum(axis=1))


def test_the_filter_kernel_leaves_every_reference_count_as_it_was() -> None:
    model = bench_model()
    rng = np.random.default_rng(3)
    states = model.sample_initial(500, rng)
    lik = np.empty(len(states))
    arrays = (*model.motion[:8], states, lik)
    before = [sys.getrefcount(a) for a in arrays]
    for second in range(200):  # long enough that many targets walk, turn and return
        predict_and_weigh(
            model.motion, model.sensor, states, 1.0, float(second), 500.0, 500.0, 1.0, 0.0, 0, True, rng, lik
        )
    assert [sys.getrefcount(a) for a in arrays] == before
    assert np.all(np.isfinite(states))
    assert np.all(lik >= 0.0)
