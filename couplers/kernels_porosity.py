"""Warp kernels of the porosity: the kernel-averaged solid fraction at the fluid particles and at
the spheres, and its Shepard smoothing over the fluid.

The solid sums over the spheres are split by DEM cell row (:mod:`sphdem.adapters.neighbours.split`):
thread (i, t) of T threads per point sums rows t, t + T, ... into part[i, t], and a second kernel
adds a point's T parts in a fixed order (deterministic, no atomics). With T = 1 (the CPU) that is
the one-thread sum, term for term. DEM arrays ``d*`` are in the coupler's cell-sorted DEM order,
SPH arrays in the solver's sorted order.
"""
import warp as wp

from sphdem.adapters.fluid_solver import FLUID
from sphdem.adapters.neighbours.cells import (Grid, cell_coord, cell_fraction, linear_cell, neighbour_row, row_count,
                                              separation)
from sphdem.adapters.neighbours.wendland import KernelConstants, kernel_value, kernel_value_r2

from .laws import porosity_from_solid

wp.set_module_options({"enable_backward": False})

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
              ck: KernelConstants, t: int, stride: int):
    """sum_p V_p W(|xa - x_p|) (dimensionless) of the spheres dx4 = (x, V) in DEM cell rows t, t + stride, ..."""
    cc = cell_coord(dgrid, xa)
    f = cell_fraction(dgrid, xa, cc)
    s = float(0.0)
    for r in range(t, row_count(DEM_REACH, 2), stride):
        rng = neighbour_row(dgrid, doffsets, cc, f, r, DEM_REACH, 2, ck.h2)
        for p in range(rng[0], rng[1]):
            q = dx4[p]
            d = separation(dgrid, xa, wp.vec3(q[0], q[1], q[2]))
            s += q[3] * kernel_value_r2(ck, wp.dot(d, d))
    return s


@wp.func
def solid_with_images(xa: wp.vec3, dx4: wp.array(dtype=wp.vec4), doffsets: wp.array(dtype=wp.int32), dgrid: Grid,
                      ck: KernelConstants, planes: wp.array(dtype=wp.vec4), n_planes: int, t: int, stride: int):
    """Rows t, t + stride, ... of the solid fraction at xa, the images of the spheres in the DEM's
    plane walls included.

    Near a wall part of a sphere's kernel falls where no fluid is; reflecting the spheres (the
    reflection method of kernel estimates) restores the bulk porosity up to the wall. The
    image of sphere p near xa is p near the image of xa, so the sum runs around mirror(xa).
    """
    s = solid_sum(xa, dx4, doffsets, dgrid, ck, t, stride)
    for m in range(n_planes):
        pl = planes[m]
        gap = wp.dot(wp.vec3(pl[0], pl[1], pl[2]), xa) - pl[3]
        if gap >= 0.0 and gap < ck.h:
            s += solid_sum(mirror(xa, pl), dx4, doffsets, dgrid, ck, t, stride)
    return s


@wp.kernel
def fluid_solid_rows(x: wp.array(dtype=wp.vec3), kind: wp.array(dtype=wp.int32), dx4: wp.array(dtype=wp.vec4),
                     doffsets: wp.array(dtype=wp.int32), dgrid: Grid, near: wp.array(dtype=wp.int32),
                     ck: KernelConstants, planes: wp.array(dtype=wp.vec4), n_planes: int,
                     part: wp.array2d(dtype=float)):
    # dx4 = (x, V) of permeable spheres (V = 0 for the others); 0 unless fluid within reach of a sphere
    i, t = wp.tid()
    s = float(0.0)
    if kind[i] == FLUID and near[linear_cell(dgrid, cell_coord(dgrid, x[i]))] != 0:
        s = solid_with_images(x[i], dx4, doffsets, dgrid, ck, planes, n_planes, t, part.shape[1])
    part[i, t] = s


@wp.kernel
def sphere_solid_rows(dx4: wp.array(dtype=wp.vec4), doffsets: wp.array(dtype=wp.int32), dgrid: Grid,
                      ck: KernelConstants, planes: wp.array(dtype=wp.vec4), n_planes: int,
                      part: wp.array2d(dtype=float)):
    p, t = wp.tid()
    q = dx4[p]
    part[p, t] = solid_with_images(wp.vec3(q[0], q[1], q[2]), dx4, doffsets, dgrid, ck, planes, n_planes, t,
                                   part.shape[1])


@wp.kernel
def porosity_from_rows(part: wp.array2d(dtype=float), eps_min: float, solid: wp.array(dtype=float),
                       eps: wp.array(dtype=float)):
    # eps = 1 where the solid is 0
    i = wp.tid()
    s = float(0.0)
    for t in range(part.shape[1]):
        s += part[i, t]
    solid[i] = s
    eps[i] = porosity_from_solid(s, eps_min)


@wp.kernel
def solid_from_rows(part: wp.array2d(dtype=float), solid: wp.array(dtype=float)):
    i = wp.tid()
    s = float(0.0)
    for t in range(part.shape[1]):
        s += part[i, t]
    solid[i] = s


@wp.func
def shepard_term(xa: wp.vec3, xb: wp.vec3, rho_b: float, eps_b: float, g: Grid, k: KernelConstants):
    """(V_b eps_b W_ab, V_b W_ab) / m of fluid neighbour b (1/m^3 per kg/m^3): V_b = m / rho*_b
    with the carried superficial density, so a bed's pores weigh as much as they hold."""
    d = separation(g, xa, xb)
    w = kernel_value(k, wp.sqrt(wp.dot(d, d))) / rho_b
    return wp.vec2(w * eps_b, w)


@wp.kernel
def smooth_porosity(x: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float), kind: wp.array(dtype=wp.int32),
                    eps_raw: wp.array(dtype=float), offsets: wp.array(dtype=wp.int32), g: Grid, reach: int,
                    k: KernelConstants, eps: wp.array(dtype=float)):
    """eps_a = sum_b V_b eps_b W_ab / sum_b V_b W_ab over the fluid within the SPH support (Shepard),
    over the cell rows around a. One thread per particle: its ~100 fluid neighbours are too few to share.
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
                t = shepard_term(xa, x[b], rho[b], eps_raw[b], g, k)
                num += t[0]
                den += t[1]
    eps[i] = num / den


@wp.kernel
def smooth_porosity_listed(x: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float), kind: wp.array(dtype=wp.int32),
                           eps_raw: wp.array(dtype=float), listed: wp.array(dtype=wp.int32),
                           count: wp.array(dtype=wp.int32), g: Grid, k: KernelConstants, eps: wp.array(dtype=float)):
    # the same sums over the fluid solver's neighbour list (the walk's candidates, in its order)
    i = wp.tid()
    if kind[i] != FLUID:
        eps[i] = 1.0
        return
    n = x.shape[0]
    xa = x[i]
    num = float(0.0)
    den = float(0.0)
    for q in range(count[i]):
        b = listed[q * n + i]
        if kind[b] == FLUID:
            t = shepard_term(xa, x[b], rho[b], eps_raw[b], g, k)
            num += t[0]
            den += t[1]
    eps[i] = num / den
