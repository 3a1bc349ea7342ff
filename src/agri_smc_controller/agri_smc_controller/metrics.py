"""Tracking metrics of a closed-loop run (the numbers of ``./agri bench tracking``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agri_common.field import Field
from agri_common.types import BoolArray, FloatArray, Phase
from agri_smc_controller.closed_loop import ClosedLoopLog

EXCLUDED_PHASES = (Phase.TAKEOFF, Phase.LANDING, Phase.LANDED, Phase.IDLE)
DETOUR_RADIUS_M = 10.0
"""A sample is "near an obstacle" when its reference is within this distance of an obstacle's surface (m)."""


@dataclass(frozen=True)
class TrackingMetrics:
    """Tracking error and chattering of one run (all drones)."""

    max_error_m: float
    rms_error_m: float
    max_error_detour_m: float
    chattering: float
    chattering_thrust_nps: float
    chattering_moment_nmps: float
    max_error_per_drone_m: tuple[float, ...]
    evaluated_s: float

    def as_dict(self) -> dict[str, float | list[float]]:
        """JSON-ready form (rounded to 0.1 mm / 0.1 unit)."""
        return {
            "max_error_m": round(self.max_error_m, 5), "rms_error_m": round(self.rms_error_m, 5),
            "max_error_detour_m": round(self.max_error_detour_m, 5), "chattering": round(self.chattering, 1),
            "chattering_thrust_nps": round(self.chattering_thrust_nps, 1),
            "chattering_moment_nmps": round(self.chattering_moment_nmps, 1),
            "max_error_per_drone_m": [round(e, 5) for e in self.max_error_per_drone_m],
            "evaluated_s": round(self.evaluated_s, 2),
        }


def evaluation_mask(log: ClosedLoopLog) -> BoolArray:
    """(N, n) samples that count: a reference is tracked and its phase is not take-off/landing/ground."""
    excluded = np.isin(log.phase, [int(p) for p in EXCLUDED_PHASES])
    return np.asarray(~excluded & np.all(np.isfinite(log.reference_m), axis=-1))


def near_obstacle_mask(log: ClosedLoopLog, field: Field, radius_m: float = DETOUR_RADIUS_M) -> BoolArray:
    """(N, n) samples whose reference is within ``radius_m`` of an obstacle's surface."""
    xy = np.nan_to_num(log.reference_m[..., :2], nan=np.inf)
    near = np.zeros(xy.shape[:-1], dtype=np.bool_)
    for ob in field.obstacles:
        near |= np.linalg.norm(xy - ob.center, axis=-1) - ob.radius_m <= radius_m
    return near


def total_variation_per_s(signal: FloatArray, mask: BoolArray, dt_s: float) -> float:
    """Mean over drones of the total variation per second of ``signal`` (N, n[, k]) over masked steps."""
    d = np.abs(np.diff(signal, axis=0))
    if d.ndim == 3:
        d = d.sum(axis=-1)
    both = mask[1:] & mask[:-1]
    seconds = both.sum(axis=0) * dt_s
    tv = np.where(both, d, 0.0).sum(axis=0)
    ok = seconds > 0
    return float(np.mean(tv[ok] / seconds[ok])) if np.any(ok) else 0.0


def tracking_metrics(log: ClosedLoopLog, field: Field | None, dt_s: float) -> TrackingMetrics:
    """Metrics of ``log`` (control period ``dt_s``); ``field`` gives the obstacles."""
    mask = evaluation_mask(log)
    err = log.error_m
    sel = err[mask]
    per_drone = tuple(float(err[mask[:, i], i].max()) if mask[:, i].any() else 0.0 for i in range(err.shape[1]))
    near = mask & near_obstacle_mask(log, field) if field is not None else np.zeros_like(mask)
    thrust_tv = total_variation_per_s(log.thrust_n, mask, dt_s)
    moment_tv = total_variation_per_s(log.moment_nm, mask, dt_s)
    return TrackingMetrics(
        max_error_m=float(sel.max()) if sel.size else 0.0,
        rms_error_m=float(np.sqrt(np.mean(sel**2))) if sel.size else 0.0,
        max_error_detour_m=float(err[near].max()) if near.any() else 0.0,
        chattering=thrust_tv + moment_tv, chattering_thrust_nps=thrust_tv, chattering_moment_nmps=moment_tv,
        max_error_per_drone_m=per_drone, evaluated_s=float(mask.sum() * dt_s / max(err.shape[1], 1)),
    )
