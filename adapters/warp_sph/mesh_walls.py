"""Boundary particles of an ``stl`` wall: a closed triangle mesh filled on the fluid's lattice (numpy).

Placement: the file's coordinates (read through :mod:`sphdem.adapters.meshes`, STL or OBJ) times
``scale``, times ``axis_scale`` per axis, turned by ``rotation`` = (a, b, c) rad about the file's
origin (extrinsic: a about x first, then b about the fixed y, then c about the fixed z; R = Rz(c)
Ry(b) Rx(a)), then moved by ``offset``.

Filling: candidate points lie on the lattice origin + (i + 1/2) dp (origin: ``lattice_origin``,
else the lower corner of the first [[fluid]] box of porosity 1, the lattice that box's water
fills), so fluid and wall keep the lattice's spacing at the surface. A point is a wall particle
where it is on the solid side and closer than ``layers`` dp to the surface (Euclidean distance to
the nearest triangle, the same strict test as a block's depth). The side is the generalised
winding number (Jacobson, Kavan & Sorkine-Hornung 2013): the sum of the solid angles the triangles
subtend at the point (Van Oosterom & Strackee 1983) over 4 pi, 1 inside a closed surface, 0
outside; |w| > 1/2 is inside whichever way the faces are oriented. ``solid = "inside"`` fills the
inside (a caisson, an obstacle); ``"outside"`` the outside (a tank whose inside holds the fluid;
its edges and corners come out rounded: points farther than ``layers`` dp from the surface are
beyond the support of every fluid particle). A box mesh whose corners lie on the lattice gives
exactly the particles of the ``block`` of that box.

The winding number needs a closed surface: after welding corners with the same coordinates (as
meshio merges them) and dropping triangles with a repeated corner, every edge must be shared by
exactly two faces that run it in opposite directions; else a CaseError naming the key and file.

Along a periodic axis of the domain the mesh is not wrapped: points beyond the domain's sides are
left out, so a mesh reaching past them continues through them. Along another axis a wall particle
outside the domain is a CaseError, as for a tank or a block. Fluid deeper inside the solid than
the layers is not removed (as in a block): keep the fluid boxes out of a solid's inside.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from sphdem.errors import CaseError

from ..meshes import read_triangles

#: (points x triangles) per chunk of the winding-number sum: about 100 MB of temporaries
WINDING_CHUNK = 1 << 20
#: (point, triangle) pairs per chunk of the distance evaluation
DISTANCE_CHUNK = 1 << 20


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


def check_closed(tris: np.ndarray, key: str, file: str) -> None:
    """CaseError (``key``) unless the triangles bound a closed, consistently oriented surface."""
    _, corner = np.unique(tris.reshape(-1, 3), axis=0, return_inverse=True)
    faces = corner.reshape(-1, 3)
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])]
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges, count = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    if np.any(count != 2):
        where = tris.reshape(-1, 3)[np.argmax(corner == edges[count != 2][0][0])]
        raise CaseError(key, f"{file} is not a closed surface: {int(np.sum(count == 1))} edge(s) belong to one "
                        f"face only, {int(np.sum(count > 2))} to three or more (one at ({_xyz(where)}) m); the "
                        "inside/outside test needs every edge shared by exactly two faces")
    _, runs = np.unique(directed, axis=0, return_counts=True)
    if np.any(runs > 1):
        raise CaseError(key, f"{file}: the faces are not consistently oriented ({int(np.sum(runs > 1))} edge(s) "
                        "run the same way in both their faces); orient every face the same way (all normals "
                        "outwards)")


def _xyz(p) -> str:
    return ", ".join(f"{c:g}" for c in p)


def winding_numbers(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Generalised winding number of the closed surface ``tris`` (n, 3, 3) at each of ``points``.

    Each triangle (a, b, c) seen from p subtends the solid angle
    2 atan2(a . (b x c), |a||b||c| + (a . b)|c| + (b . c)|a| + (c . a)|b|) with a, b, c taken
    relative to p; their sum over 4 pi is +-1 inside, 0 outside.
    """
    out = np.empty(len(points))
    per = max(1, WINDING_CHUNK // max(1, len(tris)))
    for s in range(0, len(points), per):
        rel = tris[None, :, :, :] - points[s:s + per, None, None, :]
        a, b, c = rel[:, :, 0], rel[:, :, 1], rel[:, :, 2]
        la, lb, lc = (np.linalg.norm(v, axis=2) for v in (a, b, c))
        det = _dot(a, _cross(b, c))
        den = la * lb * lc + _dot(a, b) * lc + _dot(b, c) * la + _dot(c, a) * lb
        out[s:s + per] = np.arctan2(det, den).sum(axis=1) / (2.0 * np.pi)
    return out


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """u x v over the last axis (np.cross is several times slower on long arrays)."""
    return np.stack([u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1], u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2],
                     u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]], axis=-1)


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("...k,...k->...", u, v)


def point_triangle_distances(p: np.ndarray, tris: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance (m) from each point p (m, 3) to the triangle tris[tri] (tri: m indices): to the face
    where the point's projection falls inside it (barycentric coordinates), else to the nearest
    of its three edges."""
    a, e0, e1 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    d00, d01, d11 = _dot(e0, e0), _dot(e0, e1), _dot(e1, e1)
    det = d00 * d11 - d01 * d01
    n = _cross(e0, e1)
    flat = det > 0.0  # not degenerate
    unit = n / np.where(flat, np.linalg.norm(n, axis=1), 1.0)[:, None]
    w = p - a[tri]
    s = (d11[tri] * _dot(w, e0[tri]) - d01[tri] * _dot(w, e1[tri])) / np.where(flat, det, 1.0)[tri]
    t = (d00[tri] * _dot(w, e1[tri]) - d01[tri] * _dot(w, e0[tri])) / np.where(flat, det, 1.0)[tri]
    within = flat[tri] & (s >= 0.0) & (t >= 0.0) & (s + t <= 1.0)
    d = np.where(within, np.abs(_dot(w, unit[tri])), np.inf)
    for u, v in ((0, 1), (1, 2), (2, 0)):
        start, edge = tris[:, u], tris[:, v] - tris[:, u]
        ee = _dot(edge, edge)
        rel = p - start[tri]
        along = np.clip(_dot(rel, edge[tri]) / np.where(ee > 0, ee, 1.0)[tri], 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(rel - along[:, None] * edge[tri], axis=1))
    return d


def surface_distances(points: np.ndarray, tris: np.ndarray, reach: float) -> np.ndarray:
    """Distance (m) from each point to the nearest triangle, inf where it is ``reach`` or farther.

    Only the pairs whose point lies within reach of the triangle's bounding sphere and of its
    plane are evaluated (a large face's sphere holds many points far from its plane).
    """
    dist = np.full(len(points), np.inf)
    if len(points) == 0:
        return dist
    centre = tris.mean(axis=1)
    radius = np.linalg.norm(tris - centre[:, None, :], axis=2).max(axis=1)
    n = _cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    length = np.linalg.norm(n, axis=1)
    unit = np.where(length[:, None] > 0, n / np.where(length > 0, length, 1.0)[:, None], 0.0)
    near = cKDTree(points).query_ball_point(centre, radius + reach, return_sorted=False)
    tri_of = np.repeat(np.arange(len(tris)), [len(hits) for hits in near])
    point_of = np.concatenate([np.asarray(hits, dtype=np.int64) for hits in near])
    for s in range(0, len(tri_of), DISTANCE_CHUNK):
        pi, ti = point_of[s:s + DISTANCE_CHUNK], tri_of[s:s + DISTANCE_CHUNK]
        close = np.abs(_dot(points[pi] - tris[ti, 0], unit[ti])) < reach
        pi, ti = pi[close], ti[close]
        np.minimum.at(dist, pi, point_triangle_distances(points[pi], tris, ti))
    dist[dist >= reach] = np.inf
    return dist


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
    tris = placed_triangles(wall, case.base_dir, f"{path}.file")
    check_closed(tris, f"{path}.file", str(Path(case.base_dir) / wall.file))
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
    pts = pts[np.isfinite(surface_distances(pts, tris, reach))]
    inside = np.abs(winding_numbers(pts, tris)) > 0.5
    pts = pts[inside if wall.solid == "inside" else ~inside]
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

