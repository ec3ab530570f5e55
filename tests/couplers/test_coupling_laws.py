"""The coupling laws as Warp functions, evaluated from Python against their published formulas.

Every expected value is computed here in float64 numpy from the published correlation (cited in each
test), written out in its own form rather than the Warp expression's, from the float32-rounded inputs
the kernel receives: the tolerance then measures the law's float32 arithmetic only. RTOL is 1e-5
relative: about ten float32 operations and one or two pow/exp/log calls, each within a few ulp
(6e-8), give at most ~1e-6; 1e-5 leaves room for CUDA's libdevice and is still far below any formula
slip (an exponent 2.65 for 2.7 moves beta by 1 % at eps = 0.8, a 150 for 180 by 20 %).
Formulas: ../shared/reference/coupled_cases.md.
"""
import math

import numpy as np
import pytest
import warp as wp

from sphdem.adapters.neighbours import wendland
from sphdem.couplers import laws

wp.set_module_options({"enable_backward": False})

RTOL = 1e-5
EPS_SWITCH = np.float32(0.8)  # the float32 0.8 the kernels compare against
ABOVE_SWITCH = np.nextafter(EPS_SWITCH, np.float32(1.0))  # the next float32 up: Wen-Yu


@wp.kernel
def eval_drag(eps: wp.array(dtype=float), r: wp.array(dtype=float), mu: wp.array(dtype=float),
              rho: wp.array(dtype=float), dv: wp.array(dtype=float), tsuji: wp.array(dtype=float),
              di_felice: wp.array(dtype=float), re: wp.array(dtype=float)):
    i = wp.tid()
    tsuji[i] = laws.tsuji_beta(eps[i], r[i], mu[i], rho[i], dv[i])
    di_felice[i] = laws.di_felice_beta(eps[i], r[i], mu[i], rho[i], dv[i])
    re[i] = laws.particle_reynolds(eps[i], rho[i], dv[i], r[i], mu[i])


@wp.kernel
def eval_drag_force(beta: wp.array(dtype=float), eps: wp.array(dtype=float), volume: wp.array(dtype=float),
                    v_fluid: wp.array(dtype=wp.vec3), v_particle: wp.array(dtype=wp.vec3),
                    force: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    force[i] = laws.drag_force(beta[i], eps[i], volume[i], v_fluid[i], v_particle[i])


@wp.kernel
def eval_porosity(solid: wp.array(dtype=float), eps_min: float, eps: wp.array(dtype=float)):
    i = wp.tid()
    eps[i] = laws.porosity_from_solid(solid[i], eps_min)


@wp.kernel
def eval_weight(k: wendland.KernelConstants, r2: wp.array(dtype=float), w: wp.array(dtype=float)):
    i = wp.tid()
    w[i] = wendland.kernel_value_r2(k, r2[i])


def f32(x):
    """The float32 values the kernel receives, back in float64 for the hand computation."""
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def drag_on(device, eps, r, mu, rho, dv):
    """(tsuji beta, di Felice beta, Re) from the Warp laws, one entry per broadcast input."""
    cols = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (eps, r, mu, rho, dv)))
    ins = [wp.array(np.ascontiguousarray(c, dtype=np.float32).ravel(), device=device) for c in cols]
    n = cols[0].size
    outs = [wp.zeros(n, dtype=float, device=device) for _ in range(3)]
    wp.launch(eval_drag, dim=n, inputs=ins, outputs=outs, device=device)
    return [o.numpy().astype(np.float64) for o in outs]


# --- hand values, float64, from the published formulas --------------------------------------------

def reynolds(eps, r, mu, rho, dv):
    """Particle Reynolds number on the superficial slip eps |dv| and the diameter d = 2r."""
    return rho * (eps * dv) * (2.0 * r) / mu


def schiller_naumann(re):
    """Schiller & Naumann (1933): C_D = 24/Re (1 + 0.15 Re^0.687) for Re < 1000, 0.44 (Newton) above."""
    re = np.asarray(re, dtype=np.float64)
    return np.where(re < 1000.0, 24.0 / re * (1.0 + 0.15 * re**0.687), 0.44)


def ergun_pressure_gradient(eps, d, mu, rho, u):
    """Ergun (1952): dP/L = 150 mu U (1-eps)^2 / (eps^3 d^2) + 1.75 rho U^2 (1-eps) / (eps^3 d), U superficial."""
    return 150.0 * mu * u * (1.0 - eps) ** 2 / (eps**3 * d**2) + 1.75 * rho * u**2 * (1.0 - eps) / (eps**3 * d)


def ergun_beta(eps, r, mu, rho, dv):
    """Tsuji's Ergun branch from the bed's pressure drop: each of the bed's (1 - eps)/V spheres per unit
    volume takes V dP/L / (1 - eps) of Ergun's dP/L at U = eps dv; the drag eps V beta dv is eps of it, the
    pressure-gradient force V dP/L the rest (the 'model A' split, coupled_cases.md), so
    beta = dP/L / ((1 - eps) dv). At dv = 0 the Darcy term's limit, beta = 150 mu (1 - eps) / (eps^2 d^2)."""
    d = 2.0 * r
    with np.errstate(divide="ignore", invalid="ignore"):
        beta = ergun_pressure_gradient(eps, d, mu, rho, eps * dv) / ((1.0 - eps) * dv)
    return np.where(dv > 0, beta, 150.0 * mu * (1.0 - eps) / (eps**2 * d**2))


def wen_yu_beta(eps, r, mu, rho, dv):
    """Wen & Yu (1966) as in Tsuji et al. (1993): beta = 3 rho |dv| C_D eps^-2.7 / (8 r), Schiller-Naumann C_D.
    At dv = 0 the Stokes limit C_D |dv| -> 24 mu / (eps rho d): beta = 18 mu eps^-3.7 / d^2, i.e. the
    force eps V beta dv is Stokes' 3 pi mu d dv times eps^-2.7."""
    d = 2.0 * r
    with np.errstate(divide="ignore", invalid="ignore"):
        beta = 3.0 * rho * dv * schiller_naumann(reynolds(eps, r, mu, rho, dv)) * eps**-2.7 / (8.0 * r)
    return np.where(dv > 0, beta, 18.0 * mu * eps**-3.7 / d**2)


def di_felice_force(eps, r, mu, rho, dv):
    """Di Felice (1994): F = 0.5 C_D rho pi r^2 |dv| dv eps^(2 - chi), C_D = (0.63 + 4.8/sqrt(Re))^2 (Dallavalle),
    chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2), Re on the superficial slip."""
    re = reynolds(eps, r, mu, rho, dv)
    chi = 3.7 - 0.65 * np.exp(-((1.5 - np.log10(re)) ** 2) / 2.0)
    cd = (0.63 + 4.8 / np.sqrt(re)) ** 2
    return 0.5 * cd * rho * math.pi * r**2 * dv * dv * eps ** (2.0 - chi)


def sphere_volume(r):
    return 4.0 / 3.0 * math.pi * r**3


# --- Tsuji --------------------------------------------------------------------------------------

def test_particle_reynolds_is_superficial_slip_times_diameter_over_kinematic_viscosity(device):
    eps, r, mu, rho, dv = f32([0.4, 0.9, 1.0]), f32([5e-4, 2e-3, 0.05]), f32([1e-3, 1.8e-5, 1e-3]), \
        f32([1000.0, 1.2, 1000.0]), f32([0.1, 3.0, 2.0])
    _, _, re = drag_on(device, eps, r, mu, rho, dv)
    assert np.allclose(re, reynolds(eps, r, mu, rho, dv), rtol=RTOL, atol=0)
    assert re[2] == pytest.approx(2.0e5, rel=RTOL)  # a 10 cm stone at 2 m/s in water


def test_tsuji_ergun_branch_matches_the_ergun_pressure_drop(device):
    """eps <= 0.8: Ergun (1952) via Tsuji et al. (1993), over eps, radii, viscosities, densities, slips."""
    grid = np.meshgrid([0.36, 0.45, 0.6, 0.7, EPS_SWITCH], [5e-4, 2e-3, 0.05], [1e-3, 1.8e-5], [1000.0, 1.2],
                       [1e-3, 0.1, 2.0], indexing="ij")
    eps, r, mu, rho, dv = (f32(g.ravel()) for g in grid)
    beta, _, re = drag_on(device, eps, r, mu, rho, dv)
    assert re.min() < 1e-2 and re.max() > 1e5  # viscous- and inertia-dominated beds both
    assert np.allclose(beta, ergun_beta(eps, r, mu, rho, dv), rtol=RTOL, atol=0)


def test_tsuji_ergun_branch_reproduces_cfdem_ergun_test_pressure_drop(device):
    """CFDEMcoupling ErgunTest (coupled_cases.md): d = 1 mm, eps = 0.451, nu = 1.5e-4, rho_f = 10, L = 0.0156 m.
    Drag eps V beta dv over the bed's (1 - eps) L / V spheres per unit area is eps dP (the pressure-gradient
    force carries the rest): dP = L (1 - eps) beta dv, against the reference's 23.0 / 57.5 / 115.1 / 230.5 Pa
    (rounded and 0.35 % below the formula at the highest U, hence rel 5e-3)."""
    eps, r, rho, L = 0.451, 5e-4, 10.0, 0.0156
    u = np.array([0.002, 0.005, 0.01, 0.02])
    beta, _, _ = drag_on(device, eps, r, 1.5e-4 * rho, rho, u / eps)
    dp = L * (1.0 - f32(eps)) * beta * f32(u / eps)
    assert np.allclose(dp, [23.0, 57.5, 115.1, 230.5], rtol=5e-3)
    dp_ergun = L * ergun_pressure_gradient(f32(eps), 2.0 * f32(r), f32(1.5e-4 * rho), rho, f32(u / eps) * f32(eps))
    assert np.allclose(dp, dp_ergun, rtol=RTOL)


def wen_yu_cases(re_targets):
    """Dilute cases (eps > 0.8) in water and in air, each slip set to reach one of re_targets."""
    eps, r, air, re = (g.ravel() for g in np.meshgrid([ABOVE_SWITCH, 0.85, 0.9, 0.97, 1.0], [5e-4, 0.05],
                                                      [False, True], re_targets, indexing="ij"))
    mu = np.where(air, 1.8e-5, 1e-3)
    rho = np.where(air, 1.2, 1000.0)
    eps, r, mu, rho = f32(eps), f32(r), f32(mu), f32(rho)
    return eps, r, mu, rho, f32(re * mu / (rho * eps * 2.0 * r))


@pytest.mark.parametrize("re_targets, regime", [([0.05, 1.0, 20.0, 300.0, 990.0], "Schiller-Naumann"),
                                                ([1010.0, 5e3, 1e5, 1e6], "Newton, C_D = 0.44")])
def test_tsuji_wen_yu_branch(device, re_targets, regime):
    """eps > 0.8: Wen & Yu (1966) with Schiller & Naumann's C_D below Re = 1000 and C_D = 0.44 above."""
    eps, r, mu, rho, dv = wen_yu_cases(re_targets)
    beta, _, re = drag_on(device, eps, r, mu, rho, dv)
    assert (np.all(re < 1000.0) if regime == "Schiller-Naumann" else np.all(re > 1000.0)), regime
    assert np.allclose(beta, wen_yu_beta(eps, r, mu, rho, dv), rtol=RTOL, atol=0)


def test_tsuji_wen_yu_at_eps_one_is_the_single_sphere_drag(device):
    """eps -> 1 (coupled_cases.md): eps V beta dv = 0.5 rho C_D (pi d^2/4) |dv| dv, the isolated sphere."""
    r, mu, rho = 5e-5, 1e-4, 10.0  # the CFDEM settling test's sphere and fluid, Re 0.1 to 100
    dv = f32([0.01, 0.137, 1.0, 10.0])
    beta, _, re = drag_on(device, 1.0, r, mu, rho, dv)
    single = 0.5 * rho * schiller_naumann(re) * math.pi * (2 * f32(r)) ** 2 / 4.0 * dv**2
    assert np.allclose(sphere_volume(f32(r)) * beta * dv, single, rtol=RTOL)


def test_tsuji_stokes_limit_is_finite_in_both_branches(device):
    """dv = 0 gives the analytic Stokes limits: Ergun's Darcy term 150 mu (1-eps)/(eps^2 d^2) (Ergun 1952),
    and Wen-Yu's 18 mu eps^-3.7 / d^2 (C_D = 24/Re, Schiller-Naumann); a tiny slip approaches them."""
    eps = f32([0.4, 0.6, EPS_SWITCH, ABOVE_SWITCH, 0.9, 1.0])
    r, mu, rho = f32(1e-3), f32(1e-3), f32(1000.0)
    d = 2.0 * r
    limit = np.where(eps <= EPS_SWITCH, 150.0 * mu * (1.0 - eps) / (eps**2 * d**2), 18.0 * mu * eps**-3.7 / d**2)
    beta0, _, _ = drag_on(device, eps, r, mu, rho, 0.0)
    assert np.all(np.isfinite(beta0))
    assert np.allclose(beta0, limit, rtol=RTOL, atol=0)
    beta_tiny, _, re = drag_on(device, eps, r, mu, rho, 1e-9)
    assert re.max() < 1e-5
    assert np.allclose(beta_tiny, limit, rtol=1e-4, atol=0)  # Re^0.687 = 4e-4 at most: 0.15 x that < 1e-4


def test_tsuji_switch_at_eps_0_8_and_its_jump(device):
    """The switch at eps = 0.8 (Tsuji et al. 1993): 0.8 is Ergun, the next float32 up is Wen-Yu. The two
    branches do not meet there: the jump beta(0.8+)/beta(0.8) equals the hand ratio Wen-Yu/Ergun at 0.8,
    a function of Re alone: 18 * 0.8^-3.7 / (150 * 0.2 / 0.64) = 0.877 in the Stokes limit, up to 0.987
    near Re = 4, down to 0.271 just above Re = 1000 and 0.33 * 0.8^-2.7 / (1.75 / 0.8) = 0.276 when inertia
    dominates (C_D = 0.44). The dilute side is always the lower."""
    r, mu, rho = f32(1e-3), f32(1e-3), f32(1000.0)
    re_target = np.array([0.0, 1e-2, 1.0, 4.2, 30.0, 100.0, 990.0, 1010.0, 1e4, 1e6])
    dv = f32(re_target * mu / (rho * 0.8 * 2.0 * r))
    ergun, _, _ = drag_on(device, EPS_SWITCH, r, mu, rho, dv)
    wen_yu, _, re = drag_on(device, ABOVE_SWITCH, r, mu, rho, dv)
    e = f32(EPS_SWITCH)
    assert np.allclose(ergun, ergun_beta(e, r, mu, rho, dv), rtol=RTOL, atol=0)
    assert np.allclose(wen_yu, wen_yu_beta(f32(ABOVE_SWITCH), r, mu, rho, dv), rtol=RTOL, atol=0)
    hand_jump = wen_yu_beta(e, r, mu, rho, dv) / ergun_beta(e, r, mu, rho, dv)
    jump = wen_yu / ergun
    for target, x, a, b in zip(re_target, re, jump, hand_jump):
        print(f"Re {target:9.3g} (kernel {x:11.5g}): beta(0.8+)/beta(0.8) = {a:.6f}, hand {b:.6f}")
    # one float32 ulp of eps moves the hand ratio by 3.7 x 6e-8 at most: the tolerance stays RTOL
    assert np.allclose(jump, hand_jump, rtol=RTOL, atol=0)
    assert hand_jump[0] == pytest.approx(18.0 * 0.8**-3.7 / (150.0 * 0.2 / 0.64), rel=1e-6)  # 0.8768
    assert hand_jump[-1] == pytest.approx(0.33 * 0.8**-2.7 / (1.75 / 0.8), rel=2e-3)  # 0.2756, viscous 0.1 %
    assert np.all(jump < 0.99)  # a real discontinuity at every Re, the dilute side always the lower
    assert hand_jump[3] == pytest.approx(0.9874, abs=1e-4)  # its largest value, the smallest jump


# --- Di Felice ----------------------------------------------------------------------------------

def test_di_felice_beta_is_its_force_over_eps_v_dv(device):
    """Di Felice (1994) across Re 0.1 to 1e4 (chi's dip near Re = 30 included), water and air, dense and dilute."""
    re_target = np.array([0.1, 1.0, 31.6, 300.0, 1e4])
    eps, r, air, re_t = (g.ravel() for g in np.meshgrid([0.4, 0.8, 0.95, 1.0], [5e-4, 0.05], [False, True],
                                                        re_target, indexing="ij"))
    mu, rho = f32(np.where(air, 1.8e-5, 1e-3)), f32(np.where(air, 1.2, 1000.0))
    eps, r = f32(eps), f32(r)
    dv = f32(re_t * mu / (rho * eps * 2.0 * r))
    _, beta, re = drag_on(device, eps, r, mu, rho, dv)
    assert np.allclose(re, re_t, rtol=1e-5)
    expect = di_felice_force(eps, r, mu, rho, dv) / (eps * sphere_volume(r) * dv)
    assert np.allclose(beta, expect, rtol=RTOL, atol=0)


def test_di_felice_slip_to_zero_limit(device):
    """dv -> 0: C_D |dv| -> 4.8^2 mu / (eps rho d) and chi -> 3.7, so beta -> 0.5 * 23.04 mu pi r^2
    eps^-1.7 / (eps rho d) / (eps V) = 17.28 mu eps^-3.7 / d^2 (Di Felice 1994, Dallavalle's C_D), the
    force eps V beta dv = 0.96 times Stokes' 3 pi mu d dv times eps^-2.7."""
    eps = f32([0.4, 0.8, 0.9, 1.0])
    r, mu, rho = f32(1e-3), f32(1e-3), f32(1000.0)
    limit = 0.5 * 4.8**2 * mu / (eps * rho * 2 * r) * rho * math.pi * r**2 * eps**-1.7 / (eps * sphere_volume(r))
    assert np.allclose(limit, 17.28 * mu * eps**-3.7 / (2 * r) ** 2, rtol=1e-12)
    _, beta0, _ = drag_on(device, eps, r, mu, rho, 0.0)
    assert np.all(np.isfinite(beta0))
    assert np.allclose(beta0, limit, rtol=RTOL, atol=0)
    _, beta_small, _ = drag_on(device, eps, r, mu, rho, 1e-8)  # Re 1.6e-5 to 2e-5
    expect = di_felice_force(eps, r, mu, rho, f32(1e-8)) / (eps * sphere_volume(r) * f32(1e-8))
    assert np.allclose(beta_small, expect, rtol=RTOL, atol=0)
    assert np.allclose(beta_small, limit, rtol=1e-2) and np.all(beta_small > limit)  # 0.63 sqrt(Re) / 4.8 ~ 6e-4


# --- force, porosity, kernel --------------------------------------------------------------------

def test_drag_force_is_eps_v_beta_times_the_slip(device):
    """F_d = eps V beta (v_f - v_p) (Tsuji et al. 1993, coupled_cases.md): along the slip, of magnitude
    eps V beta |slip|."""
    rng = np.random.default_rng(7)
    n = 16
    beta = f32(10.0 ** rng.uniform(2, 7, n))
    eps = f32(rng.uniform(0.35, 1.0, n))
    volume = f32(sphere_volume(10.0 ** rng.uniform(-4, -1, n)))
    v_f, v_p = f32(rng.normal(0, 1, (n, 3))), f32(rng.normal(0, 1, (n, 3)))
    v_p[0] = v_f[0]  # no slip, no force
    out = wp.zeros(n, dtype=wp.vec3, device=device)
    ins = [wp.array(x.astype(np.float32), device=device) for x in (beta, eps, volume)]
    ins += [wp.array(v.astype(np.float32), dtype=wp.vec3, device=device) for v in (v_f, v_p)]
    wp.launch(eval_drag_force, dim=n, inputs=ins, outputs=[out], device=device)
    force = out.numpy().astype(np.float64)
    slip = v_f - v_p
    assert np.all(force[0] == 0.0)
    scale = (eps * volume * beta)[:, None]
    assert np.allclose(force, scale * slip, rtol=RTOL, atol=RTOL * np.abs(scale * slip).max(axis=1, keepdims=True))
    mag = np.linalg.norm(force[1:], axis=1)
    assert np.allclose(mag, scale[1:, 0] * np.linalg.norm(slip[1:], axis=1), rtol=RTOL)
    assert np.allclose(np.sum(force[1:] * slip[1:], axis=1) / (mag * np.linalg.norm(slip[1:], axis=1)), 1.0,
                       atol=1e-6)  # drags the sphere along the fluid's relative velocity


def test_porosity_from_solid_is_clamped_to_eps_min_and_one(device):
    eps_min = 0.3
    solid = f32([-0.2, -1e-6, 0.0, 0.25, 0.5, 0.7, 0.7 + 1e-6, 0.9, 1.0, 1.4])
    eps = wp.zeros(len(solid), dtype=float, device=device)
    wp.launch(eval_porosity, dim=len(solid), inputs=[wp.array(solid.astype(np.float32), device=device), eps_min],
              outputs=[eps], device=device)
    eps = eps.numpy().astype(np.float64)
    expect = np.minimum(np.maximum(1.0 - solid, f32(eps_min)), 1.0)
    assert np.allclose(eps, expect, rtol=0, atol=1e-7)
    assert np.all(eps[:3] == 1.0)  # no solid, or the negative round-off of an empty kernel sum
    assert np.all(eps[6:] == np.float32(eps_min))  # at, beyond, and far beyond a full cell
    assert np.allclose(eps[3:6], [0.75, 0.5, 0.3], atol=1e-7)


def weight_on(device, h, r):
    r2 = wp.array((np.asarray(r, dtype=np.float64) ** 2).astype(np.float32), device=device)
    w = wp.zeros(r2.shape[0], dtype=float, device=device)
    wp.launch(eval_weight, dim=r2.shape[0], inputs=[wendland.kernel_constants(h), r2], outputs=[w], device=device)
    return w.numpy().astype(np.float64)


def wendland_c2(h, r):
    """Wendland (1995) C2 in 3-D: W = 21/(2 pi h^3) (1 - q)^4 (4q + 1), q = r/h < 1, zero beyond."""
    q = np.asarray(r, dtype=np.float64) / h
    return np.where(q < 1.0, 21.0 / (2.0 * math.pi * h**3) * (1.0 - q) ** 4 * (4.0 * q + 1.0), 0.0)


def test_coupling_weight_values(device):
    """The coupling's weight: the Wendland kernel of the coupling support at a squared distance."""
    h = 0.004  # two DEM diameters of 2 mm
    w = weight_on(device, h, [0.0, 0.5 * h, 0.9 * h, h, 1.01 * h, 3.0 * h])
    peak = 21.0 / (2.0 * math.pi * h**3)
    assert w[0] == pytest.approx(peak, rel=RTOL)
    assert w[1] == pytest.approx(peak * 0.5**4 * 3.0, rel=RTOL)  # (1 - 1/2)^4 (4/2 + 1) = 3/16
    assert w[2] == pytest.approx(wendland_c2(h, 0.9 * h), rel=1e-4)  # 1 - q = 0.1 amplifies the rounding of q
    assert np.all(w[3:] == 0.0)  # r2 >= h^2: outside the support
    r = np.linspace(0.0, 0.999 * h, 200)
    assert np.allclose(weight_on(device, h, r), wendland_c2(h, r), rtol=2e-3, atol=RTOL * peak)


def test_coupling_weight_integrates_to_one_over_its_support(device):
    # 4 pi int_0^h r^2 W(r) dr = 1, midpoint rule on 4000 shells (quadrature error ~1e-7)
    for h in (0.004, 0.05):
        edges = np.linspace(0.0, h, 4001)
        r = 0.5 * (edges[1:] + edges[:-1])
        integral = np.sum(4.0 * math.pi * r**2 * weight_on(device, h, r) * np.diff(edges))
        assert integral == pytest.approx(1.0, rel=1e-5)
