"""stl walls of the SPH solver: a closed mesh filled with boundary particles on its solid side."""
from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np
import pytest
from scipy.spatial import ConvexHull, cKDTree

from sphdem.adapters.warp_sph.geometry import block_points, build, tank_points, wall_particles
from sphdem.adapters.warp_sph.mesh_walls import closed_surface, near_surface, point_triangle_distances
from sphdem.adapters.warp_sph.parameters import derive
from sphdem.case import load, loads
from sphdem.errors import CaseError

DP, LAYERS = 0.02, 3
# the unit box's corner c = i + 2 j + 4 k at (i, j, k); the 12 facets with outward normals
UNIT = [(i, j, k) for k in (0, 1) for j in (0, 1) for i in (0, 1)]
FACETS = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
          (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]

CASE = """
[domain]
min = [-0.3, -0.3, -0.3]
max = [0.9, 0.8, 0.7]
periodic = {periodic}
[sph]
dp = 0.02
wall_layers = 3
[[fluid]]
min = {fluid_min}
max = [0.3, 0.3, 0.1]
[[walls]]
{wall}
[run]
end_time = 0.1
"""


def box_triangles(lo, hi, facets=FACETS) -> np.ndarray:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return np.array([[lo + np.array(UNIT[c]) * (hi - lo) for c in f] for f in facets])


def write_stl(path, tris) -> None:
    lines = ["solid s"]
    for t in tris:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {float(v[0])!r} {float(v[1])!r} {float(v[2])!r}" for v in t]
        lines += ["endloop", "endfacet"]
    path.write_text("\n".join(lines + ["endsolid s"]) + "\n")


def case_with(tmp_path, wall: str, fluid_min=(0.1, 0.2, 0.0), periodic="[]"):
    return loads(CASE.format(wall=wall, fluid_min=list(fluid_min), periodic=periodic), str(tmp_path / "case.toml"))


def walls_of(case) -> np.ndarray:
    return wall_particles(case, DP, LAYERS)[0]


LO, HI = (0.1, 0.2, 0.0), (0.5, 0.4, 0.3)


def test_a_closed_box_mesh_gives_the_block_of_that_box_bit_for_bit(tmp_path):
    write_stl(tmp_path / "box.stl", box_triangles(LO, HI))
    block = block_points(LO, HI, DP, LAYERS)
    # on the fluid's lattice (the fluid box's corner is the block's), and on a lattice given explicitly
    for wall, fluid_min in (('type = "stl"\nfile = "box.stl"', LO),
                            ('type = "stl"\nfile = "box.stl"\nlattice_origin = [0.1, 0.2, 0.0]', (0.0, 0.0, 0.0))):
        pts = walls_of(case_with(tmp_path, wall, fluid_min))
        assert len(pts) == len(block) == 2496
        assert pts.tobytes() == block.tobytes()


def test_a_box_mesh_on_the_fluid_lattice_gives_the_block_points_to_round_off(tmp_path):
    # corner 5 and 10 dp from the fluid's (0, 0, 0): the same lattice points, summed another way
    write_stl(tmp_path / "box.stl", box_triangles(LO, HI))
    pts = walls_of(case_with(tmp_path, 'type = "stl"\nfile = "box.stl"', (0.0, 0.0, 0.0)))
    block = block_points(LO, HI, DP, LAYERS)
    assert pts.shape == block.shape and np.allclose(pts, block, rtol=0, atol=1e-12)


def test_scale_axis_scale_rotation_offset_and_obj_place_the_same_box(tmp_path):
    # the unit cube as an OBJ, turned a quarter about z (x -> y): [0, 0.2] x [0, 0.4] x [0, 0.3] in
    # the file's units after scale and axis_scale, to x in [-0.4, 0] then moved to LO
    (tmp_path / "unit.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in UNIT)
                                       + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in FACETS))
    wall = ('type = "stl"\nfile = "unit.obj"\nscale = 0.5\naxis_scale = [0.4, 0.8, 0.6]\n'
            f"rotation = [0.0, 0.0, {np.pi / 2!r}]\noffset = [0.5, 0.2, 0.0]")
    pts = walls_of(case_with(tmp_path, wall, LO))
    block = block_points(LO, HI, DP, LAYERS)
    assert pts.shape == block.shape and np.allclose(pts, block, rtol=0, atol=1e-12)


@pytest.mark.parametrize("suffix, options", [(".ply", {"binary": True}), (".ply", {"binary": False}),
                                             (".off", {}), (".vtk", {"binary": True}), (".vtk", {"binary": False}),
                                             (".vtu", {"binary": True}), (".vtu", {"binary": False})])
def test_the_box_as_ply_off_vtk_or_vtu_gives_the_particles_of_the_stl(tmp_path, suffix, options):
    write_stl(tmp_path / "box.stl", box_triangles(LO, HI))
    points = np.array([np.array(c, float) * np.subtract(HI, LO) + LO for c in UNIT])
    meshio.write(str(tmp_path / f"box{suffix}"), meshio.Mesh(points, [("triangle", np.array(FACETS))]), **options)
    stl = walls_of(case_with(tmp_path, 'type = "stl"\nfile = "box.stl"', LO))
    other = walls_of(case_with(tmp_path, f'type = "stl"\nfile = "box{suffix}"', LO))
    assert len(other) == 2496 and other.tobytes() == stl.tobytes()


def test_the_outside_of_a_box_mesh_is_the_tank_less_what_lies_beyond_every_support(tmp_path):
    write_stl(tmp_path / "box.stl", box_triangles(LO, HI))
    pts = walls_of(case_with(tmp_path, 'type = "stl"\nfile = "box.stl"\nsolid = "outside"', LO))
    tank = tank_points(LO, HI, DP, LAYERS, [])
    kept = np.isin(tank.view("V24").ravel(), pts.view("V24").ravel())
    assert kept.sum() == len(pts) == 5476  # every stl point is a tank point, bit for bit
    gap = np.maximum(np.maximum(np.subtract(LO, tank), np.subtract(tank, HI)), 0.0)
    distance = np.linalg.norm(gap, axis=1)
    assert np.all(distance[kept] < LAYERS * DP) and np.all(distance[~kept] >= LAYERS * DP)
    assert (~kept).sum() == 260  # the tank's edges and corners


def test_inward_normals_give_the_same_particles(tmp_path):
    write_stl(tmp_path / "out.stl", box_triangles(LO, HI))
    write_stl(tmp_path / "in.stl", box_triangles(LO, HI)[:, ::-1])
    for solid in ("inside", "outside"):
        a, b = (walls_of(case_with(tmp_path, f'type = "stl"\nfile = "{f}"\nsolid = "{solid}"', LO))
                for f in ("out.stl", "in.stl"))
        assert a.tobytes() == b.tobytes()


TETRA = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])[
    [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]]


def test_the_side_and_distance_of_points_around_a_tetrahedron_either_way_round():
    p = np.random.default_rng(3).uniform(-0.3, 1.1, size=(4000, 3))
    inside = np.all(p > 0, axis=1) & (p.sum(axis=1) < 1)
    # inside, the nearest face is the nearest plane; outside, sampled below (it may be an edge or a corner)
    planes = np.minimum(p.min(axis=1), (1 - p.sum(axis=1)) / np.sqrt(3))
    for tris in (TETRA, TETRA[:, ::-1]):  # faces outwards, and all inwards
        dist, found = near_surface(p, closed_surface(tris, "k", "tetra"), 10.0)
        assert inside.sum() > 200 and np.array_equal(found, inside)
        assert np.allclose(dist[inside], planes[inside], rtol=0, atol=1e-12)
    sampled = sampled_distances(p[~inside], TETRA)
    assert np.all(dist[~inside] <= sampled + 1e-12) and np.all(sampled - dist[~inside] < 1e-2)


def sampled_distances(p, tris, n=101):
    s, t = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    bary = np.stack([s.ravel(), t.ravel()], axis=1)
    bary = bary[bary.sum(axis=1) <= 1]
    samples = np.concatenate([tri[0] + bary[:, :1] * (tri[1] - tri[0]) + bary[:, 1:] * (tri[2] - tri[0])
                              for tri in tris])
    return cKDTree(samples).query(p)[0]


def test_point_triangle_distance_is_the_least_over_the_triangle():
    p = np.random.default_rng(5).uniform(-1.0, 2.0, size=(400, 3))
    surface = closed_surface(TETRA, "k", "tetra")
    d, _ = point_triangle_distances(p, surface, np.full(len(p), 3))
    sampled = sampled_distances(p, TETRA[3:])
    assert np.all(d <= sampled + 1e-12) and np.all(sampled - d < 1e-2)


def test_a_faceted_sphere_is_filled_inside_or_outside_its_surface(tmp_path):
    # the hull of points on a sphere of radius 0.2 about (0.3, 0.3, 0.3): its facets lie between
    # the sphere and sag inside it
    v = np.random.default_rng(7).normal(size=(2000, 3))
    v = 0.2 * v / np.linalg.norm(v, axis=1)[:, None]
    hull = ConvexHull(v)
    tris = v[hull.simplices] + 0.3
    sag = 0.2 + hull.equations[:, 3].max()  # the radius less the nearest facet plane's distance
    assert 0.0005 < sag < 0.01
    write_stl(tmp_path / "ball.stl", tris)  # as the hull orders them: some faces in, some out
    with pytest.raises(CaseError, match="not consistently oriented"):
        walls_of(case_with(tmp_path, 'type = "stl"\nfile = "ball.stl"', LO))
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    outwards = np.einsum("ij,ij->i", normals, tris.mean(axis=1) - 0.3) > 0
    write_stl(tmp_path / "ball.stl", np.where(outwards[:, None, None], tris, tris[:, ::-1]))
    index = np.stack(np.meshgrid(*[np.arange(-30, 30)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    lattice = np.asarray(LO) + (index + 0.5) * DP
    r = np.linalg.norm(lattice - 0.3, axis=1)
    for solid in ("inside", "outside"):
        pts = walls_of(case_with(tmp_path, f'type = "stl"\nfile = "ball.stl"\nsolid = "{solid}"', LO))
        depth = (0.2 - r) if solid == "inside" else (r - 0.2)
        sure = lattice[(depth > sag) & (depth < LAYERS * DP - sag)]
        kept = lattice[(depth > -sag) & (depth < LAYERS * DP + sag)]
        assert len(pts) > 2500 and len(sure) > 0.8 * len(pts)
        assert np.isin(sure.view("V24").ravel(), pts.view("V24").ravel()).all()
        assert np.isin(pts.view("V24").ravel(), kept.view("V24").ravel()).all()


def test_a_mesh_with_a_hole_or_a_flipped_face_is_a_case_error_naming_key_and_file(tmp_path):
    write_stl(tmp_path / "open.stl", box_triangles(LO, HI)[1:])
    flipped = box_triangles(LO, HI)
    flipped[3] = flipped[3][::-1]
    write_stl(tmp_path / "flipped.stl", flipped)
    for name, reason in (("open.stl", "is not a closed surface: 3 edge"), ("flipped.stl", "not consistently oriented")):
        with pytest.raises(CaseError, match=reason) as err:
            walls_of(case_with(tmp_path, f'type = "stl"\nfile = "{name}"', LO))
        assert err.value.key == "walls[0].file" and str(tmp_path / name) in str(err.value)


def test_layers_outside_the_domain_are_an_error_unless_the_axis_is_periodic(tmp_path):
    # a floor slab whose sides reach past the domain: an error, but left out along periodic x and y
    write_stl(tmp_path / "slab.stl", box_triangles((-0.5, -0.5, -0.1), (1.2, 1.2, 0.0)))
    wall = 'type = "stl"\nfile = "slab.stl"'
    with pytest.raises(CaseError, match=r"reach x from -0\.49 to 1\.19 m, outside the domain") as err:
        walls_of(case_with(tmp_path, wall, LO))
    assert err.value.key == "walls[0]"
    case = loads(CASE.format(wall=wall, fluid_min=[0.0, 0.0, 0.0], periodic='["x", "y"]')
                 .replace("min = [-0.3, -0.3, -0.3]", "min = [0.0, 0.0, -0.3]")
                 .replace("max = [0.9, 0.8, 0.7]", "max = [0.3, 0.3, 0.7]"), str(tmp_path / "case.toml"))
    pts = walls_of(case)
    assert len(pts) == 15 * 15 * 5  # the slab's 5 layers across the periodic 15 x 15 dp
    assert pts[:, 0].min() == 0.5 * DP and pts[:, 0].max() < 0.3 and pts[:, 2].max() < 0.0


def test_an_stl_wall_moves_and_cuts_the_fluid_like_a_block(tmp_path):
    write_stl(tmp_path / "box.stl", box_triangles(LO, HI))
    history = "velocity_history = [[0.0, 0.1, 0.0, 0.0], [1.0, 0.1, 0.0, 0.0]]"
    stl = case_with(tmp_path, f'type = "stl"\nfile = "box.stl"\n{history}', LO)
    block = case_with(tmp_path, f'type = "block"\nmin = {list(LO)}\nmax = {list(HI)}\n{history}', LO)
    a, b = build(stl, derive(stl)), build(block, derive(block))
    for field in ("x", "v", "rho", "kind", "body", "wall", "surface"):
        assert getattr(a, field).tobytes() == getattr(b, field).tobytes(), field
    assert a.motion == b.motion == [[[0.0, 0.1, 0.0, 0.0], [1.0, 0.1, 0.0, 0.0]]]


def test_the_hydrostatic_stl_tank_is_the_tank_rounded_at_its_edges_and_closed_by_a_lid():
    here = Path(__file__).parents[2] / "validation" / "cases" / "hydrostatic"
    stl, tank = load(here / "case_stl.toml"), load(here / "case.toml")
    dp, layers = stl.sph.dp, 3
    a, b = wall_particles(stl, dp, layers)[0], wall_particles(tank, dp, layers)[0]
    lo, hi = np.asarray(tank.walls[0].min), np.asarray(tank.walls[0].max)
    distance = np.linalg.norm(np.maximum(np.maximum(lo - b, b - hi), 0.0), axis=1)
    below = a[:, 2] < hi[2]
    assert a[below].tobytes() == b[distance < layers * dp].tobytes()  # the tank's particles, in its order
    assert np.all(a[~below, 2] < hi[2] + layers * dp) and (~below).sum() > 86 * 46 * 2  # the lid


def test_an_stl_wall_needs_a_file_and_turns_by_rotation_only(tmp_path):
    with pytest.raises(CaseError, match="required for an stl wall") as err:
        case_with(tmp_path, 'type = "stl"')
    assert err.value.key == "walls[0].file"
    with pytest.raises(CaseError, match="turns by rotation") as err:
        case_with(tmp_path, 'type = "stl"\nfile = "box.stl"\nrotation_z = 0.5')
    assert err.value.key == "walls[0].rotation_z"
    with pytest.raises(CaseError, match="y factor must be > 0") as err:
        case_with(tmp_path, 'type = "stl"\nfile = "box.stl"\naxis_scale = [1.0, 0.0, 1.0]')
    assert err.value.key == "walls[0].axis_scale"


def l_prism(height=0.2) -> np.ndarray:
    """The L-shaped prism [0, 0.4] x [0, 0.2] u [0, 0.2] x [0, 0.4], z in [0, height], faces outwards."""
    ring = np.array([(0.0, 0.0), (0.4, 0.0), (0.4, 0.2), (0.2, 0.2), (0.2, 0.4), (0.0, 0.4)])  # anticlockwise
    bottom, top = np.c_[ring, np.zeros(6)], np.c_[ring, np.full(6, height)]
    fan = [(3, 4, 5), (3, 5, 0), (3, 0, 1), (3, 1, 2)]  # star-shaped about the reflex corner 3
    tris = [top[list(f)] for f in fan] + [bottom[list(f[::-1])] for f in fan]
    for i in range(6):
        j = (i + 1) % 6
        tris += [np.array([bottom[i], bottom[j], top[j]]), np.array([bottom[i], top[j], top[i]])]
    return np.array(tris)


def test_the_side_of_points_around_a_concave_prism():
    p = np.random.default_rng(11).uniform(-0.1, 0.5, size=(6000, 3))
    in_l = ((p[:, 0] > 0) & (p[:, 1] > 0) & (p[:, 2] > 0) & (p[:, 2] < 0.2)
            & (((p[:, 0] < 0.4) & (p[:, 1] < 0.2)) | ((p[:, 0] < 0.2) & (p[:, 1] < 0.4))))
    dist, inside = near_surface(p, closed_surface(l_prism(), "k", "l"), 10.0)
    assert in_l.sum() > 500 and np.array_equal(inside, in_l) and np.all(np.isfinite(dist))
