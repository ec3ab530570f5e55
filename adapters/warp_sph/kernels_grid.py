"""Warp kernels of the cell grid: keys, offsets, gathers, neighbour counts."""
from typing import Any

import warp as wp

from .cells import Grid, cell_coord, cell_fraction, linear_cell, row_range, separation

wp.set_module_options({"enable_backward": False})


@wp.kernel
def cell_keys(x: wp.array(dtype=wp.vec3), g: Grid, keys: wp.array(dtype=wp.int32),
              perm: wp.array(dtype=wp.int32)):
    i = wp.tid()
    keys[i] = linear_cell(g, cell_coord(g, x[i]))
    perm[i] = i


@wp.kernel
def cell_offsets(keys: wp.array(dtype=wp.int32), n: int, offsets: wp.array(dtype=wp.int32)):
    # offsets[c] = first sorted index whose key >= c, for c = 0..ncells: one thread per cell,
    # a binary search of the sorted keys (no atomics, deterministic). One thread per particle
    # filling the empty cells after it would leave one thread to fill the whole empty top or
    # bottom of the grid alone (2 ms at 4 M particles on an H100).
    c = wp.tid()
    lo = int(0)
    hi = n
    while lo < hi:
        mid = (lo + hi) // 2
        if keys[mid] < c:
            lo = mid + 1
        else:
            hi = mid
    offsets[c] = lo


@wp.kernel
def gather(src: wp.array(dtype=Any), perm: wp.array(dtype=wp.int32), dst: wp.array(dtype=Any)):
    i = wp.tid()
    dst[i] = src[perm[i]]


@wp.kernel
def assign(src: wp.array(dtype=Any), dst: wp.array(dtype=Any)):
    i = wp.tid()
    dst[i] = src[i]


@wp.kernel
def sort_due(x: wp.array(dtype=wp.vec3), x_sorted: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3),
             dt: wp.array(dtype=wp.float64), skin: float, since: wp.array(dtype=wp.int32), every: int,
             due: wp.array(dtype=wp.int32)):
    # due[0] = 1 once a particle may leave the skin before the step ends (moved + |v| dt), or
    # after ``every`` steps; only ever set here, reset by the re-sort
    i = wp.tid()
    if i == 0 and since[0] >= every:
        due[0] = 1
    if wp.length(x[i] - x_sorted[i]) + wp.length(v[i]) * float(dt[0]) >= skin:
        due[0] = 1


@wp.kernel
def sorted_now(since: wp.array(dtype=wp.int32), due: wp.array(dtype=wp.int32)):
    since[0] = 0
    due[0] = 0


@wp.kernel
def count_step(since: wp.array(dtype=wp.int32)):
    since[0] = since[0] + 1


@wp.kernel
def count_neighbours(x: wp.array(dtype=wp.vec3), offsets: wp.array(dtype=wp.int32), g: Grid, h2: float,
                     reach: int, counts: wp.array(dtype=wp.int32)):
    i = wp.tid()
    xa = x[i]
    c = cell_coord(g, xa)
    f = cell_fraction(g, xa, c)
    n = int(0)
    for dz in range(-reach, reach + 1):
        for dy in range(-reach, reach + 1):
            for piece in range(2):
                r = row_range(g, offsets, c, f, dy, dz, reach, piece, h2)
                for j in range(r[0], r[1]):
                    d = separation(g, xa, x[j])
                    if j != i and wp.dot(d, d) < h2:
                        n += 1
    counts[i] = n
