"""Submerged bed at rest (item 3): the fluid force on the spheres equals their buoyancy
rho_f g sum V within 2%, and the water stays at rest (rms speed below 2% of sqrt(g H)).

The water laid inside the bed needs time to find its rest (the bed's pore water rearranges, and
draws in the water its whole-particle tiling missed). The full case relaxes 0.5 s and holds the
2% tolerance (CPU: force -1.13%, rms speed 0.34%); the quick CI run relaxes 0.2 s and states 4%
(+1.26%, 0.57%; with 0.3 s +1.25%, 1.03%).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from sphdem.adapters.dem_build import build_particles
from sphdem.case import load

from ...metrics import CaseResult, Metric, ValidationCase
from ...runs import figure, run, series, variant

HERE = Path(__file__).parent


def run_case(quick: bool, device: str, work: Path, engine: str = "warp_dem") -> CaseResult:
    case = variant(load(HERE / "case.toml"), dem={"engine": engine})
    if not quick:
        case = variant(case, run={"end_time": 0.5}, coupling={"settle_time": 0.5})
    out = run(case, work, device, name=f"buoyancy_{engine}")
    return evaluate(case, out, work, engine)


def evaluate(case, out: Path, work: Path, engine: str) -> CaseResult:
    s = series(out)
    t = s["time"]
    late = t >= 0.5 * t[-1]
    parts = build_particles(case.dem, engine)
    g = -case.physics.gravity[2]
    buoyancy = case.physics.density * g * float(np.sum(4 / 3 * math.pi * parts.radius**3))
    force = float(np.mean(s["fluid_force_z"][late]))
    depth = max(b.max[2] for b in case.fluid)
    fluid_mass = case.physics.density * float(np.prod(np.subtract(case.fluid[1].max, case.fluid[1].min)))
    fluid_mass += case.physics.density * case.fluid[0].porosity * float(np.prod(np.subtract(case.fluid[0].max,
                                                                                        case.fluid[0].min)))
    v_rms = float(np.sqrt(2 * s["kinetic_energy"][late].max() / fluid_mass))
    res = CaseResult()
    tolerance = 0.04 if case.coupling.settle_time < 0.5 else 0.02
    res.metrics.append(Metric("fluid force on the bed (vertical), mean of the last half", force, buoyancy, tolerance,
                              "N", source="buoyancy rho_f g sum V"))
    res.metrics.append(Metric("fluid rms speed, largest in the last half / sqrt(g H)", v_rms / math.sqrt(g * depth),
                              0.0, 0.02, relative=False, kind="max", source="water at rest"))
    plt = figure()
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    ax[0].plot(t, s["fluid_force_z"], label=f"sphdem ({engine})")
    ax[0].axhline(buoyancy, color="k", ls="--", label="rho_f g sum V")
    ax[0].set(xlabel="t [s]", ylabel="vertical fluid force on the bed [N]")
    ax[0].legend()
    ax[1].semilogy(t[1:], np.maximum(s["kinetic_energy"][1:], 1e-16))
    ax[1].set(xlabel="t [s]", ylabel="fluid kinetic energy [J]")
    fig.tight_layout()
    png = work / f"buoyancy_{engine}.png"
    fig.savefig(png, dpi=90)
    plt.close(fig)
    res.plots.append(("force on the bed and fluid kinetic energy", png))
    res.notes.append(f"{parts.n} spheres of d = {2 * parts.radius[0]:g} m; the fluid first relaxes for "
                     f"{case.coupling.settle_time:g} s around the fixed bed")
    return res


CASE = ValidationCase("coupled_buoyancy", "SPH-DEM: submerged bed at rest, force = buoyancy", run_case)
