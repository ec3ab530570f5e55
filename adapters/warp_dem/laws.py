"""Contact and bond laws of Warp DEM, as small Warp functions (SI units, float64).

The contact law is LIGGGHTS's ``pair_style gran model hooke/stiffness tangential history
absolute_damping on`` term by term (src/normal_model_hooke_stiffness.h,
tangential_model_history.h, surface_model_default.h of LIGGGHTS-PUBLIC 3.8), so that the two
engines agree to round-off on simple contacts:

* normal: ``Fn = k_n delta - gamma_n v_n`` (no clamping: the dashpot may pull at the end of a
  contact, which is what makes e = exp(-gamma t_c) exact);
* tangential: the shear displacement grows by ``v_t,rel dt`` and is projected onto the
  tangent plane (no rescaling); ``Ft = -k_t s``; if ``|Ft| > mu |Fn|`` it is scaled back to
  the Coulomb limit and ``s = -Ft / k_t`` (no dashpot while sliding), else ``Ft -= gamma_t v_t``
  (``[dem.warp_dem] tangential_limit = "total"`` caps spring plus dashpot instead, as LAMMPS);
* lever arm from the centre to the contact point ``c_r = r - delta / 2`` for spheres *and*
  walls (LIGGGHTS uses the half overlap for walls too).

Bonds (the seed's stones) reuse the tangential law; their normal spring resists tension as
well as compression, and their tangential force is limited by ``mu_b max(Fn, 0)``, so it is
zero once the bond is not in compression. See docs/dem-model.md for the equations.
"""
from __future__ import annotations

import math

import warp as wp

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


def restitution_damping_factor(e: float) -> float:
    """zeta(e) = -ln e / sqrt(pi^2 + ln^2 e): damping ratio that gives restitution e (dimensionless).

    The dashpot is then ``gamma = 2 zeta sqrt(m_eff k)`` (N s/m), which equals LIGGGHTS's
    ``gamman_abs = sqrt(4 m_eff k ln^2 e / (ln^2 e + pi^2))``.
    """
    if e >= 1.0:
        return 0.0
    le = math.log(e)
    return -le / math.sqrt(math.pi**2 + le * le)


@wp.func
def dashpot(m_eff: wp.float64, k: wp.float64, zeta: wp.float64) -> wp.float64:
    """Dashpot coefficient gamma = 2 zeta sqrt(m_eff k), N s/m (m_eff in kg, k in N/m)."""
    return f64(2.0) * zeta * wp.sqrt(m_eff * k)


@wp.func
def effective_mass(m1: wp.float64, m2: wp.float64) -> wp.float64:
    """m1 m2 / (m1 + m2), kg; a wall is passed as m2 = 0 and gives m1 (LIGGGHTS convention)."""
    if m2 <= f64(0.0):
        return m1
    return m1 * m2 / (m1 + m2)


@wp.func
def normal_force(kn: wp.float64, gn: wp.float64, overlap: wp.float64, vn: wp.float64) -> wp.float64:
    """Linear spring-dashpot normal force, N (positive pushes apart).

    kn: N/m, gn: N s/m, overlap: m (> 0 in contact), vn: normal relative velocity, m/s
    (negative while approaching).
    """
    return kn * overlap - gn * vn


@wp.func
def sliding_velocity(vr: wp.vec3d, en: wp.vec3d, wi: wp.vec3d, wj: wp.vec3d,
                     cri: wp.float64, crj: wp.float64) -> wp.vec3d:
    """Tangential relative velocity of the contact points, m/s.

    vr = v_i - v_j (m/s), en unit normal from j to i, wi/wj angular velocities (rad/s),
    cri/crj lever arms from the centres to the contact point (m).
    """
    vt = vr - wp.dot(vr, en) * en
    return vt - wp.cross(cri * wi + crj * wj, en)


@wp.func
def shear_step(shear: wp.vec3d, vtr: wp.vec3d, en: wp.vec3d, dt: wp.float64) -> wp.vec3d:
    """Shear displacement after one step, m: add vtr dt and project onto the tangent plane."""
    s = shear + vtr * dt
    return s - wp.dot(s, en) * en


@wp.func
def tangential_force(shear: wp.vec3d, vtr: wp.vec3d, kt: wp.float64, gt: wp.float64,
                     limit: wp.float64, cap_total: int):
    """Tangential spring-dashpot force with a Coulomb limit, N; returns (Ft, shear).

    shear: m, vtr: m/s, kt: N/m, gt: N s/m, limit: largest |Ft| allowed (N).
    cap_total = 0 (LIGGGHTS tangential history): the limit applies to the spring force
    kt |shear|; beyond it the force is scaled to the limit and the shear truncated to
    -Ft/kt with no dashpot, below it the dashpot -gt vtr is added on top (so |Ft| may exceed
    the limit while the spring builds up). cap_total = 1 (LAMMPS gran/hooke/history): the
    limit applies to spring plus dashpot, and the shear is set so that the capped force is
    again -kt shear - gt vtr.
    """
    if cap_total != 0:
        ft = -kt * shear - gt * vtr
        mag = wp.length(ft)
        if mag > limit:
            if mag > f64(0.0):
                ft = ft * (limit / mag)
                shear = -(ft + gt * vtr) / kt
        return ft, shear
    ft = -kt * shear
    spring = kt * wp.length(shear)
    if spring > limit:
        if spring > f64(0.0):
            ft = ft * (limit / spring)
            shear = -ft / kt
        else:
            ft = wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    else:
        ft = ft - gt * vtr
    return ft, shear


@wp.func
def contact_force(en: wp.vec3d, overlap: wp.float64, vr: wp.vec3d, wi: wp.vec3d, wj: wp.vec3d,
                  cri: wp.float64, crj: wp.float64, kn: wp.float64, kt: wp.float64,
                  gn: wp.float64, gt: wp.float64, mu: wp.float64, shear: wp.vec3d,
                  dt: wp.float64, update: int, cap_total: int):
    """Force and torque on sphere i of one touching contact; returns (F_i, T_i, shear).

    en: unit normal pointing from j (or the wall) to i; overlap: m; vr = v_i - v_j, m/s;
    wi, wj: rad/s (wj = 0 for a wall); cri, crj: lever arms, m; kn, kt: N/m; gn, gt: N s/m;
    mu: friction coefficient; shear: m; dt: s; update = 0 evaluates without advancing the
    shear (LIGGGHTS's set-up force pass); cap_total as in :func:`tangential_force`.
    """
    vn = wp.dot(vr, en)
    fn = normal_force(kn, gn, overlap, vn)
    vtr = sliding_velocity(vr, en, wi, wj, cri, crj)
    if update != 0:
        shear = shear_step(shear, vtr, en, dt)
    ft, shear = tangential_force(shear, vtr, kt, gt, mu * wp.abs(fn), cap_total)
    torque = -cri * wp.cross(en, ft)
    return fn * en + ft, torque, shear


@wp.func
def bond_force(en: wp.vec3d, distance: wp.float64, rest: wp.float64, vr: wp.vec3d, wi: wp.vec3d,
               wj: wp.vec3d, cri: wp.float64, crj: wp.float64, kn: wp.float64, kt: wp.float64,
               gn: wp.float64, gt: wp.float64, mu: wp.float64, cohesion: wp.float64, shear: wp.vec3d,
               dt: wp.float64, update: int, cap_total: int):
    """Force and torque on sphere i of a bond to sphere j; returns (F_i, T_i, shear).

    The normal spring acts on (rest - distance) (m) in tension and compression; the tangential
    spring is limited to cohesion + mu max(Fn, 0) (N): with cohesion 0 (the seed's bond) it
    vanishes once the bond is not compressed; a cohesion far above the forces (1e12 N) glues it.
    Units as in :func:`contact_force`.
    """
    vn = wp.dot(vr, en)
    fn = normal_force(kn, gn, rest - distance, vn)
    vtr = sliding_velocity(vr, en, wi, wj, cri, crj)
    if update != 0:
        shear = shear_step(shear, vtr, en, dt)
    ft, shear = tangential_force(shear, vtr, kt, gt, cohesion + mu * wp.max(fn, f64(0.0)), cap_total)
    torque = -cri * wp.cross(en, ft)
    return fn * en + ft, torque, shear


@wp.func
def lever_arm(radius: wp.float64, overlap: wp.float64) -> wp.float64:
    """Centre-to-contact-point distance r - delta/2, m (LIGGGHTS surface model 'default')."""
    return radius - f64(0.5) * overlap


@wp.func
def pair_params(mat_pair: wp.array2d(dtype=wp.float64), p: int, m1: wp.float64, m2: wp.float64):
    """(kn, kt, mu, gamma_n, gamma_t) of material pair row p for damping masses m1, m2 (m2 = 0: wall)."""
    kn = mat_pair[p, 0]
    kt = mat_pair[p, 1]
    meff = effective_mass(m1, m2)
    return kn, kt, mat_pair[p, 2], dashpot(meff, kn, mat_pair[p, 3]), dashpot(meff, kt, mat_pair[p, 4])
