"""The region of a dense group under a surface mesh (``[dem.spheres] below``).

The region is the part of the group's box [min, max] whose points' upward vertical rays meet the
mesh (read through adapters/meshes.py): under its highest surface, wherever the mesh stands over
the point. Its volume comes from a height field: the mesh's highest point over the centre of each
cell of an xy grid over the box (rays cast down through a Warp BVH), the column under it clipped to
the box. The grid's cells are at most ``GRID_CELL`` D50 wide, at most ``GRID_MAX`` along x or y.
Under a plane face the midpoint rule is exact but in the cells where the box's top or bottom cuts
the face (relative errors of 1e-5 and less in tests/warp_dem/test_packing.py); where the mesh's edge
crosses the box in plan, a cell is in or out by its centre, an error of up to half a cell times that
edge's length times the column's height. The relaxation keeps every sphere under the surface, a
wall like the box's faces, through the mesh's closest-point query (kernels_packing.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import warp as wp

from sphdem.errors import CaseError

from . import kernels_packing as kp
from .meshes import read_triangles

#: the height field's cells are at most this many D50 wide ...
GRID_CELL = 1.0 / 16.0
#: ... and at most this many along x or y
GRID_MAX = 2048


@dataclass
class Surface:
    """A dense group's region under a mesh: Warp's mesh (coordinates relative to ``corner``), the
    height field (nx, ny) of its top over the grid cells (m, relative to the corner; -1e30 where no
    triangle stands over the cell), the cell size (dx, dy) and the region's volume (m^3)."""

    mesh: wp.Mesh
    corner: np.ndarray
    top: np.ndarray
    cell: tuple[float, float]
    volume: float

    def heights_at(self, xy: np.ndarray) -> np.ndarray:
        """The height field (m, absolute) at points (n, 2) of the box's plan, cell by cell."""
        ij = np.floor((xy - self.corner[:2]) / np.asarray(self.cell)).astype(np.int64)
        ij = np.clip(ij, 0, np.array(self.top.shape) - 1)
        return self.corner[2] + self.top[ij[:, 0], ij[:, 1]]


def mesh_path(s, base_dir) -> Path:
    """The ``below`` file: relative to ``base_dir`` (the case file's folder; the working folder if None)."""
    return Path(base_dir if base_dir is not None else Path.cwd()) / s.below


def surface_region(s, path: str, base_dir, device: str) -> Surface:
    """The :class:`Surface` of dense group ``s`` (key ``path``); CaseError naming ``path.below`` for an
    unusable mesh or one that leaves no region in the box."""
    key = f"{path}.below"
    lo, hi = np.array(s.min, dtype=float), np.array(s.max, dtype=float)
    tris = read_triangles(mesh_path(s, base_dir), key) - lo
    size = hi - lo
    counts = [min(GRID_MAX, max(1, math.ceil(size[k] / (GRID_CELL * 2.0 * s.radius)))) for k in range(2)]
    dx, dy = size[0] / counts[0], size[1] / counts[1]
    with wp.ScopedDevice(device):
        mesh = wp.Mesh(points=wp.array(tris.reshape(-1, 3), dtype=wp.vec3f),
                       indices=wp.array(np.arange(3 * len(tris), dtype=np.int32)))
        top = wp.zeros(counts[0] * counts[1], dtype=wp.float64)
        z_start = max(float(tris[:, :, 2].max()), float(size[2])) + 1.0
        wp.launch(kp.top_heights, top.shape, inputs=[mesh.id, 0.0, 0.0, dx, dy, counts[1], z_start, top])
    top = top.numpy().reshape(counts)
    volume = float(np.clip(top, 0.0, size[2]).sum() * dx * dy)
    if not volume > 0.0:
        raise CaseError(key, f"{mesh_path(s, base_dir)}: no part of the region [min, max] lies under the mesh "
                        "(no vertical line through the box meets it above the box's bottom)")
    return Surface(mesh, lo, top, (dx, dy), volume)


def random_centres(surface: Surface, r: np.ndarray, lo, hi, rng: np.random.Generator, key: str) -> np.ndarray:
    """Centres (n, 3) uniform at random in the box [lo + r, hi - r] under the height field less r (seeded),
    overlapping freely: candidates drawn in turn for the spheres still without a place."""
    x = np.zeros((len(r), 3))
    todo = np.arange(len(r))
    for _ in range(1000):
        c = lo + r[todo, None] + rng.random((len(todo), 3)) * (hi - lo - 2.0 * r[todo, None])
        ok = c[:, 2] < surface.heights_at(c[:, :2]) - r[todo]
        x[todo[ok]] = c[ok]
        todo = todo[~ok]
        if not len(todo):
            return x
    raise CaseError(key, f"{len(todo)} spheres found no place under the mesh in 1000 draws: the region under "
                    "it is thinner than the spheres")
