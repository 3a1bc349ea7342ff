"""./agri plan: writes the plan JSON and PNG; bad input exits 2 writing nothing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agri_common.trajectory import LEADER_ID
from agri_planner.bench import main as bench_main
from agri_planner.cli import EXIT_BAD_INPUT, main
from agri_planner.plan_io import read_plan_trajectory

CONFIG = Path(__file__).resolve().parents[1] / "config"


def test_plan_writes_json_and_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out" / "plan.json"
    assert main([str(CONFIG / "paper_field_test.geojson"), "--out", str(out)]) == 0
    png = out.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads(out.read_text())
    assert doc["plan"]["method"] == "apf"
    assert doc["plan"]["keepout_entries"] == 0
    assert doc["plan"]["n_passes"] == 3
    assert len(doc["field"]["obstacles"]) == 3
    traj = read_plan_trajectory(out.read_text(), str(out))
    assert traj.drone_id == LEADER_ID
    assert traj.duration_s == pytest.approx(doc["plan"]["duration_s"])
    np.testing.assert_allclose(traj.position_m[0, :2], [0.0, 15.0], atol=0.01)
    assert "keep-out entries" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("text", "problem"),
    [("boundary: [[0, 0], [150, 0]]\n", "at least 3 vertices"),
     ("boundary: [[0, 0], [150, 0], [150, 90], [0, 90]]\nobstacles: [{name: p, center: [0, 15], radius_m: 2}]\n",
      "inside a keep-out"),
     ("boundary: [[0, 0], [150, 0], [150, 90], [0, 90]]\nobstacles: [{name: p, center: [1e9, 0], radius_m: 2}]\n",
      "wholly outside"),
     ("{{{{", "not valid YAML")],
)
def test_bad_input_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, problem: str
) -> None:
    field = tmp_path / "bad.yaml"
    field.write_text(text, encoding="utf-8")
    out_dir = tmp_path / "out"
    assert main([str(field), "--out", str(out_dir / "plan.json")]) == EXIT_BAD_INPUT
    assert not out_dir.exists()
    err = capsys.readouterr().err.strip()
    assert err.startswith("agri plan: ")
    assert str(field) in err
    assert problem in err
    assert len(err.splitlines()) == 1


def test_bad_option_exits_2(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as info:
        main([str(CONFIG / "paper_sim_field.yaml"), "--out", str(tmp_path / "p.json"), "--method", "dijkstra"])
    assert info.value.code == 2
    assert main([str(CONFIG / "paper_sim_field.yaml"), "--out", str(tmp_path / "p.json"), "--speed", "-1"]) == 2
    assert not (tmp_path / "p.json").exists()


def test_bench_writes_every_method(tmp_path: Path) -> None:
    out = tmp_path / "b" / "planner.json"
    assert bench_main(["--json", str(out), "--runs", "2"]) == 0
    doc = json.loads(out.read_text())
    assert set(doc["methods"]) == {"apf", "apf_classic", "astar"}
    for entry in doc["methods"].values():
        assert entry["reached"] is True
        assert entry["keepout_entries"] == 0
        assert {"median_ms", "max_ms", "path_length_m", "max_curvature_1pm"} <= set(entry)
        assert entry["max_ms"] >= entry["median_ms"] > 0
        assert entry["runs"] == 2
        assert entry["first_plan_ms"] > 0  # the first plan, reported apart from the median
        assert entry["minor_faults_median"] >= 0
    assert doc["import_s"] > 0  # a fresh process imported the planner and its kernels


def test_bench_reports_both_paper_fields(tmp_path: Path) -> None:
    out = tmp_path / "planner.json"
    assert bench_main(["--json", str(out), "--runs", "1", "--no-import-time"]) == 0
    doc = json.loads(out.read_text())
    assert doc["import_s"] is None
    assert set(doc["fields"]) == {"paper_sim_field", "paper_field_test"}
    assert doc["fields"]["paper_sim_field"]["methods"]["apf"]["path_length_m"] == doc["methods"]["apf"]["path_length_m"]
    for entry in doc["fields"].values():
        assert set(entry["methods"]) == {"apf", "apf_classic", "astar"}
        assert all(m["reached"] and m["keepout_entries"] == 0 for m in entry["methods"].values())
        assert entry["astar_over_apf"] > 0
    assert doc["load_average"]["before"] >= 0
