"""Walls of the ``[dem]`` section as LIGGGHTS wall fixes (and the triangle meshes they need).

- A fixed plane whose normal is a coordinate axis becomes a LIGGGHTS primitive wall
  (``xplane``/``yplane``/``zplane``): exact and infinite.
- Any other plane (oblique, or moving) becomes a mesh: the polygon where the plane cuts
  the DEM box, in triangles. A moving plane should move along its normal: its mesh is
  only as large as the box section at the start.
- A box becomes a mesh of its faces (two triangles each), open faces left out.
- An STL wall is read through :mod:`sphdem.adapters.meshes` (ASCII or binary STL, or OBJ),
  scaled then offset as the case says, and written again as ASCII STL for LIGGGHTS, so a bad
  file is reported before LIGGGHTS starts.

A wall with a velocity history moves with ``fix move/mesh ... linear/variable``: its
velocity is an equal-style variable, piecewise linear in time as the table says, taken
at the middle of each step (exact displacement on every linear stretch of the table).
"""
from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from sphdem.errors import CaseError

from ..meshes import wall_triangles

AXES = "xyz"


def write_stl(path: Path, tris: np.ndarray, name: str) -> None:
    """ASCII STL with full double precision (LIGGGHTS reads it with atof)."""
    lines = [f"solid {name}"]
    for t in tris:
        n = np.cross(t[1] - t[0], t[2] - t[0])
        norm = np.linalg.norm(n)
        n = n / norm if norm > 0 else n
        lines.append(f"  facet normal {n[0]:.17g} {n[1]:.17g} {n[2]:.17g}")
        lines.append("    outer loop")
        for v in t:
            lines.append(f"      vertex {v[0]:.17g} {v[1]:.17g} {v[2]:.17g}")
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    path.write_text("\n".join(lines) + "\n")


def plane_section(point, normal, lo, hi) -> np.ndarray:
    """Triangles of the polygon where the plane (point, normal) cuts the box [lo, hi]."""
    p0 = np.asarray(point, float)
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    corners = np.array(list(itertools.product(*zip(lo, hi))), dtype=float)
    edges = [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
    d = (corners - p0) @ n
    pts = []
    for i, j in edges:
        if d[i] == 0.0:
            pts.append(corners[i])
        if (d[i] < 0.0 < d[j]) or (d[j] < 0.0 < d[i]):
            pts.append(corners[i] + (corners[j] - corners[i]) * (d[i] / (d[i] - d[j])))
    if len(pts) < 3:
        return np.zeros((0, 3, 3))
    pts = np.unique(np.round(np.array(pts), 15), axis=0)
    centre = pts.mean(axis=0)
    u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    order = np.argsort(np.arctan2((pts - centre) @ w, (pts - centre) @ u))
    ring = pts[order]
    return np.array([[centre, ring[k], ring[(k + 1) % len(ring)]] for k in range(len(ring))])


def box_faces(lo, hi, open_faces) -> np.ndarray:
    """Two triangles per closed face of the box [lo, hi]."""
    tris = []
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    for axis in range(3):
        for side, sign in ((lo, "-"), (hi, "+")):
            if f"{sign}{AXES[axis]}" in open_faces:
                continue
            a, b = [k for k in range(3) if k != axis]
            quad = []
            for ua, ub in ((0, 0), (1, 0), (1, 1), (0, 1)):
                p = np.empty(3)
                p[axis] = side[axis]
                p[a] = (lo, hi)[ua][a]
                p[b] = (lo, hi)[ub][b]
                quad.append(p)
            tris += [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]]
    return np.array(tris).reshape(-1, 3, 3)


def axis_plane(w):
    """(axis letter, coordinate) if the plane wall can be a primitive (fixed, axis-aligned), else None."""
    if w.velocity_history:
        return None
    nz = [i for i in range(3) if w.normal[i] != 0.0]
    if len(nz) != 1:
        return None
    return AXES[nz[0]], w.point[nz[0]]


def velocity_expression(table: list[list[float]], comp: int, time: str) -> str:
    """Equal-style LIGGGHTS expression of component ``comp`` of a piecewise-linear velocity table."""
    ts = [row[0] for row in table]
    vs = [row[1 + comp] for row in table]
    if len(table) == 1:
        return f"{vs[0]:.17g}"
    terms = [f"({time}<{ts[0]:.17g})*{vs[0]:.17g}", f"({time}>={ts[-1]:.17g})*{vs[-1]:.17g}"]
    for k in range(len(ts) - 1):
        slope = (vs[k + 1] - vs[k]) / (ts[k + 1] - ts[k])
        terms.append(f"({time}>={ts[k]:.17g})*({time}<{ts[k + 1]:.17g})*"
                     f"({vs[k]:.17g}+{slope:.17g}*({time}-{ts[k]:.17g}))")
    return "+".join(terms)


def drop_periodic_faces(tris: np.ndarray, lo, hi, periodic) -> np.ndarray:
    """The triangles (n, 3, 3) less those lying in a periodic boundary plane of the box.

    Across a periodic axis the planes at lo and hi are one plane: a body that spans the width (a
    caisson in a periodic slice) has its two side faces there, which LIGGGHTS refuses as
    duplicate elements, and they bound nothing a sphere can reach.
    """
    keep = np.ones(len(tris), dtype=bool)
    for k, axis in enumerate("xyz"):
        if axis not in periodic:
            continue
        tol = 1e-9 * (hi[k] - lo[k])
        c = tris[:, :, k]
        on = np.all(np.abs(c - lo[k]) <= tol, axis=1) | np.all(np.abs(c - hi[k]) <= tol, axis=1)
        keep &= ~on
    return tris[keep]


def wall_commands(spec, wall_type: dict[int, int], lo, hi, base_dir: Path, work_dir: Path,
                  model: str, step0: int, time0: float, periodic=()) -> list[str]:
    """LIGGGHTS commands for every wall; meshes are written into ``work_dir``."""
    cmds: list[str] = []
    meshes: list[str] = []
    if any(w.velocity_history for w in spec.walls):
        # mid-step time of the step being integrated (ntimestep is already incremented then)
        cmds.append(f"variable sphdem_tmid equal (step-{step0}-0.5)*dt+{time0:.17g}")
    for i, w in enumerate(spec.walls):
        key = f"dem.walls[{i}]"
        t = wall_type[w.material]
        fid = f"sphdem_wall{i}"
        if w.type == "plane":
            prim = axis_plane(w)
            if prim is not None:
                cmds.append(f"fix {fid} all wall/gran {model} primitive type {t} {prim[0]}plane {prim[1]:.17g} "
                            "absolute_damping on")
                continue
            tris = plane_section(w.point, w.normal, lo, hi)
            if len(tris) == 0:
                raise CaseError(f"{key}.point", "the plane does not cut the DEM box")
        elif w.type == "box":
            tris = box_faces(w.min, w.max, w.open)
            if len(tris) == 0:
                raise CaseError(f"{key}.open", "every face of the box is open: no wall left")
        else:
            tris = wall_triangles(w, base_dir, f"{key}.file")
        tris = drop_periodic_faces(tris, lo, hi, periodic)
        if len(tris) == 0:
            raise CaseError(key, "every face of this wall lies in a periodic boundary plane: no wall left")
        path = work_dir / f"wall{i}.stl"
        write_stl(path, tris, fid)
        mesh = f"sphdem_mesh{i}"
        cmds.append(f"fix {mesh} all mesh/surface file {path} type {t}")
        meshes.append(mesh)
        if w.velocity_history:
            for c in range(3):
                expr = velocity_expression(w.velocity_history, c, "v_sphdem_tmid")
                cmds.append(f"variable sphdem_w{i}_v{AXES[c]} equal {expr}")
            cmds.append(f"fix sphdem_move{i} all move/mesh mesh {mesh} linear/variable "
                        f"v_sphdem_w{i}_vx v_sphdem_w{i}_vy v_sphdem_w{i}_vz")
    if meshes:
        cmds.append(f"fix sphdem_meshwalls all wall/gran {model} mesh n_meshes {len(meshes)} "
                    f"meshes {' '.join(meshes)} absolute_damping on")
    return cmds
