"""Coupling laws as Warp functions (SI units), unit-tested from Python.

Drag is written as a momentum-exchange coefficient beta (kg/(m^3 s)) with the force on a
DEM sphere of radius r, volume V, in fluid of porosity eps:  F_d = eps V beta (v_f - v_p)
(Tsuji et al. 1993 form, as in the seed; ../shared/reference/coupled_cases.md). A drag law is
chosen by name ([coupling].drag) from the registry in :mod:`.drag`; the coupling's averages weigh
with the SPH solver's Wendland kernel (:mod:`sphdem.adapters.neighbours.wendland`) of the coupling
support.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})

#: porosity at which Tsuji's drag switches from Ergun to Wen-Yu
ERGUN_LIMIT = wp.constant(0.8)


@wp.func
def porosity_from_solid(solid: float, eps_min: float):
    """Porosity 1 - (kernel-averaged solid fraction), kept within [eps_min, 1]."""
    return wp.clamp(1.0 - solid, eps_min, 1.0)


@wp.func
def particle_reynolds(eps: float, rho_f: float, dv: float, r: float, mu: float):
    """Re = eps rho_f |v_f - v_p| 2r / mu (dimensionless)."""
    return eps * rho_f * dv * 2.0 * r / mu


@wp.func
def tsuji_beta(eps: float, r: float, mu: float, rho_f: float, dv: float):
    """Tsuji et al. (1993) momentum exchange coefficient, kg/(m^3 s).

    eps <= 0.8 (Ergun): beta = [150 (1-eps) mu / (2r) + 1.75 rho_f eps |dv|] / (2 r eps^2);
    eps > 0.8 (Wen-Yu): beta = 3 rho_f |dv| C_D eps^-2.7 / (8 r), C_D from Re = eps rho_f |dv| 2r/mu.
    The Stokes limit of |dv| C_D is taken analytically, so beta stays finite as dv -> 0.
    """
    if eps <= ERGUN_LIMIT:
        return (150.0 * (1.0 - eps) * mu / (2.0 * r) + 1.75 * rho_f * eps * dv) / (2.0 * r * eps * eps)
    re = particle_reynolds(eps, rho_f, dv, r, mu)
    # |dv| C_D = 24 mu / (eps rho_f 2r) (1 + 0.15 Re^0.687) for Re < 1000
    dv_cd = 24.0 * mu / (eps * rho_f * 2.0 * r) * (1.0 + 0.15 * wp.pow(re, 0.687))
    if re >= 1000.0:
        dv_cd = 0.44 * dv
    return 3.0 * rho_f * dv_cd * wp.pow(eps, -2.7) / (8.0 * r)


@wp.func
def di_felice_beta(eps: float, r: float, mu: float, rho_f: float, dv: float):
    """Di Felice (1994): single-sphere drag times eps^(2 - chi), as beta (kg/(m^3 s)).

    F = 0.5 C_D rho_f pi r^2 |dv| dv eps^(2-chi), chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2),
    C_D = (0.63 + 4.8 / sqrt(Re))^2; beta = F / (eps V dv).
    """
    re = wp.max(particle_reynolds(eps, rho_f, dv, r, mu), 1.0e-12)
    lg = wp.log(re) / wp.log(10.0)
    chi = 3.7 - 0.65 * wp.exp(-0.5 * (1.5 - lg) * (1.5 - lg))
    # |dv| C_D with C_D = (0.63 + 4.8/sqrt(Re))^2, finite as dv -> 0
    s = wp.sqrt(eps * rho_f * 2.0 * r / mu)
    root = 0.63 * wp.sqrt(dv) + 4.8 / s
    dv_cd = root * root
    volume = 4.0 / 3.0 * wp.pi * r * r * r
    return 0.5 * dv_cd * rho_f * wp.pi * r * r * wp.pow(eps, 2.0 - chi) / (eps * volume)


@wp.func
def drag_force(beta: float, eps: float, volume: float, v_fluid: wp.vec3, v_particle: wp.vec3):
    """F_d = eps V beta (v_f - v_p), N."""
    return (eps * volume * beta) * (v_fluid - v_particle)
