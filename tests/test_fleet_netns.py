"""Several hosts: the fleet split across two network namespaces joined by a veth
link, DDS over the link.

- ground station netns: planner, formation, recorder, mission (``--group ground``);
- vehicle netns: the sim and the controllers (``--group air``). The sim is one node
  for the whole fleet, so the lockstep hot loop (sim <-> controller_container)
  stays on one host, as on a companion computer that simulates; references,
  mission statuses and the recorder's copy of the states cross the link.

DDS discovery: ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET and ROS_STATIC_PEERS set to
the other end. Needs root and ``ip netns``; skips with the reason otherwise. Only
addresses inside the namespaces created here are used (10.231.<pid % 250>.0/30).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
from collections.abc import Iterator
from pathlib import Path

import fleet_run  # tests/conftest.py puts tests/ on sys.path
import pytest

from agri_analysis.bag_io import BagReader

pytestmark = pytest.mark.graph




def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=False)


@pytest.fixture
def netns_pair() -> Iterator[tuple[str, str, str, str]]:
    """Two namespaces (ground, air) joined by a veth pair; yields (ns_g, ns_a, ip_g, ip_a)."""
    if shutil.which("ip") is None:
        pytest.skip("no `ip` command (iproute2)")
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root")
    tag = f"{os.getpid() % 100000}"
    ns_g, ns_a = f"agri_g{tag}", f"agri_a{tag}"
    sub = f"10.231.{os.getpid() % 250}"
    ip_g, ip_a = f"{sub}.1", f"{sub}.2"
    if _ip("netns", "add", ns_g).returncode != 0:
        pytest.skip(f"cannot create a network namespace: {_ip('netns', 'add', ns_g).stderr.strip()}")
    try:
        steps = [
            ("netns", "add", ns_a),
            ("link", "add", f"vg{tag}", "type", "veth", "peer", "name", f"va{tag}"),
            ("link", "set", f"vg{tag}", "netns", ns_g),
            ("link", "set", f"va{tag}", "netns", ns_a),
            ("-n", ns_g, "addr", "add", f"{ip_g}/30", "dev", f"vg{tag}"),
            ("-n", ns_a, "addr", "add", f"{ip_a}/30", "dev", f"va{tag}"),
            ("-n", ns_g, "link", "set", f"vg{tag}", "up", "multicast", "on"),
            ("-n", ns_a, "link", "set", f"va{tag}", "up", "multicast", "on"),
            ("-n", ns_g, "link", "set", "lo", "up"),
            ("-n", ns_a, "link", "set", "lo", "up"),
            ("-n", ns_g, "route", "add", "224.0.0.0/4", "dev", f"vg{tag}"),
            ("-n", ns_a, "route", "add", "224.0.0.0/4", "dev", f"va{tag}"),
        ]
        for step in steps:
            res = _ip(*step)
            if res.returncode != 0:
                pytest.skip(f"cannot set up the veth link (ip {' '.join(step)}): {res.stderr.strip()}")
        yield ns_g, ns_a, ip_g, ip_a
    finally:
        _ip("netns", "del", ns_a)
        _ip("netns", "del", ns_g)


def _in_ns(ns: str, peer: str, argv: list[str], log: Path) -> subprocess.Popen[bytes]:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", ROS_STATIC_PEERS=peer)
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("wb") as fh:
        return subprocess.Popen(["ip", "netns", "exec", ns, *argv], stdout=fh, stderr=subprocess.STDOUT,
                                env=env, start_new_session=True)


def test_mission_across_two_hosts(tmp_path: Path, netns_pair: tuple[str, str, str, str]) -> None:
    ns_g, ns_a, ip_g, ip_a = netns_pair
    field = fleet_run.small_field(tmp_path)
    common = ["--field", str(field)]
    air = _in_ns(ns_a, ip_g, [str(fleet_run.FLEET_SH), "--log-dir", str(tmp_path / "air"), "--group", "air", *common],
                 tmp_path / "air.out")
    ground = _in_ns(ns_g, ip_a, [str(fleet_run.FLEET_SH), "--log-dir", str(tmp_path / "ground"), "--group", "ground",
                                 "--bag", str(tmp_path / "bag"), "--summary", str(tmp_path / "summary.json"),
                                 *common], tmp_path / "ground.out")
    try:
        rc = ground.wait(timeout=300.0)
    finally:
        for proc in (ground, air):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
                proc.wait(timeout=60.0)
    out = (tmp_path / "ground.out").read_text(errors="replace")
    assert rc == 0, out[-2000:] + (tmp_path / "air.out").read_text(errors="replace")[-2000:]
    with BagReader(tmp_path / "bag") as bag:
        topics = bag.topics()
        n_states = bag.count(["/fleet/state"])
    assert "/fleet/state" in topics, "the ground station records the vehicle side's states over the link"
    assert n_states > 1000
