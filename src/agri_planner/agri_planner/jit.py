"""``jit(signature)``: the planner's numba decorator, typed for mypy.

Eager (a signature), so a kernel is compiled, or loaded from numba's on-disk cache in
``__pycache__`` (``cache=True``), when its module is imported and never during a plan;
numpy's error model (a division by zero gives inf, as in the numpy formulations); no
fast-math, so the kernels keep IEEE arithmetic.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar, cast

from numba import njit as _numba_njit

_F = TypeVar("_F", bound=Callable[..., object])


def jit(signature: str) -> Callable[[_F], _F]:
    """``numba.njit(signature, cache=True, error_model="numpy", nogil=True)``."""

    def wrap(fn: _F) -> _F:
        return cast(_F, _numba_njit(signature, cache=True, error_model="numpy", nogil=True)(fn))

    return wrap
