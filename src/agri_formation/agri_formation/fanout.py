"""Fan the leader trajectory out into every drone's whole-mission reference.

Pipeline (all ROS-free):

1. validate the inputs (finite, increasing time, non-empty, the formation fits the field);
2. lanes ``leader + o_i u`` and detours on the cross line (:mod:`agri_formation.deform`);
3. the formation's time law: stretch the clock where a detour needs it, resample at
   ``dt_s`` (:mod:`agri_formation.timelaw`) and carry the detours to the new samples
   (:mod:`agri_formation.resample_kernels`; recomputed there when a check fails), so the
   guarantees are checked exactly at the published samples;
4. the mission wrap (:mod:`agri_formation.mission`);
5. spray flags and section control (:mod:`agri_formation.section`);
6. the guarantees checked on every sample (:mod:`agri_formation.checks`); a plan that
   fails one raises :class:`FormationError` and nothing is produced.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon

from agri_common.field import Field
from agri_common.trajectory import Trajectory
from agri_common.types import BoolArray, FloatArray, Phase
from agri_formation.assemble_kernels import masks_kernel, yaw_kernel
from agri_formation.checks import (
    TOLERANCE_M,
    checked_margins,
    field_region,
    max_field_excess_m,
    max_field_excess_where_m,
    min_clearance_m,
    min_separation_m,
)
from agri_formation.config import FormationConfig, MissionConfig
from agri_formation.deform import deform_lateral
from agri_formation.diff_kernels import moving_kinematics_kernel
from agri_formation.errors import FormationConfigError, FormationError
from agri_formation.kernels import arclength_kernel, positions_kernel
from agri_formation.lateral import first_lateral_axis, lateral_axes
from agri_formation.mission import Segment, wrap_mission
from agri_formation.publish import fleet_trajectories
from agri_formation.resample_kernels import changing_kernel, hermite_slopes, resampled_lateral_kernel
from agri_formation.section import base_spray, section_control
from agri_formation.timelaw import (
    LeaderSamples,
    derivatives,
    refine_warp,
    refine_warp_from,
    retime,
    warp_factor,
    warp_factor_from,
)

_RETIME_ROUNDS = 4
"""Retimings at most: the first uses the detours on the leader's samples; later ones
slow down where the published samples still exceed the acceleration budget."""

RESAMPLE_WIDENING_M = 2e-3
"""How much wider the first round plans the keep-outs' bounds and the spacing when later
rounds interpolate its detours at their own samples (m): for the interpolant's sag
between the leader's samples."""

DETOUR_TOLERANCE_M = 1e-3
"""A sample whose lateral coordinate differs from its lane by more than this is a detour (m)."""


@dataclass(frozen=True)
class FormationPart:
    """The formation part of the mission (n drones, N equal-time samples)."""

    leader: LeaderSamples
    axis: FloatArray  # (N, 2) lateral axis
    lateral_m: FloatArray  # (n, N) lateral coordinate s_i
    positions_m: FloatArray  # (n, N, 3)

    def detour(self, offsets_m: FloatArray) -> BoolArray:
        """(n, N) samples off the lane."""
        return np.asarray(np.abs(self.lateral_m - offsets_m[:, None]) > DETOUR_TOLERANCE_M)


@dataclass(frozen=True)
class FormationPlan:
    """The fan-out of one leader plan."""

    trajectories: tuple[Trajectory, ...]
    deformed: tuple[bool, ...]
    formation_slice: slice
    min_clearance_m: float
    min_separation_m: float
    detour_samples: BoolArray  # (n, N_total)

    @property
    def path_length_m(self) -> tuple[float, ...]:
        """Whole-mission path length per drone (m)."""
        return tuple(t.path_length_m() for t in self.trajectories)


def formation_width_m(field: Field, axis_xy: FloatArray) -> float:
    """Extent of the field along the lateral axis (m)."""
    ring = np.asarray(field.boundary.exterior.coords)
    proj = ring @ axis_xy
    return float(proj.max() - proj.min())


def _validate(leader: Trajectory, field: Field, cfg: FormationConfig) -> None:
    if leader.n < 2:
        raise FormationError(f"leader trajectory has {leader.n} sample(s); it needs at least 2")
    axis0 = first_lateral_axis(leader.yaw_rad, leader.spray, cfg.frame)
    width = formation_width_m(field, axis0)
    need = cfg.n_drones * cfg.spacing_m
    if need > width + 1e-9:
        raise FormationConfigError(
            f"{cfg.n_drones} drones at {cfg.spacing_m} m spacing need {need:.1f} m; "
            f"field {field.name!r} is {width:.1f} m wide across the passes"
        )


def formation_part(
    leader: Trajectory, field: Field, cfg: FormationConfig, regions: tuple[Polygon, Polygon], *, exact: bool = False,
) -> FormationPart:
    """Detoured, retimed formation part (steps 2 and 3).

    Unless ``exact``, the detours are planned once, on the leader's samples (bounds
    :data:`RESAMPLE_WIDENING_M` wider), and every later round interpolates them at its
    resampled samples (:mod:`agri_formation.resample_kernels`); ``exact`` plans them afresh
    on every round's samples.
    """
    offsets = np.asarray(cfg.offsets_m)

    def lateral(ls: LeaderSamples, widen_m: float) -> tuple[FloatArray, FloatArray]:
        axis = np.ascontiguousarray(lateral_axes(ls.yaw_rad, ls.spray, cfg.frame))
        spraying = ls.phase == int(Phase.SPRAY)
        ell = np.empty(ls.n)
        arclength_kernel(np.ascontiguousarray(ls.xy_m), ell)
        s = deform_lateral(ls.xy_m, axis, ell, offsets, field=field, regions=regions,
                           spraying=spraying, cfg=cfg, widen_m=widen_m)
        return axis, s

    def geometry(ls: LeaderSamples, widen_m: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        axis, s = lateral(ls, widen_m)
        pos = np.empty((s.shape[0], ls.n, 3))
        positions_kernel(np.ascontiguousarray(ls.xy_m), s, axis, ls.z_m, pos)
        return axis, s, pos

    ls0 = LeaderSamples.from_trajectory(leader)
    slopes, moving = np.empty(0), np.empty(0, dtype=np.bool_)
    if exact:
        axis0, s0, pos0 = geometry(ls0, 0.0)
        sigma = warp_factor(ls0.t_s, pos0, ls0.xy_m, cfg)
    else:  # the kinematics form the positions on their windows only (the values of positions_kernel's)
        axis0, s0 = lateral(ls0, RESAMPLE_WIDENING_M)
        sigma = np.ones(ls0.n)
        if ls0.n >= 3:
            changing = np.empty(ls0.n - 1, dtype=np.bool_)
            changing_kernel(s0, axis0, changing)
            speed, acc, mov = np.empty(ls0.n), np.empty(ls0.n), np.empty(ls0.n, dtype=np.bool_)
            moving_kinematics_kernel(ls0.t_s, s0, np.ascontiguousarray(ls0.xy_m), axis0, ls0.z_m, speed, acc, mov,
                                     changing, True)
            sigma = warp_factor_from(ls0.t_s, speed=speed, acc=acc, moving=mov, cfg=cfg)
        slopes, moving = np.empty_like(s0), np.empty(ls0.n, dtype=np.bool_)
        hermite_slopes(ls0.t_s, s0, slopes, moving)
    for _ in range(_RETIME_ROUNDS):
        ls1, tau_j = retime(ls0, sigma, cfg.dt_s)
        if exact:
            axis, s, pos = geometry(ls1, 0.0)
            sigma, done = refine_warp(sigma, ls0.t_s, tau_j, ls1.t_s, positions_m=pos, leader_xy_m=ls1.xy_m, cfg=cfg)
        else:
            axis = np.ascontiguousarray(lateral_axes(ls1.yaw_rad, ls1.spray, cfg.frame))
            s = np.empty((offsets.shape[0], ls1.n))
            resampled_lateral_kernel(ls0.t_s, s0, slopes, moving, tau_j, s)
            if ls1.n < 3:
                break
            changing = np.empty(ls1.n - 1, dtype=np.bool_)
            changing_kernel(s, axis, changing)
            speed, acc, mov = np.empty(ls1.n), np.empty(ls1.n), np.empty(ls1.n, dtype=np.bool_)
            moving_kinematics_kernel(ls1.t_s, s, ls1.xy_m, axis, ls1.z_m, speed, acc, mov, changing, False)
            sigma, done = refine_warp_from(sigma, ls0.t_s, tau_j, speed=speed, acc=acc, moving=mov, cfg=cfg)
        if done:
            break
    if not exact:  # the positions of the last round's samples (resampled_kernel's)
        pos = np.empty((offsets.shape[0], ls1.n, 3))
        positions_kernel(ls1.xy_m, s, axis, ls1.z_m, pos)
    return FormationPart(ls1, axis, s, pos)


def _concat(segments: list[Segment], n: int) -> tuple[FloatArray, FloatArray]:
    if not segments:
        return np.zeros((n, 0, 3)), np.zeros(0, dtype=np.uint8)
    pos = np.concatenate([s.positions_m for s in segments], axis=1)
    phase = np.concatenate([np.full(s.positions_m.shape[1], int(s.phase), dtype=np.uint8) for s in segments])
    return pos, phase


def _wrap_margins(field: Field, segments: list[Segment],
                  margins: dict[int, tuple[FloatArray, float, float]]) -> tuple[float, float]:
    """The smallest clearance and separation over the wrap's segments: a route's, from its checks
    (``margins``, by the checked array), the others' (take-off and landing) computed. The wrap's
    samples are these segments' and the take-off's ground sample, whose clearance (in the plane)
    and separation (the drones level) are those of the climb above it; the last transit sample
    is dropped, the formation's first."""
    clr = sep = float("inf")
    for seg in segments:
        known = margins.get(id(seg.positions_m))
        if known is not None and known[0] is seg.positions_m:
            c, d = known[1], known[2]
        else:
            c, d = min_clearance_m(field, seg.positions_m), min_separation_m(seg.positions_m)
        clr, sep = min(clr, c), min(sep, d)
    return clr, sep


def _checked_part(
    leader: Trajectory, field: Field, cfg: FormationConfig, regions: tuple[Polygon, Polygon], *, exact: bool,
) -> tuple[FormationPart, float, float, BoolArray]:
    """The formation part, its clearance and separation and its base valve flags, once every
    guarantee holds at every sample (else :class:`FormationError`)."""
    part = formation_part(leader, field, cfg, regions, exact=exact)
    spraying = part.leader.phase == int(Phase.SPRAY)
    why, clr_mid, sep_mid = checked_margins(field, part.positions_m, cfg.min_separation_m,
                                            clearance_min_m=cfg.tracking_buffer_m)
    if why is not None:
        raise FormationError(f"formation part of plan {leader.plan_id}: {why}")
    # Base valve flags: on only over the field (within TOLERANCE_M of it), where a sample is at
    # most TOLERANCE_M outside the field plus margin (margin >= 0); so the spraying check need
    # only visit the spraying samples with the valve off, and finds the same excess above it.
    spray_mid = base_spray(field, part.positions_m[..., :2], spraying[None, :])
    for what, excess in (
        ("spraying", max_field_excess_where_m(regions[0], part.positions_m, spraying[None, :] & ~spray_mid)),
        ("turning", max_field_excess_m(regions[1], part.positions_m, ~spraying) if np.any(~spraying) else 0.0),
    ):
        if excess > TOLERANCE_M:
            raise FormationError(
                f"formation part of plan {leader.plan_id} ({what}): a drone leaves the field plus margin "
                f"by {excess:.3f} m"
            )
    return part, clr_mid, sep_mid, spray_mid


def fan_out(
    leader: Trajectory, field: Field, cfg: FormationConfig | None = None,
    mission: MissionConfig | None = None, wrap: bool = True,
) -> FormationPlan:
    """Every drone's reference for the leader plan (whole mission when ``wrap``).

    Raises:
        FormationConfigError: the formation does not fit the field.
        FormationError: a guarantee cannot be met (the reason names drone and place).
    """
    cfg = cfg or FormationConfig()
    mission = mission or MissionConfig()
    _validate(leader, field, cfg)
    n, dt = cfg.n_drones, cfg.dt_s
    # While spraying a drone may overhang the boundary by the field's keep-out margin
    # plus the tracking buffer: the same allowance for tracking error as at the keep-outs,
    # which lets a detour pass on the boundary side of a keep-out that reaches the edge.
    spray_margin_m = (
        field.keepout_margin_m + cfg.tracking_buffer_m if cfg.field_margin_m is None else cfg.field_margin_m
    )
    regions = (field_region(field, spray_margin_m), field_region(field, cfg.turn_margin_m))
    try:
        part, clr_mid, sep_mid, spray_mid = _checked_part(leader, field, cfg, regions, exact=False)
    except FormationError:  # planned again the exact way (the first round's bumps did not hold)
        part, clr_mid, sep_mid, spray_mid = _checked_part(leader, field, cfg, regions, exact=True)
    xy_mid = part.positions_m[..., :2]

    margins: dict[int, tuple[FloatArray, float, float]] = {}  # id -> (array, clearance, separation)

    def ok(p: FloatArray) -> str | None:
        why, clr, sep = checked_margins(field, p, cfg.min_separation_m, clearance_min_m=cfg.tracking_buffer_m)
        if why is None:
            margins[id(p)] = (p, clr, sep)
        return why

    clr_wrap = sep_wrap = float("inf")
    if wrap:
        before, after = wrap_mission(part.positions_m, axis_first=part.axis[0], axis_last=part.axis[-1],
                                     cfg=mission, dt_s=dt, ok=ok)
        home0 = before[0].positions_m[:, :1, :].copy()
        home0[..., 2] = 0.0
        pre_pos, pre_phase = _concat(before, n)
        pre_pos = np.concatenate([home0, pre_pos[:, :-1]], axis=1)
        pre_phase = np.concatenate([[int(Phase.TAKEOFF)], pre_phase[:-1]]).astype(np.uint8)
        post_pos, post_phase = _concat(after, n)
        clr_wrap, sep_wrap = _wrap_margins(field, [*before, *after], margins)
    else:
        pre_pos, pre_phase = np.zeros((n, 0, 3)), np.zeros(0, dtype=np.uint8)
        post_pos, post_phase = np.zeros((n, 0, 3)), np.zeros(0, dtype=np.uint8)
    n_pre, n_mid, n_post = pre_pos.shape[1], part.leader.n, post_pos.shape[1]
    mid = slice(n_pre, n_pre + n_mid)
    n_all = n_pre + n_mid + n_post
    detour = np.empty((n, n_all), dtype=np.bool_)
    spray = np.empty((n, n_all), dtype=np.bool_)
    detour_on = masks_kernel(part.lateral_m, np.ascontiguousarray(cfg.offsets_m, dtype=np.float64),
                             DETOUR_TOLERANCE_M, np.ascontiguousarray(spray_mid, dtype=np.bool_), n_pre, detour, spray)
    if cfg.section_control and detour_on:
        spray[:, mid] = section_control(field, xy_mid, spray_mid, detour[:, mid], radius_m=cfg.spray_radius_m,
                                        min_new_fraction=cfg.section_min_new_fraction)
    # The (n, N, 3) arrays last, so that their validation reads them while they are still cached.
    t = np.concatenate([
        np.arange(n_pre) * dt, n_pre * dt + part.leader.t_s,
        n_pre * dt + part.leader.t_s[-1] + np.arange(1, n_post + 1) * dt,
    ])
    positions = np.concatenate([pre_pos, part.positions_m, post_pos], axis=1)
    phase = np.concatenate([pre_phase, part.leader.phase, post_phase]).astype(np.uint8)
    vel, acc = derivatives(t, positions)
    yaw, yaw_rate = np.empty_like(t), np.empty_like(t)
    yaw_kernel(np.ascontiguousarray(part.leader.yaw_rad, dtype=np.float64), n_pre, n_post, t, yaw, yaw_rate)
    trajs = fleet_trajectories(t, positions, vel, acc, yaw_rad=yaw, yaw_rate_radps=yaw_rate, spray=spray, phase=phase,
                               plan_id=leader.plan_id)
    return FormationPlan(
        trajectories=trajs, deformed=tuple(bool(np.any(detour[i])) for i in range(n)), formation_slice=mid,
        min_clearance_m=min(clr_mid, clr_wrap), min_separation_m=min(sep_mid, sep_wrap),
        detour_samples=detour,
    )


def warm_up() -> float:
    """Fan out a small plan (one pole on a lane) so the numba kernels are compiled or loaded
    from their cache before the first real plan; returns the seconds it took."""
    import time

    from agri_common.field import field_from_dict
    from agri_formation.demo_leader import boustrophedon_leader
    from agri_formation.kernels import refine_excess_kernel
    from agri_formation.timelaw import kinematics

    t0 = time.perf_counter()
    fld = field_from_dict({"name": "warm-up", "boundary": [[0, 0], [40, 0], [40, 18], [0, 18]],
                           "obstacles": [{"name": "pole", "center": [20, 4], "radius_m": 1.0}]})
    fan_out(boustrophedon_leader((0.0, 40.0), (9.0,)), fld, FormationConfig(n_drones=3))
    # A refinement round's kernel, which so small a plan may not need (section control's
    # kernels compile whole on its first window).
    z = np.zeros(4)
    refine_excess_kernel(z, z, z, z, z, np.zeros(4, dtype=np.bool_), 4.0, 7.0, np.zeros(4))
    # The exact re-plan's kinematics (on the positions), which a plan that passes its checks never runs.
    kinematics(np.arange(4, dtype=np.float64), np.zeros((2, 4, 3)), np.zeros((4, 2)), np.zeros(3, dtype=np.bool_))
    return time.perf_counter() - t0
