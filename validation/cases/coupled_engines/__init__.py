"""LIGGGHTS and Warp DEM under the same coupled cases (item 5): settling, packed bed, free bed
fluidising (full set only) and submerged bed (full set only) give the same numbers within 2% on
either engine, the case files differing in [dem].engine only."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sphdem.case import load

from ...metrics import CaseResult, Metric, ValidationCase
from ...runs import run, series, variant
from ..coupled_buoyancy import HERE as BUOYANCY
from ..coupled_ergun import VELOCITIES, measure
from ..coupled_ergun import HERE as ERGUN
from ..coupled_fluidisation import HERE as FLUIDISATION
from ..coupled_fluidisation import LIFTING, fluidise
from ..coupled_settling import HERE as SETTLING

ENGINES = ("warp_dem", "liggghts")


def run_case(quick: bool, device: str, work: Path) -> CaseResult:
    res = CaseResult()
    # settling: the sphere's velocity history (from the DEM kinetic energy) on both engines
    settle = load(SETTLING / "case.toml")
    if quick:
        settle = variant(settle, run={"end_time": 0.03})
    v = {}
    for engine in ENGINES:
        s = series(run(variant(settle, dem={"engine": engine}), work, device, name=f"settling_{engine}"))
        v[engine] = np.sqrt(s["dem_kinetic_energy"])
    scale = float(v["warp_dem"].max())
    res.metrics.append(Metric("settling v(t), max |LIGGGHTS - Warp DEM| / v_max", float(np.max(np.abs(
        v["liggghts"] - v["warp_dem"])) / scale), 0.0, 0.02, relative=False, kind="max", source="engine agreement"))
    # packed bed: the superficial velocity reached under the same driving force
    ergun = load(ERGUN / "case.toml")
    for U in (VELOCITIES[:2] if quick else VELOCITIES):
        got = {engine: measure(ergun, device, work, U, engine)["U"] for engine in ENGINES}
        res.metrics.append(Metric(f"packed bed U at target {U:g} m/s, LIGGGHTS vs Warp DEM", got["liggghts"],
                                  got["warp_dem"], 0.02, "m/s", source="engine agreement"))
    if not quick:  # the full set only. Free bed: the minimum fluidisation velocity and the lifted bed's rise
        fl = {engine: fluidise(variant(load(FLUIDISATION / "case.toml"), dem={"engine": engine}), device,
                               work / f"fluidisation_{engine}") for engine in ENGINES}
        res.metrics.append(Metric("free bed U_mf, LIGGGHTS vs Warp DEM", fl["liggghts"]["u_mf"],
                                  fl["warp_dem"]["u_mf"], 0.02, "m/s", source="engine agreement"))
        res.metrics.append(Metric(f"free bed rise at {LIFTING:g} W, LIGGGHTS vs Warp DEM", fl["liggghts"]["lift"]["rise"],
                                  fl["warp_dem"]["lift"]["rise"], 0.02, "m", source="engine agreement"))
        # submerged bed: the fluid force on the resting bed
        bed = variant(load(BUOYANCY / "case.toml"), run={"end_time": 0.5}, coupling={"settle_time": 0.5})
        force = {}
        for engine in ENGINES:
            s = series(run(variant(bed, dem={"engine": engine}), work, device, name=f"buoyancy_{engine}"))
            late = s["time"] >= 0.5 * s["time"][-1]
            force[engine] = float(np.mean(s["fluid_force_z"][late]))
        res.metrics.append(Metric("submerged bed fluid force, LIGGGHTS vs Warp DEM", force["liggghts"],
                                  force["warp_dem"], 0.02, "N", source="engine agreement"))
    return res


CASE = ValidationCase("coupled_engines", "SPH-DEM: LIGGGHTS and Warp DEM give the same coupled results", run_case,
                      needs=("liggghts",))
