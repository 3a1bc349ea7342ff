"""Every agri_msgs message crosses Fast DDS between two separate processes intact."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from agri_common.launch import NodeProcess

HELPER = Path(__file__).parent / "helpers" / "msg_exchange.py"
TYPES = ["Trajectory", "DroneState", "DroneCommand", "Field", "MissionStatus", "PlanInfo", "FleetState", "FleetCommand"]


@pytest.mark.graph
def test_every_message_round_trips_between_processes(tmp_path: Path) -> None:
    with NodeProcess([sys.executable, str(HELPER), "send"], tmp_path / "sender.log"):
        result = subprocess.run(
            [sys.executable, str(HELPER), "receive"], capture_output=True, text=True, timeout=60, check=False
        )
    assert result.returncode == 0, result.stdout + result.stderr
    for name in TYPES:
        assert f"OK {name}" in result.stdout
