"""Overflow post-processing on synthetic frames: stone centres, displacements, profiles, discharge."""
import shutil

import numpy as np
import pytest

from sphdem.adapters.dem_build import build_particles, rotation_matrix
from sphdem.case import load
from sphdem.output import FrameWriter
from sphdem.validation.cases.overflow import COARSE_DIR
from sphdem.validation.cases.overflow.report import caisson_estimate, discharge, make_report
from sphdem.validation.cases.overflow.stones import crest_profile, displacement, group_summary, stones_of

CASE = COARSE_DIR / "overflow_coarse_permeable.toml"


def dem_block(x, parts):
    return {"position": x, "radius": parts.radius, "body": parts.body, "group": parts.group}


def test_centre_of_mass_is_the_mass_weighted_mean_and_survives_a_rotation():
    r = np.array([0.3, 0.1, 0.2, 0.2])
    x = np.array([[0.0, 0, 0], [1.0, 0, 0], [5.0, 5, 5], [5.0, 5, 6]])
    dem = {"position": x, "radius": r, "body": np.array([0, 0, 1, 1]), "group": np.array([0, 0, 1, 1])}
    s = stones_of(dem)
    assert s.com[0] == pytest.approx([1.0 * 0.001 / 0.028, 0, 0])  # r^3 weights 0.027, 0.001
    assert s.com[1] == pytest.approx([5.0, 5.0, 5.5])
    assert s.mass[1] == pytest.approx(2650 * 4 / 3 * np.pi * 2 * 0.008)
    assert s.diameter[1] == pytest.approx(2 * (2 * 0.008) ** (1 / 3))
    R = rotation_matrix([1.0, 2.0, 0.5], 1.1)
    x2 = x.copy()
    x2[2:] = (x[2:] - s.com[1]) @ R.T + s.com[1]
    d = displacement(dem, dict(dem, position=x2))
    assert np.allclose(d.d, 0.0, atol=1e-12)


def synthetic_run(tmp_path, shift_armour, shift_mound, frames=3):
    """A run folder holding the coarse case and frames in which the stones move rigidly."""
    out = tmp_path / "run"
    out.mkdir()
    shutil.copyfile(CASE, out / "case.toml")
    shutil.copyfile(COARSE_DIR / "caisson.stl", out / "caisson.stl")
    case = load(out / "case.toml")
    parts = build_particles(case.dem, case.dem.engine)
    names = parts.group_names
    arm, mnd = parts.group == names.index("armour"), parts.group == names.index("mound")
    fw = FrameWriter(out)
    water = np.array([[1.0, 1.0, 1.0], [20.0, 3.0, 15.0]])
    for k in range(frames):
        f = k / (frames - 1)
        x = parts.position.copy()
        x[arm] += f * np.asarray(shift_armour)
        x[mnd] += f * np.asarray(shift_mound)
        fw.write(1.8 * f, 100 * k, {"fluid": {"position": water, "velocity": np.ones((2, 3))},
                                     "dem": dem_block(x, parts)})
    t = np.linspace(0.0, 1.8, 61)
    rate = 3000.0  # kg/s moved by the pump
    with open(out / "probes.csv", "w") as fh:
        fh.write("time,h_upstream,h_crown,h_armour,h_downstream,h_caisson_sea,h_caisson_harbour,caisson_fx,"
                 "caisson_fz,caisson_my,caisson_base_fz,recycled_mass_0\n")
        for tt in t:  # the caisson's loads grow linearly in time, its levels stay
            fh.write(f"{tt},{19.0},{3.0},{4.0},{7.0},{17.78},{3.78},{1e6 * tt},{2e5 * tt},{5e6 * tt},{3e5 * tt},"
                     f"{rate * tt}\n")
    return out, parts, rate, case


def test_report_displacements_profiles_and_discharge(tmp_path):
    out, parts, rate, case = synthetic_run(tmp_path, shift_armour=(1.0, 0.0, 0.2), shift_mound=(0.1, 0.0, 0.0))
    s = make_report(out, times=[0.0, 1.8])
    g = s["groups"]
    D = g["armour"]["diameter"]
    assert D == pytest.approx(0.8981, abs=1e-3)
    assert g["armour"]["mean_downstream"] == pytest.approx(1.0, abs=1e-9)
    assert g["armour"]["fraction_moved"] == 1.0  # |d| = 1.02 m > D
    assert g["armour"]["mean_uplift"] == pytest.approx(0.2, abs=1e-9)
    assert g["mound"]["mean_downstream"] == pytest.approx(0.1, abs=1e-9)
    assert g["mound"]["fraction_moved"] == 0.0  # 0.1 m < D of a mound stone (0.56 m)
    n_stones = len(parts.stones)
    assert g["armour"]["stones"] + g["mound"]["stones"] == n_stones
    width = case.domain.max[1] - case.domain.min[1]
    assert s["discharge_mean_second_half"] == pytest.approx(rate / 1000.0 / width, rel=1e-9)
    assert s["levels_final"]["h_downstream"] == pytest.approx(7.0 + case.probes[3].point[2])
    # the armour moved up by 0.2 m and 1 m downstream: material was deposited, none eroded upstream of it
    assert s["profile"]["deposited_area"] > 0.0
    rep = out / "report"
    # the caisson: the probes per metre of the slice, beside the estimate from the levels 20.5 m / 8 m
    c = s["caisson"]
    assert c["levels"]["sea_final"] == pytest.approx(20.5) and c["levels"]["harbour_final"] == pytest.approx(8.0)
    assert c["force_x"]["final"] == pytest.approx(1.8e6 / width)
    assert c["moment_y"]["mean_second_half"] == pytest.approx(5e6 * np.mean(np.linspace(0.0, 1.8, 61)[30:]) / width)
    assert c["uplift"]["final"] == pytest.approx(0.54e6 / width)
    assert c["force_x"]["estimate_final"] == pytest.approx(9810.0 * (146.625 - 18.0))
    for name in ("levels.png", "discharge.png", "caisson.png", "displacement.png", "profile.png", "side_t000.00.png",
                 "top_t001.80.png", "stones.csv", "summary.json"):
        assert (rep / name).stat().st_size > 500, name
    rows = (rep / "stones.csv").read_text().splitlines()
    assert len(rows) == n_stones + 1


def test_crest_profile_and_group_summary_by_hand():
    x = np.array([[0.2, 0, 1.0], [0.7, 0, 2.0], [1.6, 0, 0.5], [1.7, 0, 0.4]])
    dem = {"position": x, "radius": np.full(4, 0.1), "body": np.array([0, 1, 2, 2]), "group": np.array([0, 0, 1, 1])}
    prof = crest_profile(dem, np.array([0.0, 1.0, 2.0, 3.0]))
    assert prof[:2] == pytest.approx([2.1, 0.6]) and np.isnan(prof[2])
    moved = dict(dem, position=x + np.array([[0.5, 0, 0], [0.0, 0, 0], [-0.3, 0, 0], [-0.3, 0, 0]]))
    g = group_summary(displacement(dem, moved), ["a", "b"])
    assert g["a"]["mean_downstream"] == pytest.approx(0.25)
    assert g["a"]["fraction_moved"] == 0.5  # 0.5 m > D = 0.2 m for one of two
    assert g["b"]["mean_downstream"] == pytest.approx(-0.3)


def test_discharge_is_the_mass_rate_per_width():
    t = np.array([0.0, 1.0, 2.0, 4.0])
    m = np.array([0.0, 1000.0, 3000.0, 3000.0])
    tq, q = discharge(t, m, 1000.0, 2.0)
    assert tq == pytest.approx([0.5, 1.5, 3.0])
    assert q == pytest.approx([0.5, 1.0, 0.0])


def test_caisson_estimate_by_hand():
    # caisson x 10..22 m, base 2 m, crown 13.5 m, moments about its harbour heel (22, 2): sea 20.5 m
    # stands above the crown, the harbour at 8 m
    rg = 9810.0
    e = caisson_estimate(np.array([20.5, 1.0]), np.array([8.0, 1.0]), (10.0, 22.0, 2.0, 13.5), (22.0, 2.0), rg)
    face_sea = 11.5 * (20.5 - 0.5 * (2.0 + 13.5))  # the whole face, pressure rg (20.5 - z)
    arm_sea = 18.5 * 11.5**2 / 2 - 11.5**3 / 3  # integral of (20.5 - z)(z - 2) over the face
    uplift = 0.5 * (18.5 + 6.0) * 12.0  # linear from rg 18.5 at the seaward toe to rg 6 at the heel
    arm_uplift = 12.0**2 * (18.5 / 3 + 6.0 / 6)  # its moment about the heel
    assert e["force_x"][0] == pytest.approx(rg * (face_sea - 6.0**2 / 2))
    assert e["moment_y"][0] == pytest.approx(rg * (arm_sea - 6.0**3 / 6 + arm_uplift))
    assert e["uplift"][0] == pytest.approx(rg * uplift)
    # both levels below the base: no load
    assert e["force_x"][1] == 0.0 and e["moment_y"][1] == 0.0 and e["uplift"][1] == 0.0
