"""The DEM cross-checks as validation cases: the harness finds them and runs them through their CROSSCHECK."""
import json

import pytest

from sphdem.crosscheck import SHIPPED, shipped
from sphdem.validation import harness


def test_every_shipped_crosscheck_is_a_validation_case_of_its_own_name():
    cases = {c.name: c for c in harness.discover()}
    for name in SHIPPED:
        assert shipped(name).name == name and cases[name].title == shipped(name).title
        assert cases[name].needs == ("liggghts",)


@pytest.mark.liggghts
def test_the_harness_runs_a_crosscheck_case_and_reports_its_metrics(tmp_path):
    report = harness.run_all(True, "cpu", tmp_path, only=["dem_impact"], log=lambda *a: None)
    (entry,) = report["cases"]
    assert entry["status"] == "passed", entry.get("reason")
    names = [m["name"] for m in entry["metrics"]]
    # each code against the formulas, and Warp DEM against LIGGGHTS
    assert "warp_dem: wall normal: restitution" in names and "liggghts: pair normal: contact time" in names
    assert "warp_dem vs liggghts: wall oblique: spin" in names
    assert (tmp_path / "dem_impact" / "report.json").exists()
    assert json.loads((tmp_path / "report.json").read_text())["passed"] is True
