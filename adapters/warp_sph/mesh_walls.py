"""Boundary particles of an ``stl`` wall: a closed triangle mesh filled on the fluid's lattice (numpy).

Placement: the file's coordinates (read through :mod:`sphdem.adapters.meshes`: STL, OBJ, PLY,
OFF, VTK, VTU) times ``scale``, times ``axis_scale`` per axis, turned by ``rotation`` = (a, b, c)
rad about the file's origin (extrinsic: a about x first, then b about the fixed y, then c about
the fixed z; R = Rz(c) Ry(b) Rx(a)), then moved by ``offset``.

Filling: candidate points lie on the lattice origin + (i + 1/2) dp (origin: ``lattice_origin``,
else the lower corner of the first [[fluid]] box of porosity 1, the lattice that box's water
fills), so fluid and wall keep the lattice's spacing at the surface. A point is a wall particle
where it is on the solid side and closer than ``layers`` dp to the surface (Euclidean distance to
the nearest triangle, the same strict test as a block's depth). The side is that of a signed
distance: (p - q) . N < 0 inside, with q the point of the surface nearest to p and N the
angle-weighted pseudo-normal of the feature q lies on (face normal; sum of an edge's two face
normals; sum of a corner's face normals weighted by their angles there), which is exact for a
closed, consistently oriented mesh (Baerentzen & Aanaes 2005) and costs only the point-triangle
pairs near the surface, where a winding number would sum every triangle at every point.
``solid = "inside"`` fills the inside (a caisson, an obstacle); ``"outside"`` the outside (a tank
whose inside holds the fluid; its edges and corners come out rounded: points farther than
``layers`` dp from the surface are beyond the support of every fluid particle). A box mesh whose
corners lie on the lattice gives exactly the particles of the ``block`` of that box.

The test needs a closed surface: after welding corners with the same coordinates (as meshio
merges them) and dropping triangles with a repeated corner, every edge must be shared by exactly
two faces that run it in opposite directions; else a CaseError naming the key and file. A mesh
whose faces all face inwards (negative enclosed volume) is turned outwards.

Along a periodic axis of the domain the mesh is not wrapped: points beyond the domain's sides are
left out, so a mesh reaching past them continues through them. Along another axis a wall particle
outside the domain is a CaseError, as for a tank or a block. The fluid builder removes the fluid
lattice points on the solid side at any depth (:func:`mesh_solid`): the solid displaces the water
of a [[fluid]] box it stands in.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from sphdem.errors import CaseError

from ..meshes import read_triangles

#: (point, triangle) pairs per chunk of the distance evaluation
DISTANCE_CHUNK = 1 << 20
#: half-width of the band around a surface (in dp) whose lattice points pass their side on to the
#: points farther away (:func:`mesh_solid`): above sqrt(3), twice the farthest a point lies from a
#: cubic lattice of spacing dp
BAND = 2.0


def placed_triangles(wall, base_dir: Path, key: str) -> np.ndarray:
    """Triangles (n, 3, 3) of an ``stl`` wall in m: scaled, rotated about the file's origin, offset.

    ``wall.file`` is relative to ``base_dir`` (the case file's folder) unless absolute.
    """
    tris = read_triangles(Path(base_dir) / wall.file, key) * wall.scale
    if tuple(wall.axis_scale) != (1.0, 1.0, 1.0):
        tris = tris * np.asarray(wall.axis_scale, dtype=float)
    if any(wall.rotation):
        tris = tris @ Rotation.from_euler("xyz", wall.rotation).as_matrix().T
    return tris + np.asarray(wall.offset, dtype=float)


#: (triangles, surface) of each stl wall read, by wall, file and the file's modification time: the
#: resources check, the wall builder and the fluid builder read and check each mesh once
_SURFACES: dict = {}


def wall_surface(case, index: int) -> tuple[np.ndarray, "Surface"]:
    """The placed triangles of the ``stl`` wall ``case.walls[index]`` and their closed :class:`Surface`."""
    wall, path = case.walls[index], f"walls[{index}]"
    file = Path(case.base_dir) / wall.file
    try:
        stamp = file.stat().st_mtime_ns
    except OSError:
        stamp = None  # read_triangles names the missing file
    key = (repr(wall), str(file.resolve()), stamp)
    if stamp is None or key not in _SURFACES:
        tris = placed_triangles(wall, case.base_dir, f"{path}.file")
        _SURFACES[key] = (tris, closed_surface(tris, f"{path}.file", str(file)))
    return _SURFACES[key]


@dataclass
class Surface:
    """A closed, outward-oriented triangle mesh with the angle-weighted pseudo-normals of its
    faces, edges and vertices (Baerentzen & Aanaes 2005), per triangle."""

    tris: np.ndarray  #: (n, 3, 3) corners, faces oriented outwards
    face: np.ndarray  #: (n, 3) unit normals (zero for a zero-area face)
    edge: np.ndarray  #: (n, 3, 3) pseudo-normal of edge k (corner k to corner k + 1) of each triangle
    vertex: np.ndarray  #: (n, 3, 3) pseudo-normal of corner k of each triangle


def closed_surface(tris: np.ndarray, key: str, file: str) -> Surface:
    """The :class:`Surface` of ``tris``; CaseError (``key``) unless they bound a closed, consistently
    oriented surface. Triangles with a repeated corner (after welding equal coordinates) are dropped;
    faces oriented inwards (negative enclosed volume) are turned outwards."""
    _, corner = np.unique(tris.reshape(-1, 3), axis=0, return_inverse=True)
    faces = corner.reshape(-1, 3)
    kept = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])
    tris, faces = tris[kept], faces[kept]
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges, edge_of, count = np.unique(np.sort(directed, axis=1), axis=0, return_inverse=True, return_counts=True)
    if np.any(count != 2):
        where = tris.reshape(-1, 3)[np.argmax(faces.ravel() == edges[count != 2][0][0])]
        raise CaseError(key, f"{file} is not a closed surface: {int(np.sum(count == 1))} edge(s) belong to one "
                        f"face only, {int(np.sum(count > 2))} to three or more (one at ({_xyz(where)}) m); the "
                        "inside/outside test needs every edge shared by exactly two faces")
    _, runs = np.unique(directed, axis=0, return_counts=True)
    if np.any(runs > 1):
        raise CaseError(key, f"{file}: the faces are not consistently oriented ({int(np.sum(runs > 1))} edge(s) "
                        "run the same way in both their faces); orient every face the same way (all normals "
                        "outwards)")
    normal = _cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    edge_of = edge_of.reshape(3, -1)  # edge_of[k, t]: edge k (corner k to k + 1) of triangle t
    if np.sum(_dot(tris[:, 0], normal)) < 0:  # six times the enclosed volume: negative if facing inwards
        tris, faces, normal = tris[:, ::-1], faces[:, ::-1], -normal
        edge_of = edge_of[[1, 0, 2]]  # corners (2, 1, 0): edge 0 is the old edge 1, edge 1 the old 0
    length = np.linalg.norm(normal, axis=1)
    face = normal / np.where(length > 0, length, 1.0)[:, None]
    return Surface(np.ascontiguousarray(tris), face, _edge_normals(face, edge_of, len(edges)),
                   _vertex_normals(tris, faces, face))


def _edge_normals(face: np.ndarray, edge_of: np.ndarray, n_edges: int) -> np.ndarray:
    """(n, 3, 3): for edge k of each triangle (index edge_of[k, t]), the sum of its two faces' normals."""
    total = np.zeros((n_edges, 3))
    for k in range(3):
        np.add.at(total, edge_of[k], face)
    return np.stack([total[edge_of[k]] for k in range(3)], axis=1)


def _vertex_normals(tris: np.ndarray, faces: np.ndarray, face: np.ndarray) -> np.ndarray:
    """(n, 3, 3): for corner k of each triangle, the sum of its faces' normals weighted by their angle there."""
    total = np.zeros((int(faces.max()) + 1, 3))
    for k in range(3):
        u, v = tris[:, (k + 1) % 3] - tris[:, k], tris[:, (k + 2) % 3] - tris[:, k]
        angle = np.arctan2(np.linalg.norm(_cross(u, v), axis=1), _dot(u, v))
        np.add.at(total, faces[:, k], angle[:, None] * face)
    return np.stack([total[faces[:, k]] for k in range(3)], axis=1)


def _xyz(p) -> str:
    return ", ".join(f"{c:g}" for c in p)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """u x v over the last axis (np.cross is several times slower on long arrays)."""
    return np.stack([u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1], u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2],
                     u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]], axis=-1)


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("...k,...k->...", u, v)


def point_triangle_distances(p: np.ndarray, s: Surface, tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) from each point p (m, 3) to the triangle s.tris[tri] (tri: m indices), and the
    side (p - q) . N, with q the nearest point of the triangle and N the pseudo-normal of the feature
    q lies on: the face where p's projection falls inside it (barycentric coordinates), else an
    edge or a corner."""
    tris = s.tris
    a, e0, e1 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    d00, d01, d11 = _dot(e0, e0), _dot(e0, e1), _dot(e1, e1)
    det = d00 * d11 - d01 * d01
    flat = det > 0.0  # not degenerate
    w = p - a[tri]
    u = (d11[tri] * _dot(w, e0[tri]) - d01[tri] * _dot(w, e1[tri])) / np.where(flat, det, 1.0)[tri]
    v = (d00[tri] * _dot(w, e1[tri]) - d01[tri] * _dot(w, e0[tri])) / np.where(flat, det, 1.0)[tri]
    within = flat[tri] & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0)
    side = _dot(w, s.face[tri])
    d = np.where(within, np.abs(side), np.inf)
    for k in range(3):
        start, edge = tris[:, k], tris[:, (k + 1) % 3] - tris[:, k]
        ee = _dot(edge, edge)
        rel = p - start[tri]
        along = np.clip(_dot(rel, edge[tri]) / np.where(ee > 0, ee, 1.0)[tri], 0.0, 1.0)
        off = rel - along[:, None] * edge[tri]
        dk = np.linalg.norm(off, axis=1)
        normal = np.where((along <= 0.0)[:, None], s.vertex[tri, k],
                          np.where((along >= 1.0)[:, None], s.vertex[tri, (k + 1) % 3], s.edge[tri, k]))
        closer = dk < d
        d, side = np.where(closer, dk, d), np.where(closer, _dot(off, normal), side)
    return d, side


def near_surface(points: np.ndarray, s: Surface, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) from each point to the surface, inf where it is ``reach`` or farther, and whether
    the point lies inside: the side of the pseudo-normal at its nearest surface point, exact for
    a closed, consistently oriented mesh (Baerentzen & Aanaes 2005).

    Only the pairs whose point lies within reach of the triangle's bounding sphere and of its
    plane are evaluated (a large face's sphere holds many points far from its plane).
    """
    dist, side = np.full(len(points), np.inf), np.zeros(len(points))
    if len(points) == 0:
        return dist, side < 0
    centre = s.tris.mean(axis=1)
    radius = np.linalg.norm(s.tris - centre[:, None, :], axis=2).max(axis=1)
    near = cKDTree(points).query_ball_point(centre, radius + reach, return_sorted=False)
    tri_of = np.repeat(np.arange(len(s.tris)), [len(hits) for hits in near])
    point_of = np.concatenate([np.asarray(hits, dtype=np.int64) for hits in near])
    for start in range(0, len(tri_of), DISTANCE_CHUNK):
        pi, ti = point_of[start:start + DISTANCE_CHUNK], tri_of[start:start + DISTANCE_CHUNK]
        close = np.abs(_dot(points[pi] - s.tris[ti, 0], s.face[ti])) < reach
        pi, ti = pi[close], ti[close]
        d, sd = point_triangle_distances(points[pi], s, ti)
        order = np.lexsort((d, pi))  # by point, then distance: each point's nearest triangle first
        first = order[np.r_[True, pi[order][1:] != pi[order][:-1]]] if len(order) else order
        better = first[d[first] < dist[pi[first]]]
        dist[pi[better]], side[pi[better]] = d[better], sd[better]
    dist[dist >= reach] = np.inf
    return dist, side < 0


def mesh_solid(case, index: int, points: np.ndarray, dp: float) -> np.ndarray:
    """Which of ``points`` lie on the solid side of the ``stl`` wall ``case.walls[index]``, at any depth.

    A point within BAND dp of the surface takes the side of :func:`near_surface`. A point farther
    away takes the side of the nearest point of the band: the points of a lattice of spacing dp
    within BAND dp of the surface. That is exact: with D >= BAND dp the point's distance to the
    surface, the lattice point nearest to the spot dp from the surface on the way to it lies on
    its side, in the band (depth within dp +- sqrt(3)/2 dp), and nearer than D, while every point
    on the other side lies D or farther.
    """
    wall = case.walls[index]
    tris, surface = wall_surface(case, index)
    lo, hi = tris.reshape(-1, 3).min(axis=0), tris.reshape(-1, 3).max(axis=0)
    boxed = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
    reach = BAND * dp
    dist, inside_boxed = near_surface(points[boxed], surface, reach)
    far = ~np.isfinite(dist)
    if far.any():
        band = lattice_between(lo - reach, hi + reach, lattice_origin(case, wall), dp)
        band_dist, band_inside = near_surface(band, surface, reach)
        near = np.isfinite(band_dist)
        _, nearest = cKDTree(band[near]).query(points[boxed[far]], k=1)
        inside_boxed[far] = band_inside[near][nearest]
    inside = np.zeros(len(points), dtype=bool)
    inside[boxed] = inside_boxed
    return inside if wall.solid == "inside" else ~inside


def lattice_between(lo, hi, origin, dp: float) -> np.ndarray:
    """Points origin + (i + 1/2) dp of the lattice in [lo, hi] (one more layer each side, which
    the tests after drop), in the order of :func:`geometry.lattice_box` (x slowest)."""
    axes = []
    for k in range(3):
        i0 = int(np.floor((lo[k] - origin[k]) / dp - 0.5)) - 1
        i1 = int(np.ceil((hi[k] - origin[k]) / dp - 0.5)) + 1
        axes.append(origin[k] + (np.arange(i0, i1 + 1) + 0.5) * dp)
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([c.ravel() for c in g], axis=1)


def lattice_origin(case, wall) -> np.ndarray:
    """The corner of the lattice an ``stl`` wall fills: its ``lattice_origin``, else the lower corner
    of the first [[fluid]] box of porosity 1 (else of the first box)."""
    if wall.lattice_origin is not None:
        return np.asarray(wall.lattice_origin, dtype=float)
    open_water = [b for b in case.fluid if b.porosity >= 1.0] or case.fluid
    return np.asarray(open_water[0].min, dtype=float)


def mesh_wall_points(case, index: int, dp: float, layers: int) -> np.ndarray:
    """Boundary particles (n, 3) of the ``stl`` wall ``case.walls[index]``, in lattice order."""
    wall, path = case.walls[index], f"walls[{index}]"
    tris, surface = wall_surface(case, index)
    reach = layers * dp
    lo, hi = tris.reshape(-1, 3).min(axis=0), tris.reshape(-1, 3).max(axis=0)
    if wall.solid == "outside":
        lo, hi = lo - reach, hi + reach
    periodic = ["xyz".index(a) for a in case.domain.periodic]
    for k in periodic:
        lo[k], hi[k] = max(lo[k], case.domain.min[k]), min(hi[k], case.domain.max[k])
    pts = lattice_between(lo, hi, lattice_origin(case, wall), dp)
    for k in periodic:
        pts = pts[(pts[:, k] >= case.domain.min[k]) & (pts[:, k] < case.domain.max[k])]
    dist, inside = near_surface(pts, surface, reach)
    pts = pts[np.isfinite(dist) & (inside if wall.solid == "inside" else ~inside)]
    if len(pts) == 0:
        raise CaseError(f"{path}.solid", f"no lattice point of spacing {dp:g} m lies {wall.solid} the mesh "
                        f"{wall.file} within {layers} layers of its surface")
    _check_in_domain(pts, case.domain, periodic, path, wall.file)
    return pts


def _check_in_domain(pts: np.ndarray, domain, periodic: list[int], path: str, file: str) -> None:
    """CaseError unless the particles lie in the domain along its non-periodic axes."""
    tol = 1e-9 * max(abs(c) for c in domain.max + domain.min) + 1e-12
    for k, c in enumerate("xyz"):
        lo, hi = float(pts[:, k].min()), float(pts[:, k].max())
        if k not in periodic and (lo < domain.min[k] - tol or hi > domain.max[k] + tol):
            raise CaseError(path, f"the boundary particles of the mesh {file} reach {c} from {lo:g} to {hi:g} m, "
                            f"outside the domain [{domain.min[k]:g}, {domain.max[k]:g}] m (its layers included): "
                            "enlarge [domain] or move the mesh (offset)")

