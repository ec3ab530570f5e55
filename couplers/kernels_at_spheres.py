"""Warp kernels of the gathers at the DEM spheres: fluid averages and drag, the pressure share.

There are far fewer spheres than fluid particles (47 k against 1 M in ``bench coupled``, 19 k
against 82 k in the overflow case), and each sphere sums over tens of fluid particles. Where the
spheres are too few to keep a GPU busy each sum is split by cell row: thread (p, t) of T threads
per sphere sums rows t, t + T, ... of the SPH cell rows around sphere p (:func:`neighbour_row`)
into part[p, t], and a second kernel adds a sphere's T parts in a fixed order (deterministic, no
atomics); T from :func:`sphdem.adapters.neighbours.split.threads_per_sphere`, 1 on the CPU.
SPH arrays are in the solver's sorted order, sphere arrays in the coupler's.
"""
import warp as wp

from sphdem.adapters.fluid_solver import FLUID
from sphdem.adapters.neighbours.cells import Grid, cell_coord, cell_fraction, neighbour_row, row_count, separation
from sphdem.adapters.neighbours.wendland import KernelConstants, kernel_value_r2

from .drag import drag_law
from .kernels_coupling import PERMEABLE
from .kernels_porosity import mirror
from .laws import drag_force

wp.set_module_options({"enable_backward": False})


@wp.kernel
def fluid_rows(dx4: wp.array(dtype=wp.vec4), dmodel: wp.array(dtype=wp.int32), x: wp.array(dtype=wp.vec3),
               v: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float), eps: wp.array(dtype=float),
               kind: wp.array(dtype=wp.int32), offsets: wp.array(dtype=wp.int32), g: Grid, reach: int,
               ck: KernelConstants, mass: float, part: wp.array2d(dtype=wp.vec4), part_rho: wp.array2d(dtype=float)):
    # rows t, t + T, ... around sphere p: (sum V_a W, sum V_a W v_a) and sum V_a W rho_a / eps_a
    p, t = wp.tid()
    part[p, t] = wp.vec4(0.0, 0.0, 0.0, 0.0)
    part_rho[p, t] = 0.0
    if dmodel[p] != PERMEABLE:
        return
    q = dx4[p]
    xp = wp.vec3(q[0], q[1], q[2])
    cc = cell_coord(g, xp)
    f = cell_fraction(g, xp, cc)
    n = float(0.0)
    vs = wp.vec3(0.0, 0.0, 0.0)
    rs = float(0.0)
    for r in range(t, row_count(reach, 2), part.shape[1]):
        rng = neighbour_row(g, offsets, cc, f, r, reach, 2, ck.h2)
        for a in range(rng[0], rng[1]):
            if kind[a] == FLUID:
                d = separation(g, x[a], xp)
                w = (mass / rho[a]) * kernel_value_r2(ck, wp.dot(d, d))
                n += w
                vs += w * v[a]
                rs += w * rho[a] / eps[a]
    part[p, t] = wp.vec4(n, vs[0], vs[1], vs[2])
    part_rho[p, t] = rs


_DRAG = {}


def fluid_at_dem_kernel(drag: str):
    """Shepard averages at each permeable sphere from its rows, and its drag by the law named ``drag``
    (a name of :data:`drag.DRAG_LAWS`)."""
    if drag not in _DRAG:
        _DRAG[drag] = _build_drag(drag_law(drag))
    return _DRAG[drag]


def _build_drag(beta_of):

    @wp.kernel(module="unique", enable_backward=False)
    def fluid_at_dem(part: wp.array2d(dtype=wp.vec4), part_rho: wp.array2d(dtype=float),
                     dvel: wp.array(dtype=wp.vec3), drad: wp.array(dtype=float), dvol: wp.array(dtype=float),
                     dmodel: wp.array(dtype=wp.int32), eps_p: wp.array(dtype=float), mu: float,
                     fd: wp.array(dtype=wp.vec3), norm: wp.array(dtype=float), vf: wp.array(dtype=wp.vec3),
                     rhof: wp.array(dtype=float)):
        # F_d = wet eps V beta (v_f - v_p), wet = min(1, sum_a V_a W / eps_p) for partly dry spheres
        p = wp.tid()
        fd[p] = wp.vec3(0.0, 0.0, 0.0)
        norm[p] = 0.0
        vf[p] = wp.vec3(0.0, 0.0, 0.0)
        rhof[p] = 0.0
        if dmodel[p] != PERMEABLE:
            return
        s = wp.vec4(0.0, 0.0, 0.0, 0.0)
        rs = float(0.0)
        for t in range(part.shape[1]):
            s += part[p, t]
            rs += part_rho[p, t]
        n = s[0]
        if n <= 0.0:
            return
        v_f = wp.vec3(s[1], s[2], s[3]) / n
        rho_f = rs / n
        e = eps_p[p]
        dv = wp.length(v_f - dvel[p])
        beta = float(0.0)
        if wp.static(beta_of is not None):
            beta = wp.static(beta_of)(e, drad[p], mu, rho_f, dv)
        wet = wp.min(1.0, n / e)
        fd[p] = wet * drag_force(beta, e, dvol[p], v_f, dvel[p])
        norm[p] = n
        vf[p] = v_f
        rhof[p] = rho_f

    return fluid_at_dem


@wp.func
def pressure_rows_sum(xp: wp.vec3, vp: float, t: int, stride: int, x: wp.array(dtype=wp.vec3),
                      kind: wp.array(dtype=wp.int32), eps: wp.array(dtype=float), solid: wp.array(dtype=float),
                      acc_sum: wp.array(dtype=wp.vec3), offsets: wp.array(dtype=wp.int32), g: Grid, reach: int,
                      ck: KernelConstants, mass: float):
    """sum_a (1 - eps_a) m g_a V_p W(|x_a - xp|) / S_a over the fluid of cell rows t, t + stride, ... around xp (N).

    g_a (m/s^2) is the pressure acceleration summed over the passes of the exchange (acc_sum).
    """
    cc = cell_coord(g, xp)
    f = cell_fraction(g, xp, cc)
    s = wp.vec3(0.0, 0.0, 0.0)
    for r in range(t, row_count(reach, 2), stride):
        rng = neighbour_row(g, offsets, cc, f, r, reach, 2, ck.h2)
        for a in range(rng[0], rng[1]):
            if kind[a] == FLUID and solid[a] > 0.0:
                d = separation(g, x[a], xp)
                w = vp * kernel_value_r2(ck, wp.dot(d, d)) / solid[a]
                s += ((1.0 - eps[a]) * mass * w) * acc_sum[a]
    return s


@wp.kernel
def pressure_rows(dx4: wp.array(dtype=wp.vec4), dmodel: wp.array(dtype=wp.int32), x: wp.array(dtype=wp.vec3),
                  kind: wp.array(dtype=wp.int32), eps: wp.array(dtype=float), solid: wp.array(dtype=float),
                  acc_sum: wp.array(dtype=wp.vec3), offsets: wp.array(dtype=wp.int32), g: Grid, reach: int,
                  ck: KernelConstants, mass: float, planes: wp.array(dtype=wp.vec4), n_planes: int, part: wp.array2d(dtype=wp.vec3)):
    # the (1 - eps_a) share of each fluid particle's pressure force (of every pass), handed to the
    # spheres around it (and to their wall images, which stand for them) in proportion to
    # V_p W / S_a, so the spheres together receive exactly sum_a (1 - eps_a) m g_a: part t of sphere p
    p, t = wp.tid()
    part[p, t] = wp.vec3(0.0, 0.0, 0.0)
    if dmodel[p] != PERMEABLE:
        return
    q = dx4[p]
    xp = wp.vec3(q[0], q[1], q[2])
    T = part.shape[1]
    s = pressure_rows_sum(xp, q[3], t, T, x, kind, eps, solid, acc_sum, offsets, g, reach, ck, mass)
    for m in range(n_planes):
        pl = planes[m]
        gap = wp.dot(wp.vec3(pl[0], pl[1], pl[2]), xp) - pl[3]
        if gap >= 0.0 and gap < ck.h:
            s += pressure_rows_sum(mirror(xp, pl), q[3], t, T, x, kind, eps, solid, acc_sum, offsets, g, reach, ck,
                                   mass)
    part[p, t] = s


@wp.kernel
def pressure_share(part: wp.array2d(dtype=wp.vec3), weight: float, fp: wp.array(dtype=wp.vec3)):
    p = wp.tid()
    s = wp.vec3(0.0, 0.0, 0.0)
    for t in range(part.shape[1]):
        s += part[p, t]
    fp[p] = fp[p] + weight * s
