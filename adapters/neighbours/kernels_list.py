"""Warp kernels of the neighbour list: each particle's neighbours listed at a sort."""
import warp as wp

from .cells import Grid, cell_coord, cell_fraction, neighbour_row, row_count, separation

wp.set_module_options({"enable_backward": False})


@wp.kernel
def list_neighbours(x: wp.array(dtype=wp.vec3), offsets: wp.array(dtype=wp.int32), g: Grid, reach: int,
                    pieces: int, walk_h2: float, keep_r2: float, capacity: int,
                    listed: wp.array(dtype=wp.int32), count: wp.array(dtype=wp.int32),
                    longest: wp.array(dtype=wp.int32)):
    # listed[q n + i] = the q-th neighbour of i within sqrt(keep_r2), in the order of the cell walk,
    # i itself included where the walk meets it (a Shepard sum counts it; the force pass skips it),
    # interleaved so that the threads of a warp read adjacent words; count[i] = how many;
    # longest[0] = the largest count, which may exceed the capacity (then the list is incomplete)
    i = wp.tid()
    n = x.shape[0]
    xa = x[i]
    c = cell_coord(g, xa)
    f = cell_fraction(g, xa, c)
    q = int(0)
    for r in range(row_count(reach, pieces)):
        rng = neighbour_row(g, offsets, c, f, r, reach, pieces, walk_h2)
        for j in range(rng[0], rng[1]):
            d = separation(g, xa, x[j])
            if wp.dot(d, d) < keep_r2:
                if q < capacity:
                    listed[q * n + i] = j
                q += 1
    count[i] = wp.min(q, capacity)
    if q > longest[0]:
        wp.atomic_max(longest, 0, q)
