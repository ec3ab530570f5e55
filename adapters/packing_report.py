"""Measures of a sphere packing in a box region: porosity, coordination number, fabric isotropy.

- region porosity: 1 - (solid volume) / (region volume), exact for spheres that lie within the
  region and overlap nowhere (a dense packing's overlaps are at most 1e-4 of a radius);
- core porosity: the same in the region shrunk by two D50 on every side, estimated from a regular
  grid of points (at most CORE_POINTS), the fraction of them inside no sphere; it leaves out the
  looser layers along the region's faces;
- coordination number: contacts per sphere, a contact being a pair whose surfaces are at most
  CONTACT_GAP (r_i + r_j) apart (faces not counted);
- fabric tensor F = mean over contacts of n n (n the unit centre line): eigenvalues (1/3 each
  when isotropic) and anisotropy = largest minus smallest eigenvalue; and the cubic index
  mean(n_x^4 + n_y^4 + n_z^4), 0.6 for isotropic normals and 1 for a simple cubic lattice (whose
  fabric tensor is isotropic too).
"""
from __future__ import annotations

import math

import numpy as np

#: surfaces at most this fraction of (r_i + r_j) apart count as a contact
CONTACT_GAP = 1.0e-2
#: grid points of the core porosity's estimate, at most
CORE_POINTS = 200_000


def contacts(x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (m, 2) in contact and their unit centre lines (m, 3) from the first to the second."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()) * (1.0 + CONTACT_GAP), output_type="ndarray")
    d = x[pairs[:, 1]] - x[pairs[:, 0]]
    dist = np.linalg.norm(d, axis=1)
    reach = r[pairs[:, 0]] + r[pairs[:, 1]]
    near = dist <= reach * (1.0 + CONTACT_GAP)
    return pairs[near], d[near] / dist[near, None]


def core_porosity(x: np.ndarray, r: np.ndarray, lo, hi, margin: float, heights=None) -> float | None:
    """Void fraction of the grid points in [lo + margin, hi - margin] (None where that box is empty),
    with ``heights`` (a function of points (n, 2) of the plan: the region's top there) those at least
    ``margin`` under it too; the spheres overlapping nowhere, a point lies in at most one."""
    from scipy.spatial import cKDTree

    a, b = np.asarray(lo) + margin, np.asarray(hi) - margin
    if np.any(b <= a):
        return None
    step = (float(np.prod(b - a)) / CORE_POINTS) ** (1.0 / 3.0)
    axes = [a[k] + step * (np.arange(max(1, int((b[k] - a[k]) / step))) + 0.5) for k in range(3)]
    pts = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    if heights is not None:
        pts = pts[pts[:, 2] <= heights(pts[:, :2]) - margin]
        if not len(pts):
            return None
    inside = cKDTree(pts).query_ball_point(x, r, return_length=True)
    return float(1.0 - np.sum(inside) / len(pts))


def packing_report(x: np.ndarray, r: np.ndarray, lo, hi, d50: float, volume: float | None = None,
                   heights=None) -> dict:
    """The measures above, by name; ``text`` holds them on one line. A region under a surface gives its
    ``volume`` (m^3) and ``heights`` (its top, see :func:`core_porosity`)."""
    volume = float(np.prod(np.asarray(hi) - np.asarray(lo))) if volume is None else volume
    pairs, n = contacts(x, r)
    fabric = n.T @ n / max(len(n), 1)
    eig = np.linalg.eigvalsh(fabric)
    rep = {
        "spheres": len(r),
        "porosity": 1.0 - float(np.sum(4.0 / 3.0 * math.pi * r**3)) / volume,
        "core_porosity": core_porosity(x, r, lo, hi, 2.0 * d50, heights),
        "coordination": 2.0 * len(pairs) / len(r),
        "fabric_eigenvalues": [float(e) for e in eig],
        "anisotropy": float(eig[-1] - eig[0]),
        "cubic_index": float(np.mean(np.sum(n**4, axis=1))) if len(n) else float("nan"),
    }
    core = "n/a (region under 4 D50 wide)" if rep["core_porosity"] is None else f"{rep['core_porosity']:.4f}"
    rep["text"] = (f"{rep['spheres']} spheres, porosity {rep['porosity']:.4f} (core {core}), coordination "
                   f"{rep['coordination']:.2f}, fabric eigenvalues {', '.join(f'{e:.3f}' for e in eig)} "
                   f"(anisotropy {rep['anisotropy']:.3f}), cubic index {rep['cubic_index']:.3f}")
    return rep
