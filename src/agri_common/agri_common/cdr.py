"""Fast CDR (XCDR1, little endian, the rmw_fastrtps encoding) of the lockstep hot-path
messages, shared by sim_node and controller_container: agri_msgs/DroneState and
agri_msgs/FleetState, written with cached ``struct`` layouts straight from the
state arrays, and agri_msgs/DroneCommand / FleetCommand read back the same way;
for the controllers the inverse directions: a FleetState read into
:class:`DroneStateCore` records and a FleetCommand written from
:class:`ControlCommand` values.

rclpy converts a FleetState of 5 drones in about 50 us and its field setters cost
as much again; this encoder does both in a few microseconds. A published
``bytes`` goes through ``Publisher.publish`` (``publish_raw``) and a raw
subscription hands ``bytes`` to the callback. The tests check every field
against ``rclpy.serialization`` round trips, so a change of the .msg files or of
the wire encoding shows up there.

CDR rules used: a 4-byte encapsulation header (0x00 0x01 0x00 0x00 = CDR_LE),
then every primitive aligned to its size (8-byte types to 8) counted from the end
of that header; strings as uint32 length (including the NUL), bytes, NUL;
sequences as uint32 count then the elements.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TypeVar

import numpy as np

from agri_common.errors import TrajectoryError
from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, DroneStateCore

ENCAPSULATION = b"\x00\x01\x00\x00"
FRAME_ID = b"map\x00"


def _pad(offset: int, align: int) -> int:
    return (-offset) % align


@lru_cache(maxsize=64)
def _drone_layout(phase: int, mode_len: int) -> struct.Struct:
    """Struct of one DroneState that starts at payload offset ``phase`` (mod 8)."""
    fmt = ["<"]
    off = phase

    def add(code: str, size: int, align: int, count: int = 1) -> None:
        nonlocal off
        pad = _pad(off, align)
        if pad:
            fmt.append(f"{pad}x")
        fmt.append(f"{count}{code}" if count != 1 else code)
        off += pad + size * count

    add("i", 4, 4)  # header.stamp.sec
    add("I", 4, 4)  # header.stamp.nanosec
    add("I", 4, 4)  # frame_id length
    add("s", 1, 1, len(FRAME_ID))
    add("I", 4, 4)  # drone_id
    add("Q", 8, 8)  # step
    add("d", 8, 8, 14)  # position, velocity, attitude, angular_velocity, mass_kg, tank_l
    add("?", 1, 1, 2)  # spraying, armed
    add("I", 4, 4)  # mode length
    add("s", 1, 1, mode_len + 1)
    add("?", 1, 1, 4)  # link_ok, healthy, holding, landed
    return struct.Struct("".join(fmt))


@dataclass(frozen=True)
class DroneStateRow:
    """The fields of one DroneState as plain Python values (SI, ENU/FLU)."""

    drone_id: int
    values: Sequence[float]  # 12 kinematic values then mass_kg and tank_l (14)
    spraying: bool
    armed: bool
    mode: str
    link_ok: bool
    healthy: bool
    holding: bool
    landed: bool


def _pack_drone(buf: bytearray, offset: int, stamp: tuple[int, int, int], row: DroneStateRow) -> int:
    sec, nanosec, step = stamp
    mode = row.mode.encode("utf-8") + b"\x00"
    layout = _drone_layout((offset - len(ENCAPSULATION)) % 8, len(mode) - 1)
    end = offset + layout.size
    if len(buf) < end:
        buf.extend(bytes(end - len(buf)))
    layout.pack_into(buf, offset, sec, nanosec, len(FRAME_ID), FRAME_ID, row.drone_id, step, *row.values,
                     row.spraying, row.armed, len(mode), mode, row.link_ok, row.healthy, row.holding, row.landed)
    return end


def encode_drone_state(sec: int, nanosec: int, step: int, row: DroneStateRow) -> bytes:
    """Serialized agri_msgs/DroneState (header frame_id 'map')."""
    buf = bytearray(ENCAPSULATION)
    end = _pack_drone(buf, len(ENCAPSULATION), (sec, nanosec, step), row)
    return bytes(buf[:end])


_FLEET_HEAD = struct.Struct("<4siII4sQI")  # encapsulation, stamp, frame_id (ends at 16: aligned), step, count


def encode_fleet_state(sec: int, nanosec: int, step: int, rows: Sequence[DroneStateRow]) -> bytes:
    """Serialized agri_msgs/FleetState (every drone stamped like the fleet)."""
    buf = bytearray(_FLEET_HEAD.size)
    _FLEET_HEAD.pack_into(buf, 0, ENCAPSULATION, sec, nanosec, len(FRAME_ID), FRAME_ID, step, len(rows))
    offset = _FLEET_HEAD.size
    stamp = (sec, nanosec, step)
    for row in rows:
        offset = _pack_drone(buf, offset + _pad(offset - len(ENCAPSULATION), 4), stamp, row)
    return bytes(buf[:offset])


@dataclass(frozen=True)
class CommandRecord:
    """The fields of one DroneCommand the sim uses."""

    drone_id: int
    step: int
    collective_thrust_n: float
    moment_body_nm: tuple[float, float, float]
    spray: bool
    hold: bool


_U32 = struct.Struct("<I")


@lru_cache(maxsize=16)
def _command_tail(phase: int) -> tuple[struct.Struct, int]:
    """Struct of a DroneCommand after its header frame_id, starting at payload phase (mod 8);
    returns it and its leading padding."""
    pad_id = _pad(phase, 4)
    off = phase + pad_id + 4
    pad_step = _pad(off, 8)
    # drone_id, step, thrust_world (3 d), collective_thrust, moment_body (3 d), attitude_setpoint (3 d), spray, hold
    fmt = f"<{pad_id}xI{pad_step}xQ3dd3d3d??"
    return struct.Struct(fmt), pad_id


def _unpack_command(data: bytes, offset: int) -> tuple[CommandRecord, int]:
    base = len(ENCAPSULATION)
    offset += _pad(offset - base, 4)
    offset += 8  # stamp
    (n,) = _U32.unpack_from(data, offset)
    offset += 4 + n
    tail, _ = _command_tail((offset - base) % 8)
    f = tail.unpack_from(data, offset)
    rec = CommandRecord(drone_id=f[0], step=f[1], collective_thrust_n=f[5], moment_body_nm=(f[6], f[7], f[8]),
                        spray=f[12], hold=f[13])
    return rec, offset + tail.size


def decode_drone_command(data: bytes) -> CommandRecord:
    """Fields of a serialized agri_msgs/DroneCommand."""
    return _unpack_command(data, len(ENCAPSULATION))[0]


_R = TypeVar("_R")


def _decode_fleet(data: bytes, unpack: Callable[[bytes, int], tuple[_R, int]]) -> tuple[int, list[_R]]:
    """(step, items) of a serialized FleetState or FleetCommand: the header, the step, then a
    sequence of per-drone messages, each read by ``unpack(data, offset) -> (item, next offset)``."""
    base = len(ENCAPSULATION)
    offset = base + 8
    (n,) = _U32.unpack_from(data, offset)
    offset += 4 + n
    offset += _pad(offset - base, 8)
    (step,) = struct.unpack_from("<Q", data, offset)
    offset += 8
    (count,) = _U32.unpack_from(data, offset)
    offset += 4
    out = []
    for _ in range(count):
        item, offset = unpack(data, offset)
        out.append(item)
    return int(step), out


def decode_fleet_command(data: bytes) -> tuple[int, list[CommandRecord]]:
    """(step, commands) of a serialized agri_msgs/FleetCommand."""
    return _decode_fleet(data, _unpack_command)


# ----------------------------------------------------------------- controller side
# The inverse directions, for the controller container's hot path: a FleetState read
# straight into core states, and one FleetCommand written from core commands.


@dataclass(frozen=True)
class StateRecord:
    """One DroneState of a FleetState as the controllers use it."""

    drone_id: int
    step: int
    sec: int
    nanosec: int
    state: DroneStateCore

    @property
    def t_s(self) -> float:
        """Header stamp in seconds (the same sum as ``msg_convert.duration_to_seconds``)."""
        return float(self.sec) + float(self.nanosec) * 1e-9


_STAMP_LEN = struct.Struct("<iII")  # stamp.sec, stamp.nanosec, frame_id length


@lru_cache(maxsize=16)
def _state_body(phase: int) -> struct.Struct:
    """DroneState from drone_id to the mode length, starting at payload phase (mod 8), 4-aligned."""
    off = phase + 4  # drone_id
    pad_step = _pad(off, 8)
    off += pad_step + 8 + 14 * 8 + 2
    pad_mode = _pad(off, 4)
    return struct.Struct(f"<I{pad_step}xQ14d??{pad_mode}xI")


_FLAGS4 = struct.Struct("<????")


def _unpack_state(data: bytes, offset: int) -> tuple[StateRecord, int]:
    base = len(ENCAPSULATION)
    offset += _pad(offset - base, 4)
    sec, nanosec, n = _STAMP_LEN.unpack_from(data, offset)
    offset += 12 + n
    offset += _pad(offset - base, 4)
    body = _state_body((offset - base) % 8)
    f = body.unpack_from(data, offset)
    offset += body.size
    offset += f[-1]  # mode string with its NUL
    _link_ok, _healthy, holding, landed = _FLAGS4.unpack_from(data, offset)
    v = f[2:16]
    state = DroneStateCore(position_m=np.array(v[0:3]), velocity_mps=np.array(v[3:6]),
                           attitude_rad=np.array(v[6:9]), body_rate_radps=np.array(v[9:12]),
                           mass_kg=v[12], tank_l=v[13], spraying=f[16], landed=landed, holding=holding)
    return StateRecord(drone_id=f[0], step=f[1], sec=sec, nanosec=nanosec, state=state), offset + 4


def decode_fleet_state(data: bytes) -> tuple[int, list[StateRecord]]:
    """(step, per-drone records) of a serialized agri_msgs/FleetState."""
    return _decode_fleet(data, _unpack_state)


@lru_cache(maxsize=16)
def _command_layout(phase: int) -> struct.Struct:
    """A whole DroneCommand (header frame_id 'map') starting 4-aligned at payload phase (mod 8)."""
    off = phase + 12 + len(FRAME_ID)  # stamp, frame_id length, frame_id
    pad_id = _pad(off, 4)
    off += pad_id + 4
    pad_step = _pad(off, 8)
    return struct.Struct(f"<iII{len(FRAME_ID)}s{pad_id}xI{pad_step}xQ3dd3d3d??")


def encode_fleet_command(sec: int, nanosec: int, step: int,
                         commands: Sequence[tuple[int, int, ControlCommand]]) -> bytes:
    """Serialized agri_msgs/FleetCommand of (drone_id, step, command) triples, each stamped like the fleet."""
    buf = bytearray(_FLEET_HEAD.size)
    _FLEET_HEAD.pack_into(buf, 0, ENCAPSULATION, sec, nanosec, len(FRAME_ID), FRAME_ID, step, len(commands))
    offset = _FLEET_HEAD.size
    base = len(ENCAPSULATION)
    for drone_id, drone_step, cmd in commands:
        offset += _pad(offset - base, 4)
        layout = _command_layout((offset - base) % 8)
        end = offset + layout.size
        buf.extend(bytes(end - len(buf)))
        tw, mb, att = cmd.thrust_world_n, cmd.moment_body_nm, cmd.attitude_setpoint_rad
        layout.pack_into(buf, offset, sec, nanosec, len(FRAME_ID), FRAME_ID, drone_id, drone_step,
                         float(tw[0]), float(tw[1]), float(tw[2]), float(cmd.collective_thrust_n),
                         float(mb[0]), float(mb[1]), float(mb[2]), float(att[0]), float(att[1]), float(att[2]),
                         bool(cmd.spray), bool(cmd.hold))
        offset = end
    return bytes(buf[:offset])


# ----------------------------------------------------------------- references
# agri_msgs/Trajectory: tens of thousands of TrajectoryPoint per drone. A rclpy
# message builds (and converts) one Python object per point; here the points are
# one numpy structured array over the CDR bytes, in both directions.
#
# Layout: header (stamp, frame_id), drone_id (uint32), plan_id (uint64, so
# 8-aligned), the point count (uint32): the points therefore always start at
# payload offset 4 (mod 8), and every point is 104 bytes, starting 4 (mod 8):
# time_from_start (int32 sec, uint32 nanosec), 4 bytes of padding, position,
# velocity, acceleration (9 float64), yaw, yaw_rate (float64), spray (bool),
# phase (uint8), 2 bytes of padding to the next point.

TRAJECTORY_POINT_DTYPE = np.dtype({
    "names": ["sec", "nanosec", "pva", "yaw", "yaw_rate", "spray", "phase"],
    "formats": ["<i4", "<u4", ("<f8", (9,)), "<f8", "<f8", "u1", "u1"],
    "offsets": [0, 4, 12, 84, 92, 100, 101],
    "itemsize": 104,
})
_TRAJ_IDS = struct.Struct("<IQI")  # drone_id, (4 bytes padding before) plan_id, point count
_NS_PER_S = 1_000_000_000


def _header_end(data: bytes | bytearray | memoryview) -> tuple[int, int, int]:
    """(sec, nanosec, absolute offset just after the header's frame_id) of a CDR message."""
    sec, nanosec, n = _STAMP_LEN.unpack_from(data, len(ENCAPSULATION))
    return sec, nanosec, len(ENCAPSULATION) + 12 + n


def decode_header_stamp(data: bytes | bytearray | memoryview) -> tuple[int, int]:
    """(sec, nanosec) of the std_msgs/Header that starts a serialized message."""
    sec, nanosec = struct.unpack_from("<iI", data, len(ENCAPSULATION))
    return int(sec), int(nanosec)


_CLOCK = struct.Struct("<4siI")


def encode_clock(sec: int, nanosec: int) -> bytes:
    """Serialized rosgraph_msgs/Clock."""
    return _CLOCK.pack(ENCAPSULATION, sec, nanosec)


def _trajectory_head(data: bytes | bytearray | memoryview) -> tuple[int, int, int, int]:
    """(drone_id, plan_id, point count, offset of the first point) of a serialized agri_msgs/Trajectory."""
    base = len(ENCAPSULATION)
    if len(data) < base + 16 or bytes(data[:2]) != ENCAPSULATION[:2]:
        raise TrajectoryError(f"not a little-endian CDR agri_msgs/Trajectory ({len(data)} bytes)")
    try:
        _sec, _nanosec, off = _header_end(data)
        off += _pad(off - base, 4)
        (drone_id,) = _U32.unpack_from(data, off)
        off += 4
        off += _pad(off - base, 8)
        (plan_id,) = struct.unpack_from("<Q", data, off)
        (count,) = _U32.unpack_from(data, off + 8)
    except struct.error as exc:
        raise TrajectoryError(f"truncated agri_msgs/Trajectory ({len(data)} bytes): {exc}") from exc
    off += 12
    if (off - base) % 8 != 4 or off + count * TRAJECTORY_POINT_DTYPE.itemsize - 2 > len(data):
        raise TrajectoryError(f"agri_msgs/Trajectory of {count} points does not fit its {len(data)} bytes")
    return int(drone_id), int(plan_id), int(count), off


def decode_trajectory_ids(data: bytes | bytearray | memoryview) -> tuple[int, int]:
    """(drone_id, plan_id) of a serialized agri_msgs/Trajectory, without decoding its points
    (to name a trajectory that :func:`decode_trajectory` refuses). Raises TrajectoryError."""
    drone_id, plan_id, _, _ = _trajectory_head(data)
    return drone_id, plan_id


def decode_trajectory(data: bytes | bytearray | memoryview) -> Trajectory:
    """Core trajectory of a serialized agri_msgs/Trajectory (the values of ``trajectory_from_msg``).

    Raises TrajectoryError when the bytes are not a Trajectory (too short, bad
    encapsulation) or the trajectory itself is malformed.
    """
    drone_id, plan_id, count, off = _trajectory_head(data)
    # The last point has no padding after it: view count - 1 whole points, then the last one.
    buf = bytes(data[off:]) + b"\x00\x00"
    pts = np.frombuffer(buf, dtype=TRAJECTORY_POINT_DTYPE, count=count)
    t = pts["sec"].astype(np.float64) + pts["nanosec"].astype(np.float64) * 1e-9
    pva = np.array(pts["pva"], dtype=np.float64)
    return Trajectory(
        t_s=t, position_m=pva[:, 0:3], velocity_mps=pva[:, 3:6], acceleration_mps2=pva[:, 6:9],
        yaw_rad=np.array(pts["yaw"]), yaw_rate_radps=np.array(pts["yaw_rate"]),
        spray=pts["spray"] != 0, phase=np.array(pts["phase"], dtype=np.uint8),
        drone_id=int(drone_id), plan_id=int(plan_id),
    )


def decode_reference(data: bytes | bytearray | memoryview) -> tuple[Trajectory, float]:
    """(trajectory, header stamp in s as ``msg_convert.duration_to_seconds``) of a serialized reference."""
    traj = decode_trajectory(data)
    sec, nanosec = decode_header_stamp(data)
    return traj, float(sec) + float(nanosec) * 1e-9


def encode_trajectory(traj: Trajectory, sec: int = 0, nanosec: int = 0, frame_id: str = "map") -> bytes:
    """Serialized agri_msgs/Trajectory of ``traj`` (the bytes of ``serialize_message(trajectory_to_msg(...))``)."""
    frame = frame_id.encode("utf-8") + b"\x00"
    head = bytearray(ENCAPSULATION)
    head += struct.pack("<iII", sec, nanosec, len(frame)) + frame
    head += bytes(_pad(len(head) - len(ENCAPSULATION), 4))
    head += _U32.pack(int(traj.drone_id))
    head += bytes(_pad(len(head) - len(ENCAPSULATION), 8))
    head += struct.pack("<QI", int(traj.plan_id), traj.n)
    ns = np.rint(traj.t_s * _NS_PER_S).astype(np.int64)
    pts = np.zeros(traj.n, dtype=TRAJECTORY_POINT_DTYPE)
    pts["sec"] = ns // _NS_PER_S
    pts["nanosec"] = ns % _NS_PER_S
    pts["pva"] = np.hstack([traj.position_m, traj.velocity_mps, traj.acceleration_mps2])
    pts["yaw"] = traj.yaw_rad
    pts["yaw_rate"] = traj.yaw_rate_radps
    pts["spray"] = traj.spray
    pts["phase"] = traj.phase
    body = pts.tobytes()
    return bytes(head) + (body[:-2] if traj.n else body)
