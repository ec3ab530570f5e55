"""Warp kernels of the SPH-DEM coupling: drag reaction, pinning, the DEM data (porosity: kernels_porosity;
sphere-side sums: kernels_at_spheres).

DEM arrays named ``d*`` are in the coupler's cell-sorted DEM order (``dperm`` maps back to
DEM rows); SPH arrays are in the solver's sorted order. Every sum is a gather by a point's
threads over its own neighbours (no write conflicts, deterministic); pair distances are
computed the same way on both sides, so a weight used to hand a force over is the weight
used to take it back, and momentum balances to round-off.
"""
import warp as wp

from sphdem.adapters.fluid_solver import FLUID, PINNED
from sphdem.adapters.neighbours.cells import (Grid, cell_coord, cell_fraction, linear_cell, neighbour_row, row_count,
                                              separation, wrap_or_skip)
from sphdem.adapters.neighbours.wendland import KernelConstants, kernel_value_r2

from .case import CouplingModel
from .kernels_porosity import DEM_REACH

wp.set_module_options({"enable_backward": False})

PERMEABLE = wp.constant(int(CouplingModel.PERMEABLE))
IMPERMEABLE = wp.constant(int(CouplingModel.IMPERMEABLE))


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


@wp.kernel
def reaction_rows(x: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float), kind: wp.array(dtype=wp.int32),
                  dx4: wp.array(dtype=wp.vec4), doffsets: wp.array(dtype=wp.int32), dgrid: Grid,
                  near: wp.array(dtype=wp.int32), ck: KernelConstants, fd: wp.array(dtype=wp.vec3),
                  norm: wp.array(dtype=float), mass: float, part: wp.array2d(dtype=wp.vec3)):
    # rows t, t + T, ... of the drag F_d of the spheres around fluid particle i, each sphere's
    # shared among the fluid particles with the weights that averaged it (N)
    i, t = wp.tid()
    s = wp.vec3(0.0, 0.0, 0.0)
    xa = x[i]
    if kind[i] == FLUID and near[linear_cell(dgrid, cell_coord(dgrid, xa))] != 0:
        va = mass / rho[i]
        cc = cell_coord(dgrid, xa)
        f = cell_fraction(dgrid, xa, cc)
        for r in range(t, row_count(DEM_REACH, 2), part.shape[1]):
            rng = neighbour_row(dgrid, doffsets, cc, f, r, DEM_REACH, 2, ck.h2)
            for p in range(rng[0], rng[1]):
                if norm[p] > 0.0:
                    q = dx4[p]
                    d = separation(dgrid, xa, wp.vec3(q[0], q[1], q[2]))
                    s += fd[p] * (va * kernel_value_r2(ck, wp.dot(d, d)) / norm[p])
    part[i, t] = s


@wp.kernel
def reaction_from_rows(part: wp.array2d(dtype=wp.vec3), mass: float, ext: wp.array(dtype=wp.vec3)):
    # -F_d back onto the fluid, as an acceleration (m/s^2)
    i = wp.tid()
    s = wp.vec3(0.0, 0.0, 0.0)
    for t in range(part.shape[1]):
        s += part[i, t]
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
def reciprocal(a: wp.array(dtype=float), out: wp.array(dtype=float)):
    i = wp.tid()
    out[i] = 1.0 / a[i]
