"""Cell-grid geometry as Warp functions: which cells, which index ranges, minimal image.

Every kernel that sums over neighbours (SPH passes, probes, the coupling's sums over fluid
particles and over spheres) walks the cells around a point through one helper, so the
neighbour loop is written once:

    c = cell_coord(g, xa); f = cell_fraction(g, xa, c)
    for r in range(row_count(reach, pieces)):
        rng = neighbour_row(g, offsets, c, f, r, reach, pieces, h2)
        for j in range(rng[0], rng[1]): ...

A row is the x-run of cells at one (dy, dz) offset (rows in order of dz, then dy, then piece,
so every sum adds its terms in a fixed order). A row is pruned when its cells lie farther than
h from the point in y-z, and its end cells along x are dropped when they lie farther than h,
so the candidates approach the support sphere as cells shrink (reach 2 = cells of h/2). With a
skin (particles sorted a few steps ago, each moved less than the skin since) the pruning
distance is h + skin. ``pieces`` is 2 on grids periodic in x, where a row may wrap round and
split in two, else 1.

A periodic axis of fewer than 2 reach + 1 cells (an extent under about 2.5 supports) would
visit some cells twice: there the walk visits each of its cells once (the whole x-row; of the
y and z offsets the first ``dims`` ones), and prunes a cell by the nearest of its images. Each
neighbour is then counted once, at its nearest image: exact while the extent is at least two
supports (no particle has two images within h), the least periodic extent the solver accepts.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.struct
class Grid:
    """Cell grid of a box; periodic axes tile the box exactly."""

    origin: wp.vec3  #: domain lower corner, m
    inv_cell: wp.vec3  #: 1 / cell edge per axis, 1/m
    cell: wp.vec3  #: cell edge per axis, m
    dims: wp.vec3i  #: cells per axis
    periodic: wp.vec3i  #: 1 where the axis wraps
    box: wp.vec3  #: domain extent per axis, m
    inv_box: wp.vec3  #: 1/extent on periodic axes, 0 elsewhere (minimal image)
    skin: float  #: m; particles may have moved this far since they were sorted into their cells


@wp.func
def cell_coord(g: Grid, x: wp.vec3):
    """Integer cell of position x (m): wrapped on periodic axes, clamped to the grid elsewhere."""
    c = wp.vec3i(0, 0, 0)
    for k in range(3):
        ck = int(wp.floor((x[k] - g.origin[k]) * g.inv_cell[k]))
        n = g.dims[k]
        if g.periodic[k] != 0:
            ck = ((ck % n) + n) % n
        else:
            ck = wp.clamp(ck, 0, n - 1)
        c[k] = ck
    return c


@wp.func
def cell_fraction(g: Grid, x: wp.vec3, c: wp.vec3i):
    """Position of x inside its cell c as fractions 0..1 per axis (clamped for escaped particles)."""
    f = wp.vec3(0.0, 0.0, 0.0)
    for k in range(3):
        u = (x[k] - g.origin[k]) * g.inv_cell[k]
        if g.periodic[k] != 0:
            u = u - float(g.dims[k]) * wp.floor(u / float(g.dims[k]))
        f[k] = wp.clamp(u - float(c[k]), 0.0, 1.0)
    return f


@wp.func
def linear_cell(g: Grid, c: wp.vec3i):
    """Linear cell index, x fastest."""
    return c[0] + g.dims[0] * (c[1] + g.dims[1] * c[2])


@wp.func
def face_gap(d: int, frac: float, edge: float):
    """Distance (m) from a point at fraction ``frac`` of its cell to a cell ``d`` cells away."""
    if d > 0:
        return (float(d - 1) + 1.0 - frac) * edge
    if d < 0:
        return (float(-d - 1) + frac) * edge
    return 0.0


@wp.func
def thin(n: int, periodic: int, reach: int):
    """Whether a periodic axis of n cells is too short for 2 reach + 1 distinct cells."""
    return periodic != 0 and n < 2 * reach + 1


@wp.func
def offset_gap(d: int, frac: float, edge: float, n: int, thin_axis: bool):
    """face_gap of the cell d away, on a thin periodic axis that of its nearest image."""
    if not thin_axis:
        return face_gap(d, frac, edge)
    m = ((d % n) + n) % n
    return wp.min(face_gap(m, frac, edge), face_gap(m - n, frac, edge))


@wp.func
def wrap_or_skip(c: int, n: int, periodic: int):
    """Cell coordinate c wrapped into 0..n-1 on a periodic axis; -1 if outside a bounded one."""
    if c >= 0 and c < n:
        return c
    if periodic != 0:
        return ((c % n) + n) % n
    return -1


@wp.func
def trimmed_ends(frac: float, edge: float, rem2: float, reach: int):
    """Cells (lo, hi) a row keeps below and above the particle's own along x: the end cells
    farther than sqrt(rem2) are dropped."""
    lo = reach
    while lo > 0:
        gx = face_gap(-lo, frac, edge)
        if gx * gx < rem2:
            break
        lo -= 1
    hi = reach
    while hi > 0:
        gx = face_gap(hi, frac, edge)
        if gx * gx < rem2:
            break
        hi -= 1
    return wp.vec2i(lo, hi)


@wp.func
def row_range(g: Grid, offsets: wp.array(dtype=wp.int32), c: wp.vec3i, f: wp.vec3, dy: int, dz: int,
              reach: int, piece: int, h2: float):
    """Sorted-index range [start, end) of the x-row (c.y + dy, c.z + dz) within reach of the particle.

    ``piece`` 0/1 covers a row split in two by wrapping along a periodic x; (0, 0) = nothing.
    """
    empty = wp.vec2i(0, 0)
    thin_y = thin(g.dims[1], g.periodic[1], reach)
    thin_z = thin(g.dims[2], g.periodic[2], reach)
    if (thin_y and dy + reach >= g.dims[1]) or (thin_z and dz + reach >= g.dims[2]):
        return empty  # an offset that repeats a cell of this thin axis
    cy = wrap_or_skip(c[1] + dy, g.dims[1], g.periodic[1])
    cz = wrap_or_skip(c[2] + dz, g.dims[2], g.periodic[2])
    if cy < 0 or cz < 0:
        return empty
    gy = offset_gap(dy, f[1], g.cell[1], g.dims[1], thin_y)
    gz = offset_gap(dz, f[2], g.cell[2], g.dims[2], thin_z)
    reach2 = h2
    if g.skin > 0.0:  # a neighbour within h now was within h + skin of where it was sorted
        hs = wp.sqrt(h2) + g.skin
        reach2 = hs * hs
    rem2 = reach2 - gy * gy - gz * gz
    if rem2 <= 0.0:
        return empty
    if thin(g.dims[0], g.periodic[0], reach):  # the whole row, once
        if piece == 1:
            return empty
        base0 = g.dims[0] * (cy + g.dims[1] * cz)
        return wp.vec2i(offsets[base0], offsets[base0 + g.dims[0]])
    ends = trimmed_ends(f[0], g.cell[0], rem2, reach)
    nx = g.dims[0]
    x0 = c[0] - ends[0]
    x1 = c[0] + ends[1]
    if g.periodic[0] == 0:
        if piece == 1:
            return empty
        x0 = wp.max(x0, 0)
        x1 = wp.min(x1, nx - 1)
    elif x0 < 0:
        if piece == 0:
            x0 = x0 + nx
            x1 = nx - 1
        else:
            x0 = 0
    elif x1 >= nx:
        if piece == 0:
            x1 = nx - 1
        else:
            x0 = 0
            x1 = x1 - nx
    elif piece == 1:
        return empty
    base = nx * (cy + g.dims[1] * cz)
    return wp.vec2i(offsets[base + x0], offsets[base + x1 + 1])


@wp.func
def row_count(reach: int, pieces: int):
    """Rows (x-runs of cells, each in up to ``pieces`` index ranges) a neighbour walk visits."""
    side = 2 * reach + 1
    return side * side * pieces


@wp.func
def neighbour_row(g: Grid, offsets: wp.array(dtype=wp.int32), c: wp.vec3i, f: wp.vec3, r: int, reach: int,
                  pieces: int, h2: float):
    """Sorted-index range [start, end) of row r (0 <= r < row_count) of the walk around a point in
    cell c at fractions f; rows run over dz, then dy, then the piece of a wrapped row."""
    side = 2 * reach + 1
    piece = r % pieces
    row = r // pieces
    return row_range(g, offsets, c, f, row % side - reach, row // side - reach, reach, piece, h2)


@wp.func
def separation(g: Grid, xa: wp.vec3, xb: wp.vec3):
    """r_ab = x_a - x_b (m), the nearest periodic image on periodic axes."""
    d = xa - xb
    return d - wp.cw_mul(g.box, wp.vec3(wp.round(d[0] * g.inv_box[0]), wp.round(d[1] * g.inv_box[1]),
                                        wp.round(d[2] * g.inv_box[2])))
