"""The steps of a sphere's wall contacts (wall_contacts.py), called one by one: which contacts
are found, which duplicates on shared edges and vertices are dropped, which old slot's shear a
contact takes over."""
from __future__ import annotations

import math

import numpy as np
import warp as wp
from wdem_helpers import case, plane, sphere, write_stl

from sphdem.adapters.warp_dem.arrays import wall_arrays, wall_slots, wall_structs
from sphdem.adapters.warp_dem.geometry import EDGE, FACE, VERTEX
from sphdem.adapters.warp_dem.wall_contacts import (WallContacts, WallMeshes, WallMotion, WallPlanes, WallSlots,
                                                    carried_shear, covered_contacts, find_mesh_contacts,
                                                    find_plane_contacts)
from sphdem.adapters.warp_dem.walls import build_walls

wp.set_module_options({"enable_backward": False})

R = 0.36


@wp.kernel
def _find_and_drop(x: wp.vec3d, r: wp.float64, planes: WallPlanes, meshes: WallMeshes, motion: WallMotion,
                   cand: wp.array(dtype=wp.int32), new_slots: WallSlots, found: WallContacts,
                   flags: wp.array(dtype=wp.int32), out: wp.array(dtype=wp.int32)):
    nc = find_plane_contacts(x, r, planes, motion, 0, new_slots, found, flags)
    nc, inactive = find_mesh_contacts(x, r, meshes, motion, cand, 0, cand.shape[0], 0, nc, new_slots, found, flags)
    out[0] = nc
    out[1] = inactive
    out[2] = covered_contacts(meshes, found, 0, nc, inactive)


@wp.kernel
def _carry(old: WallSlots, key: int, en: wp.vec3d, used: int, shear: wp.array(dtype=wp.vec3d),
           used_after: wp.array(dtype=wp.int32)):
    sh, u = carried_shear(old, 0, key, en, used)
    shear[0] = sh
    used_after[0] = u


def contacts(walls_toml: str, centre):
    """(count, flat mask, dropped mask, kinds, triangles, flags) of a sphere of radius R at centre
    against walls_toml, every triangle a candidate."""
    c = case(sphere((0.0, 0.0, 2.0)) + walls_toml)
    d = wall_arrays(build_walls(c.dem, c.base_dir), "cpu")
    planes, meshes, motion = wall_structs(d)
    slots, found = wall_slots(1, "cpu")
    flags = wp.zeros(4, dtype=wp.int32)
    out = wp.zeros(3, dtype=wp.int32)
    cand = wp.array(np.arange(d["tri_key"].shape[0], dtype=np.int32), dtype=wp.int32)
    wp.launch(_find_and_drop, 1, inputs=[wp.vec3d(*centre), R, planes, meshes, motion, cand, slots[0], found, flags,
                                         out])
    nc, inactive, dropped = (int(v) for v in out.numpy())
    return nc, inactive, dropped, found.kind.numpy()[:nc], found.tri.numpy()[:nc], int(flags.numpy()[1])


def stl(path) -> str:
    return f'\n[[dem.walls]]\ntype = "stl"\nname = "mesh"\nmaterial = "rock"\nfile = "{path}"\n'


def flat_grid(path) -> str:
    """A flat 2 x 2 m square in 8 triangles; its centre vertex, inside, is flat (inactive)."""
    xs = [-1.0, 0.0, 1.0]
    tris = []
    for i in range(2):
        for j in range(2):
            a, b = (xs[i], xs[j], 0.0), (xs[i + 1], xs[j], 0.0)
            cc, dd = (xs[i + 1], xs[j + 1], 0.0), (xs[i], xs[j + 1], 0.0)
            tris += [[a, b, cc], [a, cc, dd]]
    write_stl(path, np.array(tris))
    return stl(path)


def ridge(path) -> str:
    """A roof ridge along y (faces z = x for x < 0 and z = -x for x > 0): a convex, active edge."""
    tris = []
    for y0 in (-0.5, 0.0):
        y1 = y0 + 0.5
        tris += [[(-1, y0, -1), (0, y0, 0), (0, y1, 0)], [(-1, y0, -1), (0, y1, 0), (-1, y1, -1)],
                 [(0, y0, 0), (1, y0, -1), (1, y1, -1)], [(0, y0, 0), (1, y1, -1), (0, y1, 0)]]
    write_stl(path, np.array(tris, dtype=float))
    return stl(path)


def kept(nc, dropped):
    return [a for a in range(nc) if not (dropped >> a) & 1]


def test_a_flat_vertex_shared_by_six_triangles_is_one_contact(tmp_path):
    walls = flat_grid(tmp_path / "flat.stl")
    nc, inactive, dropped, kinds, _, flags = contacts(walls, (0.0, 0.0, R - 0.01))
    assert nc == 6 and list(kinds) == [VERTEX] * 6 and inactive == 0b111111 and flags == 0
    assert kept(nc, dropped) == [0]  # equally deep: the first one stays
    # off the vertex, the face contact of the triangle under the centre is the deepest and stays alone
    nc, inactive, dropped, kinds, _, _ = contacts(walls, (0.05, 0.02, R - 0.01))
    assert nc > 1 and [kinds[a] for a in kept(nc, dropped)] == [FACE]


def test_a_ridge_edge_is_one_contact_and_a_face_covers_its_own_edge(tmp_path):
    walls = ridge(tmp_path / "ridge.stl")
    d = (R - 0.01) / math.sqrt(2.0)
    nc, inactive, dropped, kinds, tris, _ = contacts(walls, (d, 0.25, d))  # over the ridge, 45 degrees
    assert nc == 2 and list(kinds) == [EDGE, EDGE] and inactive == 0  # the same active edge, seen from both faces
    assert kept(nc, dropped) == [0]
    # over the left face close to the ridge: that face, and the ridge edge of a right-face triangle
    centre = np.array([-0.03, 0.25, -0.03]) + (R - 0.01) * np.array([-1.0, 0.0, 1.0]) / math.sqrt(2)
    nc, inactive, dropped, kinds, tris, _ = contacts(walls, centre)
    assert nc == 2 and sorted(kinds) == [FACE, EDGE]
    assert [kinds[a] for a in kept(nc, dropped)] == [FACE]


def test_planes_beyond_the_slots_raise_the_overflow_flag():
    walls = "".join(plane(name=f"p{i}") for i in range(9))
    nc, _, dropped, kinds, tris, flags = contacts(walls, (0.0, 0.0, R - 0.01))
    assert nc == 8 and flags == 1 and dropped == 0 and list(tris) == [-1] * 8 and list(kinds) == [FACE] * 8
    nc, _, _, _, _, flags = contacts("".join(plane(name=f"p{i}") for i in range(8)), (0.0, 0.0, R - 0.01))
    assert nc == 8 and flags == 0


def test_a_contact_takes_the_shear_of_the_closest_unused_slot_with_its_key():
    slots, _ = wall_slots(1, "cpu")
    old = slots[0]
    c = 0.8
    old.key.assign(np.array([3, 3, 5, 3, -1, -1, -1, -1], dtype=np.int32))
    old.normal.assign(np.array([[0, 0, 1], [0.6, 0, c], [0, 0, 1], [0, 1, 0]] + [[0, 0, 0]] * 4, dtype=float))
    old.shear.assign(np.array([[1e-3, 0, 0], [2e-3, 0, 0], [3e-3, 0, 0], [4e-3, 0, 0]] + [[0, 0, 0]] * 4))
    shear = wp.zeros(1, dtype=wp.vec3d)
    used = wp.zeros(1, dtype=wp.int32)

    def carry(key, en, mask):
        wp.launch(_carry, 1, inputs=[old, key, wp.vec3d(*en), mask, shear, used])
        return shear.numpy()[0][0], int(used.numpy()[0])

    assert carry(3, (0.6, 0.0, c), 0) == (2e-3, 0b10)  # the same normal beats the one at cos 0.8
    assert carry(3, (0.6, 0.0, c), 0b10) == (1e-3, 0b11)  # taken already: the next closest
    assert carry(3, (0.6, 0.0, c), 0b11) == (0.0, 0b11)  # slot 3's normal is at cos 0 (< 0.5)
    assert carry(5, (0.0, 0.0, -1.0), 0) == (0.0, 0)  # same key, opposite normal
    assert carry(7, (0.0, 0.0, 1.0), 0) == (0.0, 0)  # no slot of that key
