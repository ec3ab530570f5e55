"""``sphdem bench liggghts``: cost of the shared-memory exchange, and LIGGGHTS's own speed.

Two tables:

1. Exchange round trip: the parent sets forces (a Warp array), LIGGGHTS advances k steps,
   the parent has the new positions (a Warp array on ``--device``). Spheres on a loose
   lattice falling in a box. "LIGGGHTS run" is the time of LIGGGHTS's own ``run k`` in
   the same exchange (timed inside the rank); "adapter adds" is the median over exchanges
   of round trip minus that: futex round trip, copies, id mapping, the load correction.
   "long run" is LIGGGHTS's time for k steps inside one 200-step run, for comparison
   (it shows what stepping LIGGGHTS one ``run`` at a time costs LIGGGHTS itself).
2. A settling bed of spheres (r = 0.36 m, as in FACTS.md; released from a touching lattice, so
   every sphere is in contact from the start) at 1 and 2 ranks: particle-steps
   per second of LIGGGHTS's ``run`` and of the whole exchange loop.
"""
from __future__ import annotations

import math
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from sphdem.devices import device_arg

from .options import positive_int


def lattice_case(n: int, radius: float, spacing: float, ranks: int, dt: float, name: str) -> str:
    """TOML of ~n spheres on a cubic lattice (a square base), falling onto the floor of a box."""
    per_side = max(1, round((n / 2) ** (1 / 3)))
    nx = ny = per_side
    nz = math.ceil(n / (nx * ny))
    step = spacing * 2 * radius
    lx, lz = nx * step, nz * step
    return f"""
[case]
name = "{name}"
[dem]
engine = "liggghts"
dt = {dt}
end_time = 1.0
gravity = [0.0, 0.0, -9.81]
domain_min = [0.0, 0.0, 0.0]
domain_max = [{lx:.6g}, {lx:.6g}, {2 * lz + 4 * radius:.6g}]
[dem.liggghts]
ranks = {ranks}
[[dem.materials]]
name = "rock"
[[dem.spheres]]
material = "rock"
radius = {radius}
spacing = {step}
min = [0.0, 0.0, {radius:.6g}]
max = [{lx:.6g}, {lx:.6g}, {lz + radius:.6g}]
[[dem.walls]]
type = "box"
material = "rock"
min = [0.0, 0.0, 0.0]
max = [{lx:.6g}, {lx:.6g}, {2 * lz + 4 * radius:.6g}]
"""


def _engine(toml: str, device: str, work: Path):
    from sphdem.adapters.liggghts.engine import LiggghtsDem
    from sphdem.case import loads

    return LiggghtsDem(loads(toml, str(work / "case.toml")), device, work)


def round_trip(n: int, steps: int, exchanges: int, device: str, work: Path) -> dict:
    import warp as wp

    e = _engine(lattice_case(n, 0.05, 1.1, 1, 5e-5, f"rt{n}"), device, work)
    try:
        rng = np.random.default_rng(1)
        forces = wp.array(rng.normal(0.0, 1e-3, (e.n, 3)).astype(np.float32), dtype=wp.vec3, device=device)
        e.step(5)  # warm-up: first exchange maps pages, builds lists
        e.step(200)
        alone = e._ctl.slots[0].run_seconds / 200 * steps
        trips, runs, adds = [], [], []
        for _ in range(exchanges):
            t0 = time.perf_counter()
            e.set_external(forces)
            e.step(steps)
            x = e.positions()
            wp.synchronize_device(device)
            trips.append(time.perf_counter() - t0)
            runs.append(e._ctl.slots[0].run_seconds)
            adds.append(trips[-1] - runs[-1])
        assert x.shape[0] == e.n
        return {"n": e.n, "steps": steps, "trip": statistics.median(trips), "run": statistics.median(runs),
                "alone": alone, "adds": statistics.median(adds),
                "adds_p10": statistics.quantiles(adds, n=10)[0] if len(adds) > 1 else adds[0]}
    finally:
        e.close()


def settling(n: int, ranks: int, exchanges: int, steps: int, work: Path) -> dict:
    e = _engine(lattice_case(n, 0.36, 1.0, ranks, 2e-4, f"bed{n}"), "cpu", work)  # touching: contacts at once
    try:
        e.step(steps)  # warm-up
        run = 0.0
        t0 = time.perf_counter()
        for _ in range(exchanges):
            e.step(steps)
            run += e._ctl.slots[0].run_seconds
        wall = time.perf_counter() - t0
        total = e.n * steps * exchanges
        return {"n": e.n, "ranks": ranks, "run_rate": total / run, "wall_rate": total / wall}
    finally:
        e.close()


def add_arguments(parser) -> None:
    parser.add_argument("--sizes", type=positive_int, nargs="+", default=[10_000, 100_000], help="particles per run")
    parser.add_argument("--steps", type=positive_int, nargs="+", default=[1, 10], help="DEM steps per exchange")
    parser.add_argument("--exchanges", type=positive_int, default=300, help="exchanges timed per row")
    parser.add_argument("--bed", type=positive_int, default=20_000, help="spheres of the settling bed")
    parser.add_argument("--ranks", type=positive_int, nargs="+", default=[1, 2], help="ranks for the settling bed")
    parser.add_argument("--device", type=device_arg, default="cpu",
                        help="Warp device of the exchanged arrays (cpu, cuda)")


def main(args) -> int:
    import warp as wp

    wp.config.quiet = True
    wp.init()
    with tempfile.TemporaryDirectory(prefix="sphdem_bench_lg_") as tmp:
        tmp = Path(tmp)
        load = os.getloadavg()[0]
        print(f"LIGGGHTS exchange round trip (device {args.device}; median of {args.exchanges}; "
              f"{os.cpu_count()} CPUs, load average {load:.2f} at start)")
        print(f"{'particles':>10} {'steps':>6} {'round trip ms':>14} {'LIGGGHTS run ms':>16} "
              f"{'adapter adds ms':>16} {'(10th pct)':>11} {'long run ms':>12}")
        for n in args.sizes:
            for k in args.steps:
                r = round_trip(n, k, args.exchanges, args.device, tmp / f"rt_{n}_{k}")
                print(f"{r['n']:>10} {k:>6} {1e3 * r['trip']:>14.3f} {1e3 * r['run']:>16.3f} "
                      f"{1e3 * r['adds']:>16.3f} {1e3 * r['adds_p10']:>11.3f} {1e3 * r['alone']:>12.3f}")
        print()
        print("LIGGGHTS settling bed (r = 0.36 m, 100 steps per exchange)")
        print(f"{'particles':>10} {'ranks':>6} {'run particle-steps/s':>21} {'loop particle-steps/s':>22}")
        for ranks in args.ranks:
            r = settling(args.bed, ranks, 10, 100, tmp / f"bed_{ranks}")
            print(f"{r['n']:>10} {ranks:>6} {r['run_rate']:>21.3e} {r['wall_rate']:>22.3e}")
    return 0
