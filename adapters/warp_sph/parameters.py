"""Derived SPH constants: sound speed, EOS stiffness, particle mass, time-step limits.

Kept apart from the kernels so that the case check (a fixed dt above the stability limit
is refused) and the solver use the same numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sphdem.errors import CaseError

#: the least extent of a periodic axis, in kernel supports: each neighbour then has one image
#: within the support (adapters/neighbours/cells.py)
PERIODIC_SUPPORTS = 2.0


@dataclass(frozen=True)
class SphParameters:
    dp: float  #: particle spacing, m
    support: float  #: kernel support h (W = 0 for r >= h), m
    rho0: float  #: reference density, kg/m^3
    mass: float  #: particle mass rho0 dp^3, kg
    nu: float  #: kinematic viscosity mu/rho0, m^2/s
    gravity: tuple  #: m/s^2
    max_velocity: float  #: expected maximum speed, m/s
    c0: float  #: numerical speed of sound, m/s
    gamma: float  #: Tait exponent
    B: float  #: Tait stiffness c0^2 rho0 / gamma, Pa
    dt_limit: float  #: stability limit at the design speed, s
    dt_limit_terms: dict  #: the individual limits (CFL, force, viscous), s

    @property
    def mach(self) -> float:
        return self.max_velocity / self.c0

    def summary(self) -> str:
        return (f"dp = {self.dp:g} m, support = {self.support:g} m, c0 = {self.c0:.4g} m/s "
                f"(design speed {self.max_velocity:.4g} m/s, Mach {self.mach:.3f}), B = {self.B:.4g} Pa, "
                f"stability limit dt = {self.dt_limit:.4g} s")


def wall_layers(sph) -> int:
    """Boundary layers: as given, else enough that a fluid particle at dp/2 sees a full support."""
    return sph.wall_layers or int(math.ceil(sph.support_factor))


def fluid_height(case) -> float:
    """Height of the fluid column along gravity: top of the highest box minus lowest fluid point."""
    g = np.asarray(case.physics.gravity, dtype=float)
    gn = float(np.linalg.norm(g))
    if gn == 0 or "xyz"[int(np.argmax(np.abs(g)))] in case.domain.periodic:
        return 0.0  # a body force along a periodic axis drives a flow; it holds up no column
    down = g / gn
    lows, highs = [], []
    for b in case.fluid:
        corners = np.array([[x, y, z] for x in (b.min[0], b.max[0]) for y in (b.min[1], b.max[1])
                            for z in (b.min[2], b.max[2])])
        depth = corners @ down
        lows.append(depth.max())
        highs.append(depth.min())
    return float(max(lows) - min(highs))


def stability_limit(sph, support: float, c0: float, speed: float, accel: float, nu: float) -> dict:
    """Time-step limits (s) of explicit WCSPH for smoothing length support/2.

    CFL (acoustic): cfl h_s / (c0 + speed); force: cfl sqrt(h_s / |a|);
    viscous (Morris et al. 1997): 0.125 h_s^2 / nu.
    """
    hs = 0.5 * support
    out = {"cfl": sph.cfl * hs / (c0 + speed)}
    if accel > 0:
        out["force"] = sph.cfl * math.sqrt(hs / accel)
    if nu > 0:
        out["viscous"] = 0.125 * hs * hs / nu
    return out


def derive(case) -> SphParameters:
    """All derived SPH constants of ``case``; CaseError for impossible combinations."""
    sph, phys = case.sph, case.physics
    support = sph.support
    g = float(np.linalg.norm(phys.gravity))
    # the design speed is at least the free-fall speed of the column, so a fluid at rest is
    # compressed by at most g H / c0^2 = mach^2 / 2 (0.5 % at Mach 0.1)
    free_fall = math.sqrt(2.0 * g * fluid_height(case))
    vmax = max(sph.max_velocity, free_fall)
    if vmax <= 0:
        raise CaseError("sph.max_velocity", "required (> 0) when there is no gravity to set it from sqrt(2 g H)")
    c0 = vmax / sph.mach
    nu = phys.viscosity / phys.density
    limits = stability_limit(sph, support, c0, vmax, g, nu)
    dt_limit = min(limits.values())
    if sph.dt > dt_limit:
        which = min(limits, key=limits.get)
        terms = ", ".join(f"{k} {v:.4g} s" for k, v in limits.items())
        raise CaseError("sph.dt", f"fixed dt = {sph.dt:g} s exceeds the stability limit {dt_limit:.4g} s "
                        f"({which}; limits: {terms}; c0 = {c0:.4g} m/s)")
    for axis in case.domain.periodic:
        k = "xyz".index(axis)
        length = case.domain.max[k] - case.domain.min[k]
        if length < PERIODIC_SUPPORTS * support * (1 - 1e-9):
            raise CaseError("domain.periodic", f"the {axis} extent {length:g} m must be at least two kernel "
                            f"supports ({PERIODIC_SUPPORTS * support:g} m) to be periodic")
        # The lattices that fill the extent meet their own images across the seam: off a whole
        # number of dp the seam holds a gap (or an overlap), a defect that seeds noise into a
        # flow that is otherwise the same along the axis (the dam break's front moved 0.6 %).
        cells = length / sph.dp
        if abs(cells - round(cells)) > 1e-3:
            raise CaseError("domain.periodic", f"the {axis} extent {length:g} m is {cells:.3f} dp; a periodic "
                            f"extent must be a whole number of dp, or particles meet their images across the "
                            f"seam {cells - round(cells):+.3f} dp off the lattice spacing")
    return SphParameters(
        dp=sph.dp, support=support, rho0=phys.density, mass=phys.density * sph.dp**3, nu=nu,
        gravity=tuple(phys.gravity), max_velocity=vmax, c0=c0, gamma=sph.eos_gamma,
        B=c0 * c0 * phys.density / sph.eos_gamma, dt_limit=dt_limit, dt_limit_terms=limits,
    )
