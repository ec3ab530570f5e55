"""Warp kernels of time integration (velocity Verlet) and of the id-order interface copies.

Loose and bonded spheres integrate as LIGGGHTS ``fix nve/sphere``; rigid clumps as
``fix multisphere`` (centre of mass, angular momentum, Richardson quaternion update), their
member spheres then placed from the body. Interface copies turn sorted float64 state into
id-ordered float32 arrays for the coupler and back.
"""
from __future__ import annotations

import warp as wp

from .rigid import omega_from_angmom, quat_to_matrix, richardson

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.kernel
def sphere_half_step(x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d), w: wp.array(dtype=wp.vec3d),
                     f: wp.array(dtype=wp.vec3d), t: wp.array(dtype=wp.vec3d), mass: wp.array(dtype=wp.float64),
                     radius: wp.array(dtype=wp.float64), clump: wp.array(dtype=wp.int32), dt: wp.float64,
                     drift: int):
    """Half kick of v and omega (and, if drift, a full drift of x) for spheres not in a clump."""
    s = wp.tid()
    if clump[s] >= 0:
        return
    dtf = f64(0.5) * dt
    dtfm = dtf / mass[s]
    r = radius[s]
    dtirotate = (dtf / f64(0.4)) / (r * r * mass[s])
    v[s] = v[s] + dtfm * f[s]
    if drift != 0:
        x[s] = x[s] + dt * v[s]
    w[s] = w[s] + dtirotate * t[s]


@wp.kernel
def clump_reduce(rows_start: wp.array(dtype=wp.int32), rows: wp.array(dtype=wp.int32),
                 inv: wp.array(dtype=wp.int32), x: wp.array(dtype=wp.vec3d), f: wp.array(dtype=wp.vec3d),
                 t: wp.array(dtype=wp.vec3d), xcm: wp.array(dtype=wp.vec3d), fcm: wp.array(dtype=wp.vec3d),
                 tcm: wp.array(dtype=wp.vec3d)):
    """Force (N) and torque about the centre of mass (N m) of each clump from its members."""
    c = wp.tid()
    fs = wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    ts = wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    for k in range(rows_start[c], rows_start[c + 1]):
        s = inv[rows[k]]
        fs = fs + f[s]
        ts = ts + wp.cross(x[s] - xcm[c], f[s]) + t[s]
    fcm[c] = fs
    tcm[c] = ts


@wp.kernel
def clump_first_half(xcm: wp.array(dtype=wp.vec3d), vcm: wp.array(dtype=wp.vec3d),
                     angmom: wp.array(dtype=wp.vec3d), omega: wp.array(dtype=wp.vec3d),
                     quat: wp.array(dtype=wp.vec4d), moments: wp.array(dtype=wp.vec3d),
                     mass: wp.array(dtype=wp.float64), fcm: wp.array(dtype=wp.vec3d),
                     tcm: wp.array(dtype=wp.vec3d), dt: wp.float64):
    """Half kick, full drift and Richardson rotation of each clump (FixMultisphere::initial_integrate)."""
    c = wp.tid()
    dtf = f64(0.5) * dt
    vcm[c] = vcm[c] + (dtf / mass[c]) * fcm[c]
    xcm[c] = xcm[c] + dt * vcm[c]
    m = angmom[c] + dtf * tcm[c]
    angmom[c] = m
    wc = omega_from_angmom(m, quat_to_matrix(quat[c]), moments[c])
    q, wc = richardson(quat[c], m, wc, moments[c], f64(0.5) * dt)
    quat[c] = q
    omega[c] = wc


@wp.kernel
def clump_second_half(vcm: wp.array(dtype=wp.vec3d), angmom: wp.array(dtype=wp.vec3d),
                      omega: wp.array(dtype=wp.vec3d), quat: wp.array(dtype=wp.vec4d),
                      moments: wp.array(dtype=wp.vec3d), mass: wp.array(dtype=wp.float64),
                      fcm: wp.array(dtype=wp.vec3d), tcm: wp.array(dtype=wp.vec3d), dt: wp.float64):
    """Second half kick of each clump (FixMultisphere::final_integrate)."""
    c = wp.tid()
    dtf = f64(0.5) * dt
    vcm[c] = vcm[c] + (dtf / mass[c]) * fcm[c]
    m = angmom[c] + dtf * tcm[c]
    angmom[c] = m
    omega[c] = omega_from_angmom(m, quat_to_matrix(quat[c]), moments[c])


@wp.kernel
def clump_members(clump: wp.array(dtype=wp.int32), row: wp.array(dtype=wp.int32),
                  displace: wp.array(dtype=wp.vec3d), xcm: wp.array(dtype=wp.vec3d),
                  vcm: wp.array(dtype=wp.vec3d), omega: wp.array(dtype=wp.vec3d),
                  quat: wp.array(dtype=wp.vec4d), set_x: int, x: wp.array(dtype=wp.vec3d),
                  v: wp.array(dtype=wp.vec3d), w: wp.array(dtype=wp.vec3d)):
    """Member spheres from their clump: x = Q d + xcm (if set_x), v = vcm + omega x Q d, w = omega."""
    s = wp.tid()
    c = clump[s]
    if c < 0:
        return
    d = quat_to_matrix(quat[c]) * displace[row[s]]
    if set_x != 0:
        x[s] = d + xcm[c]
    v[s] = wp.cross(omega[c], d) + vcm[c]
    w[s] = omega[c]


@wp.kernel
def vec_to_rows_f32(src: wp.array(dtype=wp.vec3d), row: wp.array(dtype=wp.int32), out: wp.array(dtype=wp.vec3)):
    s = wp.tid()
    out[row[s]] = wp.vec3(src[s])


@wp.kernel
def rows_to_vec_f64(src: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3d)):
    r = wp.tid()
    out[r] = wp.vec3d(src[r])


@wp.kernel
def rows64_to_vec_f64(src: wp.array(dtype=wp.vec3d), out: wp.array(dtype=wp.vec3d)):
    r = wp.tid()
    out[r] = src[r]
