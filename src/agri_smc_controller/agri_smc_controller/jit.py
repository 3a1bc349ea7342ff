"""A typed wrapper of ``numba.njit`` so that mypy keeps the kernels' signatures."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

F = TypeVar("F", bound=Callable[..., Any])


def jit(fn: F) -> F:
    """Compile ``fn`` in nopython mode (cached on disk); the result is called like ``fn``."""
    return cast(F, numba.njit(cache=True, fastmath=False, nogil=True)(fn))
