"""Fixed packed bed with imposed through-flow (item 2): the pressure drop within 5% of Ergun (1952)
for the five superficial velocities of CFDEMcoupling's ErgunTest (0.002, 0.005, 0.01, 0.0145 (the
stated minimum fluidisation), 0.02 m/s).

Each run drives the fluid with a body force f near the one Ergun's law gives for the target
velocity and measures the superficial velocity U = eps <v> it reaches. In steady state the drag
on the spheres, eps V dP/L per unit bed volume, carries the whole driving force M_f f, so the
imposed pressure gradient is dP/L = M_f f / (eps V_box); the metric compares it with Ergun's
dP/L at the measured U and the bed's measured porosity.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.case import load

from ...metrics import CaseResult, Metric, ValidationCase
from ...runs import figure, run, series, shareable, variant

HERE = Path(__file__).parent
VELOCITIES = (0.002, 0.005, 0.01, 0.0145, 0.02)  # m/s


def ergun(U: float, eps: float, d: float, mu: float, rho: float) -> float:
    """Ergun pressure gradient dP/L (Pa/m) at superficial velocity U (m/s)."""
    return 150 * mu * U * (1 - eps) ** 2 / (eps**3 * d**2) + 1.75 * rho * U**2 * (1 - eps) / (eps**3 * d)


@shareable("work")
def measure(case, device: str, work: Path, U: float, engine: str) -> dict:
    d = 2 * case.dem.spheres[0].radius
    mu, rho = case.physics.viscosity, case.physics.density
    eps0 = 1 - np.pi / 6
    f = ergun(U, eps0, d, mu, rho) / rho
    c = variant(case, physics={"gravity": (f, 0.0, 0.0)}, dem={"engine": engine})
    from sphdem.couplers.simulation import CoupledSimulation

    sim = CoupledSimulation(c, device, work / f"U{U:g}_{engine}")
    try:
        sim.advance(c.run.end_time)
        s = sim.solver
        fluid = s.state.kind.numpy() == ParticleKind.FLUID
        eps = s.state.eps.numpy()[fluid].astype(float)
        v = s.state.v.numpy()[fluid][:, 0].astype(float)
        fluid_mass = s.params.mass * int(fluid.sum())
    finally:
        sim.close()
    box = np.prod(np.subtract(c.domain.max, c.domain.min))
    U_sim = float(np.mean(eps) * np.mean(v))
    return {"target": U, "U": U_sim, "eps": float(np.mean(eps)),
            "dPdL_imposed": fluid_mass * f / (float(np.mean(eps)) * box),
            "dPdL_ergun": ergun(U_sim, float(np.mean(eps)), d, mu, rho)}


def run_case(quick: bool, device: str, work: Path, engine: str = "warp_dem") -> CaseResult:
    case = load(HERE / "case.toml")
    res = CaseResult()
    rows = [measure(case, device, work, U, engine) for U in VELOCITIES]
    for r in rows:
        res.metrics.append(Metric(f"dP/L at U = {r['U']:.4g} m/s (target {r['target']:g})", r["dPdL_imposed"],
                                  r["dPdL_ergun"], 0.05, "Pa/m",
                                  source=f"Ergun (1952) at the bed's porosity {r['eps']:.3f}"))
    L = 0.0156  # ErgunTest bed length, for the pressure drop in Pa
    plt = figure()
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    Us = np.linspace(0, 0.022, 50)
    eps = rows[0]["eps"]
    d, mu, rho = 2 * case.dem.spheres[0].radius, case.physics.viscosity, case.physics.density
    ax.plot(Us, [ergun(u, eps, d, mu, rho) * L for u in Us], "k-", label=f"Ergun, eps = {eps:.3f}")
    ax.plot([r["U"] for r in rows], [r["dPdL_imposed"] * L for r in rows], "o", label=f"sphdem ({engine})")
    ax.set(xlabel="superficial velocity U [m/s]", ylabel="pressure drop over 15.6 mm [Pa]")
    ax.legend()
    fig.tight_layout()
    png = work / f"ergun_{engine}.png"
    fig.savefig(png, dpi=90)
    plt.close(fig)
    res.plots.append(("pressure drop of a packed bed", png))
    res.notes.append("ErgunTest (eps = 0.451): 23.0 / 57.5 / 115.1 / 230.5 Pa at U = 0.002 / 0.005 / 0.01 / 0.02 m/s; "
                     "this lattice bed has eps = 0.476, so Ergun is evaluated at the measured porosity")
    return res


CASE = ValidationCase("coupled_ergun", "SPH-DEM: packed bed pressure drop vs Ergun", run_case)
