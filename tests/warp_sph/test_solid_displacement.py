"""Solids standing in a [[fluid]] box displace its water: the builder keeps no fluid particle inside
a block or on the solid side of an stl wall, at any depth, and leaves the water around it as it is;
the hydrostatic pressure around a submerged closed box mesh keeps the hydrostatic case's 2 %."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull, cKDTree

from sphdem.adapters.warp_sph.geometry import build, displaced_summary
from sphdem.adapters.warp_sph.mesh_walls import mesh_solid
from sphdem.adapters.warp_sph.parameters import derive
from sphdem.case import load, loads
from sphdem.validation.runs import run, series, variant

# the unit box's corner c = i + 2 j + 4 k at (i, j, k); the 12 facets with outward normals
UNIT = [(i, j, k) for k in (0, 1) for j in (0, 1) for i in (0, 1)]
FACETS = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
          (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]


def box_triangles(lo, hi) -> np.ndarray:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return np.array([[lo + np.array(UNIT[c]) * (hi - lo) for c in f] for f in FACETS])


def octahedron(centre, radius) -> np.ndarray:
    """A closed octahedron, faces outwards: a solid whose faces lie off the lattice's planes."""
    c, tris = np.asarray(centre, float), []
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                a, b, z = c + [sx * radius, 0, 0], c + [0, sy * radius, 0], c + [0, 0, sz * radius]
                tri = [a, b, z] if sx * sy * sz > 0 else [a, z, b]
                tris.append(tri)
    return np.array(tris)


def write_stl(path, tris) -> None:
    lines = ["solid s"]
    for t in tris:
        lines += ["facet normal 0 0 0", "outer loop"] + [f"vertex {v[0]!r} {v[1]!r} {v[2]!r}" for v in t.tolist()]
        lines += ["endloop", "endfacet"]
    path.write_text("\n".join(lines + ["endsolid s"]) + "\n")


CASE = """
[domain]
min = [-0.1, -0.1, -0.1]
max = [0.7, 0.7, 0.6]
[sph]
dp = 0.02
wall_layers = 2
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.6, 0.6, 0.4]
[[walls]]
type = "tank"
min = [0.0, 0.0, 0.0]
max = [0.6, 0.6, 0.5]
{solid}
[run]
end_time = 0.1
"""


def fluid_of(tmp_path, solid: str = "", name: str = "case"):
    case = loads(CASE.format(solid=solid), str(tmp_path / f"{name}.toml"))
    parts = build(case, derive(case))
    return case, parts, parts.x[parts.wall < 0], parts.x[parts.wall == 1]


LO, HI = np.array([0.2, 0.14, 0.1]), np.array([0.42, 0.38, 0.3])
CENTRE, RADIUS = np.array([0.3, 0.31, 0.2]), 0.17


def inside_shape(shape: str, x: np.ndarray) -> np.ndarray:
    if shape == "box":
        return np.all((x > LO) & (x < HI), axis=1)
    return np.abs(x - CENTRE).sum(axis=1) < RADIUS


@pytest.mark.parametrize("shape", ["box", "octahedron"])
def test_an_obstacle_mesh_leaves_no_water_inside_it_and_the_water_around_it_as_it_is(tmp_path, shape):
    tris = box_triangles(LO, HI) if shape == "box" else octahedron(CENTRE, RADIUS)
    write_stl(tmp_path / "obstacle.stl", tris)
    _, _, open_water, _ = fluid_of(tmp_path, name="open")
    case, parts, water, wall = fluid_of(tmp_path, '[[walls]]\ntype = "stl"\nname = "obstacle"\nfile = "obstacle.stl"')
    inside = inside_shape(shape, open_water)
    assert inside.sum() > 500  # the solid is deep: far more than its layers hold
    np.testing.assert_array_equal(mesh_solid(case, 1, open_water, 0.02), inside)
    assert not inside_shape(shape, water).any()
    near_wall = np.isfinite(cKDTree(wall).query(open_water, distance_upper_bound=0.75 * 0.02)[0])
    # the water left is the open water less what lies inside the solid or beside its particles, in order
    np.testing.assert_array_equal(water, open_water[~inside & ~near_wall])
    assert parts.displaced == [(1, int(inside.sum()))]
    summary = f"walls[1] (obstacle) displaced {int(inside.sum())} fluid particles"
    assert displaced_summary(case, parts.displaced) == summary


def test_a_finely_meshed_ball_displaces_exactly_the_water_inside_its_polyhedron(tmp_path):
    # the convex hull of 2000 points on a sphere of radius 0.15 m (about 4000 faces): inside at any
    # depth where every face's half-space holds the point
    v = np.random.default_rng(0).normal(size=(2000, 3))
    hull = ConvexHull(v / np.linalg.norm(v, axis=1)[:, None])
    tris = hull.points[hull.simplices]
    inward = np.einsum("ij,ij->i", np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), tris[:, 0]) < 0
    tris[inward] = tris[inward][:, ::-1]
    write_stl(tmp_path / "ball.stl", tris * 0.15 + [0.3, 0.3, 0.2])
    _, _, open_water, _ = fluid_of(tmp_path, name="open")
    case, parts, water, _ = fluid_of(tmp_path, '[[walls]]\ntype = "stl"\nfile = "ball.stl"')
    exact = np.all((open_water - [0.3, 0.3, 0.2]) / 0.15 @ hull.equations[:, :3].T + hull.equations[:, 3] < 0, axis=1)
    assert exact.sum() > 1500
    np.testing.assert_array_equal(mesh_solid(case, 1, open_water, 0.02), exact)
    assert parts.displaced == [(1, int(exact.sum()))]


def test_a_thick_block_displaces_the_water_of_its_box_and_a_turned_one_its_turned_box(tmp_path):
    _, _, open_water, _ = fluid_of(tmp_path, name="open")
    for turn in (0.0, 0.3):
        block = f'[[walls]]\ntype = "block"\nmin = [0.2, 0.14, 0.1]\nmax = [0.42, 0.38, 0.3]\nrotation_z = {turn}'
        _, parts, water, _ = fluid_of(tmp_path, block, name=f"block{turn}")
        c, s = np.cos(-turn), np.sin(-turn)
        d = open_water[:, :2] - [0.31, 0.26]
        q = np.column_stack([0.31 + c * d[:, 0] - s * d[:, 1], 0.26 + s * d[:, 0] + c * d[:, 1], open_water[:, 2]])
        inside = np.all((q > [0.2, 0.14, 0.1]) & (q < [0.42, 0.38, 0.3]), axis=1)
        assert parts.displaced == [(1, int(inside.sum()))] and inside.sum() > 500
        kept = {tuple(p) for p in water.tolist()}
        assert not any(tuple(p) in kept for p in open_water[inside].tolist())


SUBMERGED = """
[case]
name = "submerged_box"
[domain]
min = [0.0, 0.0, -0.05]
max = [0.12, 0.09, 0.3]
periodic = ["x", "y"]
[physics]
density = 1000.0
viscosity = 1.0e-3
[sph]
dp = 0.01
artificial_viscosity = 0.02
density_diffusion = "fourtakas"
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.12, 0.09, 0.16]
[[walls]]
type = "tank"
min = [0.0, 0.0, 0.0]
max = [0.12, 0.09, 0.3]
open = ["+z", "-x", "+x", "-y", "+y"]
[[walls]]
type = "stl"
name = "box"
file = "box.stl"
{probes}
[run]
end_time = 0.25
[output]
probe_interval = 0.01
"""
H = 0.16
#: (x, y, z) m: beside the box (the gap between its periodic images along x), under it, above it
PROBES = [(0.0, 0.045, z) for z in (0.02, 0.06, 0.10, 0.14)] + [(0.06, 0.045, 0.02), (0.06, 0.045, 0.14)]


@pytest.mark.slow(seconds=60)
def test_the_pressure_around_a_submerged_box_mesh_stays_hydrostatic(tmp_path):
    # a bar 8 dp square across the periodic y (the mesh reaches past the domain's sides), 4 dp over
    # the floor, 4 dp under the surface, 4 dp from its next periodic image along x
    write_stl(tmp_path / "box.stl", box_triangles((0.02, -0.05, 0.04), (0.10, 0.14, 0.12)))
    probes = "\n".join(f'[[probes]]\nname = "p{i}"\ntype = "pressure"\npoint = {list(p)}' for i, p in enumerate(PROBES))
    case = loads(SUBMERGED.format(probes=probes), str(tmp_path / "case.toml"))
    parts = build(case, derive(case))
    assert parts.displaced == [(1, 8 * 9 * 8)]  # 2 x 9 x 2 of them deeper than the wall's layers
    s = series(run(case, tmp_path, "cpu"))
    late = s["time"] >= 0.8 * s["time"][-1]
    for i, (_, _, z) in enumerate(PROBES):
        p, ref = float(np.mean(s[f"p{i}"][late])), 1000.0 * 9.81 * (H - z)
        print(f"p at {PROBES[i]}: {p:.1f} Pa vs {ref:.1f} Pa ({p / ref - 1:+.4f})")
        assert abs(p / ref - 1.0) < 0.02, (PROBES[i], p, ref)


EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "caisson_dambreak.toml"


def test_the_caisson_example_displaces_the_still_water_and_runs(tmp_path):
    case = load(EXAMPLE)
    parts = build(case, derive(case))
    water = parts.x[parts.wall < 0]
    assert parts.displaced == [(1, 10 * 12 * 6)]  # the body (0.25 m x 0.3 m) in the 0.15 m of water
    body = np.all((water > [0.9, 0.15, 0.0]) & (water < [1.15, 0.45, 0.2]), axis=1)
    crown = np.all((water > [0.9, 0.15, 0.2]) & (water < [0.975, 0.45, 0.3]), axis=1)
    assert not (body | crown).any() and np.sum(parts.wall == 1) > 1000
    out = run(variant(case, run={"end_time": 0.003}), tmp_path, "cpu")
    s = series(out)
    assert s["time"][-1] == pytest.approx(0.003) and np.all(np.isfinite(s["p_face"]))
