"""Hydrostatic tank: after settling, p on a vertical line within 2% of rho0 g (H - z) below the
top 2 dp, and the kinetic energy decaying."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sphdem.adapters.warp_sph.case import Probe
from sphdem.case import load

from ...metrics import CaseResult, Metric, ValidationCase
from ...runs import figure, run, series, variant

HERE = Path(__file__).parent
#: (quick, full) case files of the tank given as an stl wall (a box mesh filled on its outside)
STL_TANK = ("quick_stl.toml", "case_stl.toml")


def run_case(quick: bool, device: str, work: Path, files: tuple[str, str] = ("quick.toml", "case.toml")) -> CaseResult:
    case = load(HERE / files[0 if quick else 1])
    box = case.fluid[0]
    H, dp = box.max[2], case.sph.dp
    cx, cy = 0.5 * (box.min[0] + box.max[0]), 0.5 * (box.min[1] + box.max[1])
    heights = np.arange(dp, H - 2 * dp + 1e-9, max(2 * dp, (H - 3 * dp) / 8))
    probes = [Probe(name=f"p_{z:.4f}", type="pressure", point=(cx, cy, float(z))) for z in heights]
    out = run(variant(case, probes=probes), work, device)
    s = series(out)
    t = s["time"]
    late = t >= 0.8 * t[-1]  # settled: the last 20 % of the run, averaged over acoustic oscillation
    rho0, g = case.physics.density, -case.physics.gravity[2]
    res = CaseResult()
    sim, ref = [], []
    for z, pr in zip(heights, probes):
        p = float(np.mean(s[pr.name][late]))
        pref = rho0 * g * (H - z)
        sim.append(p)
        ref.append(pref)
        res.metrics.append(Metric(f"pressure at z = {z:.3f} m", p, pref, 0.02, "Pa",
                                  source="rho0 g (H - z), H = initial water depth"))
    ke = s["kinetic_energy"]
    ratio = float(np.mean(ke[late]) / ke.max())
    res.metrics.append(Metric("kinetic energy, mean of last 20% / peak", ratio, 0.0, 0.1, relative=False,
                              kind="max", source="decays at rest"))
    plt = figure()
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    ax[0].plot(ref, heights, "k-", label="rho0 g (H - z)")
    ax[0].plot(sim, heights, "o", label="SPH (time mean, last 20%)")
    ax[0].set(xlabel="pressure [Pa]", ylabel="z [m]")
    ax[0].legend()
    ax[1].semilogy(t[1:], ke[1:])
    ax[1].set(xlabel="t [s]", ylabel="fluid kinetic energy [J]")
    fig.tight_layout()
    png = work / "hydrostatic.png"
    fig.savefig(png, dpi=90)
    plt.close(fig)
    res.plots.append(("pressure profile and kinetic energy", png))
    res.notes.append(f"dp = {dp} m, H = {H} m, {case.sph.integrator} integrator, "
                     f"density diffusion {case.sph.density_diffusion}")
    return res


CASE = ValidationCase("hydrostatic", "hydrostatic tank: pressure profile and decay to rest", run_case)
