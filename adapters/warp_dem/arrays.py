"""Device arrays of Warp DEM built from the host-side model (particles, walls, bonds, clumps).

All state is float64: at the breakwater's scale (tens of metres) a float32 position resolves
only ~4 um, while a seed contact overlaps ~1 mm, so float32 would put ~0.4 % noise on every
contact force; float64 also lets the engine agree with LIGGGHTS (double) to round-off.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import warp as wp

from .constants import WALL_SLOTS
from .laws import restitution_damping_factor
from .wall_contacts import ContactLaw, WallContacts, WallMeshes, WallMotion, WallPlanes, WallSlots


def material_pairs(materials) -> np.ndarray:
    """(n_mat * n_mat, 5) table [k_n, k_t, mu, zeta_n, zeta_t] of each material pair.

    A pair takes the mean of the two materials' k_n, k_t, e, e_t and mu; zeta(e) turns the
    mean restitution into the damping ratio of the LIGGGHTS absolute dashpot.
    """
    nm = len(materials)
    table = np.zeros((max(nm * nm, 1), 5))
    for a, ma in enumerate(materials):
        for b, mb in enumerate(materials):
            e = 0.5 * (ma.restitution + mb.restitution)
            et = 0.5 * (ma.e_t + mb.e_t)
            table[a * nm + b] = [0.5 * (ma.stiffness_normal + mb.stiffness_normal), 0.5 * (ma.k_t + mb.k_t),
                                 0.5 * (ma.friction + mb.friction), restitution_damping_factor(e),
                                 restitution_damping_factor(et)]
    return table


@dataclass
class ParticleArrays:
    """Per-particle state in sorted order (two sets exist: re-sorting gathers one into the other)."""

    x: wp.array
    v: wp.array
    w: wp.array
    f: wp.array  # force of the last force pass, N (re-sorted too, so a rebuild may come at any time)
    t: wp.array  # torque, N m
    radius: wp.array
    mass: wp.array  # the sphere's own mass, kg
    dmass: wp.array  # mass that sets contact damping: the clump's mass for clump members, kg
    material: wp.array
    clump: wp.array
    row: wp.array

    @classmethod
    def zeros(cls, n: int, device) -> "ParticleArrays":
        v3 = lambda: wp.zeros(n, dtype=wp.vec3d, device=device)  # noqa: E731
        f = lambda: wp.zeros(n, dtype=wp.float64, device=device)  # noqa: E731
        i = lambda: wp.zeros(n, dtype=wp.int32, device=device)  # noqa: E731
        return cls(x=v3(), v=v3(), w=v3(), f=v3(), t=v3(), radius=f(), mass=f(), dmass=f(), material=i(), clump=i(), row=i())

    def numpy(self) -> dict:
        return {f"p_{f.name}": getattr(self, f.name).numpy() for f in fields(self)}

    def assign(self, st: dict) -> None:
        for f in fields(self):
            getattr(self, f.name).assign(st[f"p_{f.name}"])


def array(data, dtype, device, width: int = 0):
    """Warp array of ``data``; an empty input gives an empty array of the right type."""
    a = np.asarray(data)
    if a.size == 0:
        return wp.zeros(0, dtype=dtype, device=device)
    if width:
        a = a.reshape(-1, width)
    return wp.array(a, dtype=dtype, device=device)


def wall_arrays(walls, device) -> dict:
    """Planes, triangles (with feature activity) and BVH meshes of a WallSet."""
    d = {"n_planes": walls.n_planes,
         "pl_point": array(walls.plane_point, wp.vec3d, device, 3),
         "pl_normal": array(walls.plane_normal, wp.vec3d, device, 3),
         "pl_wall": array(walls.plane_wall, wp.int32, device),
         "pl_material": array(walls.plane_material, wp.int32, device)}
    tri = {k: [] for k in ("a", "b", "c", "key", "wall", "mat", "verts", "edges", "normal")}
    edge_verts, edge_active, vert_active = [], [], []
    bases, meshes = [], []
    nv = ne = nt = 0
    for m, mesh in enumerate(walls.meshes):
        v = mesh.vertices
        t = mesh.triangles
        bases.append(nt)
        tri["a"].append(v[t[:, 0]])
        tri["b"].append(v[t[:, 1]])
        tri["c"].append(v[t[:, 2]])
        tri["key"].append(np.full(len(t), walls.n_planes + m))
        tri["wall"].append(np.full(len(t), walls.mesh_wall[m]))
        tri["mat"].append(np.full(len(t), walls.mesh_material[m]))
        tri["verts"].append(t + nv)
        tri["edges"].append(mesh.tri_edges + ne)
        tri["normal"].append(mesh.normals)
        edge_verts.append(mesh.edge_vertices + nv)
        edge_active.append(mesh.edge_active)
        vert_active.append(mesh.vertex_active)
        meshes.append(wp.Mesh(points=wp.array(v.astype(np.float32), dtype=wp.vec3, device=device),
                              indices=wp.array(t.reshape(-1).astype(np.int32), dtype=wp.int32, device=device)))
        nv += len(v)
        ne += len(mesh.edge_vertices)
        nt += len(t)
    cat = lambda parts, w=0: np.concatenate(parts).reshape((-1, w) if w else -1) if parts else np.zeros(0)  # noqa
    d.update({"tri_a": array(cat(tri["a"], 3), wp.vec3d, device, 3),
              "tri_b": array(cat(tri["b"], 3), wp.vec3d, device, 3),
              "tri_c": array(cat(tri["c"], 3), wp.vec3d, device, 3),
              "tri_key": array(cat(tri["key"]), wp.int32, device),
              "tri_wall": array(cat(tri["wall"]), wp.int32, device),
              "tri_material": array(cat(tri["mat"]), wp.int32, device),
              "tri_verts": array(cat(tri["verts"], 3), wp.vec3i, device, 3),
              "tri_edges": array(cat(tri["edges"], 3), wp.vec3i, device, 3),
              "tri_normal": array(cat(tri["normal"], 3), wp.vec3d, device, 3),
              "edge_verts": array(cat(edge_verts, 2), wp.vec2i, device, 2),
              "edge_active": array(cat(edge_active), wp.int32, device),
              "vert_active": array(cat(vert_active), wp.int32, device),
              "n_meshes": len(meshes), "meshes": meshes,
              "mesh_ids": array(np.array([m.id for m in meshes], dtype=np.uint64), wp.uint64, device),
              "mesh_wall": array(walls.mesh_wall, wp.int32, device),
              "mesh_tri_base": array(bases, wp.int32, device),
              "wall_offset": wp.zeros(max(len(walls.names), 1), dtype=wp.vec3d, device=device),
              "wall_vel": wp.zeros(max(len(walls.names), 1), dtype=wp.vec3d, device=device)})
    return d


def bond_arrays(bonds, device) -> dict:
    return {"start": array(bonds.start, wp.int32, device), "partner": array(bonds.partner, wp.int32, device),
            "rest": array(bonds.rest, wp.float64, device), "kn": array(bonds.kn, wp.float64, device),
            "kt": array(bonds.kt, wp.float64, device), "gn": array(bonds.gn, wp.float64, device),
            "gt": array(bonds.gt, wp.float64, device), "mu": array(bonds.mu, wp.float64, device),
            "cohesion": array(bonds.cohesion, wp.float64, device),
            "shear": wp.zeros(len(bonds.partner), dtype=wp.vec3d, device=device)}


def clump_arrays(clumps, device) -> dict:
    nc = clumps.count
    return {"rows_start": array(clumps.rows_start, wp.int32, device), "rows": array(clumps.rows, wp.int32, device),
            "mass": array(clumps.mass, wp.float64, device), "moments": array(clumps.moments, wp.vec3d, device, 3),
            "xcm": array(clumps.xcm, wp.vec3d, device, 3), "vcm": array(clumps.vcm, wp.vec3d, device, 3),
            "angmom": array(clumps.angmom, wp.vec3d, device, 3), "quat": array(clumps.quat, wp.vec4d, device, 4),
            "omega": wp.zeros(nc, dtype=wp.vec3d, device=device),
            "fcm": wp.zeros(nc, dtype=wp.vec3d, device=device), "tcm": wp.zeros(nc, dtype=wp.vec3d, device=device),
            "displace": array(clumps.displace, wp.vec3d, device, 3)}


#: clump arrays that change while running (the rest is fixed by the case)
CLUMP_STATE = ("xcm", "vcm", "angmom", "quat", "omega", "fcm", "tcm")


#: fields of a slot set, in the order checkpoints hold them
SLOT_FIELDS = ("key", "normal", "shear")


def wall_slots(n: int, device) -> tuple[list[WallSlots], WallContacts]:
    """Two sets of per-row wall-contact slots (each step reads one, writes the other), and
    the force pass's per-slot records (what each contact touches, its force)."""
    k = n * WALL_SLOTS
    sets = []
    for _ in range(2):
        slots = WallSlots()
        slots.key = wp.full(k, -1, dtype=wp.int32, device=device)
        slots.normal = wp.zeros(k, dtype=wp.vec3d, device=device)
        slots.shear = wp.zeros(k, dtype=wp.vec3d, device=device)
        sets.append(slots)
    found = WallContacts()
    found.force = wp.zeros(k, dtype=wp.vec3d, device=device)
    for name, dt in (("overlap", wp.float64), ("kind", wp.int32), ("feat", wp.int32), ("tri", wp.int32),
                     ("wall", wp.int32), ("material", wp.int32)):
        setattr(found, name, wp.zeros(k, dtype=dt, device=device))
    return sets, found


def wall_structs(d: dict) -> tuple[WallPlanes, WallMeshes, WallMotion]:
    """The planes, triangles and wall motion of ``wall_arrays``'s dict as the structs the force
    pass takes (the same arrays: assigning the dict's offsets moves the walls)."""
    planes = WallPlanes()
    planes.count = d["n_planes"]
    for field, key in (("point", "pl_point"), ("normal", "pl_normal"), ("wall", "pl_wall"),
                       ("material", "pl_material")):
        setattr(planes, field, d[key])
    meshes = WallMeshes()
    for field in ("a", "b", "c", "key", "wall", "material", "verts", "edges", "normal"):
        setattr(meshes, field, d[f"tri_{field}"])
    for field in ("edge_verts", "edge_active", "vert_active"):
        setattr(meshes, field, d[field])
    motion = WallMotion()
    motion.offset = d["wall_offset"]
    motion.velocity = d["wall_vel"]
    return planes, meshes, motion


def contact_law(mat_pair, n_mat: int, dt: float, update: int, cap_total: int) -> ContactLaw:
    """The contact law's table and settings of one force pass (update = 0: shear not advanced)."""
    law = ContactLaw()
    law.mat_pair = mat_pair
    law.n_mat = n_mat
    law.dt = dt
    law.update = update
    law.cap_total = cap_total
    return law
