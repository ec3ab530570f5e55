"""GPU time per step of the coupled and SPH steps for several thread splits of their sums.

    python tools/split_sweep.py overflow --case CASE.toml --configs "default 1,1,1/1 25,1,1/4"
    python tools/split_sweep.py coupled --configs "default 1,1,1/1 1,1,1/2"
    python tools/split_sweep.py sph --dp 0.0058 --configs "default /1 /2"

A config ``S,F,D/P`` splits the coupler's sums per fluid particle over the spheres into S threads,
its Shepard sum over F, each sphere's porosity over D, and the SPH pass over P threads per
particle (:mod:`sphdem.adapters.neighbours.split`); ``default`` keeps what the solver and the
coupler choose. One simulation per case, re-split between configurations, plain launches (no
CUDA graph, so the kernels are timed apart). Prints one table: config, wall and GPU ms per step,
and the GPU ms of the pass and of the coupler's split sums. A development tool for choosing the
splits; the figures that docs/performance.md records come from ``sphdem bench``.
"""
from __future__ import annotations

import argparse
import dataclasses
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
        "reaction": ("reaction_rows", "reaction_from_rows"), "shepard": ("shepard_rows", "shepard_from_rows"),
        "dem_solid": ("sphere_solid_rows",)}


def simulation(a, work: Path):
    from sphdem.case import load

    if a.what == "sph":
        from sphdem.adapters.warp_sph.solver import SphSolver
        from sphdem.benches.sph import CASE

        base = load(CASE)
        case = dataclasses.replace(base, sph=dataclasses.replace(base.sph, dp=a.dp or 0.0058, sort_skin=0.1,
                                                                 neighbour_search=a.neighbours))
        s = SphSolver(case, a.device, reach=3)
        s.end_steps_at(math.inf)
        return s, None, s.step
    from sphdem.benches.coupled import bed_case
    from sphdem.couplers.simulation import CoupledSimulation
    from sphdem.validation.runs import variant

    if a.what == "coupled":
        case = bed_case(a.dp or 0.0058, 50_000, "warp_dem", 1, graph=False)
    else:
        case = variant(load(a.case), coupling={"settle_time": 0.0, "sph_steps_per_exchange": 1, "cuda_graph": False})
    sim = CoupledSimulation(case, a.device, work / "run")
    sim.solver.end_steps_at(math.inf)
    return sim.solver, sim, sim.stepper.interval


def apply(config: str, solver, coupler, defaults) -> None:
    if config == "default":
        sums, pass_threads = defaults
    else:
        left, _, right = config.partition("/")
        sums = tuple(int(t) for t in left.split(",")) if left else defaults[0]
        pass_threads = int(right) if right else defaults[1]
    solver.split_pass(pass_threads)
    if coupler is not None:
        coupler.split_point_sums(*sums)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["sph", "coupled", "overflow"])
    ap.add_argument("--case", default=None)
    ap.add_argument("--dp", type=float, default=None)
    ap.add_argument("--neighbours", default="list", help="sph: [sph].neighbour_search")
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--configs", default="default")
    a = ap.parse_args()
    wp.init()
    work = Path(tempfile.mkdtemp(prefix="sphdem-sweep-"))
    solver, sim, step = simulation(a, work)
    c = sim.coupler if sim is not None else None
    defaults = ((c.threads_over_spheres, c.threads_over_fluid, c.threads_per_dem) if c else (), solver.pass_threads)
    label = a.case and Path(a.case).stem or a.what
    print(f"{label}: {solver.n} SPH" + (f" + {sim.dem.n} DEM" if sim else "") + f", default split "
          f"{','.join(map(str, defaults[0]))}/{defaults[1]}")
    print(f"{'config':>14} {'wall':>7} {'GPU':>7} " + " ".join(f"{k:>9}" for k in SUMS))
    try:
        for config in a.configs.split():
            apply(config, solver, c, defaults)
            results, wall = profile(step, a.steps, a.device)
            total = defaultdict(float)
            for r in results:
                total[r.name] += r.elapsed / a.steps
            gpu = sum(total.values())
            part = {k: sum(t for n, t in total.items() if any(f" {m}_" in n or f"_{m}" in n or f" {m}" in n
                                                                  for m in names)) for k, names in SUMS.items()}
            print(f"{config:>14} {wall:>7.3f} {gpu:>7.3f} " + " ".join(f"{part[k]:>9.4f}" for k in SUMS), flush=True)
    finally:
        if sim is not None:
            sim.close()
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
