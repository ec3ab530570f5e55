"""GPU time per step of the coupled step for several thread splits of the coupler's sums.

    python tools/split_sweep.py overflow --case CASE.toml --configs "default 1,1 25,8"
    python tools/split_sweep.py coupled --configs "default 1,1 2,2"

A config ``S,D[,F]`` splits the coupler's sums per fluid particle over the spheres (porosity, drag
reaction) into S threads, each sphere's porosity into D and, given, each sphere's sums over the
fluid (fluid averages, pressure share) into F (:mod:`sphdem.adapters.neighbours.split`);
``default`` keeps what the coupler chooses. One simulation per case, re-split between
configurations, plain launches (no CUDA graph, so the kernels are timed apart). Prints one table:
config, wall and GPU ms per step, and the GPU ms of the pass and of the split sums. A development
tool for choosing the splits; the figures that docs/performance.md records come from ``sphdem bench``.
"""
from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import warp as wp

sys.path.insert(0, str(Path(__file__).parent))
from profile_kernels import profile  # noqa: E402

SUMS = {"pass": ("interact",), "solid": ("fluid_solid_rows", "porosity_from_rows"),
        "reaction": ("reaction_rows", "reaction_from_rows"), "shepard": ("smooth_porosity",),
        "dem_solid": ("sphere_solid_rows",), "fluid_rows": ("fluid_rows",), "pressure_rows": ("pressure_rows",)}


def simulation(a, work: Path):
    from sphdem.benches.coupled import bed_case
    from sphdem.case import load
    from sphdem.couplers.simulation import CoupledSimulation
    from sphdem.validation.runs import variant

    if a.what == "coupled":
        case = bed_case(a.dp or 0.0058, 50_000, "warp_dem", 1, graph=False)
    else:
        case = variant(load(a.case), coupling={"settle_time": 0.0, "sph_steps_per_exchange": 1, "cuda_graph": False})
    sim = CoupledSimulation(case, a.device, work / "run")
    sim.solver.end_steps_at(math.inf)
    return sim


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["coupled", "overflow"])
    ap.add_argument("--case", default=None)
    ap.add_argument("--dp", type=float, default=None)
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--configs", default="default")
    a = ap.parse_args()
    wp.init()
    work = Path(tempfile.mkdtemp(prefix="sphdem-sweep-"))
    sim = simulation(a, work)
    c = sim.coupler
    default = (c.threads_over_spheres, c.threads_per_dem, c.threads_per_sphere)
    label = a.case and Path(a.case).stem or a.what
    print(f"{label}: {sim.solver.n} SPH + {sim.dem.n} DEM, default split {','.join(map(str, default))}")
    print(f"{'config':>14} {'wall':>7} {'GPU':>7} " + " ".join(f"{k:>9}" for k in SUMS))
    try:
        for config in a.configs.split():
            split = default if config == "default" else [int(t) for t in config.split(",")]
            c.split_point_sums(*split[:2])
            c.split_sphere_sums(split[2] if len(split) > 2 else default[2])
            results, wall = profile(sim.stepper.interval, a.steps, a.device)
            total = defaultdict(float)
            for r in results:
                total[r.name] += r.elapsed / a.steps
            gpu = sum(total.values())
            part = {k: sum(t for n, t in total.items() if any(m in n for m in names)) for k, names in SUMS.items()}
            print(f"{config:>14} {wall:>7.3f} {gpu:>7.3f} " + " ".join(f"{part[k]:>9.4f}" for k in SUMS), flush=True)
    finally:
        sim.close()
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
