"""Warp kernels of the time integration: EOS packing, time step, symplectic and Verlet updates.

The time and the time step live on the device (float64) so that a chunk of steps runs
without host synchronisation; the host reads them only every ``sync_every`` steps.
"""
import warp as wp

from sphdem.adapters.fluid_solver import FLUID, PINNED, REMOVED, WALL

from .constants import SphConstants
from .laws import piecewise_linear_velocity, tait_pressure

wp.set_module_options({"enable_backward": False})

#: reasons a particle stops the run (see :class:`sphdem.errors.SimulationAborted`)
BAD_NAN = wp.constant(1)
BAD_ESCAPED = wp.constant(2)
BAD_DENSITY = wp.constant(3)
MAX_BAD = wp.constant(16)


@wp.struct
class Motion:
    """Prescribed velocity histories of moving walls: rows (t, vx, vy, vz) per body; the time each
    body's particles are removed at (inf: never); ``held`` != 0 holds every wall where it is (a
    relaxation before t = 0)."""

    table: wp.array(dtype=wp.vec4)
    start: wp.array(dtype=wp.int32)
    count: wp.array(dtype=wp.int32)
    remove_at: wp.array(dtype=wp.float64)
    held: int


@wp.struct
class Exits:
    """What becomes of a fluid particle leaving the domain: ``remove`` = 0 stops the run, else it
    is removed and counted per face (-x, +x, -y, +y, -z, +z); ``due`` (the solver's sort flag) is
    raised so that the next step's sort takes it out of the cells."""

    remove: int
    count: wp.array(dtype=wp.int32)
    due: wp.array(dtype=wp.int32)


@wp.struct
class Recyclers:
    """Pumps: a fluid particle entering out_lo..out_hi moves to in_lo + (x - out_lo)."""

    n: int
    out_lo: wp.array(dtype=wp.vec3)
    out_hi: wp.array(dtype=wp.vec3)
    in_lo: wp.array(dtype=wp.vec3)
    velocity: wp.array(dtype=wp.vec3)
    moved: wp.array(dtype=wp.int32)  #: particles moved so far, per pump


@wp.struct
class Faults:
    """First MAX_BAD particles that made the run unphysical: id, why, where, density, when."""

    count: wp.array(dtype=wp.int32)
    id: wp.array(dtype=wp.int32)
    reason: wp.array(dtype=wp.int32)
    position: wp.array(dtype=wp.vec3)
    density: wp.array(dtype=float)
    time: wp.array(dtype=wp.float64)


@wp.func
def wall_velocity(motion: Motion, body: int, t: float):
    if body < 0 or motion.held != 0:
        return wp.vec3(0.0, 0.0, 0.0)
    return piecewise_linear_velocity(motion.table, motion.start[body], motion.count[body], t)


@wp.func
def pack(x: wp.vec3, v: wp.vec3, rho: float, eps: float, kind: int, c: SphConstants):
    """(x, +-rho) and (v, p/rho^2) for the interaction pass.

    rho is the density carried, eps rho in porous coupling: the EOS takes the intrinsic rho/eps.
    The sign of the fourth component says whether the particle is fluid (+) or not (-), so the
    pass learns a neighbour's kind from the record it reads anyway.
    """
    p = tait_pressure(rho / eps, c.rho0, c.B, c.gamma)
    signed = rho
    if kind != FLUID:
        signed = -rho
    return wp.vec4(x[0], x[1], x[2], signed), wp.vec4(v[0], v[1], v[2], p / (rho * rho))


@wp.func
def report(faults: Faults, pid: int, why: int, x: wp.vec3, rho: float, t: wp.float64):
    slot = wp.atomic_add(faults.count, 0, 1)
    if slot < MAX_BAD:
        faults.id[slot] = pid
        faults.reason[slot] = why
        faults.position[slot] = x
        faults.density[slot] = rho
        faults.time[slot] = t


@wp.func
def check_and_wrap(pid: int, x: wp.vec3, v: wp.vec3, rho: float, c: SphConstants, periodic: wp.vec3i,
                   faults: Faults, t: wp.float64, exits: Exits):
    """(x wrapped on periodic axes, -1), or (x, face 0..5) for a particle that left the domain and
    is removed (the first face beyond which it lies, in x, y, z order); reports NaN, density out
    of bounds, and an escape where escaped particles stop the run."""
    if wp.isnan(x) or wp.isnan(v) or wp.isnan(rho):
        report(faults, pid, BAD_NAN, x, rho, t)
        return x, -1
    y = x
    face = int(-1)
    for k in range(3):
        lo = c.domain_lo[k]
        hi = c.domain_hi[k]
        if periodic[k] != 0:
            L = hi - lo
            y[k] = y[k] - L * wp.floor((y[k] - lo) / L)
        elif y[k] < lo or y[k] > hi:
            if exits.remove == 0:
                report(faults, pid, BAD_ESCAPED, x, rho, t)
            elif face < 0:
                face = 2 * k + int(y[k] > hi)
    if face < 0 and (rho < c.rho_lo or rho > c.rho_hi):
        report(faults, pid, BAD_DENSITY, x, rho, t)
    return y, face


@wp.func
def count_exit(exits: Exits, face: int):
    """Count a particle removed through ``face`` and ask for the sort that takes it out of the cells."""
    wp.atomic_add(exits.count, face, 1)
    exits.due[0] = 1


@wp.func
def pump(x: wp.vec3, v: wp.vec3, pumps: Recyclers):
    """(x, v, 1) for a particle the pumps move from an outflow to its inflow box, else (x, v, 0)."""
    moved = int(0)
    y = x
    u = v
    for z in range(pumps.n):
        lo = pumps.out_lo[z]
        hi = pumps.out_hi[z]
        if x[0] >= lo[0] and x[0] <= hi[0] and x[1] >= lo[1] and x[1] <= hi[1] and x[2] >= lo[2] and x[2] <= hi[2]:
            y = pumps.in_lo[z] + (x - lo)
            u = pumps.velocity[z]
            moved = 1
            wp.atomic_add(pumps.moved, z, 1)
    return y, u, moved


@wp.kernel
def pack_state(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float),
               eps: wp.array(dtype=float), kind: wp.array(dtype=wp.int32), c: SphConstants,
               xr: wp.array(dtype=wp.vec4), vp: wp.array(dtype=wp.vec4)):
    i = wp.tid()
    a, b = pack(x[i], v[i], rho[i], eps[i], kind[i], c)
    xr[i] = a
    vp[i] = b


@wp.kernel
def compute_dt(stats: wp.array(dtype=float), c: SphConstants, time: wp.array(dtype=wp.float64),
               until: wp.array(dtype=wp.float64), dt: wp.array(dtype=wp.float64),
               dt_range: wp.array(dtype=wp.float64)):
    # stats = (max |a|^2, max mu_ab) from the interaction pass; reset for the next pass
    step = c.dt_fixed
    if step <= wp.float64(0.0):
        a_max = wp.sqrt(stats[0])
        adaptive = c.cfl * c.hs / (c.c0 + stats[1])
        if a_max > 0.0:
            adaptive = wp.min(adaptive, c.cfl * wp.sqrt(c.hs / a_max))
        step = wp.float64(wp.min(adaptive, c.dt_viscous))
    stats[0] = 0.0
    stats[1] = 0.0
    d = wp.min(step, until[0] - time[0])
    d = wp.max(d, wp.float64(0.0))
    dt[0] = d
    if d > wp.float64(0.0):
        dt_range[0] = wp.min(dt_range[0], d)
        dt_range[1] = wp.max(dt_range[1], d)


@wp.kernel
def advance_time(time: wp.array(dtype=wp.float64), dt: wp.array(dtype=wp.float64),
                 steps: wp.array(dtype=wp.int64)):
    time[0] = time[0] + dt[0]
    if dt[0] > wp.float64(0.0):
        steps[0] = steps[0] + wp.int64(1)


@wp.kernel
def symplectic_predict(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float),
                       acc: wp.array(dtype=wp.vec3), drho: wp.array(dtype=float), kind: wp.array(dtype=wp.int32),
                       body: wp.array(dtype=wp.int32), motion: Motion, time: wp.array(dtype=wp.float64),
                       dt: wp.array(dtype=wp.float64), eps: wp.array(dtype=float), c: SphConstants,
                       xh: wp.array(dtype=wp.vec3), vh: wp.array(dtype=wp.vec3), rhoh: wp.array(dtype=float),
                       xr: wp.array(dtype=wp.vec4), vp: wp.array(dtype=wp.vec4)):
    # half step: x, v, rho at t + dt/2, packed for the corrector's interaction pass
    i = wp.tid()
    half = float(dt[0]) * 0.5
    ka = kind[i]
    if ka == REMOVED:
        return
    r = rho[i] + half * drho[i]
    if ka == FLUID:
        vn = v[i]
        xn = x[i] + half * vn
        vn = vn + half * acc[i]
    else:
        r = wp.max(r, c.rho0)  # boundary particles never pull fluid onto them
        vn = v[i]
        if ka == WALL:
            vn = wall_velocity(motion, body[i], float(time[0]) + half)
        xn = x[i] + half * vn
    xh[i] = xn
    vh[i] = vn
    rhoh[i] = r
    a, b = pack(xn, vn, r, eps[i], ka, c)
    xr[i] = a
    vp[i] = b


@wp.kernel
def symplectic_correct(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float),
                       xh: wp.array(dtype=wp.vec3), vh: wp.array(dtype=wp.vec3), rhoh: wp.array(dtype=float),
                       acc: wp.array(dtype=wp.vec3), drho: wp.array(dtype=float), kind: wp.array(dtype=wp.int32),
                       body: wp.array(dtype=wp.int32), motion: Motion, time: wp.array(dtype=wp.float64),
                       dt: wp.array(dtype=wp.float64), c: SphConstants, periodic: wp.vec3i, pumps: Recyclers,
                       ids: wp.array(dtype=wp.int32), eps: wp.array(dtype=float), faults: Faults, exits: Exits):
    # full step from t to t + dt with the half-step rates (DualSPHysics' symplectic scheme)
    i = wp.tid()
    step = float(dt[0])
    half = 0.5 * step
    ka = kind[i]
    if ka == REMOVED:
        return
    e = -drho[i] / rhoh[i] * step
    r = rho[i] * (2.0 - e) / (2.0 + e)
    if ka == FLUID:
        vn = vh[i] + half * acc[i]
        xn = xh[i] + half * vn
        xn, face = check_and_wrap(ids[i], xn, vn, r / eps[i], c, periodic, faults, time[0] + dt[0], exits)
        if face >= 0:
            count_exit(exits, face)
            kind[i] = REMOVED
            vn = wp.vec3(0.0, 0.0, 0.0)
        else:
            xn, vn, moved = pump(xn, vn, pumps)
            if moved != 0:
                r = c.rho0 * eps[i]
        x[i] = xn
        v[i] = vn
    else:
        r = wp.max(r, c.rho0)
        if ka == WALL:
            t = float(time[0])
            x[i] = x[i] + step * wall_velocity(motion, body[i], t + half)
            v[i] = wall_velocity(motion, body[i], t + step)
        else:
            x[i] = x[i] + step * v[i]
    rho[i] = r


@wp.kernel
def verlet_update(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float),
                  v_prev: wp.array(dtype=wp.vec3), rho_prev: wp.array(dtype=float),
                  acc: wp.array(dtype=wp.vec3), drho: wp.array(dtype=float), kind: wp.array(dtype=wp.int32),
                  body: wp.array(dtype=wp.int32), motion: Motion, time: wp.array(dtype=wp.float64),
                  dt: wp.array(dtype=wp.float64), euler: int, c: SphConstants, periodic: wp.vec3i,
                  pumps: Recyclers, ids: wp.array(dtype=wp.int32), eps: wp.array(dtype=float), faults: Faults,
                  exits: Exits):
    # Verlet (Monaghan 1989, as in DualSPHysics): leapfrog over two steps, an Euler step every
    # `verlet_correction_every` steps decouples the odd and even sequences
    i = wp.tid()
    step = float(dt[0])
    ka = kind[i]
    if ka == REMOVED:
        return
    r0 = rho[i]
    if euler != 0:
        r = r0 + step * drho[i]
    else:
        r = rho_prev[i] + 2.0 * step * drho[i]
    rho_prev[i] = r0
    if ka == FLUID:
        v0 = v[i]
        a = acc[i]
        xn = x[i] + step * v0 + (0.5 * step * step) * a
        if euler != 0:
            vn = v0 + step * a
        else:
            vn = v_prev[i] + (2.0 * step) * a
        v_prev[i] = v0
        xn, face = check_and_wrap(ids[i], xn, vn, r / eps[i], c, periodic, faults, time[0] + dt[0], exits)
        if face >= 0:
            count_exit(exits, face)
            kind[i] = REMOVED
            vn = wp.vec3(0.0, 0.0, 0.0)
            v_prev[i] = vn
        else:
            xn, vn, moved = pump(xn, vn, pumps)
            if moved != 0:
                v_prev[i] = vn
                r = c.rho0 * eps[i]
                rho_prev[i] = r
        x[i] = xn
        v[i] = vn
    else:
        r = wp.max(r, c.rho0)
        if ka == WALL:
            t = float(time[0])
            x[i] = x[i] + step * wall_velocity(motion, body[i], t + 0.5 * step)
            v[i] = wall_velocity(motion, body[i], t + step)
            v_prev[i] = v[i]
        elif ka == PINNED:
            x[i] = x[i] + step * v[i]
    rho[i] = r


@wp.kernel
def damp_velocity(v: wp.array(dtype=wp.vec3), kind: wp.array(dtype=wp.int32), factor: float):
    i = wp.tid()
    if kind[i] == FLUID:
        v[i] = factor * v[i]


@wp.kernel
def remove_walls(kind: wp.array(dtype=wp.int32), body: wp.array(dtype=wp.int32), motion: Motion,
                 time: wp.array(dtype=wp.float64), dt: wp.array(dtype=wp.float64), due: wp.array(dtype=wp.int32)):
    # at the start of a step: a wall whose remove_at lies within half a step (the last one's) of
    # the time goes, so it goes at the step boundary nearest remove_at; held walls stay
    i = wp.tid()
    b = body[i]
    if kind[i] != WALL or b < 0 or motion.held != 0:
        return
    if time[0] + wp.float64(0.5) * dt[0] >= motion.remove_at[b]:
        kind[i] = REMOVED
        due[0] = 1
