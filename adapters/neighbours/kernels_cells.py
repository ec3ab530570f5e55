"""Warp kernels of the cell list: cell keys, per-cell offsets, neighbour counts."""
import warp as wp

from .cells import Grid, cell_coord, cell_fraction, linear_cell, neighbour_row, row_count, separation

wp.set_module_options({"enable_backward": False})


@wp.kernel
def cell_keys(x: wp.array(dtype=wp.vec3), g: Grid, keys: wp.array(dtype=wp.int32),
              perm: wp.array(dtype=wp.int32)):
    i = wp.tid()
    keys[i] = linear_cell(g, cell_coord(g, x[i]))
    perm[i] = i


@wp.kernel
def cell_keys_except(x: wp.array(dtype=wp.vec3), kind: wp.array(dtype=wp.int32), left_out: int, g: Grid,
                     beyond: int, keys: wp.array(dtype=wp.int32), perm: wp.array(dtype=wp.int32)):
    # cell_keys, with particles of kind ``left_out`` given the key ``beyond`` (the number of cells):
    # they sort after every cell, so no neighbour range ever holds them
    i = wp.tid()
    if kind[i] == left_out:
        keys[i] = beyond
    else:
        keys[i] = linear_cell(g, cell_coord(g, x[i]))
    perm[i] = i


@wp.kernel
def cell_offsets(keys: wp.array(dtype=wp.int32), n: int, offsets: wp.array(dtype=wp.int32)):
    # offsets[c] = first sorted index whose key >= c, for c = 0..ncells: one thread per cell,
    # a binary search of the sorted keys (no atomics, deterministic). One thread per particle
    # filling the empty cells after it would leave one thread to fill the whole empty top or
    # bottom of the grid alone.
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
def count_neighbours(x: wp.array(dtype=wp.vec3), offsets: wp.array(dtype=wp.int32), g: Grid, h2: float,
                     reach: int, counts: wp.array(dtype=wp.int32)):
    i = wp.tid()
    xa = x[i]
    c = cell_coord(g, xa)
    f = cell_fraction(g, xa, c)
    n = int(0)
    for r in range(row_count(reach, 2)):
        rng = neighbour_row(g, offsets, c, f, r, reach, 2, h2)
        for j in range(rng[0], rng[1]):
            d = separation(g, xa, x[j])
            if j != i and wp.dot(d, d) < h2:
                n += 1
    counts[i] = n
