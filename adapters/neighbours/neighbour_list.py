"""Neighbour list: each particle's neighbours within h + 2 skin, listed at every sort by cell.

A pass over the cell rows reads every candidate of the trimmed rows (about twice the
neighbours); a pass over the list reads one index per listed neighbour. The list is valid for
as long as the cell list it was built from: every particle moves less than the skin between
sorts (the solver's sort criterion), so a pair within h now was within h + 2 skin at the sort.
The order of a particle's list is the order of the cell walk, so with no skin the sums of a
listed pass add the same terms in the same order as a pass over the cells.
"""
from __future__ import annotations

import math

import numpy as np
import warp as wp

from . import kernels_list as kl
from .cells import Grid

#: headroom of the capacity over a lattice's count: densities up to 1.3 rho0 and disorder
CAPACITY_MARGIN = 1.3 * 1.25


def list_capacity(support: float, skin: float, dp: float) -> int:
    """Entries per particle for neighbours within support + 2 skin (m) of fluid at spacing dp (m)."""
    r = (support + 2.0 * skin) / dp
    return int(math.ceil(CAPACITY_MARGIN * 4.0 / 3.0 * math.pi * r ** 3)) + 8


class NeighbourList:
    """``listed[q * n + i]``: the q-th neighbour of particle i (sorted index), ``count[i]`` of them."""

    def __init__(self, n: int, capacity: int, support: float, skin: float, device):
        self.n, self.capacity, self.device = n, capacity, device
        self.support, self.skin = support, skin
        self.listed = wp.zeros(max(1, n * capacity), dtype=wp.int32, device=device)
        self.count = wp.zeros(max(1, n), dtype=wp.int32, device=device)
        self.longest = wp.zeros(1, dtype=wp.int32, device=device)  #: largest count since the last check

    def build(self, x: wp.array, offsets: wp.array, grid: Grid, reach: int) -> None:
        """List the neighbours of the just-sorted positions ``x`` over the cells ``offsets``."""
        pieces = 2 if int(grid.periodic[0]) else 1
        # the walk prunes at sqrt(walk_h2) + grid.skin: h + 2 skin with walk_h2 = (h + skin)^2
        walk = self.support + self.skin if grid.skin > 0 else self.support
        keep = self.support + 2.0 * self.skin
        wp.launch(kl.list_neighbours, dim=self.n,
                  inputs=[x, offsets, grid, reach, pieces, walk * walk, keep * keep, self.capacity],
                  outputs=[self.listed, self.count, self.longest], device=self.device)

    def overflowed(self) -> int:
        """The largest neighbour count found beyond the capacity since the last call (0: none)."""
        longest = int(self.longest.numpy()[0])
        self.longest.zero_()
        return longest if longest > self.capacity else 0

    def counts(self) -> np.ndarray:
        return self.count.numpy()[: self.n]
