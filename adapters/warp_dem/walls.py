"""Walls of Warp DEM on the host: planes, box faces and triangle meshes from files, and their motion.

Every ``[[dem.walls]]`` entry becomes plane primitives (a plane is one, a box up to six
inward-facing ones) or one triangle mesh. Contacts are keyed per primitive: plane ``p`` has
key ``p``; mesh ``m`` has key ``n_planes + m`` (its contacts are told apart by normal). A wall
with a ``velocity_history`` translates rigidly; its displacement is the exact integral of the
piecewise-linear velocity.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sphdem.errors import CaseError

from ..dem_case import FACE_NORMALS
from ..meshes import wall_triangles
from .constants import FLAT_COS

#: two mesh faces meeting at less than this angle (~0.8 deg) form a flat (inactive) edge
FLAT_EDGE_COS = float(FLAT_COS)


@dataclass
class Motion:
    """Prescribed translation of a wall from rows [t, vx, vy, vz] (linear between, held outside)."""

    table: np.ndarray  # (k, 4)

    def velocity(self, t: float) -> np.ndarray:
        if len(self.table) == 0:
            return np.zeros(3)
        ts = self.table[:, 0]
        return np.array([np.interp(t, ts, self.table[:, 1 + c]) for c in range(3)])

    def displacement(self, t: float) -> np.ndarray:
        """Integral of the velocity from 0 to t, m (exact for the piecewise-linear table)."""
        if len(self.table) == 0 or t <= 0.0:
            return np.zeros(3)
        ts = self.table[:, 0]
        vs = self.table[:, 1:]
        knots = np.concatenate([[0.0], ts[(ts > 0.0) & (ts < t)], [t]])
        vel = np.stack([np.interp(knots, ts, vs[:, c]) for c in range(3)], axis=1)
        return np.sum(0.5 * (vel[1:] + vel[:-1]) * np.diff(knots)[:, None], axis=0)


@dataclass
class TriMesh:
    """A welded triangle mesh with edge and vertex activity (convex or boundary features)."""

    vertices: np.ndarray  # (nv, 3)
    triangles: np.ndarray  # (nt, 3) vertex indices
    tri_edges: np.ndarray  # (nt, 3) edge indices: ab, bc, ca
    edge_vertices: np.ndarray  # (ne, 2)
    edge_active: np.ndarray  # (ne,) int32
    vertex_active: np.ndarray  # (nv,) int32
    normals: np.ndarray  # (nt, 3) unit normals


@dataclass
class WallSet:
    """All wall primitives of a case, in arrays ready for the device."""

    names: list[str] = field(default_factory=list)  # per wall
    motions: list[Motion] = field(default_factory=list)  # per wall
    plane_point: list = field(default_factory=list)
    plane_normal: list = field(default_factory=list)
    plane_wall: list = field(default_factory=list)
    plane_material: list = field(default_factory=list)
    plane_label: list = field(default_factory=list)
    meshes: list[TriMesh] = field(default_factory=list)
    mesh_wall: list = field(default_factory=list)
    mesh_material: list = field(default_factory=list)

    @property
    def n_planes(self) -> int:
        return len(self.plane_point)

    @property
    def moving(self) -> bool:
        return any(len(m.table) for m in self.motions)

    def offsets(self, t: float) -> np.ndarray:
        return np.array([m.displacement(t) for m in self.motions]).reshape(-1, 3)

    def velocities(self, t: float) -> np.ndarray:
        return np.array([m.velocity(t) for m in self.motions]).reshape(-1, 3)

    def key_labels(self) -> list[str]:
        """Name of every contact key: planes first (box faces as 'name:-z'), then meshes."""
        return list(self.plane_label) + [self.names[w] for w in self.mesh_wall]

    def key_walls(self) -> np.ndarray:
        return np.array(list(self.plane_wall) + list(self.mesh_wall), dtype=np.int32)


def build_walls(spec, base_dir: Path, path: str = "dem.walls") -> WallSet:
    """WallSet of the ``[[dem.walls]]`` entries of ``spec`` (a :class:`Dem`)."""
    ws = WallSet()
    mat_index = {m.name: i for i, m in enumerate(spec.materials)}
    for i, w in enumerate(spec.walls):
        name = w.name or f"wall{i}"
        ws.names.append(name)
        ws.motions.append(Motion(np.asarray(w.velocity_history, dtype=float).reshape(-1, 4)))
        mat = mat_index[w.material]
        if w.type == "plane":
            n = np.asarray(w.normal, dtype=float)
            _add_plane(ws, np.asarray(w.point, dtype=float), n / np.linalg.norm(n), i, mat, name)
        elif w.type == "box":
            lo, hi = np.asarray(w.min, dtype=float), np.asarray(w.max, dtype=float)
            for face, (axis, sign) in FACE_NORMALS.items():
                if face in w.open:
                    continue
                n = np.zeros(3)
                n[axis] = sign
                _add_plane(ws, lo if sign > 0 else hi, n, i, mat, f"{name}:{face}")
        else:
            tris = wall_triangles(w, base_dir, f"{path}[{i}].file")
            ws.meshes.append(weld(tris, f"{path}[{i}].file"))
            ws.mesh_wall.append(i)
            ws.mesh_material.append(mat)
    return ws


def _add_plane(ws: WallSet, point, normal, wall: int, mat: int, label: str) -> None:
    ws.plane_point.append(point)
    ws.plane_normal.append(normal)
    ws.plane_wall.append(wall)
    ws.plane_material.append(mat)
    ws.plane_label.append(label)


def weld(tris: np.ndarray, key: str) -> TriMesh:
    """Shared vertices and edges of a triangle soup, degenerate triangles dropped."""
    area2 = np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    scale = float(np.ptp(tris.reshape(-1, 3), axis=0).max()) if len(tris) else 0.0
    keep = area2 > 1e-12 * max(scale, 1e-300) ** 2
    tris = tris[keep]
    if len(tris) == 0:
        raise CaseError(key, "the mesh has no triangle of non-zero area")
    tol = 1e-9 * scale
    q = np.round(tris.reshape(-1, 3) / tol).astype(np.int64)
    _, first, inverse = np.unique(q, axis=0, return_index=True, return_inverse=True)
    vertices = tris.reshape(-1, 3)[first]
    triangles = inverse.reshape(-1, 3).astype(np.int32)
    pairs = np.stack([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]], axis=1).reshape(-1, 2)
    pairs = np.sort(pairs, axis=1)
    edge_vertices, edge_of = np.unique(pairs, axis=0, return_inverse=True)
    tri_edges = edge_of.reshape(-1, 3).astype(np.int32)
    normals = np.cross(vertices[triangles[:, 1]] - vertices[triangles[:, 0]],
                       vertices[triangles[:, 2]] - vertices[triangles[:, 0]])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    ne = len(edge_vertices)
    edge_active = np.zeros(ne, dtype=np.int32)
    owners: list[list[int]] = [[] for _ in range(ne)]
    for t, es in enumerate(tri_edges):
        for e in es:
            owners[e].append(t)
    for e, ts in enumerate(owners):
        if len(ts) != 2 or abs(float(normals[ts[0]] @ normals[ts[1]])) < FLAT_EDGE_COS:
            edge_active[e] = 1  # boundary, non-manifold or a real crease
    vertex_active = np.zeros(len(vertices), dtype=np.int32)
    for e in np.nonzero(edge_active)[0]:
        vertex_active[edge_vertices[e]] = 1
    return TriMesh(vertices, triangles, tri_edges, edge_vertices.astype(np.int32), edge_active, vertex_active,
                   normals)

