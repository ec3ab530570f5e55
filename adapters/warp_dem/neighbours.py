"""Cell grid, re-sorting and pair/triangle lists of Warp DEM (host side of kernels_neighbours).

A rebuild happens when some particle may have moved more than half the skin (less what a
moving wall moved) since the last one (see stepping.py): particles are sorted by cell (stable radix sort, so ties keep
their order and the result is deterministic), every per-particle array is gathered into the
new order, and the pair and triangle lists are rebuilt with their shear history carried over.
"""
from __future__ import annotations

import numpy as np
import warp as wp

from . import kernels_neighbours as kn
from .stepping import MAX_BATCH, REBUILD_FRACTION

#: the grid never has more cells than this (cells grow for sparse domains)
MAX_CELLS = 1 << 24


class Grid:
    """A uniform cell grid over [lo, hi] with cells of at least ``min_cell`` (m)."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, min_cell: float):
        size = np.maximum(np.asarray(hi, dtype=float) - np.asarray(lo, dtype=float), min_cell)
        h = float(min_cell)
        while True:
            dims = np.maximum(1, np.floor(size / h).astype(np.int64))
            if int(np.prod(dims)) <= MAX_CELLS:
                break
            h *= 1.25
        self.h = float(np.max(size / dims))  # cells fill the box exactly and are >= min_cell
        self.dims = dims
        self.origin = np.asarray(lo, dtype=float)

    @property
    def count(self) -> int:
        return int(np.prod(self.dims))


def _grow(arr, need: int, dtype, device):
    """arr if it holds ``need`` entries, else a larger array (1.5x, so rebuilds rarely reallocate)."""
    if arr is not None and arr.shape[0] >= need:
        return arr
    return wp.zeros(max(need + need // 2, 16), dtype=dtype, device=device)


class PairLists:
    """Sorting and neighbour lists; holds two list buffers so history can be carried over."""

    def __init__(self, eng, grid: Grid, skin: float):
        self.eng = eng
        self.device = eng.device
        self.grid = grid
        self.skin = float(skin)
        n = eng.n
        d = self.device
        self.keys = wp.zeros(2 * max(n, 1), dtype=wp.int32, device=d)
        self.order = wp.zeros(2 * max(n, 1), dtype=wp.int32, device=d)
        self.cell_start = wp.zeros(grid.count, dtype=wp.int32, device=d)
        self.cell_end = wp.zeros(grid.count, dtype=wp.int32, device=d)
        self.counts = wp.zeros(n + 1, dtype=wp.int32, device=d)
        self.start = wp.zeros(n + 1, dtype=wp.int32, device=d)
        self.old_start = wp.zeros(n + 1, dtype=wp.int32, device=d)
        self.nb_j = _grow(None, 0, wp.int32, d)
        self.nb_row = _grow(None, 0, wp.int32, d)
        self.nb_shear = _grow(None, 0, wp.vec3d, d)
        self.old_row = _grow(None, 0, wp.int32, d)
        self.old_shear = _grow(None, 0, wp.vec3d, d)
        self.cand_start = wp.zeros(n + 1, dtype=wp.int32, device=d)
        self.cand_tri = _grow(None, 0, wp.int32, d)
        self.x_build = wp.zeros(n, dtype=wp.vec3d, device=d)
        #: [steps the lists stay valid for, wall-slot overflow, non-finite position, steps valid if
        #: rebuilt], as kernels_neighbours.reset_flags leaves them for the next check
        self.flag = wp.array([MAX_BATCH, 0, 0, MAX_BATCH], dtype=wp.int32, device=d)
        #: [displacement (m) that ends the lists' validity, dt (s)]
        self.check_limit_dev = wp.zeros(2, dtype=wp.float64, device=d)
        self.rebuilds = 0
        self.wall_offset_build = None

    # -- when -----------------------------------------------------------------------------
    def set_check_limit(self, wall_shift: float, wall_speed: float, dt: float) -> None:
        """Displacement (m) after which the lists expire: REBUILD_FRACTION of the skin, less what
        the walls moved since the last rebuild and may move in the next two steps (moving walls
        are stepped one step per batch)."""
        limit = REBUILD_FRACTION * self.skin - wall_shift - 2.0 * dt * wall_speed
        self.check_limit_dev.assign(np.array([limit, dt]))

    # -- how ------------------------------------------------------------------------------
    def rebuild(self) -> None:
        """Re-sort and rebuild the lists; the host waits here for the pair count, and the lists may
        grow: a device that fails or runs out of memory gives an EngineFailure."""
        try:
            self._rebuild()
        except RuntimeError as e:
            self.eng.stepper.raise_if_device_error(e)
            raise

    def _rebuild(self) -> None:
        eng = self.eng
        n = eng.n
        d = self.device
        if n == 0:
            return
        g = self.grid
        origin = wp.vec3d(*g.origin)
        inv_h = 1.0 / g.h
        dims = wp.vec3i(*[int(c) for c in g.dims])
        p = eng.p
        wp.launch(kn.cell_keys, n, inputs=[p.x, origin, inv_h, dims, self.keys, self.order], device=d)
        wp.utils.radix_sort_pairs(self.keys, self.order, n)
        q = eng.q  # the spare particle buffer receives the sorted copy
        wp.launch(kn.gather_particles, n,
                  inputs=[self.order, p.x, p.v, p.w, p.f, p.t, p.radius, p.mass, p.dmass, p.material, p.clump, p.row,
                          q.x, q.v, q.w, q.f, q.t, q.radius, q.mass, q.dmass, q.material, q.clump, q.row, eng.inv],
                  device=d)
        eng.p, eng.q = q, p
        p = eng.p
        self.cell_start.zero_()
        self.cell_end.zero_()
        wp.launch(kn.cell_ranges, n, inputs=[self.keys, n, self.cell_start, self.cell_end], device=d)

        # the lists of the previous build become the "old" lists history is read from
        self.old_start, self.start = self.start, self.old_start
        self.old_row, self.nb_row = self.nb_row, self.old_row
        self.old_shear, self.nb_shear = self.nb_shear, self.old_shear
        b = eng.bonds_dev
        args = [p.x, p.radius, p.clump, p.row, b["start"], b["partner"], self.cell_start, self.cell_end,
                origin, inv_h, dims, self.skin]
        self.counts.zero_()
        wp.launch(kn.pair_search, n, inputs=args + [0, self.counts, self.start, self.nb_j, self.nb_row,
                                                    self.nb_shear, self.order, self.old_start, self.old_row,
                                                    self.old_shear], device=d)
        wp.utils.array_scan(self.counts, self.start, inclusive=False)
        total = int(self.start.numpy()[n])
        self.nb_j = _grow(self.nb_j, total, wp.int32, d)
        self.nb_row = _grow(self.nb_row, total, wp.int32, d)
        self.nb_shear = _grow(self.nb_shear, total, wp.vec3d, d)
        wp.launch(kn.pair_search, n, inputs=args + [1, self.counts, self.start, self.nb_j, self.nb_row,
                                                    self.nb_shear, self.order, self.old_start, self.old_row,
                                                    self.old_shear], device=d)
        self._triangles()
        wp.copy(self.x_build, p.x)
        self.rebuilds += 1

    def _triangles(self) -> None:
        eng = self.eng
        w = eng.walls_dev
        n = eng.n
        d = self.device
        self.wall_offset_build = eng.wall_offset_host.copy()
        if w["n_meshes"] == 0:
            return
        p = eng.p
        args = [p.x, p.radius, w["mesh_ids"], w["mesh_wall"], w["mesh_tri_base"], w["wall_offset"],
                w["n_meshes"], self.skin]
        self.counts.zero_()
        wp.launch(kn.triangle_search, n, inputs=args + [0, self.counts, self.cand_start, self.cand_tri], device=d)
        wp.utils.array_scan(self.counts, self.cand_start, inclusive=False)
        total = int(self.cand_start.numpy()[n])
        self.cand_tri = _grow(self.cand_tri, total, wp.int32, d)
        wp.launch(kn.triangle_search, n, inputs=args + [1, self.counts, self.cand_start, self.cand_tri], device=d)

    def wall_shift(self) -> float:
        """Largest displacement of a mesh wall since the last rebuild, m."""
        meshes = self.eng.walls.mesh_wall
        if self.wall_offset_build is None or not meshes:
            return 0.0
        shift = self.eng.wall_offset_host[meshes] - self.wall_offset_build[meshes]
        return float(np.max(np.linalg.norm(shift, axis=1)))

    # -- checkpoints --------------------------------------------------------------------
    def state(self) -> dict:
        n = self.eng.n
        total = int(self.start.numpy()[n]) if n else 0
        ctotal = int(self.cand_start.numpy()[n]) if n else 0
        return {"nb_start": self.start.numpy(), "nb_j": self.nb_j.numpy()[:total],
                "nb_row": self.nb_row.numpy()[:total], "nb_shear": self.nb_shear.numpy()[:total],
                "cand_start": self.cand_start.numpy(), "cand_tri": self.cand_tri.numpy()[:ctotal],
                "x_build": self.x_build.numpy(),
                "wall_offset_build": np.asarray(self.wall_offset_build if self.wall_offset_build is not None
                                                else np.zeros((0, 3))), "rebuilds": np.array(self.rebuilds)}

    def restore(self, st: dict) -> None:
        d = self.device
        self.start = wp.array(st["nb_start"], dtype=wp.int32, device=d)
        self.nb_j = wp.array(_pad(st["nb_j"]), dtype=wp.int32, device=d)
        self.nb_row = wp.array(_pad(st["nb_row"]), dtype=wp.int32, device=d)
        self.nb_shear = wp.array(_pad(st["nb_shear"], 3), dtype=wp.vec3d, device=d)
        self.cand_start = wp.array(st["cand_start"], dtype=wp.int32, device=d)
        self.cand_tri = wp.array(_pad(st["cand_tri"]), dtype=wp.int32, device=d)
        self.x_build = wp.array(st["x_build"], dtype=wp.vec3d, device=d)
        self.wall_offset_build = np.asarray(st["wall_offset_build"]).reshape(-1, 3)
        self.rebuilds = int(st["rebuilds"])


def _pad(a: np.ndarray, width: int = 0) -> np.ndarray:
    """At least one row, so a Warp array can be made of an empty list."""
    if len(a):
        return a
    return np.zeros((1, width) if width else 1, dtype=a.dtype)


def cell_size(radius: np.ndarray, skin: float) -> float:
    """Smallest cell that holds every pair within r_i + r_j + skin in neighbouring cells, m."""
    return 2.0 * float(np.max(radius)) + skin if len(radius) else 1.0


def skin_length(radius: np.ndarray, fraction: float) -> float:
    return fraction * 2.0 * float(np.max(radius)) if len(radius) else 0.0

