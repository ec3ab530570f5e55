"""A free bed fluidises at the velocity Ergun's drag gives (issue 5, item 2).

A bed of L = 24 mm (24 lattice layers of 1 mm spheres, porosity 1 - pi/6) rests on a distributor
floor in a periodic column of height H; the fluid is driven upwards by a body force f on all of
it. The total fluid force on the bed is then M_f f in steady state whatever the drag law
(momentum balance of the fluid), so each run sets f as a fraction R of the bed's buoyant weight
W: M_f f = R W, and the bed must lift off at R = 1.

Where the bed fluidises in velocity is the drag law's business. With the body force inside the
bed too, the clear fluid above it (H - L) holds a pressure rise rho_f f (H - L) that the bed gives
back, so the fluid in the pores is driven by rho_f f (1 + (H - L) / L) per unit volume; Ergun's
pressure gradient at the superficial velocity U must equal that. The reference U_mf solves it at
R = 1 (it is not the U_mf of a gravity-driven column, where only the pressure drives).

- R = 0.7 and 0.85: the bed stays on the floor; the superficial velocities U (averaged over the
  second half of each run), extrapolated linearly to R = 1, give the measured U_mf.
- R = 2: the bed lifts off and rises as the momentum balance says, (R - 1) W t^2 / (2 (M_bed + M_f)).

The porosity is smoothed (porosity_smoothing = "shepard"): without it the spheres' small contact
oscillations on the floor put pressure noise of +-4 % in density into the pores after 5 ms.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.case import load

from ...metrics import CaseResult, Metric, ValidationCase
from ...runs import shareable, variant
from ..coupled_ergun import ergun

HERE = Path(__file__).parent
RESTING = (0.7, 0.85)  #: fractions of the bed's buoyant weight carried by the fluid, bed at rest
LIFTING = 2.0
LIFT_TIME = 0.01  # s
SAMPLES = 8  # U is sampled at 8 times over a resting run and averaged over the last half
BED_HEIGHT = 0.024  # m, as in case.toml
POROSITY = 1.0 - np.pi / 6.0


def _state(sim):
    s = sim.solver
    fluid = s.state.kind.numpy() == ParticleKind.FLUID
    rho = s.state.rho.numpy()[fluid].astype(float)
    eps = s.state.eps.numpy()[fluid].astype(float)
    vz = s.state.v.numpy()[fluid][:, 2].astype(float)
    volume = s.params.mass * eps / rho  # the intrinsic volume m / rho each particle fills
    z_bed = float(sim.dem.positions().numpy()[:, 2].astype(float).mean())
    return s.params.mass * int(fluid.sum()), volume, vz, z_bed


def masses(case, device: str, work: Path) -> tuple[float, float, float]:
    """The bed's mass and buoyant weight, and the fluid's mass (kg, N, kg)."""
    from sphdem.adapters.dem_build import build_particles
    from sphdem.couplers.simulation import CoupledSimulation

    m_bed = float(build_particles(case.dem, case.dem.engine).mass.sum())
    probe = CoupledSimulation(case, device, work / "probe")
    try:
        m_fluid = _state(probe)[0]
    finally:
        probe.close()
    return m_bed, m_bed * abs(case.dem.gravity[2]), m_fluid


def run_once(case, device: str, work: Path, R: float, weight: float, m_fluid: float) -> dict:
    """One run with M_f f = R W: superficial velocity U (m/s) over its second half, bed rise (m)."""
    from sphdem.couplers.simulation import CoupledSimulation

    end = LIFT_TIME if R > 1.0 else case.run.end_time
    c = variant(case, physics={"gravity": (0.0, 0.0, R * weight / m_fluid)}, run={"end_time": end})
    box = float(np.prod(np.subtract(c.domain.max, c.domain.min)))
    sim = CoupledSimulation(c, device, work / f"R{R:g}")
    U = []
    try:
        z0 = _state(sim)[3]
        for k in range(1, SAMPLES + 1):
            sim.advance(end * k / SAMPLES)
            _, volume, vz, z1 = _state(sim)
            U.append(float((volume * vz).sum() / box))
    finally:
        sim.close()
    return {"R": R, "U": float(np.mean(U[SAMPLES // 2:])), "U_spread": float(np.ptp(U[SAMPLES // 2:])),
            "rise": z1 - z0, "t": end}


@shareable("work")
def fluidise(case, device: str, work: Path) -> dict:
    """The resting and lifting runs of `case`: measured and Ergun's U_mf (m/s), the runs, the lift's
    acceleration (m/s^2)."""
    work = Path(work)
    d = 2 * case.dem.spheres[0].radius
    mu, rho = case.physics.viscosity, case.physics.density
    height = case.domain.max[2] - case.domain.min[2]
    m_bed, weight, m_fluid = masses(case, device, work)
    rest = [run_once(case, device, work, R, weight, m_fluid) for R in RESTING]
    lift = run_once(case, device, work, LIFTING, weight, m_fluid)
    f_mf = weight / m_fluid
    drive = rho * f_mf * height / BED_HEIGHT  # Pa/m driving the pore fluid at R = 1
    u_mf_ergun = brentq(lambda U: ergun(U, POROSITY, d, mu, rho) - drive, 1e-6, 10.0)
    (R0, U0), (R1, U1) = [(r["R"], r["U"]) for r in rest]
    u_mf = U0 + (1.0 - R0) * (U1 - U0) / (R1 - R0)
    a = (LIFTING - 1.0) * weight / (m_bed + m_fluid)
    return {"u_mf": u_mf, "u_mf_ergun": u_mf_ergun, "rest": rest, "lift": lift, "a": a}


def run_case(quick: bool, device: str, work: Path) -> CaseResult:
    case = load(HERE / "case.toml")
    d = 2 * case.dem.spheres[0].radius
    f = fluidise(case, device, work)
    rest, lift = f["rest"], f["lift"]
    res = CaseResult()
    res.metrics += [
        # 10 %: the 2 mm coupling kernel smears the porosity over a support at each end of the bed
        Metric("minimum fluidisation velocity U_mf", f["u_mf"], f["u_mf_ergun"], 0.10, "m/s",
               source=f"Ergun (1952) at porosity {POROSITY:.3f}, driving rho_f f H / L at M_f f = W"),
        Metric(f"bed rise at {RESTING[-1]:g} W (stays on the floor)", abs(rest[-1]["rise"]), 0.05 * d, 0.0, "m",
               relative=False, kind="max", source="below U_mf the floor carries the rest of the weight"),
        Metric(f"bed rise at {LIFTING:g} W after {lift['t']:g} s", lift["rise"], 0.5 * f["a"] * lift["t"] ** 2, 0.10, "m",
               source="momentum balance of bed + fluid: (R - 1) W t^2 / (2 (M_bed + M_f))"),
    ]
    for r in rest + [lift]:
        res.notes.append(f"R = {r['R']:g} W: superficial velocity {r['U']:.5f} m/s (spread {r['U_spread']:.5f}), "
                         f"bed rise {r['rise'] * 1e3:+.4f} mm")
    res.notes.append(f"Ergun U_mf of this column at porosity {POROSITY:.3f}: {f['u_mf_ergun']:.5f} m/s; "
                     f"the reference's gravity-driven ErgunTest bed (porosity 0.451) fluidises near 0.0145 m/s")
    return res


CASE = ValidationCase("coupled_fluidisation", "SPH-DEM: free bed fluidises at Ergun's U_mf", run_case)
