"""The DEM cross-check: shipped cases on Warp DEM and LIGGGHTS, and other codes' trajectory files."""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from sphdem.adapters.dem_simulation import Trajectory
from sphdem.cli import main as cli
from sphdem.crosscheck import run_case
from sphdem.errors import InputError
from sphdem.validation.crosscheck import Run, warp_option
from sphdem.validation.cases.dem_incline import TOTAL

WARP = [Run("warp_dem", "warp_dem")]


def failed(report):
    return [(m.name, m.value, m.reference, m.error) for m in report.metrics if not m.passed]


def test_impacts_on_warp_dem_meet_the_formulas(tmp_path):
    rep = run_case("dem_impact", WARP, "cpu", tmp_path, reference="warp_dem", quiet=True)
    assert len(rep.metrics) == 6 and not failed(rep)  # e and t_c of wall and pair impacts within 1 %
    assert (tmp_path / "report.html").exists() and json.loads((tmp_path / "report.json").read_text())["passed"]


def test_incline_with_the_total_cap_follows_the_rigid_body_solution(tmp_path):
    runs = [Run(TOTAL, "warp_dem", modify=warp_option(tangential_limit="total")), Run("warp_dem", "warp_dem")]
    rep = run_case("dem_incline", runs, "cpu", tmp_path, reference="warp_dem", quiet=True)
    names = [m.name for m in rep.metrics if "rigid-body" in m.name]
    assert len(names) == 2 and not failed(rep)


@pytest.mark.liggghts
@pytest.mark.parametrize("name", ["dem_impact", "dem_incline",
                                  pytest.param("dem_settling", marks=pytest.mark.slow(seconds=94)),
                                  pytest.param("dem_collapse", marks=pytest.mark.slow(seconds=120))])
def test_shipped_cross_check_against_liggghts(name, tmp_path):
    rep = run_case(name, None, "cpu", tmp_path, quick=True, quiet=True)
    assert rep.metrics and not failed(rep), failed(rep)


@pytest.mark.liggghts
@pytest.mark.slow(seconds=40)
def test_stone_engines_agree_and_the_bonded_representation_is_measured(tmp_path):
    rep = run_case("dem_stone", None, "cpu", tmp_path, quiet=True)
    by_name = {m.name: m for m in rep.metrics}
    clump = by_name["warp_dem (clump) vs liggghts: centre-of-mass path"]
    assert clump.passed and clump.value < 1e-9  # the same rigid clump tumbles alike to round-off
    bonded = by_name["warp_dem vs liggghts: centre-of-mass path"]
    # The seed's bonded stone is not rigid: its bonds resist no twisting and carry no tangential
    # force when unloaded, so the bottom spheres roll and the stone tips over later than the
    # clump (measured: 0.17 of the travel, above the 3 %; reported, not hidden).
    assert 0.0 < bonded.value < 0.5 and np.isfinite(bonded.value)
    # glued bonds (bond_cohesion = 1e12 N), 100 times stiffer, are the rigid limit of bonded spheres:
    # they follow the clump within the 3 % (measured 0.0061)
    glued = by_name["warp_dem (glued bonds, 100 k_n) vs liggghts: centre-of-mass path"]
    assert glued.passed and 0.0 < glued.value < 0.03


def test_other_codes_trajectories_are_compared_in_the_documented_layout(tmp_path):
    case_file = tmp_path / "fall.toml"
    case_file.write_text("""
[case]
name = "fall"
[dem]
dt = 1e-4
end_time = 0.2
domain_min = [-2, -2, -1]
domain_max = [2, 2, 3]
[[dem.materials]]
name = "rock"
[[dem.spheres]]
material = "rock"
radius = 0.2
min = [-0.6, -0.6, 0.5]
max = [0.6, 0.6, 1.0]
[[dem.walls]]
type = "plane"
material = "rock"
point = [0, 0, 0]
normal = [0, 0, 1]
""")
    # 'our code' = Warp DEM written to a file, 'their code' = a copy with a 1 % error in the fall
    rep = run_case(str(case_file), WARP, "cpu", tmp_path / "a", reference="warp_dem", save_trajectories=True,
                   quiet=True)
    mine = Trajectory.load(tmp_path / "a" / "trajectory_warp_dem.h5")
    assert mine.position.shape == (201, 9, 3) and mine.code == "warp_dem"  # end / 200 by default
    theirs = tmp_path / "theirs.h5"
    with h5py.File(theirs, "w") as f:
        order = np.arange(9)[::-1]  # any row order: rows are matched by id
        for name in ("time", "id", "radius", "position", "velocity"):
            data = getattr(mine, name)
            if name in ("id", "radius"):
                data = data[order]
            elif name != "time":
                data = data[:, order].copy()
                if name == "position":
                    data[..., 2] = mine.position[:, order, 2][0] + 1.01 * (data[..., 2] - data[:1, :, 2])
            f.create_dataset(name, data=data)
    code = cli(["crosscheck", "dem", str(case_file), "--engines", "", "--trajectory", f"mine={tmp_path / 'a' / 'trajectory_warp_dem.h5'}",
                "--trajectory", f"theirs={theirs}", "--reference", "mine", "--out", str(tmp_path / "b"),
                "--tolerance", "0.005"])
    report = json.loads((tmp_path / "b" / "fall" / "report.json").read_text())
    com = next(m for m in report["metrics"] if "centre-of-mass path of all" in m["name"])
    assert com["value"] == pytest.approx(0.01, rel=0.05)  # the 1 % error in the fall is what it reports
    assert code == 1 and not report["passed"]  # 1 % > the 0.5 % asked for


def test_trajectory_files_with_the_wrong_layout_are_named(tmp_path):
    bad = tmp_path / "bad.h5"
    with h5py.File(bad, "w") as f:
        f["time"] = np.arange(3.0)
        f["id"] = np.arange(1, 5)
        f["radius"] = np.ones(4)
        f["position"] = np.zeros((3, 5, 3))
        f["velocity"] = np.zeros((3, 4, 3))
    with pytest.raises(InputError, match=r"'/position' has shape \(3, 5, 3\), expected \(3, 4, 3\)"):
        Trajectory.load(bad)
    with h5py.File(bad, "a") as f:
        del f["velocity"]
    with pytest.raises(InputError, match="dataset '/velocity' missing"):
        Trajectory.load(bad)
    assert cli(["crosscheck", "dem", "dem_impact", "--trajectory", "nofile"]) == 2


def test_export_initial_particles(tmp_path):
    out = tmp_path / "init.h5"
    assert cli(["crosscheck", "dem", "dem_stone", "--export-initial", str(out)]) == 0
    t = Trajectory.load(out)
    assert t.position.shape == (1, 4, 3) and list(t.body) == [0, 0, 0, 0]


def test_realisations_are_averaged_before_the_codes_are_compared():
    from sphdem.validation.crosscheck import compare_bulk, realisation_runs

    runs = realisation_runs("liggghts", 3, lambda case, k: (case, k))
    assert [r.label for r in runs] == ["liggghts", "liggghts#2", "liggghts#3"]
    assert runs[0].modify is None and runs[2].modify("c") == ("c", 2)
    # single realisations of "a" differ by up to 9 %, the means by 1 %
    measured = {"warp_dem": {"a": 1.04}, "warp_dem#2": {"a": 0.96}, "liggghts": {"a": 1.03}, "liggghts#2": {"a": 0.95}}
    metrics, notes = compare_bulk(measured, "liggghts", {"a": 0.02}, {}, 1.0, "test")
    assert len(metrics) == 1 and metrics[0].name == "warp_dem vs liggghts: a"
    assert metrics[0].value == pytest.approx(1.00) and metrics[0].reference == pytest.approx(0.99)
    assert metrics[0].passed
    assert any("2 and 2 realisations" in n for n in notes)


@pytest.mark.liggghts
def test_runs_at_once_give_what_they_give_one_after_another(tmp_path):
    # with jobs > 1 on the CPU, LIGGGHTS runs from threads and Warp DEM runs in worker processes
    from sphdem.case import load
    from sphdem.crosscheck import shipped
    from sphdem.validation.crosscheck import collect

    check = shipped("dem_impact")
    case = load(check.case_file(True))
    runs = [Run("liggghts", "liggghts"), Run("warp_dem", "warp_dem"), Run("liggghts#2", "liggghts"),
            Run("warp_dem#2", "warp_dem")]
    apart = collect(case, runs, "cpu", tmp_path / "a", 1e-3, quiet=True, jobs=2)
    alone = collect(case, runs[:2], "cpu", tmp_path / "b", 1e-3, quiet=True, jobs=1)
    assert list(apart) == ["liggghts", "warp_dem", "liggghts#2", "warp_dem#2"]
    for label in ("liggghts", "warp_dem"):
        for again in (label, f"{label}#2"):
            assert apart[again].code == again
            np.testing.assert_array_equal(apart[again].position, alone[label].position)
            np.testing.assert_array_equal(apart[again].velocity, alone[label].velocity)
