"""The one numba decorator of the simulator kernels, typed for mypy."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar, cast

from numba import njit as _numba_njit

TWO_PI = 2.0 * math.pi

_F = TypeVar("_F", bound=Callable[..., object])
FASTMATH = frozenset({"nsz", "arcp", "contract", "afn", "reassoc"})
"""LLVM fast-math flags without 'nnan'/'ninf': inf gust starts and NaN checks stay exact."""


def njit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` (fast-math without nnan/ninf, numpy error model), typed for mypy."""
    return cast(_F, _numba_njit(cache=True, fastmath=set(FASTMATH), error_model="numpy")(fn))


def njit_inline(fn: _F) -> _F:
    """As :func:`njit`, inlined into its callers at numba IR level (so constant arguments fold)."""
    return cast(_F, _numba_njit(cache=True, fastmath=set(FASTMATH), error_model="numpy", inline="always")(fn))
