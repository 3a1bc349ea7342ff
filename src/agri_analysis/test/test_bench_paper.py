"""The paper bench starts the fleet's own process list with each variant's methods,
the recorder first (so it sees every latched topic), and reads Table 2 from a report."""

from __future__ import annotations

from pathlib import Path

import pytest

from agri_analysis.bench_paper import TABLE2_KEYS, VARIANTS, _processes, _row
from agri_analysis.mission_data import DroneSeries, MissionData
from agri_analysis.report import build_report


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: v.name)
def test_variant_methods_reach_planner_and_controllers(tmp_path: Path, variant: object) -> None:
    procs = _processes(variant, tmp_path / "bag", tmp_path / "logs", {})  # type: ignore[arg-type]
    argv = {p.log_path.stem: " ".join(p.argv) for p in procs}
    assert procs[0].log_path.stem == "recorder"
    assert f"bag_path:={tmp_path / 'bag'}" in argv["recorder"]
    assert argv["planner"].endswith(f"method:={variant.planner_method}")  # type: ignore[attr-defined]
    assert argv["controller_container"].endswith(f"method:={variant.controller_method}")  # type: ignore[attr-defined]
    assert "paper_field_test.yaml" in argv["planner"]
    assert "lockstep_drone_timeout_s:=0.0" in argv["sim"]


def test_row_has_every_table2_column() -> None:
    import numpy as np
    from shapely.geometry import box

    from agri_common.field import Field

    d = DroneSeries(0, np.arange(3.0), np.arange(3), np.zeros((3, 3)), np.ones(3, bool), np.zeros(3, bool))
    report = build_report(MissionData(Path("b"), Field(box(0, 0, 10, 10)), (d,), ((),), ())).report
    row = _row(report)
    assert set(TABLE2_KEYS) <= set(row)
    assert row["over_spray_m2"] == report.over_spray_m2
    assert row["max_tracking_error_m"] is None  # no reference: NaN becomes null in the JSON
