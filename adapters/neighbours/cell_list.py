"""Cell grid for neighbour search, as in the seed: particles sorted by cell, per-cell offsets.

Cells have an edge of at least h / reach, so all neighbours within the support h of a
particle lie in the (2 reach + 1)^3 cells around its own. The linear cell index runs
fastest along x, so the 2 reach + 1 cells of one x-row are contiguous in the sorted arrays
and a row is one index range ``offsets[first] .. offsets[last + 1]``. Sorting is a stable
radix sort, so the order (and every sum over neighbours) is deterministic.
"""
from __future__ import annotations

import math

import numpy as np
import warp as wp

from . import kernels_cells as kc
from .cells import Grid


def make_grid(lo, hi, support: float, reach: int, periodic: tuple[bool, bool, bool], skin: float = 0.0,
              cell_skin: float | None = None) -> Grid:
    """Cells of edge >= (support + cell_skin) / reach over the box lo..hi (m); ``cell_skin``
    defaults to ``skin`` (a neighbour list reaching support + 2 skin asks for 2 skin)."""
    g = Grid()
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    ext = hi - lo
    target = (support + (skin if cell_skin is None else cell_skin)) / reach
    dims, inv_cell = [], []
    for k in range(3):
        n = max(1, int(math.floor(ext[k] / target))) if periodic[k] else max(1, int(math.ceil(ext[k] / target)))
        dims.append(n)
        inv_cell.append(n / ext[k] if periodic[k] else 1.0 / target)
    g.origin = wp.vec3(*lo)
    g.inv_cell = wp.vec3(*inv_cell)
    g.cell = wp.vec3(*[1.0 / c for c in inv_cell])
    g.dims = wp.vec3i(*dims)
    g.periodic = wp.vec3i(*[int(p) for p in periodic])
    g.box = wp.vec3(*ext)
    g.inv_box = wp.vec3(*[1.0 / ext[k] if periodic[k] else 0.0 for k in range(3)])
    g.skin = float(skin)
    return g


class CellList:
    """Sorts particles by cell each step and keeps per-cell offsets into the sorted order.

    ``perm[i]`` is the old index of the particle now at position i; callers gather their
    arrays with it (:meth:`gather`).
    """

    def __init__(self, grid: Grid, capacity: int, device):
        self.grid = grid
        self.device = device
        self.ncells = int(grid.dims[0]) * int(grid.dims[1]) * int(grid.dims[2])
        # radix sort needs room for 2 n keys and values
        self.keys = wp.zeros(2 * capacity, dtype=wp.int32, device=device)
        self.perm = wp.zeros(2 * capacity, dtype=wp.int32, device=device)
        self.offsets = wp.zeros(self.ncells + 1, dtype=wp.int32, device=device)
        self.n = 0

    def build(self, x: wp.array, n: int, kind: wp.array | None = None, left_out: int = -1) -> None:
        """Sort particles 0..n-1 by the cell of ``x`` and compute the cell offsets; with ``kind``,
        particles of kind ``left_out`` sort after every cell and lie in none."""
        self.n = n
        if kind is None:
            wp.launch(kc.cell_keys, dim=n, inputs=[x, self.grid], outputs=[self.keys, self.perm], device=self.device)
        else:
            wp.launch(kc.cell_keys_except, dim=n, inputs=[x, kind, left_out, self.grid, self.ncells],
                      outputs=[self.keys, self.perm], device=self.device)
        wp.utils.radix_sort_pairs(self.keys, self.perm, n)
        wp.launch(kc.cell_offsets, dim=self.ncells + 1, inputs=[self.keys, n], outputs=[self.offsets],
                  device=self.device)

    def neighbour_counts(self, x: wp.array, support: float, reach: int) -> np.ndarray:
        """Number of particles within the support of each particle (itself excluded); for benchmarks."""
        counts = wp.zeros(self.n, dtype=wp.int32, device=self.device)
        wp.launch(kc.count_neighbours, dim=self.n, inputs=[x, self.offsets, self.grid, support * support, reach],
                  outputs=[counts], device=self.device)
        return counts.numpy()
