"""GPU time per kernel in one step of the benchmark cases (CUDA activity timing).

    python tools/profile_kernels.py sph [--dp 0.0034] [--reach 2] [--sort-skin 0.1] [--neighbours list]
    python tools/profile_kernels.py coupled [--dp 0.0058] [--graph off]
    python tools/profile_kernels.py overflow --case CASE.toml [--graph off] [--split 25,8]

Prints, per kernel or copy, the GPU time per step (ms), launches per step and share, sorted by
time, plus the sum and the wall time of the same steps. A development tool: the figures that
docs/performance.md records come from ``sphdem bench``.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import shutil
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import warp as wp


def profile(step, steps: int, device) -> tuple[list, float]:
    for _ in range(3):
        step()
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    wp.synchronize_device(device)
    wall = 1e3 * (time.perf_counter() - t0) / steps
    wp.timing_begin(cuda_filter=wp.TIMING_ALL)
    for _ in range(steps):
        step()
    results = wp.timing_end()
    return results, wall


def report(title: str, results, wall: float, steps: int) -> None:
    total = defaultdict(float)
    count = defaultdict(int)
    for r in results:
        name = r.name.split("(")[0][:60]
        total[name] += r.elapsed
        count[name] += 1
    gpu = sum(total.values()) / steps
    print(f"\n{title}: wall {wall:.3f} ms/step, GPU activity {gpu:.3f} ms/step")
    if not gpu:
        return
    print(f"{'ms/step':>9} {'launches':>8} {'share':>6}  activity")
    for name, t in sorted(total.items(), key=lambda kv: -kv[1])[:30]:
        print(f"{t / steps:>9.4f} {count[name] / steps:>8.1f} {100 * t / steps / gpu:>5.1f}%  {name}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["sph", "coupled", "overflow"])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--dp", type=float, default=None)
    ap.add_argument("--reach", type=int, default=2)
    ap.add_argument("--case", default=None)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--exchange", type=int, default=1, help="SPH steps per exchange (coupled, overflow)")
    ap.add_argument("--sort-skin", type=float, default=0.1, help="sph: [sph].sort_skin in dp")
    ap.add_argument("--neighbours", default="cells", help="sph: [sph].neighbour_search (cells, list)")
    ap.add_argument("--graph", default="off", choices=["off", "on"],
                    help="coupled, overflow: [coupling].cuda_graph (a graph's replay is one activity, so off splits "
                         "it into its kernels)")
    ap.add_argument("--split", default=None, help="coupled, overflow: threads per fluid particle and per sphere of "
                    "the coupler's sums over the spheres, e.g. 25,8 (default: the coupler's choice)")
    a = ap.parse_args()
    from sphdem.adapters.warp_sph.solver import SphSolver
    from sphdem.benches.sph import CASE
    from sphdem.case import load

    wp.init()
    work = Path(tempfile.mkdtemp(prefix="sphdem-profile-"))
    try:
        if a.what == "sph":
            base = load(CASE)
            case = dataclasses.replace(base, sph=dataclasses.replace(base.sph, dp=a.dp or 0.0034, sort_skin=a.sort_skin,
                                                                     neighbour_search=a.neighbours))
            s = SphSolver(case, a.device, reach=a.reach)
            s.end_steps_at(math.inf)
            res, wall = profile(s.step, a.steps, a.device)
            report(f"sph, {s.n} particles, reach {a.reach}, skin {a.sort_skin} dp, {a.neighbours}", res, wall, a.steps)
        else:
            from sphdem.benches.coupled import bed_case
            from sphdem.couplers.simulation import CoupledSimulation
            from sphdem.validation.runs import variant

            if a.what == "coupled":
                case = bed_case(a.dp or 0.0058, 50_000, "warp_dem", a.exchange, graph=a.graph == "on")
            else:
                case = variant(load(a.case), coupling={"settle_time": 0.0, "sph_steps_per_exchange": a.exchange,
                                                       "cuda_graph": a.graph == "on"})
            sim = CoupledSimulation(case, a.device, work / "run")
            try:
                if a.split:
                    sim.coupler.split_point_sums(*(int(t) for t in a.split.split(",")))
                c = sim.coupler
                print(f"threads per point: fluid over the spheres {c.threads_over_spheres}, sphere over the "
                      f"spheres {c.threads_per_dem}, sphere over the fluid {c.threads_per_sphere}")
                sim.solver.end_steps_at(math.inf)
                intervals = max(1, a.steps // a.exchange)  # whole exchange intervals, per SPH step below
                res, wall = profile(sim.stepper.interval, intervals, a.device)
                report(f"{a.what}, {sim.solver.n} SPH + {sim.dem.n} DEM, graph {a.graph}", res, wall / a.exchange,
                       intervals * a.exchange)
            finally:
                sim.close()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
