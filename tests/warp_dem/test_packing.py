"""Dense random packing (``[dem.spheres] arrangement = "dense"``): porosity at two targets, reproducible
from its seed, size distributions by mass, the example case, refusals.

The porosity is checked independently of the packing's own sum of sphere volumes: the fraction of
200 000 random points of the region inside no sphere (standard error about 0.001), which counts
overlaps and spheres outside the region against it.
"""
from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphdem.adapters.dem_build import build_particles
from sphdem.adapters.dem_case import DemSpheres
from sphdem.adapters.packing import OVERLAP_TOLERANCE, dense_packing, diameter_bounds, sample_diameters
from sphdem.case import load, loads
from sphdem.errors import CaseError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "docs" / "examples" / "dense_bed.toml"


def group(side: float, porosity: float, **kw) -> DemSpheres:
    return DemSpheres(material="rock", radius=0.5, arrangement="dense", min=(0.0, 0.0, 0.0),
                      max=(side, side, side), porosity=porosity, **kw)


def point_porosity(x, r, lo, hi, n=200_000, seed=5) -> float:
    """Fraction of random points of [lo, hi] inside no sphere."""
    pts = np.asarray(lo) + np.random.default_rng(seed).random((n, 3)) * (np.asarray(hi) - np.asarray(lo))
    inside = np.zeros(n, dtype=bool)
    tree = cKDTree(pts)
    for ball in tree.query_ball_point(x, r):
        inside[ball] = True
    return float(1.0 - inside.mean())


def largest_overlap(x, r, lo, hi) -> float:
    """Largest pair overlap over the smaller radius, and face overlap over the sphere's radius."""
    pairs = cKDTree(x).query_pairs(2.0 * r.max(), output_type="ndarray")
    d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    pair = (r[pairs[:, 0]] + r[pairs[:, 1]] - d) / np.minimum(r[pairs[:, 0]], r[pairs[:, 1]])
    face = np.maximum(r[:, None] - (x - lo), r[:, None] - (hi - x)) / r[:, None]
    return float(max(pair.max(initial=-1.0), face.max()))


@pytest.mark.parametrize("porosity, side, sizes", [
    (0.45, 10.0, {}),
    (0.38, 10.0, {"size_distribution": "uniform", "size_spread": 0.6}),
])
def test_porosity_at_two_targets(porosity, side, sizes):
    s = group(side, porosity, **sizes)
    res, rep = dense_packing(s, "dem.spheres[0]")
    lo, hi = np.zeros(3), np.full(3, side)
    measured = point_porosity(res.x, res.r, lo, hi)
    print(f"\ntarget {porosity}: {rep['text']}; {res.iterations} iterations; porosity from random points "
          f"{measured:.4f}")
    assert largest_overlap(res.x, res.r, lo, hi) <= OVERLAP_TOLERANCE
    assert abs(measured - porosity) < 0.01
    assert abs(rep["porosity"] - porosity) < 0.01
    assert 3.0 < rep["coordination"] < 8.0
    assert rep["anisotropy"] < 0.05  # isotropic contact normals (sampling noise of a few thousand contacts)
    assert abs(rep["cubic_index"] - 0.6) < 0.03  # not a lattice (1.0 for simple cubic)
    assert rep["core_porosity"] < rep["porosity"]  # the layers along the faces are the looser ones


def test_same_seed_same_packing_other_seed_other_packing():
    a, _ = dense_packing(group(7.0, 0.45), "p")
    b, _ = dense_packing(group(7.0, 0.45), "p")
    c, _ = dense_packing(group(7.0, 0.45, seed=99), "p")
    assert np.array_equal(a.x, b.x) and np.array_equal(a.r, b.r)
    assert not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("dist, spread", [("uniform", 0.4), ("lognormal", 0.3)])
def test_size_distribution_by_mass(dist, spread):
    """D50 is the mass median; every diameter within the distribution's bounds."""
    s = group(7.0, 0.45, size_distribution=dist, size_spread=spread)
    d = sample_diameters(s, np.random.default_rng(3).random(400_000))
    a, b = diameter_bounds(s)
    assert d.min() >= a * (1 - 1e-12) and d.max() <= b * (1 + 1e-12)
    order = np.argsort(d)
    mass = np.cumsum(d[order] ** 3)
    d50 = d[order][np.searchsorted(mass, 0.5 * mass[-1])]
    assert abs(d50 - 1.0) < 5e-3
    if dist == "uniform":  # the mass is spread evenly over [a, b]: its quartiles at a + (b - a) / 4 ...
        q1 = d[order][np.searchsorted(mass, 0.25 * mass[-1])]
        assert abs(q1 - (a + 0.25 * (b - a))) < 5e-3


def test_packing_with_a_lognormal_distribution():
    s = group(8.0, 0.42, size_distribution="lognormal", size_spread=0.25)
    res, rep = dense_packing(s, "p")
    a, b = diameter_bounds(s)
    assert 2 * res.r.min() >= a * (1 - 1e-12) and 2 * res.r.max() <= b * (1 + 1e-12)
    assert abs(point_porosity(res.x, res.r, np.zeros(3), np.full(3, 8.0)) - 0.42) < 0.01


def test_example_case_runs_and_reports(tmp_path):
    case = load(EXAMPLE)
    s = case.dem.spheres[0]
    parts = build_particles(case.dem, "warp_dem")
    volume = math.prod(hi - lo for lo, hi in zip(s.min, s.max))
    assert abs(1 - np.sum(4 / 3 * math.pi * parts.radius**3) / volume - s.porosity) < 0.01
    text = EXAMPLE.read_text().replace("end_time = 0.2", "end_time = 0.004")
    short = tmp_path / "dense_bed.toml"
    short.write_text(text)
    out = subprocess.run([sys.executable, "-m", "sphdem", "run", str(short), "--device", "cpu", "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "dense packing:" in out.stdout and "coordination" in out.stdout


BASE = """
[case]
name = "bad"
[dem]
dt = 1e-4
end_time = 0.01
domain_min = [-1, -1, -1]
domain_max = [2, 2, 2]
[[dem.materials]]
name = "rock"
[[dem.spheres]]
material = "rock"
radius = 0.1
arrangement = "dense"
min = [0, 0, 0]
max = [{side}, {side}, {side}]
{extra}
"""


@pytest.mark.parametrize("extra, side, key, words", [
    ("size_spread = 0.2", 1, "size_spread", "single size has no spread"),
    ('size_distribution = "lognormal"', 1, "size_spread", "needs size_spread > 0"),
    ('size_distribution = "uniform"\nsize_spread = 1.0', 1, "size_spread", ">= 1"),
    ("porosity = 0.2", 0.6, "porosity", "holds no random packing this dense"),
])
def test_refusals_name_the_key(extra, side, key, words):
    with pytest.raises(CaseError) as e:
        case = loads(BASE.format(side=side, extra=extra), "bad.toml")
        build_particles(case.dem, "warp_dem")
    assert e.value.key.endswith(key) and words in str(e.value)


def test_other_arrangements_unchanged_by_new_keys():
    """A packed group ignores the dense keys: the same spheres whatever porosity says."""
    s = DemSpheres(material="rock", radius=0.1, arrangement="packed", min=(0, 0, 0), max=(1, 1, 1), count=50)
    from sphdem.adapters.dem_build import packed_positions
    assert np.array_equal(packed_positions(s, "p"), packed_positions(dataclasses.replace(s, porosity=0.3), "p"))


def test_dense_region_outside_the_dem_box_is_refused_before_packing():
    case = loads(BASE.format(side=1, extra="").replace("domain_max = [2, 2, 2]", "domain_max = [0.5, 2, 2]"), "b.toml")
    with pytest.raises(CaseError) as e:
        build_particles(case.dem, "warp_dem")
    assert e.value.key == "dem.spheres[0].max" and "dense spheres' centres" in str(e.value)


def test_porosity_in_the_core():
    """porosity_in = "core": the region less two D50 along every face holds the porosity asked; the
    whole region, its faces' looser layers included, is looser."""
    s = group(12.0, 0.40, porosity_in="core")
    res, rep = dense_packing(s, "p")
    print(f"\ncore target 0.40: {rep['text']}")
    core = point_porosity(res.x, res.r, np.full(3, 2.0), np.full(3, 10.0))
    assert abs(core - 0.40) < 0.01
    assert rep["porosity"] > 0.42
    with pytest.raises(CaseError) as e:
        dense_packing(group(4.0, 0.45, porosity_in="core"), "p")
    assert e.value.key == "p.porosity_in"
