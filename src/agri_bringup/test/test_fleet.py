"""The fleet's process list (agri_bringup.fleet) and its CLI (fleet_cli)."""

from __future__ import annotations

import shlex
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agri_bringup import fleet_cli
from agri_bringup.errors import FleetConfigError
from agri_bringup.fleet import (
    HOME_SPACING_M,
    Backend,
    FleetOptions,
    Group,
    Layout,
    build_processes,
    check_field,
    homes_m,
    load_fleet_urls,
)

GEO_FIELD = Path(__file__).resolve().parents[2] / "agri_planner" / "config" / "paper_field_test.geojson"
"""The paper's field-test field at a WGS84 origin (what real aircraft need)."""


def _arg(spec_args: tuple[str, ...], key: str) -> str:
    """Value of ``-p key:=value`` in a --ros-args list."""
    for i, a in enumerate(spec_args):
        if a == "-p" and spec_args[i + 1].startswith(key + ":="):
            value = spec_args[i + 1].split(":=", 1)[1]
            return value[1:-1] if value.startswith("'") else value  # YAML-quoted string
    raise KeyError(key)


@given(st.integers(1, 64))
def test_homes_are_a_line_south_of_the_field_spaced_beyond_separation(n: int) -> None:
    h = homes_m(n)
    assert h.shape == (n, 3)
    assert np.all(h[:, 1] < 0.0)
    assert np.all(h[:, 2] == 0.0)
    if n > 1:
        assert np.allclose(np.diff(h[:, 0]), HOME_SPACING_M)
        assert HOME_SPACING_M >= 4.0


def test_default_homes_match_the_params_file() -> None:
    """fleet.yaml states the 5-drone homes literally; they must be the ones the launcher sets."""
    import yaml

    from agri_bringup.fleet import DEFAULT_PARAMS_FILE

    doc = yaml.safe_load(DEFAULT_PARAMS_FILE.read_text())
    h = homes_m(5)
    assert doc["formation"]["ros__parameters"]["homes_x_m"] == h[:, 0].tolist()
    assert doc["sim"]["ros__parameters"]["initial_positions"] == h.reshape(-1).tolist()


@given(st.integers(1, 24), st.sets(st.integers(0, 23), max_size=4))
def test_every_drone_has_exactly_one_controller(n: int, solo: set[int]) -> None:
    solo_ids = tuple(sorted(i for i in solo if i < n))
    procs = build_processes(FleetOptions(n_drones=n, solo_controllers=solo_ids))
    owners: list[int] = []
    for p in procs:
        if p.exe == "controller_container":
            owners += [int(v) for v in _arg(p.ros_args, "drone_ids").strip("[]").split(",")]
        elif p.exe == "controller_node":
            owners.append(int(_arg(p.ros_args, "drone_id")))
            assert f"__ns:=/drone_{_arg(p.ros_args, 'drone_id')}" in p.ros_args
    assert sorted(owners) == list(range(n))
    assert len({p.name for p in procs}) == len(procs), "log names must be unique"


def test_recorder_only_with_a_bag_and_started_first() -> None:
    assert all(p.exe != "recorder_node" for p in build_processes(FleetOptions()))
    procs = build_processes(FleetOptions(bag_path="/tmp/b"))
    assert procs[0].exe == "recorder_node"
    assert _arg(procs[0].ros_args, "bag_path") == "/tmp/b"
    # a separate recorder: the sim's start gate waits for it, so the bag starts at state 0
    sims = [p for p in build_processes(FleetOptions(bag_path="/tmp/b", layout=Layout.SPLIT)) if p.exe == "sim_node"]
    assert [_arg(p.ros_args, "wait_for_subscribers") for p in sims] == ["[recorder]"]
    assert all("wait_for_subscribers" not in " ".join(p.ros_args) for p in build_processes(FleetOptions()))
    # composed, whole fleet: the recorder lives in lockstep_fleet (no gate: it records from the loop)
    composed = build_processes(FleetOptions(bag_path="/tmp/b", layout=Layout.COMPOSED))
    assert [p.exe for p in composed].count("recorder_node") == 0
    (fleet,) = [p for p in composed if p.exe == "lockstep_fleet"]
    assert _arg(fleet.ros_args, "record") == "true"
    assert _arg(fleet.ros_args, "bag_path") == "/tmp/b"
    assert "wait_for_subscribers" not in " ".join(fleet.ros_args)
    # composed but split across hosts: the recorder stays on the ground station
    ground = build_processes(FleetOptions(bag_path="/tmp/b", layout=Layout.COMPOSED, group=Group.GROUND))
    assert ground[0].exe == "recorder_node"


def test_mavlink_sim_backend_has_a_bridge_per_drone_and_realtime_controllers() -> None:
    procs = build_processes(FleetOptions(backend=Backend.MAVLINK_SIM, n_drones=3))
    exes = [p.exe for p in procs]
    assert "sim_node" not in exes
    assert exes.count("mavlink_vehicle") == 1
    bridges = [p for p in procs if p.exe == "bridge_node"]
    ports = [int(_arg(b.ros_args, "connection_url").rsplit(":", 1)[1]) for b in bridges]
    assert len(set(ports)) == 3
    ctrls = [p for p in procs if p.exe == "controller_node"]
    assert len(ctrls) == 3
    assert all(_arg(c.ros_args, "lockstep") == "false" for c in ctrls)
    # no /clock without the lockstep sim: wall time, and the simulated vehicles are started by their bridges
    assert all(_arg(c.ros_args, "use_sim_time") == "false" for c in ctrls)
    assert all(_arg(b.ros_args, "auto_start") == "true" for b in bridges)
    # one reference clock: the controllers start theirs at the bridge's reference_start (after the
    # autopilot's take-off), and mission_node counts mission time from the first (wall-stamped) status
    assert all(_arg(c.ros_args, "start_from_vehicle") == "true" for c in ctrls)
    mission = next(p for p in procs if p.exe == "mission_node")
    assert _arg(mission.ros_args, "status_clock") == "wall"
    # one start for the fleet: the bridges hover at their take-off height until mission_node's /fleet/start
    assert _arg(mission.ros_args, "start_barrier") == "true"
    assert all(_arg(b.ros_args, "wait_for_fleet_start") == "true" for b in bridges)
    lockstep = build_processes(FleetOptions())
    assert _arg(next(p for p in lockstep if p.exe == "mission_node").ros_args, "status_clock") == "sim"


def test_real_aircraft_are_never_auto_started(tmp_path: Path) -> None:
    f = tmp_path / "fleet.yaml"
    f.write_text("drones:\n  - {id: 0, url: 'udpin:0.0.0.0:15001'}\n")
    procs = build_processes(FleetOptions(backend=Backend.MAVLINK, n_drones=1, fleet_file=f, bag_path="/b",
                                         field_file=GEO_FIELD))
    bridges = [p for p in procs if p.exe == "bridge_node"]
    assert bridges
    assert all(_arg(b.ros_args, "auto_start") == "false" for b in bridges)
    # the operator flies them up; they start together at mission_node's /fleet/start
    assert all(_arg(b.ros_args, "wait_for_fleet_start") == "true" for b in bridges)
    assert _arg(next(p for p in procs if p.exe == "mission_node").ros_args, "start_barrier") == "true"
    rec = next(p for p in procs if p.exe == "recorder_node")
    assert _arg(rec.ros_args, "use_sim_time") == "false"


def test_mavlink_backend_takes_urls_from_the_fleet_file(tmp_path: Path) -> None:
    f = tmp_path / "fleet.yaml"
    f.write_text("drones:\n  - {id: 1, url: 'udpin:0.0.0.0:15001'}\n  - {id: 0, url: 'tcp:10.0.0.2:5760'}\n")
    assert load_fleet_urls(f, 2) == ["tcp:10.0.0.2:5760", "udpin:0.0.0.0:15001"]
    procs = build_processes(FleetOptions(backend=Backend.MAVLINK, n_drones=2, fleet_file=f, field_file=GEO_FIELD))
    assert [_arg(p.ros_args, "connection_url") for p in procs if p.exe == "bridge_node"] == [
        "tcp:10.0.0.2:5760", "udpin:0.0.0.0:15001"]
    with pytest.raises(FleetConfigError, match="no url for drones \\[2\\]"):
        load_fleet_urls(f, 3)


@pytest.mark.parametrize("text", ["bad: [", "boundary: [[0, 0], [1, 0]]\n", ""])
def test_broken_field_refuses_take_off_naming_the_file(tmp_path: Path, text: str,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "field.yaml"
    f.write_text(text)
    with pytest.raises(FleetConfigError, match="refusing to take off"):
        check_field(f)
    assert fleet_cli.main(["--field", str(f)]) == 2
    captured = capsys.readouterr()
    assert str(f) in captured.err
    assert captured.out == ""


def test_cli_lines_round_trip_through_the_shell(capsys: pytest.CaptureFixture[str]) -> None:
    assert fleet_cli.main(["--drones", "3", "--solo-controllers", "2", "--summary", ""]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [shlex.split(line) for line in lines]
    # fleet.sh (the CLI) defaults to the composed layout without a recorder; FleetOptions() to split
    expected = build_processes(FleetOptions(n_drones=3, solo_controllers=(2,), layout=Layout.COMPOSED))
    assert [(r[0], r[1], r[2], tuple(r[3:])) for r in rows] == [(p.name, p.pkg, p.exe, p.ros_args) for p in expected]
    assert "lockstep_fleet" in [r[2] for r in rows]
    assert fleet_cli.main(["--bag", "/tmp/b"]) == 0  # recording: composed, the recorder in lockstep_fleet
    exes = [shlex.split(line)[2] for line in capsys.readouterr().out.splitlines()]
    assert "lockstep_fleet" in exes
    assert "recorder_node" not in exes
    # recording a fleet split across hosts: a separate recorder on the ground, the split layout it keeps up with
    assert fleet_cli.main(["--bag", "/tmp/b", "--group", "air"]) == 0
    air = {shlex.split(line)[2] for line in capsys.readouterr().out.splitlines()}
    assert {"sim_node", "controller_container"} <= air
    assert fleet_cli.main(["--bag", "/tmp/b", "--group", "ground"]) == 0
    assert "recorder_node" in [shlex.split(line)[2] for line in capsys.readouterr().out.splitlines()]
    assert fleet_cli.main(["--bag", "/tmp/b", "--layout", "split"]) == 0
    assert {"sim_node", "recorder_node"} <= {shlex.split(line)[2] for line in capsys.readouterr().out.splitlines()}


@given(st.integers(1, 24), st.sets(st.integers(0, 23), max_size=4))
def test_composed_layout_puts_sim_and_shared_controllers_in_one_process(n: int, solo: set[int]) -> None:
    solo_ids = tuple(sorted(i for i in solo if i < n))
    procs = build_processes(FleetOptions(n_drones=n, solo_controllers=solo_ids, layout=Layout.COMPOSED))
    exes = [p.exe for p in procs]
    shared = [i for i in range(n) if i not in solo_ids]
    assert "controller_container" not in exes
    if shared:  # one process: the sim's parameters and the container's drone_ids
        (composed,) = [p for p in procs if p.exe == "lockstep_fleet"]
        assert _arg(composed.ros_args, "drone_ids") == "[" + ",".join(map(str, shared)) + "]"
        assert _arg(composed.ros_args, "n_drones") == str(n)
        assert "sim_node" not in exes
    else:  # nothing to compose: the plain sim
        assert exes.count("sim_node") == 1
        assert "lockstep_fleet" not in exes
    assert exes.count("controller_node") == len(solo_ids)
    air = build_processes(FleetOptions(n_drones=n, solo_controllers=solo_ids, layout=Layout.COMPOSED,
                                       group=Group.AIR))
    assert ("lockstep_fleet" in [p.exe for p in air]) == bool(shared)


def test_bad_options_are_refused() -> None:
    with pytest.raises(FleetConfigError):
        FleetOptions(n_drones=0)
    with pytest.raises(FleetConfigError, match="solo_controllers"):
        FleetOptions(n_drones=2, solo_controllers=(5,))


@given(st.sampled_from(list(Backend)), st.integers(1, 5))
def test_ground_and_air_groups_partition_the_fleet(backend: Backend, n: int) -> None:
    from agri_bringup.fleet import Group

    def names(group: Group) -> list[str]:
        return [p.name for p in build_processes(FleetOptions(backend=backend, n_drones=n, bag_path="/b", group=group,
                                                             fleet_file=_FLEET_FILE, field_file=GEO_FIELD))]

    ground, air, every = names(Group.GROUND), names(Group.AIR), names(Group.ALL)
    assert sorted(ground + air) == sorted(every)
    assert set(ground) == {"recorder", "mission", "formation", "planner"}


_FLEET_FILE = Path(__file__).resolve().parents[1] / "config" / "fleet_mavlink.yaml"


def test_real_aircraft_are_placed_by_the_fields_origin_and_refused_without_one(tmp_path: Path) -> None:
    f = tmp_path / "fleet.yaml"
    f.write_text("drones:\n  - {id: 0, url: 'udpin:0.0.0.0:15001'}\n")
    origin = check_field(GEO_FIELD).origin
    assert origin is not None
    procs = build_processes(FleetOptions(backend=Backend.MAVLINK, n_drones=1, fleet_file=f, field_file=GEO_FIELD))
    bridge = next(p for p in procs if p.exe == "bridge_node")
    assert float(_arg(bridge.ros_args, "field_origin_lat_deg")) == pytest.approx(origin.lat_deg)
    assert float(_arg(bridge.ros_args, "field_origin_lon_deg")) == pytest.approx(origin.lon_deg)
    assert _arg(bridge.ros_args, "fence_field_file") == str(GEO_FIELD)
    with pytest.raises(FleetConfigError, match="has no WGS84 origin"):
        build_processes(FleetOptions(backend=Backend.MAVLINK, n_drones=1, fleet_file=f))  # the YAML sim field
    # the simulated ones too: EKF origins at their homes, placed from the field origin the simulator is given
    sim = build_processes(FleetOptions(backend=Backend.MAVLINK_SIM, n_drones=1))
    vehicle = next(p for p in sim if p.exe == "mavlink_vehicle")
    sim_bridge = next(p for p in sim if p.exe == "bridge_node")
    assert _arg(vehicle.ros_args, "ekf_origin_at_home") == "true"
    for key in ("field_origin_lat_deg", "field_origin_lon_deg"):
        assert _arg(vehicle.ros_args, key) == _arg(sim_bridge.ros_args, key)
