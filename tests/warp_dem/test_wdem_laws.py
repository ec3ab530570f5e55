"""The Warp DEM contact, bond, geometry and rigid-body laws, called from Python one by one."""
from __future__ import annotations

import math

import numpy as np
import pytest
import warp as wp

from sphdem.adapters.warp_dem import geometry, laws, rigid

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.kernel
def _contact(inp: wp.array(dtype=wp.vec3d), par: wp.array(dtype=wp.float64), flags: wp.array(dtype=wp.int32),
             out: wp.array(dtype=wp.vec3d)):
    # inp: en, vr, wi, wj, shear; par: overlap, cri, crj, kn, kt, gn, gt, mu, dt
    f, t, s = laws.contact_force(inp[0], par[0], inp[1], inp[2], inp[3], par[1], par[2], par[3], par[4], par[5],
                                 par[6], par[7], inp[4], par[8], flags[0], flags[1])
    out[0] = f
    out[1] = t
    out[2] = s


@wp.kernel
def _bond(inp: wp.array(dtype=wp.vec3d), par: wp.array(dtype=wp.float64), flags: wp.array(dtype=wp.int32),
          out: wp.array(dtype=wp.vec3d)):
    # par: distance, rest, cri, crj, kn, kt, gn, gt, mu, dt, cohesion
    f, t, s = laws.bond_force(inp[0], par[0], par[1], inp[1], inp[2], inp[3], par[2], par[3], par[4], par[5],
                              par[6], par[7], par[8], par[10], inp[4], par[9], flags[0], flags[1])
    out[0] = f
    out[1] = t
    out[2] = s


@wp.kernel
def _scalars(par: wp.array(dtype=wp.float64), out: wp.array(dtype=wp.float64)):
    out[0] = laws.dashpot(par[0], par[1], par[2])
    out[1] = laws.effective_mass(par[0], par[3])
    out[2] = laws.effective_mass(par[0], f64(0.0))
    out[3] = laws.normal_force(par[1], par[4], par[5], par[6])
    out[4] = laws.lever_arm(par[7], par[5])


@wp.kernel
def _closest(p: wp.array(dtype=wp.vec3d), tri: wp.array(dtype=wp.vec3d), out: wp.array(dtype=wp.vec3d),
             kind: wp.array(dtype=wp.int32)):
    i = wp.tid()
    c, k, idx = geometry.closest_point_triangle(p[i], tri[0], tri[1], tri[2])
    out[i] = c
    kind[2 * i] = k
    kind[2 * i + 1] = idx


@wp.kernel
def _rotate(q: wp.array(dtype=wp.vec4d), m: wp.array(dtype=wp.vec3d), moments: wp.array(dtype=wp.vec3d),
            dt: wp.float64, steps: int, out_q: wp.array(dtype=wp.vec4d), out_w: wp.array(dtype=wp.vec3d)):
    qq = q[0]
    w = rigid.omega_from_angmom(m[0], rigid.quat_to_matrix(qq), moments[0])
    for _ in range(steps):
        qq, w = rigid.richardson(qq, m[0], w, moments[0], f64(0.5) * dt)
    out_q[0] = qq
    out_w[0] = w


def v3(*xs):
    return np.array(xs, dtype=float)


def contact(en, vr, wi, wj, shear, overlap, cri, crj, kn, kt, gn, gt, mu, dt, update=1, cap_total=0):
    inp = wp.array(np.array([en, vr, wi, wj, shear], dtype=float), dtype=wp.vec3d)
    par = wp.array(np.array([overlap, cri, crj, kn, kt, gn, gt, mu, dt]), dtype=wp.float64)
    out = wp.zeros(3, dtype=wp.vec3d)
    wp.launch(_contact, 1, inputs=[inp, par, wp.array([update, cap_total], dtype=wp.int32), out])
    return out.numpy()


def bond(en, vr, wi, wj, shear, distance, rest, cri, crj, kn, kt, gn, gt, mu, dt, update=1, cap_total=0, cohesion=0.0):
    inp = wp.array(np.array([en, vr, wi, wj, shear], dtype=float), dtype=wp.vec3d)
    par = wp.array(np.array([distance, rest, cri, crj, kn, kt, gn, gt, mu, dt, cohesion]), dtype=wp.float64)
    out = wp.zeros(3, dtype=wp.vec3d)
    wp.launch(_bond, 1, inputs=[inp, par, wp.array([update, cap_total], dtype=wp.int32), out])
    return out.numpy()


ZERO = v3(0, 0, 0)
EZ = v3(0, 0, 1)


@pytest.mark.parametrize("e, zeta", [(0.1, 0.591), (0.25, 0.404), (0.3, 0.358), (0.5, 0.216), (0.7, 0.113),
                                     (0.9, 0.0335)])
def test_damping_ratio_matches_dem_formulas_table(e, zeta):
    # shared/reference/dem_formulas.md tabulates zeta = c / (2 sqrt(k m_eff)) against e
    assert laws.restitution_damping_factor(e) == pytest.approx(zeta, abs=6e-4)


def test_scalar_laws():
    m1, k, zeta, m2, gn, overlap, vn, r = 500.0, 4e6, 0.404, 300.0, 1000.0, 1e-3, -0.5, 0.36
    out = wp.zeros(5, dtype=wp.float64)
    wp.launch(_scalars, 1, inputs=[wp.array([m1, k, zeta, m2, gn, overlap, vn, r], dtype=wp.float64), out])
    d, meff, mwall, fn, cr = out.numpy()
    assert d == pytest.approx(2 * zeta * math.sqrt(m1 * k), rel=1e-14)  # LIGGGHTS gamman_abs form
    le = math.log(0.25)
    assert 2 * laws.restitution_damping_factor(0.25) * math.sqrt(m1 * k) == pytest.approx(
        math.sqrt(4 * m1 * k * le * le / (le * le + math.pi**2)), rel=1e-14)
    assert meff == pytest.approx(m1 * m2 / (m1 + m2), rel=1e-15)
    assert mwall == m1  # a wall contact takes the sphere's mass
    assert fn == pytest.approx(k * overlap - gn * vn, rel=1e-15)
    assert cr == pytest.approx(r - overlap / 2, rel=1e-15)


def test_normal_force_is_spring_plus_dashpot_along_the_normal():
    f, t, s = contact(EZ, v3(0, 0, -0.5), ZERO, ZERO, ZERO, 1e-3, 0.36, 0.0, 4e6, 1e6, 2e4, 1e4, 0.5, 1e-5)
    assert np.allclose(f, [0, 0, 4e6 * 1e-3 + 2e4 * 0.5], rtol=1e-15)
    assert np.all(t == 0) and np.all(s == 0)


def test_tangential_spring_grows_with_slip_and_adds_dashpot_below_the_limit():
    dt, kt, gt = 1e-5, 1e6, 100.0
    f, t, s = contact(EZ, v3(0.2, 0, 0), ZERO, ZERO, ZERO, 1e-3, 0.36, 0.0, 4e6, kt, 0.0, gt, 0.5, dt)
    assert s == pytest.approx(v3(0.2 * dt, 0, 0), abs=1e-18)
    assert f[0] == pytest.approx(-kt * 0.2 * dt - gt * 0.2, rel=1e-14)
    # torque on i = -c_i n x Ft, with the contact point below the centre
    assert t == pytest.approx(-0.36 * np.cross(EZ, [f[0], 0, 0]), abs=1e-12)


def test_sliding_truncates_shear_to_the_coulomb_limit_without_dashpot():
    kn, kt, mu, gn = 4e6, 1e6, 0.5, 300.0
    fn = kn * 1e-3 + gn * 0.1  # approaching at 0.1 m/s: |Fn| includes the dashpot
    f, _, s = contact(EZ, v3(2.0, 0, -0.1), ZERO, ZERO, v3(0.01, 0, 0), 1e-3, 0.36, 0.0, kn, kt, gn, 5e3, mu, 1e-5)
    assert f[0] == pytest.approx(-mu * fn, rel=1e-13)
    assert s[0] == pytest.approx(mu * fn / kt, rel=1e-13)


def test_total_cap_limits_spring_plus_dashpot():
    kn, kt, mu, gt = 4e6, 1e6, 0.5, 5e4
    f, _, s = contact(EZ, v3(2.0, 0, 0), ZERO, ZERO, ZERO, 1e-3, 0.36, 0.0, kn, kt, 0.0, gt, mu, 1e-5, cap_total=1)
    assert np.linalg.norm(f[:2]) == pytest.approx(mu * kn * 1e-3, rel=1e-13)
    assert -kt * s[0] - gt * 2.0 == pytest.approx(f[0], rel=1e-12)  # the shear is consistent with the capped force
    f2, _, _ = contact(EZ, v3(2.0, 0, 0), ZERO, ZERO, ZERO, 1e-3, 0.36, 0.0, kn, kt, 0.0, gt, mu, 1e-5, cap_total=0)
    assert abs(f2[0]) > 10 * mu * kn * 1e-3  # the LIGGGHTS law lets the dashpot exceed the limit


def test_shear_is_projected_onto_the_tangent_plane_and_rolling_does_not_slip():
    s0 = v3(1e-4, 0, 3e-5)  # carries a normal component from a previous normal direction
    _, _, s = contact(EZ, ZERO, ZERO, ZERO, s0, 1e-3, 0.36, 0.0, 4e6, 1e6, 0.0, 0.0, 0.5, 1e-5)
    assert s == pytest.approx(v3(1e-4, 0, 0), abs=1e-20)
    c = 0.36 - 0.5e-3
    # rolling: v = omega x (c n), no slip at the contact point -> no tangential force
    f, _, s = contact(EZ, v3(1.0, 0, 0), v3(0, 1.0 / c, 0), ZERO, ZERO, 1e-3, c, 0.0, 4e6, 1e6, 0.0, 100.0, 0.5,
                      1e-5)
    assert abs(f[0]) < 1e-9 and np.all(np.abs(s) < 1e-18)


def test_setup_pass_does_not_advance_shear():
    _, _, s = contact(EZ, v3(1.0, 0, 0), ZERO, ZERO, v3(1e-5, 0, 0), 1e-3, 0.36, 0.0, 4e6, 1e6, 0.0, 0.0, 0.5, 1e-5,
                      update=0)
    assert s == pytest.approx(v3(1e-5, 0, 0), abs=0)


def test_bond_resists_tension_and_compression():
    kb = 4e6
    # stretched by 1 mm: pulls i towards j (n points from j to i)
    f, _, _ = bond(EZ, ZERO, ZERO, ZERO, ZERO, 0.401, 0.4, 0.2, 0.2, kb, 1e6, 0.0, 0.0, 0.5, 1e-5)
    assert f == pytest.approx(v3(0, 0, -kb * 1e-3), rel=1e-12)
    f, _, _ = bond(EZ, ZERO, ZERO, ZERO, ZERO, 0.399, 0.4, 0.2, 0.2, kb, 1e6, 0.0, 0.0, 0.5, 1e-5)
    assert f == pytest.approx(v3(0, 0, kb * 1e-3), rel=1e-12)


def test_bond_has_no_tangential_force_unless_compressed():
    shear = v3(1e-4, 0, 0)
    for distance in (0.401, 0.4):  # tension, and unloaded (Fn = 0)
        f, _, s = bond(EZ, v3(0.1, 0, 0), ZERO, ZERO, shear, distance, 0.4, 0.2, 0.2, 4e6, 1e6, 0.0, 50.0, 0.5, 1e-5)
        assert f[0] == 0.0 and np.all(s == 0.0)
    f, _, s = bond(EZ, ZERO, ZERO, ZERO, shear, 0.399, 0.4, 0.2, 0.2, 4e6, 1e6, 0.0, 0.0, 0.5, 1e-5)
    assert f[0] == pytest.approx(-1e6 * 1e-4, rel=1e-12)  # compressed by 4000 N: spring holds 100 N < 2000 N


def test_bond_cohesion_holds_the_tangential_force_in_tension():
    shear = v3(1e-4, 0, 0)  # the spring asks 100 N
    args = (EZ, ZERO, ZERO, ZERO, shear, 0.401, 0.4, 0.2, 0.2, 4e6, 1e6, 0.0, 0.0, 0.5, 1e-5)  # 4000 N of tension
    f, _, s = bond(*args, cohesion=30.0)  # Mohr-Coulomb: |Ft| <= 30 N + 0.5 max(Fn, 0)
    assert f[0] == pytest.approx(-30.0, rel=1e-12) and s[0] == pytest.approx(3e-5, rel=1e-12)
    f, _, s = bond(*args, cohesion=1e12)  # glued
    assert f[0] == pytest.approx(-100.0, rel=1e-12) and s[0] == pytest.approx(1e-4, rel=1e-12)
    f, _, _ = bond(*args[:5], 0.399, *args[6:], cohesion=30.0)  # compressed by 4000 N: limit 2030 N
    assert f[0] == pytest.approx(-100.0, rel=1e-12)


@pytest.mark.parametrize("p, point, kind, index", [
    ((0.2, 0.2, 1.0), (0.2, 0.2, 0.0), geometry.FACE, 0),
    ((0.5, -1.0, 0.3), (0.5, 0.0, 0.0), geometry.EDGE, 0),
    ((-1.0, 0.5, 0.0), (0.0, 0.5, 0.0), geometry.EDGE, 2),
    ((1.0, 1.0, 0.0), (0.5, 0.5, 0.0), geometry.EDGE, 1),
    ((-1.0, -1.0, 2.0), (0.0, 0.0, 0.0), geometry.VERTEX, 0),
    ((2.0, -0.5, 0.0), (1.0, 0.0, 0.0), geometry.VERTEX, 1),
    ((-0.2, 3.0, 0.0), (0.0, 1.0, 0.0), geometry.VERTEX, 2),
])
def test_closest_point_of_triangle_and_its_feature(p, point, kind, index):
    tri = wp.array(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float), dtype=wp.vec3d)
    out = wp.zeros(1, dtype=wp.vec3d)
    k = wp.zeros(2, dtype=wp.int32)
    wp.launch(_closest, 1, inputs=[wp.array(np.array([p], dtype=float), dtype=wp.vec3d), tri, out, k])
    assert out.numpy()[0] == pytest.approx(point, abs=1e-15)
    assert k.numpy().tolist() == [kind, index]


def test_richardson_rotation_conserves_energy_and_matches_uniform_spin():
    moments = v3(1.0, 2.0, 3.0)
    # spin about a principal axis: omega constant, the quaternion turns at omega t / 2
    q0 = wp.array(np.array([[1.0, 0, 0, 0]]), dtype=wp.vec4d)
    out_q, out_w = wp.zeros(1, dtype=wp.vec4d), wp.zeros(1, dtype=wp.vec3d)
    dt, steps = 1e-3, 1000
    wp.launch(_rotate, 1, inputs=[q0, wp.array([v3(0, 0, 3.0)], dtype=wp.vec3d), wp.array([moments], dtype=wp.vec3d),
                                  dt, steps, out_q, out_w])
    q = out_q.numpy()[0]
    # omega = 1 rad/s for 1 s; Richardson iteration errs O(dt^3) per step
    assert q == pytest.approx([math.cos(0.5), 0, 0, math.sin(0.5)], abs=1e-7)
    # tumbling about no principal axis: |L| fixed by construction, kinetic energy L.omega/2 conserved
    m = v3(1.0, 2.0, 3.0)
    wp.launch(_rotate, 1, inputs=[q0, wp.array([m], dtype=wp.vec3d), wp.array([moments], dtype=wp.vec3d),
                                  dt, 1, out_q, out_w])
    e0 = 0.5 * m @ out_w.numpy()[0]
    wp.launch(_rotate, 1, inputs=[q0, wp.array([m], dtype=wp.vec3d), wp.array([moments], dtype=wp.vec3d),
                                  dt, 20000, out_q, out_w])
    assert 0.5 * m @ out_w.numpy()[0] == pytest.approx(e0, rel=1e-5)
    assert np.linalg.norm(out_q.numpy()[0]) == pytest.approx(1.0, abs=1e-14)
