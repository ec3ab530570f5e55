"""Warp DEM walls: triangle meshes against planes, creases, moving walls, boxes, STL files."""
from __future__ import annotations

import math

import numpy as np
import pytest
from wdem_helpers import case, plane, sphere, write_stl

from sphdem.adapters.meshes import read_triangles
from sphdem.adapters.warp_dem.engine import WarpDem
from sphdem.adapters.warp_dem.walls import weld
from sphdem.errors import CaseError

R = 0.36
M = 2650 * 4 / 3 * math.pi * R**3


def grid_square(half: float, n: int, z: float = 0.0) -> np.ndarray:
    """A flat square [-half, half]^2 at height z cut into 2 n^2 triangles."""
    xs = np.linspace(-half, half, n + 1)
    tris = []
    for i in range(n):
        for j in range(n):
            a, b = (xs[i], xs[j], z), (xs[i + 1], xs[j], z)
            c, d = (xs[i + 1], xs[j + 1], z), (xs[i], xs[j + 1], z)
            tris += [[a, b, c], [a, c, d]]
    return np.array(tris)


def stl_wall(path) -> str:
    return f"""
[[dem.walls]]
type = "stl"
name = "mesh"
material = "rock"
file = "{path}"
"""


def run(body, steps, device, **kw):
    e = WarpDem(case(body, **kw), device)
    e.step(steps)
    ff = e.frame_fields()
    return e, ff["position"][0], ff["velocity"][0], ff["angular_velocity"][0]


def test_flat_mesh_equals_plane_on_a_vertex_and_while_rolling_over_edges(device, tmp_path):
    write_stl(tmp_path / "floor.stl", grid_square(3.0, 6))  # vertices every 1 m; one at the origin
    # dropped onto a vertex shared by six triangles: one contact, the plane's rebound
    drop = sphere((0.0, 0.0, R + 0.005), velocity=(0, 0, -0.5))
    _, x_p, v_p, _ = run(drop + plane(), 3000, device, gravity=(0, 0, 0))
    _, x_m, v_m, _ = run(drop + stl_wall(tmp_path / "floor.stl"), 3000, device, gravity=(0, 0, 0))
    assert v_p[2] == pytest.approx(0.5 * 0.25, rel=0.01)
    assert np.allclose(x_m, x_p, atol=1e-12) and np.allclose(v_m, v_p, atol=1e-12)
    # sliding and rolling at rest overlap across triangle edges keeps its shear history
    roll = sphere((-0.9, 0.3, R - M * 9.81 / 4e6), velocity=(2.0, 0, 0))
    _, x_p, v_p, w_p = run(roll + plane(), 20000, device, dt=1e-4)
    _, x_m, v_m, w_m = run(roll + stl_wall(tmp_path / "floor.stl"), 20000, device, dt=1e-4)
    assert x_p[0] > 1.5  # crossed the triangle edges at x = 0 and 1 and their diagonals
    assert np.allclose(x_m, x_p, atol=1e-9) and np.allclose(v_m, v_p, atol=1e-9) and np.allclose(w_m, w_p, atol=1e-9)


def test_convex_edge_of_a_mesh_pushes_along_its_bisector(device, tmp_path):
    # a long roof ridge along y: two faces meeting at x = 0, z = 0 at 90 degrees
    ridge = []
    for y0 in np.linspace(-2, 1.5, 8):
        y1 = y0 + 0.5
        ridge += [[(-2, y0, -2), (0, y0, 0), (0, y1, 0)], [(-2, y0, -2), (0, y1, 0), (-2, y1, -2)],
                  [(0, y0, 0), (2, y0, -2), (2, y1, -2)], [(0, y0, 0), (2, y1, -2), (0, y1, 0)]]
    write_stl(tmp_path / "ridge.stl", np.array(ridge, dtype=float))
    d = (R + 0.005) / math.sqrt(2.0)
    drop = sphere((d, 0.25, d), velocity=(-0.5 / math.sqrt(2), 0, -0.5 / math.sqrt(2)))  # at the ridge, 45 deg
    _, x, v, w = run(drop + stl_wall(tmp_path / "ridge.stl"), 3000, device, gravity=(0, 0, 0))
    assert v == pytest.approx(np.array([1, 0, 1]) * 0.125 / math.sqrt(2), rel=0.01, abs=1e-9)  # e = 0.25
    assert np.allclose(w, 0, atol=1e-9)


def test_moving_plane_carries_a_resting_sphere(device):
    # the floor rises at 0.2 m/s from t = 0.05 s: the sphere on it ends moving with it
    body = sphere((0, 0, R - M * 9.81 / 4e6)) + plane(velocity_history=[[0.05, 0.0, 0.0, 0.0],
                                                                        [0.06, 0.0, 0.0, 0.2]])
    e, x, v, _ = run(body, 4000, device, dt=1e-4)
    assert v[2] == pytest.approx(0.2, rel=1e-3)
    lift = 0.2 * (0.4 - 0.055)  # exact integral of the velocity history up to t = 0.4 s
    assert e.walls.offsets(e.time)[0, 2] == pytest.approx(lift, rel=1e-12)
    assert x[2] == pytest.approx(R - M * 9.81 / 4e6 + lift, abs=2e-4)


def test_box_walls_and_their_forces(device):
    box = """
[[dem.walls]]
type = "box"
name = "box"
material = "rock"
min = [-1.0, -1.0, 0.0]
max = [1.0, 1.0, 2.0]
"""
    e, x, v, _ = run(sphere((0.0, 0.0, 1.0), velocity=(-1.0, 0, 0)) + box, 40000, device, dt=1e-4,
                     gravity=(0, 0, 0))
    assert v[0] > 0 and x[0] > -1.0 + R  # bounced off the -x face
    e = WarpDem(case(sphere((0.0, 0.0, R - M * 9.81 / 4e6)) + box, dt=1e-4), device)
    e.step(1000)
    forces = e.wall_forces()
    assert forces["box:-z"] == pytest.approx([0, 0, -M * 9.81], rel=1e-6, abs=1e-6)
    assert set(forces) == {f"box:{s}{a}" for s in "-+" for a in "xyz"} - {"box:+z"}  # open by default


def test_committed_caisson_becomes_a_mesh_of_its_facets_in_file_order():
    from sphdem.adapters.warp_dem.walls import build_walls
    from sphdem.case import load
    from sphdem.validation.cases.overflow import COARSE_DIR
    from sphdem.validation.cases.overflow.layout import COARSE
    from sphdem.validation.cases.overflow.meshes import caisson_triangles

    case = load(COARSE_DIR / "overflow_coarse_permeable.toml")
    walls = build_walls(case.dem, case.base_dir)
    (mesh,) = walls.meshes
    assert walls.names[walls.mesh_wall[0]] == "caisson"
    facets = np.vectorize(lambda c: float(f"{c:.9g}"))(caisson_triangles(COARSE))  # the file's 9 digits
    assert mesh.vertices[mesh.triangles].tobytes() == facets.tobytes()
    assert len(mesh.vertices) == 8 and mesh.edge_active.sum() == 12  # a box: its 12 edges are creases


def test_welded_flat_mesh_and_bad_files(tmp_path):
    write_stl(tmp_path / "b.stl", grid_square(1.0, 2))
    mesh = weld(read_triangles(tmp_path / "b.stl", "k"), "k")
    assert len(mesh.vertices) == 9 and len(mesh.edge_vertices) == 16
    assert mesh.edge_active.sum() == 8  # the boundary; interior edges of a flat mesh are inactive
    assert mesh.vertex_active.sum() == 8  # all but the centre vertex
    (tmp_path / "bad.stl").write_bytes(b"solid bad\n" + b"\x00\xff\n" * 40)
    with pytest.raises(CaseError, match=r"dem\.walls\[0\]\.file: .*bad\.stl is not a readable STL file"):
        WarpDem(case(stl_wall(tmp_path / "bad.stl")), "cpu")
    with pytest.raises(CaseError, match=r"dem\.walls\[0\]\.file: STL file .*missing\.stl not found"):
        WarpDem(case(stl_wall(tmp_path / "missing.stl")), "cpu")
    flat = [[(0, 0, 0), (1, 0, 0), (2, 0, 0)], [(0, 0, 0), (0, 0, 0), (0, 0, 1)]]
    write_stl(tmp_path / "flat.stl", flat)
    with pytest.raises(CaseError, match=r"dem\.walls\[0\]\.file: the mesh has no triangle of non-zero area"):
        WarpDem(case(stl_wall(tmp_path / "flat.stl")), "cpu")
