"""Optional: one bridge against ArduPilot's own SITL (arm, takeoff, a setpoint leg, a 2 s link cut, land).

Runs only when AGRI_ARDUPILOT_SITL names an ``arducopter`` SITL binary (the project does not build
SITL); AGRI_ARDUPILOT_DEFAULTS may name a defaults parameter file. Loopback only.
"""

from __future__ import annotations

import os
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand
from agri_mavlink_bridge.bridge import Bridge
from agri_mavlink_bridge.config import BridgeConfig
from agri_mavlink_bridge.relay import UdpRelay

SITL = os.environ.get("AGRI_ARDUPILOT_SITL", "")
pytestmark = [
    pytest.mark.skipif(not SITL, reason="AGRI_ARDUPILOT_SITL is not set (path of an arducopter SITL binary); "
                                        "the project does not build SITL"),
    pytest.mark.slow,
    pytest.mark.realtime,
]


def _pump(b: Bridge, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        b.poll()
        b.tick()
        time.sleep(0.02)


def test_bridge_flies_arducopter_sitl(tmp_path: Path) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    # SITL sends to the relay as a UDP client; the relay forwards to the bridge's udpin port and can cut
    relay = UdpRelay(port).start()
    args = [SITL, "--model", "+", "--speedup", "1", "--home", "34.7512,113.6205,100,0", "-w",
            "--sim-address", "127.0.0.1", "--serial0", f"udpclient:127.0.0.1:{relay.port}"]
    if os.environ.get("AGRI_ARDUPILOT_DEFAULTS"):
        args += ["--defaults", os.environ["AGRI_ARDUPILOT_DEFAULTS"]]
    proc = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        b = Bridge(BridgeConfig(connection_url=f"udpin:127.0.0.1:{port}", ack_timeout_s=3.0, retry_min_s=0.5))
        end = time.monotonic() + 30.0
        while not b.link_ok and time.monotonic() < end:
            _pump(b, 0.2)
        assert b.link_ok
        assert b.set_mode("GUIDED").success
        end = time.monotonic() + 90.0
        while not b.arm().success:
            assert time.monotonic() < end, "SITL never became armable"
            _pump(b, 2.0)
        assert b.takeoff(5.0).success
        _pump(b, 10.0)
        assert b.snapshot().position_m[2] > 4.5
        p0 = b.snapshot().position_m
        t = np.array([0.0, 10.0])
        pos = np.array([p0, p0 + np.array([10.0, 0.0, 0.0])])
        ref = Trajectory(t_s=t, position_m=pos, velocity_mps=np.zeros((2, 3)), acceleration_mps2=np.zeros((2, 3)),
                         yaw_rad=np.zeros(2), yaw_rate_radps=np.zeros(2), spray=np.zeros(2, bool),
                         phase=np.full(2, 3, np.uint8))
        b.on_reference(ref)
        end = time.monotonic() + 12.0
        z = np.zeros(3)
        while time.monotonic() < end:
            b.on_command(ControlCommand(z, 392.0, z, z))
            _pump(b, 0.05)
        assert np.linalg.norm(b.snapshot().position_m - pos[1]) < 1.5
        relay.set_cut(True)
        _pump(b, 2.0)
        assert not b.link_ok
        assert not b.spraying
        relay.set_cut(False)
        _pump(b, 3.0)
        assert b.link_ok
        assert b.snapshot().mode == "GUIDED"
        assert b.land().success
        _pump(b, 15.0)
        assert not b.snapshot().armed
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        relay.stop()
