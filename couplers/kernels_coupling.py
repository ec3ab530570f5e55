"""Warp kernels of the SPH-DEM coupling: porosity, drag reaction, pinning (sphere-side sums: kernels_at_spheres).

DEM arrays named ``d*`` are in the coupler's cell-sorted DEM order (``dperm`` maps back to
DEM rows); SPH arrays are in the solver's sorted order. Every sum is a gather by one
thread over its own neighbours (no write conflicts, deterministic); pair distances are
computed the same way on both sides, so a weight used to hand a force over is the weight
used to take it back, and momentum balances to round-off.
"""
import warp as wp

from sphdem.adapters.fluid_solver import FLUID, PINNED
from sphdem.adapters.neighbours.cells import (Grid, cell_coord, cell_fraction, linear_cell, neighbour_row, row_count,
                                              separation, wrap_or_skip)
from sphdem.adapters.neighbours.wendland import KernelConstants, kernel_value, kernel_value_r2

from .case import CouplingModel
from .laws import porosity_from_solid

wp.set_module_options({"enable_backward": False})

PERMEABLE = wp.constant(int(CouplingModel.PERMEABLE))
IMPERMEABLE = wp.constant(int(CouplingModel.IMPERMEABLE))
#: the coupler's DEM cells have an edge of support / DEM_REACH: sums over the spheres around a
#: point walk (2 DEM_REACH + 1)^2 rows trimmed to the support sphere. Stones of small spheres
#: put ~170 spheres in a cell of the overflow case's 2.16 m support; cells of half that edge
#: visit about a third as many candidates as 27 cells of the full edge.
DEM_REACH = wp.constant(2)


@wp.func
def mirror(x: wp.vec3, plane: wp.vec4):
    """Reflection of x (m) in the plane n . x = d, plane = (n, d) with |n| = 1."""
    n = wp.vec3(plane[0], plane[1], plane[2])
    return x - (2.0 * (wp.dot(n, x) - plane[3])) * n


@wp.func
def solid_sum(xa: wp.vec3, dx4: wp.array(dtype=wp.vec4), doffsets: wp.array(dtype=wp.int32), dgrid: Grid,
              ck: KernelConstants):
    """Kernel-averaged solid fraction sum_p V_p W(|xa - x_p|) of the spheres in dx4 = (x, V)."""
    cc = cell_coord(dgrid, xa)
    f = cell_fraction(dgrid, xa, cc)
    s = float(0.0)
    for r in range(row_count(DEM_REACH, 2)):
        rng = neighbour_row(dgrid, doffsets, cc, f, r, DEM_REACH, 2, ck.h2)
        for p in range(rng[0], rng[1]):
            q = dx4[p]
            d = separation(dgrid, xa, wp.vec3(q[0], q[1], q[2]))
            s += q[3] * kernel_value_r2(ck, wp.dot(d, d))
    return s


@wp.func
def solid_with_images(xa: wp.vec3, dx4: wp.array(dtype=wp.vec4), doffsets: wp.array(dtype=wp.int32), dgrid: Grid,
                      ck: KernelConstants, planes: wp.array(dtype=wp.vec4), n_planes: int):
    """Solid fraction at xa including the images of the spheres in the DEM's plane walls.

    Near a wall part of a sphere's kernel falls where no fluid is; reflecting the spheres (the
    reflection method of kernel estimates) restores the bulk porosity up to the wall. The
    image of sphere p near xa is p near the image of xa, so the sum runs around mirror(xa).
    """
    s = solid_sum(xa, dx4, doffsets, dgrid, ck)
    for m in range(n_planes):
        pl = planes[m]
        gap = wp.dot(wp.vec3(pl[0], pl[1], pl[2]), xa) - pl[3]
        if gap >= 0.0 and gap < ck.h:
            s += solid_sum(mirror(xa, pl), dx4, doffsets, dgrid, ck)
    return s


@wp.kernel
def mark_near(dx4: wp.array(dtype=wp.vec4), dgrid: Grid, near: wp.array(dtype=wp.int32)):
    # near[c] = 1 for every cell within DEM_REACH cells of sphere p's cell (zeroed before): a
    # point farther from every sphere than that (>= the coupling support) skips its sums. Every
    # writer writes 1, so the result does not depend on their order. Wall images need no cells
    # of their own: a sphere within h of the image of x is within h of x itself.
    p = wp.tid()
    q = dx4[p]
    c = cell_coord(dgrid, wp.vec3(q[0], q[1], q[2]))
    nx = dgrid.dims[0]
    ny = dgrid.dims[1]
    for dz in range(-DEM_REACH, DEM_REACH + 1):
        z = wrap_or_skip(c[2] + dz, dgrid.dims[2], dgrid.periodic[2])
        for dy in range(-DEM_REACH, DEM_REACH + 1):
            y = wrap_or_skip(c[1] + dy, ny, dgrid.periodic[1])
            for dx in range(-DEM_REACH, DEM_REACH + 1):
                xx = wrap_or_skip(c[0] + dx, nx, dgrid.periodic[0])
                if z >= 0 and y >= 0 and xx >= 0:
                    near[xx + nx * (y + ny * z)] = 1


@wp.func
def fluid_solid(i: int, x: wp.array(dtype=wp.vec3), kind: wp.array(dtype=wp.int32), dx4: wp.array(dtype=wp.vec4),
                doffsets: wp.array(dtype=wp.int32), dgrid: Grid, near: wp.array(dtype=wp.int32), ck: KernelConstants,
                planes: wp.array(dtype=wp.vec4), n_planes: int):
    """Kernel-averaged solid fraction at SPH particle i: 0 unless it is fluid within reach of a sphere."""
    if kind[i] != FLUID or near[linear_cell(dgrid, cell_coord(dgrid, x[i]))] == 0:
        return 0.0
    return solid_with_images(x[i], dx4, doffsets, dgrid, ck, planes, n_planes)


@wp.kernel
def sph_porosity(x: wp.array(dtype=wp.vec3), kind: wp.array(dtype=wp.int32), dx4: wp.array(dtype=wp.vec4),
                 doffsets: wp.array(dtype=wp.int32), dgrid: Grid, near: wp.array(dtype=wp.int32), ck: KernelConstants,
                 eps_min: float, planes: wp.array(dtype=wp.vec4), n_planes: int,
                 solid: wp.array(dtype=float), eps: wp.array(dtype=float)):
    # dx4 = (x, V) of permeable spheres (V = 0 for the others); eps = 1 where the solid is 0
    i = wp.tid()
    s = fluid_solid(i, x, kind, dx4, doffsets, dgrid, near, ck, planes, n_planes)
    solid[i] = s
    eps[i] = porosity_from_solid(s, eps_min)


@wp.kernel
def sph_solid(x: wp.array(dtype=wp.vec3), kind: wp.array(dtype=wp.int32), dx4: wp.array(dtype=wp.vec4),
              doffsets: wp.array(dtype=wp.int32), dgrid: Grid, near: wp.array(dtype=wp.int32), ck: KernelConstants,
              planes: wp.array(dtype=wp.vec4), n_planes: int, solid: wp.array(dtype=float)):
    # the solid fraction alone, at the particles' current positions
    i = wp.tid()
    solid[i] = fluid_solid(i, x, kind, dx4, doffsets, dgrid, near, ck, planes, n_planes)


@wp.kernel
def dem_porosity(dx4: wp.array(dtype=wp.vec4), doffsets: wp.array(dtype=wp.int32), dgrid: Grid,
                 ck: KernelConstants, eps_min: float, planes: wp.array(dtype=wp.vec4), n_planes: int,
                 eps_p: wp.array(dtype=float)):
    p = wp.tid()
    q = dx4[p]
    s = solid_with_images(wp.vec3(q[0], q[1], q[2]), dx4, doffsets, dgrid, ck, planes, n_planes)
    eps_p[p] = porosity_from_solid(s, eps_min)


@wp.kernel
def drag_reaction(x: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float), kind: wp.array(dtype=wp.int32),
                  dx4: wp.array(dtype=wp.vec4), doffsets: wp.array(dtype=wp.int32), dgrid: Grid,
                  near: wp.array(dtype=wp.int32), ck: KernelConstants, fd: wp.array(dtype=wp.vec3),
                  norm: wp.array(dtype=float), mass: float, ext: wp.array(dtype=wp.vec3)):
    # -F_d of each sphere shared among the fluid particles with the weights that averaged it
    i = wp.tid()
    ext[i] = wp.vec3(0.0, 0.0, 0.0)
    xa = x[i]
    if kind[i] != FLUID or near[linear_cell(dgrid, cell_coord(dgrid, xa))] == 0:
        return
    va = mass / rho[i]
    cc = cell_coord(dgrid, xa)
    f = cell_fraction(dgrid, xa, cc)
    s = wp.vec3(0.0, 0.0, 0.0)
    for r in range(row_count(DEM_REACH, 2)):
        rng = neighbour_row(dgrid, doffsets, cc, f, r, DEM_REACH, 2, ck.h2)
        for p in range(rng[0], rng[1]):
            if norm[p] > 0.0:
                q = dx4[p]
                d = separation(dgrid, xa, wp.vec3(q[0], q[1], q[2]))
                s += fd[p] * (va * kernel_value_r2(ck, wp.dot(d, d)) / norm[p])
    ext[i] = -s / mass


@wp.kernel
def pinned_force(kind: wp.array(dtype=wp.int32), body: wp.array(dtype=wp.int32), acc: wp.array(dtype=wp.vec3),
                 xr: wp.array(dtype=wp.vec4), volume: wp.array(dtype=float), weight: float,
                 fpin: wp.array(dtype=wp.vec3)):
    # impermeable model: F = rho_sph V_dem f_ff on the sphere each pinned particle follows
    i = wp.tid()
    if kind[i] != PINNED:
        return
    r = body[i]
    fpin[r] = fpin[r] + (weight * wp.abs(xr[i][3]) * volume[r]) * acc[i]  # xr[3] = -rho: not fluid


@wp.kernel
def set_pinned(kind: wp.array(dtype=wp.int32), body: wp.array(dtype=wp.int32), dem_x: wp.array(dtype=wp.vec3),
               dem_v: wp.array(dtype=wp.vec3), x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    if kind[i] == PINNED:
        x[i] = dem_x[body[i]]
        v[i] = dem_v[body[i]]


@wp.kernel
def gather_dem(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), r: wp.array(dtype=float),
               vol: wp.array(dtype=float), model: wp.array(dtype=wp.int32), perm: wp.array(dtype=wp.int32),
               dx4: wp.array(dtype=wp.vec4), dvel: wp.array(dtype=wp.vec3), drad: wp.array(dtype=float),
               dvol: wp.array(dtype=float), dmodel: wp.array(dtype=wp.int32)):
    k = wp.tid()
    row = perm[k]
    p = x[row]
    m = model[row]
    solid = float(0.0)
    if m == PERMEABLE:
        solid = vol[row]
    dx4[k] = wp.vec4(p[0], p[1], p[2], solid)
    dvel[k] = v[row]
    drad[k] = r[row]
    dvol[k] = vol[row]
    dmodel[k] = m


@wp.kernel
def total_force(perm: wp.array(dtype=wp.int32), fd: wp.array(dtype=wp.vec3), fp: wp.array(dtype=wp.vec3),
                fpin: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3)):
    k = wp.tid()
    row = perm[k]
    out[row] = fd[k] + fp[k] + fpin[row]


@wp.kernel
def smooth_porosity(x: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float), kind: wp.array(dtype=wp.int32),
                    eps_raw: wp.array(dtype=float), offsets: wp.array(dtype=wp.int32), g: Grid, reach: int,
                    k: KernelConstants, eps: wp.array(dtype=float)):
    """eps_a = sum_b V_b eps_b W_ab / sum_b V_b W_ab over the fluid within the SPH support (Shepard).

    V_b = m / rho*_b with the carried superficial density, so a bed's pores weigh as much as they hold.
    """
    i = wp.tid()
    if kind[i] != FLUID:
        eps[i] = 1.0
        return
    xa = x[i]
    cc = cell_coord(g, xa)
    f = cell_fraction(g, xa, cc)
    num = float(0.0)
    den = float(0.0)
    for r in range(row_count(reach, 2)):
        rng = neighbour_row(g, offsets, cc, f, r, reach, 2, k.h2)
        for b in range(rng[0], rng[1]):
            if kind[b] == FLUID:
                d = separation(g, xa, x[b])
                w = kernel_value(k, wp.sqrt(wp.dot(d, d))) / rho[b]
                num += w * eps_raw[b]
                den += w
    eps[i] = num / den


@wp.kernel
def reciprocal(a: wp.array(dtype=float), out: wp.array(dtype=float)):
    i = wp.tid()
    out[i] = 1.0 / a[i]
