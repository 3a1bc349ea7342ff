"""The workspace's numba decorators, in one place, typed for mypy (the decorated
kernel keeps its Python signature).

Every kernel is cached on disk (``cache=True``, numba's files in ``__pycache__``), so
a fresh process loads it instead of compiling it. Three policies:

- :func:`jit`: IEEE arithmetic, Python's error model (a division by zero raises),
  the GIL released. The controllers' laws.
- :func:`jit_signature`: as :func:`jit` but eager (compiled, or loaded from the cache,
  when its module is imported, never during a call) and with numpy's error model (a
  division by zero gives inf, as the numpy formulations it is tested against). The
  planner's kernels.
- :func:`jit_fast` / :func:`jit_fast_inline`: LLVM fast-math *without* ``nnan`` and
  ``ninf`` (:data:`FAST_MATH_FLAGS`: reassociation and contraction let the loops over
  drones vectorise, while inf and NaN checks stay exact), numpy's error model. The
  simulator's and the formation's kernels; their results are held to plain numpy
  references by tests, and stay bit-identical from run to run on one machine.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar, cast

from numba import njit as _numba_njit

_F = TypeVar("_F", bound=Callable[..., object])

FAST_MATH_FLAGS = frozenset({"nsz", "arcp", "contract", "afn", "reassoc"})
"""LLVM fast-math flags of :func:`jit_fast`: everything but 'nnan' and 'ninf'."""


def jit(fn: _F) -> _F:
    """``numba.njit(cache=True, nogil=True)``: IEEE arithmetic, Python's error model."""
    return cast(_F, _numba_njit(cache=True, fastmath=False, nogil=True)(fn))


def jit_signature(signature: str) -> Callable[[_F], _F]:
    """``numba.njit(signature, cache=True, error_model="numpy", nogil=True)``: eager."""

    def wrap(fn: _F) -> _F:
        return cast(_F, _numba_njit(signature, cache=True, error_model="numpy", nogil=True)(fn))

    return wrap


def jit_fast(fn: _F) -> _F:
    """``numba.njit(cache=True)`` with :data:`FAST_MATH_FLAGS` and numpy's error model."""
    return cast(_F, _numba_njit(cache=True, fastmath=set(FAST_MATH_FLAGS), error_model="numpy")(fn))


def jit_fast_inline(fn: _F) -> _F:
    """As :func:`jit_fast`, inlined into its callers at numba IR level (constant arguments fold)."""
    return cast(
        _F, _numba_njit(cache=True, fastmath=set(FAST_MATH_FLAGS), error_model="numpy", inline="always")(fn)
    )
