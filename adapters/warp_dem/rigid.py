"""Rigid-clump rotation, the LAMMPS/LIGGGHTS ``fix rigid`` / ``fix multisphere`` way (float64).

Quaternions are ``wp.vec4d`` as (w, x, y, z); the body frame is the principal frame of
inertia. The orientation advances by Richardson iteration of dq/dt = 1/2 omega q with omega
from the angular momentum at the half step (MathExtra::richardson), so a Warp DEM clump and a
LIGGGHTS multisphere body integrate alike.
"""
from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.func
def quat_normalize(q: wp.vec4d) -> wp.vec4d:
    """Unit quaternion (w, x, y, z)."""
    return q / wp.length(q)


@wp.func
def vec_quat(a: wp.vec3d, q: wp.vec4d) -> wp.vec4d:
    """Quaternion product (0, a) * q, for dq/dt = 1/2 omega q (a in rad/s)."""
    qv = wp.vec3d(q[1], q[2], q[3])
    v = q[0] * a + wp.cross(a, qv)
    return wp.vec4d(-wp.dot(a, qv), v[0], v[1], v[2])


@wp.func
def quat_to_matrix(q: wp.vec4d) -> wp.mat33d:
    """Rotation matrix of a unit quaternion; its columns are the body axes ex, ey, ez in space."""
    w = q[0]
    x = q[1]
    y = q[2]
    z = q[3]
    one = f64(1.0)
    two = f64(2.0)
    return wp.mat33d(
        one - two * (y * y + z * z), two * (x * y - w * z), two * (x * z + w * y),
        two * (x * y + w * z), one - two * (x * x + z * z), two * (y * z - w * x),
        two * (x * z - w * y), two * (y * z + w * x), one - two * (x * x + y * y))


@wp.func
def omega_from_angmom(m: wp.vec3d, rot: wp.mat33d, moments: wp.vec3d) -> wp.vec3d:
    """Angular velocity (rad/s) from angular momentum m (kg m^2/s), body axes rot, principal moments (kg m^2).

    A zero principal moment contributes nothing (as MathExtra::angmom_to_omega).
    """
    w = wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    for k in range(3):
        axis = wp.vec3d(rot[0, k], rot[1, k], rot[2, k])
        if moments[k] > f64(0.0):
            w = w + (wp.dot(m, axis) / moments[k]) * axis
    return w


@wp.func
def richardson(q: wp.vec4d, m: wp.vec3d, w: wp.vec3d, moments: wp.vec3d, dtq: wp.float64):
    """One orientation step by Richardson iteration; returns (q_new, omega_half).

    q: orientation, m: angular momentum at the half step (kg m^2/s), w: its angular velocity
    (rad/s), moments: principal moments (kg m^2), dtq = dt/2 (s).
    """
    wq = vec_quat(w, q)
    qfull = quat_normalize(q + dtq * wq)
    qhalf = quat_normalize(q + f64(0.5) * dtq * wq)
    w2 = omega_from_angmom(m, quat_to_matrix(qhalf), moments)
    wq2 = vec_quat(w2, qhalf)
    qhalf = quat_normalize(qhalf + f64(0.5) * dtq * wq2)
    qnew = quat_normalize(f64(2.0) * qhalf - qfull)
    return qnew, w2
