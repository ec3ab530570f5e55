"""Warp kernels of the probes: kernel interpolation at points, surge-front extent."""
import warp as wp

from sphdem.adapters.fluid_solver import FLUID
from sphdem.adapters.neighbours.cells import Grid, cell_coord, cell_fraction, neighbour_row, row_count, separation
from sphdem.adapters.neighbours.wendland import KernelConstants, kernel_value

from .constants import SphConstants
from .laws import tait_pressure

wp.set_module_options({"enable_backward": False})


@wp.kernel
def interpolate_at_points(points: wp.array(dtype=wp.vec3), xr: wp.array(dtype=wp.vec4),
                          kind: wp.array(dtype=wp.int32), eps: wp.array(dtype=float),
                          offsets: wp.array(dtype=wp.int32), g: Grid,
                          k: KernelConstants, c: SphConstants, reach: int,
                          fraction: wp.array(dtype=float), pressure: wp.array(dtype=float)):
    # fluid fraction sum_b V_b W and Shepard-normalised pressure sum_b p_b V_b W / sum_b V_b W
    i = wp.tid()
    xa = points[i]
    cc = cell_coord(g, xa)
    f = cell_fraction(g, xa, cc)
    s = float(0.0)
    sp = float(0.0)
    for r in range(row_count(reach, 2)):
        rng = neighbour_row(g, offsets, cc, f, r, reach, 2, k.h2)
        for j in range(rng[0], rng[1]):
            if kind[j] == FLUID:
                b4 = xr[j]
                d = separation(g, xa, wp.vec3(b4[0], b4[1], b4[2]))
                r2 = wp.dot(d, d)
                if r2 < k.h2:
                    w = kernel_value(k, wp.sqrt(r2)) * c.mass / b4[3]
                    s += w
                    sp += w * tait_pressure(b4[3] / eps[j], c.rho0, c.B, c.gamma)
    fraction[i] = s
    if s > 0.0:
        pressure[i] = sp / s
    else:
        pressure[i] = 0.0


@wp.kernel
def front_extent(x: wp.array(dtype=wp.vec3), kind: wp.array(dtype=wp.int32), axis: wp.array(dtype=wp.int32),
                 ref: wp.array(dtype=wp.vec3), band: wp.array(dtype=float), up: wp.vec3,
                 out: wp.array2d(dtype=float)):
    # out[probe, 0] = max coordinate along the probe's axis of fluid particles within the band
    i, p = wp.tid()
    if kind[i] != FLUID:
        return
    xi = x[i]
    if band[p] > 0.0:
        hgt = wp.dot(xi - ref[p], up)
        if hgt < 0.0 or hgt > band[p]:
            return
    val = xi[axis[p]]
    if val > out[p, 0]:
        wp.atomic_max(out, p, 0, val)
