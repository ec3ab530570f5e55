"""Walls: STL meshes, oblique planes (meshes) and walls with a prescribed velocity history."""
from __future__ import annotations

import dataclasses
import math
import struct

import numpy as np
import pytest

from lgcases import dem_case, one_sphere, sphere_mass
from sphdem.adapters.liggghts.engine import LiggghtsDem

pytestmark = pytest.mark.liggghts

R, K = 0.05, 4.0e6


def write_binary_stl(path, tris) -> None:
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(tris)))
        for t in tris:
            f.write(struct.pack("<12fH", 0, 0, 0, *np.asarray(t, float).ravel(), 0))


def test_sphere_bounces_off_stl_floor_with_the_wall_restitution(tmp_path, no_leak):
    # a unit square in the file, scaled to 0.8 m and lifted to z = 0.1 m by the case
    write_binary_stl(tmp_path / "floor.stl", [[(0, 0, 0), (1, 0, 0), (1, 1, 0)], [(0, 0, 0), (1, 1, 0), (0, 1, 0)]])
    wall = ('[[dem.walls]]\ntype = "stl"\nmaterial = "rock"\nfile = "floor.stl"\nscale = 0.8\n'
            'offset = [0.1, 0.1, 0.1]\n')
    z0 = 0.1 + R + 0.001
    case = dem_case(tmp_path, one_sphere([0.5, 0.5, z0], R, (0.0, 0.0, -1.0)) + wall)
    with LiggghtsDem(case, "cpu", tmp_path / "work") as e:
        e.step(1000)
        v = e.frame_fields()["velocity"][0]
    assert v[2] / 1.0 == pytest.approx(0.25, abs=0.005)  # m_eff = m on a mesh wall too
    assert np.abs(v[:2]).max() < 1e-9


def test_sphere_rolls_down_an_oblique_plane(tmp_path, no_leak):
    """30 degrees, tan < 7/2 mu: rolls without slipping at a = 5/7 g sin(theta) (dem_formulas.md)."""
    g, theta, dt = 9.81, math.radians(30.0), 2e-5
    n = np.array([-math.sin(theta), 0.0, math.cos(theta)])
    downhill = -np.array([math.cos(theta), 0.0, math.sin(theta)])  # the plane rises along +x
    p0 = np.array([0.5, 0.5, 0.5])
    overlap = sphere_mass(R) * g * math.cos(theta) / K
    centre = p0 + (R - overlap) * n
    wall = (f'[[dem.walls]]\ntype = "plane"\nmaterial = "rock"\npoint = [{p0[0]}, {p0[1]}, {p0[2]}]\n'
            f"normal = [{float(n[0])!r}, {float(n[1])!r}, {float(n[2])!r}]\n")
    case = dem_case(tmp_path, one_sphere([float(c) for c in centre], R) + wall, dt=dt, gravity=(0.0, 0.0, -g))
    t, s = [], []
    with LiggghtsDem(case, "cpu", tmp_path / "work") as e:
        x0 = e.frame_fields()["position"][0]
        for _ in range(40):
            e.step(250)
            t.append(e.time)
            s.append(float((e.frame_fields()["position"][0] - x0) @ downhill))
        ff = e.frame_fields()
    a = 2.0 * np.polyfit(np.array(t), np.array(s), 2)[0]
    assert a == pytest.approx(5.0 / 7.0 * g * math.sin(theta), rel=0.01)
    v, w = ff["velocity"][0], ff["angular_velocity"][0]
    assert abs(np.linalg.norm(v) - np.linalg.norm(w) * R) < 1e-3 * np.linalg.norm(v)  # rolling: v = omega r


def test_wall_follows_its_velocity_history(tmp_path, no_leak):
    """A floor lifted by a ramp-then-constant velocity carries a resting sphere with it."""
    g, dt = 9.81, 2e-5
    table = [[0.0, 0.0, 0.0, 0.0], [0.1, 0.0, 0.0, 0.5], [1.0, 0.0, 0.0, 0.5]]
    wall = ('[[dem.walls]]\ntype = "plane"\nmaterial = "rock"\npoint = [0.0, 0.0, 0.1]\n'
            f"normal = [0.0, 0.0, 1.0]\nvelocity_history = {table}\n")
    z0 = 0.1 + R - sphere_mass(R) * g / K
    case = dem_case(tmp_path, one_sphere([0.5, 0.5, z0], R) + wall, dt=dt, gravity=(0.0, 0.0, -g))
    with LiggghtsDem(case, "cpu", tmp_path / "work") as e:
        x0 = e.frame_fields()["position"][0, 2]
        e.step(10_000)  # 0.2 s: 0.025 m of ramp, then 0.05 m at 0.5 m/s
        ff = e.frame_fields()
    lift = 0.5 * 0.1 * 0.5 + 0.5 * 0.1
    # the sphere rides on the floor: only its overlap changes (by m a / k, ~1e-5 m)
    assert ff["position"][0, 2] - x0 == pytest.approx(lift, abs=3e-5)
    assert ff["velocity"][0, 2] == pytest.approx(0.5, abs=0.01)


def test_faces_in_a_periodic_boundary_plane_are_dropped():
    # a caisson spanning a y-periodic slice: its faces at y = 0 and y = W are one plane there
    # (LIGGGHTS refuses them as duplicate elements); the other faces stay
    from sphdem.adapters.liggghts.walls import box_faces, drop_periodic_faces

    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([10.0, 2.0, 5.0])
    tris = box_faces([4.0, 0.0, 0.0], [6.0, 2.0, 3.0], [])
    kept = drop_periodic_faces(tris, lo, hi, ["y"])
    assert len(tris) == 12 and len(kept) == 8
    y = kept[:, :, 1]
    assert not np.any(np.all(y == 0.0, axis=1) | np.all(y == 2.0, axis=1))
    assert len(drop_periodic_faces(tris, lo, hi, [])) == 12
    # a box inside the slice keeps all its faces
    assert len(drop_periodic_faces(box_faces([4.0, 0.5, 0.0], [6.0, 1.5, 3.0], []), lo, hi, ["y"])) == 12


def test_committed_caisson_reaches_liggghts_as_its_facets_less_the_periodic_sides(tmp_path):
    # the mesh file LIGGGHTS reads is the case's STL read through meshio, scaled, offset and
    # stripped of the faces in the periodic planes y = 0 and y = width, facet order kept
    from sphdem.adapters.liggghts.walls import wall_commands
    from sphdem.adapters.meshes import read_triangles
    from sphdem.case import load
    from sphdem.validation.cases.overflow import COARSE_DIR
    from sphdem.validation.cases.overflow.layout import COARSE
    from sphdem.validation.cases.overflow.meshes import caisson_triangles

    case = load(COARSE_DIR / "overflow_coarse_permeable.toml")
    (caisson,) = [w for w in case.dem.walls if w.type == "stl"]
    lo, hi = np.array(case.domain.min), np.array(case.domain.max)
    for scale, offset in ((1.0, (0.0, 0.0, 0.0)), (0.5, (0.25, 0.5, -0.125))):
        spec = dataclasses.replace(case.dem, walls=[dataclasses.replace(caisson, scale=scale, offset=offset)])
        cmds = wall_commands(spec, {"rock": 1}, lo, hi, COARSE_DIR, tmp_path, "hertz", 0, 0.0, ["y"])
        assert f"fix sphdem_mesh0 all mesh/surface file {tmp_path / 'wall0.stl'} type 1" in cmds
        facets = np.vectorize(lambda c: float(f"{c:.9g}"))(caisson_triangles(COARSE))  # the file's 9 digits
        facets = facets * scale + np.array(offset)
        y = facets[:, :, 1]
        sides = np.all(y == lo[1], axis=1) | np.all(y == hi[1], axis=1)
        assert sides.sum() == (4 if scale == 1.0 else 0)  # only the full-width caisson has faces there
        assert read_triangles(tmp_path / "wall0.stl", "k").tobytes() == facets[~sides].tobytes()


def test_axes_closed_by_plane_walls_are_not_periodic_for_liggghts():
    # as on Warp DEM: no contact reaches across DEM walls standing on both faces of a periodic axis
    from pathlib import Path

    from sphdem.adapters.liggghts.inputdeck import dem_box
    from sphdem.case import load
    from sphdem.validation.runs import variant

    base = load(Path(__file__).parents[2] / "validation" / "cases" / "coupled_buoyancy" / "case.toml")
    assert dem_box(base)[2] == []
    floor_only = variant(base, dem={"walls": [w for w in base.dem.walls if abs(w.normal[2]) == 1.0]})
    assert dem_box(floor_only)[2] == ["x", "y"]
    # the wall at x = 0 removed: x is open on one face and stays periodic, y is closed
    no_x0 = variant(base, dem={"walls": [w for w in base.dem.walls if w.normal[0] <= 0.0]})
    assert dem_box(no_x0)[2] == ["x"]


def test_a_closed_box_closes_the_axes_it_spans():
    from pathlib import Path

    from sphdem.adapters.liggghts.inputdeck import dem_box
    from sphdem.case import load
    from sphdem.validation.runs import variant

    base = load(Path(__file__).parents[2] / "validation" / "cases" / "coupled_fluidisation" / "case.toml")
    assert dem_box(base)[2] == []  # the column box closes x, y and z
    (box,) = [w for w in base.dem.walls if w.type == "box"]
    lidless = variant(base, dem={"walls": [dataclasses.replace(box, open=["+z"])]})
    assert dem_box(lidless)[2] == ["z"]
