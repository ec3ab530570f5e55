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


# ---- under a surface mesh (below) --------------------------------------------------------------------
MOUND = ROOT / "docs" / "examples" / "dense_mound.toml"


def plane_mesh(path: Path, z0: float, slope: float, y_to: float = 11.0) -> Path:
    """An STL of the plane z = z0 - slope x over x in [-1, 11], y in [-1, y_to] (two triangles)."""
    import meshio

    pts = np.array([[-1.0, -1.0, z0 + slope], [11.0, -1.0, z0 - 11 * slope], [11.0, y_to, z0 - 11 * slope],
                    [-1.0, y_to, z0 + slope]])
    meshio.write_points_cells(str(path), pts, [("triangle", np.array([[0, 1, 2], [0, 2, 3]]))], binary=False)
    return path


def under_plane_porosity(x, r, z0, slope, n=400_000, seed=5) -> float:
    """Fraction of random points of the box [0, 10]^3 under z = z0 - slope x inside no sphere."""
    pts = np.random.default_rng(seed).random((n, 3)) * 10.0
    pts = pts[pts[:, 2] < z0 - slope * pts[:, 0]]
    inside = np.zeros(len(pts), dtype=bool)
    for ball in cKDTree(pts).query_ball_point(x, r):
        inside[ball] = True
    return float(1.0 - inside.mean())


def test_packing_under_a_sloping_face(tmp_path):
    """A 1:2 face over a 10 D50 box: the porosity asked over the region under it (its volume from the
    height field within 1e-6 of the exact 500 m^3), and every sphere under the plane to within
    OVERLAP_TOLERANCE of its radius (float32 mesh: 1e-6 m more)."""
    plane_mesh(tmp_path / "face.stl", 7.5, 0.5)
    s = group(10.0, 0.45, below="face.stl")
    from sphdem.adapters.packing_surface import surface_region
    assert abs(surface_region(s, "p", tmp_path, "cpu").volume / 500.0 - 1.0) < 1e-6
    res, rep = dense_packing(s, "p", "cpu", tmp_path)
    measured = under_plane_porosity(res.x, res.r, 7.5, 0.5)
    height = res.x[:, 2] - (7.5 - 0.5 * res.x[:, 0])  # of the centre above the plane, vertically
    top = height / math.sqrt(1.25) + res.r  # of the sphere's highest point above the plane, along its normal
    print(f"\nunder a 1:2 face, target 0.45: {rep['text']}; porosity from random points {measured:.4f}; "
          f"centres at least {-height.max():.4f} m under the plane, sphere tops {-top.max():.2e} m")
    assert abs(measured - 0.45) < 0.01 and abs(rep["porosity"] - 0.45) < 0.01
    assert top.max() <= OVERLAP_TOLERANCE * res.r.min() + 1e-6
    assert height.max() <= -res.r.min()  # a centre lies a radius (times sqrt(1.25)) under the face
    assert largest_overlap(res.x, res.r, np.zeros(3), np.full(3, 10.0)) <= OVERLAP_TOLERANCE
    assert rep["core_porosity"] < rep["porosity"]


@pytest.mark.parametrize("z0, slope, y_to", [
    (12.03, 1.0, 11.0),  # cut by the box's top for x < 2.03, inside a grid cell
    (12.03, 1.3, 5.03),  # the mesh stands over half the box only: the rest is outside the region
    (9.01, 0.7, 11.0),  # meets the box's bottom inside the box
])
def test_region_volume_from_the_height_field(tmp_path, z0, slope, y_to):
    """The height field's volume (cells of D50 / 16) within 2e-4 of the exact one (the integral of the
    clipped plane, by a million-point midpoint sum along x) where the mesh stands over the whole box;
    where its edge crosses the box, within half a cell times that edge's length (10 m) times the box's
    height (10 m) more: a cell is in or out by its centre."""
    from sphdem.adapters.packing_surface import surface_region
    plane_mesh(tmp_path / "face.stl", z0, slope, y_to)
    volume = surface_region(group(10.0, 0.45, below="face.stl"), "p", tmp_path, "cpu").volume
    x = (np.arange(1_000_000) + 0.5) * 1e-5
    exact = float(np.clip(z0 - slope * x, 0.0, 10.0).sum() * 1e-5 * min(y_to, 10.0))
    print(f"\nz = {z0} - {slope} x, y to {y_to}: height-field volume {volume:.6f} m^3, exact {exact:.6f}, "
          f"relative error {volume / exact - 1.0:.2e}")
    edge = 0.5 * (1.0 / 16.0) * 10.0 * 10.0 if y_to < 10.0 else 0.0
    assert abs(volume - exact) < 2e-4 * exact + edge


def test_mound_example_case_packs_under_its_face(tmp_path):
    from sphdem.adapters.packing_surface import surface_region
    case = load(MOUND)
    s = case.dem.spheres[0]
    parts = build_particles(case.dem, "warp_dem", base_dir=case.base_dir)
    volume = surface_region(s, "p", case.base_dir, "cpu").volume
    assert abs(1 - np.sum(4 / 3 * math.pi * parts.radius**3) / volume - s.porosity) < 0.01
    face = np.interp(parts.position[:, 0], [0.3, 1.05], [0.5, 0.0])  # crest, 1:1.5 face, toe
    assert np.all(parts.position[:, 2] < face)
    short = tmp_path / "dense_mound.toml"  # run from another folder: the mesh is found next to the case
    short.write_text(MOUND.read_text().replace("end_time = 0.2", "end_time = 0.004"))
    (tmp_path / "mound_face.stl").write_bytes((MOUND.parent / "mound_face.stl").read_bytes())
    out = subprocess.run([sys.executable, "-m", "sphdem", "run", str(short), "--device", "cpu", "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "dense packing:" in out.stdout


@pytest.mark.parametrize("content, words", [(None, "not found"), (b"solid x\nfacet nonsense\n", "not a readable")])
def test_missing_or_corrupt_mesh_is_exit_2_naming_below(tmp_path, content, words):
    case = tmp_path / "bad.toml"
    case.write_text(BASE.format(side=1, extra='below = "face.stl"'))
    if content is not None:
        (tmp_path / "face.stl").write_bytes(content)
    out = subprocess.run([sys.executable, "-m", "sphdem", "run", str(case), "--device", "cpu", "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    assert out.returncode == 2, out.stderr[-2000:]
    assert "dem.spheres[0].below" in out.stderr and words in out.stderr and "Traceback" not in out.stderr


def test_below_is_refused_where_it_cannot_hold(tmp_path):
    plane_mesh(tmp_path / "face.stl", -5.0, 0.0)  # under the box's bottom: no region
    with pytest.raises(CaseError) as e:
        dense_packing(group(10.0, 0.45, below="face.stl"), "p", "cpu", tmp_path)
    assert e.value.key == "p.below" and "no part of the region" in str(e.value)
    with pytest.raises(CaseError) as e:
        dense_packing(group(10.0, 0.45, below="face.stl", porosity_in="core"), "p", "cpu", tmp_path)
    assert e.value.key == "p.porosity_in"
    with pytest.raises(CaseError) as e:
        loads(BASE.format(side=1, extra='below = "face.stl"').replace('"dense"', '"packed"'), "b.toml")
    assert e.value.key == "dem.spheres[0].below"


ERGUN = ROOT / "validation" / "cases" / "coupled_ergun" / "case.toml"


@pytest.mark.parametrize("spread, refused", [(0.2, False), (0.5, True)])
def test_coupling_support_holds_a_dense_groups_largest_diameter(spread, refused):
    """D50 = 2 mm under a 2.5 mm support; uniform sizes up to 2.4 mm pass, up to 3 mm do not."""
    text = ERGUN.read_text().replace("radius = 0.0005\n", 'radius = 0.001\narrangement = "dense"\n'
                                     f'size_distribution = "uniform"\nsize_spread = {spread}\n')
    if not refused:
        loads(text, str(ERGUN))
        return
    with pytest.raises(CaseError) as e:
        loads(text, str(ERGUN))
    assert e.value.key == "coupling.support" and "largest DEM diameter 0.003 m" in str(e.value)


def test_resource_count_of_a_dense_group_names_its_porosity():
    from sphdem import resources
    case = load(EXAMPLE)
    n, key, setting = resources.dem_count(case.dem)
    assert key == "dem.spheres[0].porosity" and "porosity = 0.42" in setting and "volume_fraction" not in setting
    assert abs(n / build_particles(case.dem, "warp_dem").n - 1.0) < 0.02
