"""``sphdem bench dem``: particle-steps per second of Warp DEM beside LIGGGHTS, on a packed bed.

The bed: seed spheres (r = 0.36 m, k_n = 4e6 N/m, e = 0.25, mu = 0.58) in a square box,
about 10 diameters deep, settled for ``--settle`` simulated seconds (not timed), then stepped
``--steps`` times (timed). ``--bed lattice`` (default) starts from a touching simple cubic
lattice, loaded by gravity at once (6 contacts per sphere; set-up takes seconds even at 1 M
spheres); ``--bed random`` rains random non-overlapping spheres and lets them settle (a random
dense packing, ~6 contacts and more neighbours per sphere; its set-up in dem_build is pure
Python, ~1 min per 100 k spheres). The same case runs on every code (identical initial
particles), so the table compares engines, not set-ups. Nothing is asserted.
"""
from __future__ import annotations

import math
import time
from sphdem.devices import device_arg

from .options import comma_list, non_negative_int, number_in, positive_float, positive_int

R = 0.36
DT = 7.5e-4  # contact time (wall) / 52


def bed_case(n: int, engine: str, ranks: int = 1, bed: str = "lattice"):
    """Case of a bed of about n seed spheres, about 10 diameters deep, in a box open at the top."""
    from sphdem.case import loads

    d = 2 * R
    if bed == "lattice":
        per_side = max(1, int(round(math.sqrt(n / 10.0))))
        layers = max(1, int(round(n / per_side**2)))
        side = per_side * d
        height = layers * d
        spheres = f"arrangement = \"lattice\"\nmin = [0.0, 0.0, 0.0]\nmax = [{side}, {side}, {height + 1e-6 * d}]"
    else:
        side = math.sqrt(n * 4.0 / 3.0 * math.pi * R**3 / (0.6 * 10 * d))
        height = n * 4.0 / 3.0 * math.pi * R**3 / (0.27 * side * side)  # rain region at 27 % solids
        spheres = f"arrangement = \"packed\"\nmin = [0.0, 0.0, 0.0]\nmax = [{side}, {side}, {height}]\ncount = {n}"
    text = f"""
[case]
name = "bench_bed_{n}"
[dem]
engine = "{engine}"
dt = {DT}
end_time = 1.0
domain_min = [0.0, 0.0, -0.5]
domain_max = [{side}, {side}, {height + 1.0}]
[dem.liggghts]
ranks = {ranks}
[[dem.materials]]
name = "rock"
[[dem.walls]]
type = "box"
material = "rock"
min = [0.0, 0.0, 0.0]
max = [{side}, {side}, {height + 1.0}]
open = ["+z"]
[[dem.spheres]]
material = "rock"
radius = {R}
{spheres}
"""
    return loads(text, f"<bench bed of {n} spheres>")


def measure(n: int, engine: str, device: str, steps: int, settle: float, ranks: int = 1, bed: str = "lattice") -> dict:
    """Settle a bed of about n spheres on ``engine`` (untimed), then time ``steps`` steps."""
    import tempfile

    import warp as wp

    from sphdem.adapters.dem_engine import make_engine

    case = bed_case(n, engine, ranks, bed)
    with tempfile.TemporaryDirectory() as work:
        t0 = time.perf_counter()
        eng = make_engine(engine, case, device, work)
        try:
            eng.step(max(0, int(round(settle / DT))))
            wp.synchronize()
            setup = time.perf_counter() - t0
            t1 = time.perf_counter()
            eng.step(steps)
            wp.synchronize()
            wall = time.perf_counter() - t1
        finally:
            n = eng.n
            eng.close()
    return {"engine": engine, "n": n, "steps": steps, "wall": wall, "setup": setup, "rate": n * steps / wall}


def add_arguments(parser):
    parser.add_argument("--device", type=device_arg, default=None, help="Warp device (default: cuda if any)")
    parser.add_argument("--sizes", type=comma_list(positive_int, allow_empty=True), default="100000,1000000",
                        help="Warp DEM bed sizes, comma separated")
    parser.add_argument("--steps", type=positive_int, default=None,
                        help="timed steps (default 2000 on cuda, 200 on cpu)")
    parser.add_argument("--bed", choices=["lattice", "random"], default="lattice", help="how the bed starts")
    parser.add_argument("--settle", type=number_in(0.0, lo_open=False), default=None,
                        help="untimed settling before timing, s (default 0.3 lattice, 2.5 random)")
    parser.add_argument("--liggghts-size", type=non_negative_int, default=20000,
                        help="bed size for LIGGGHTS (0 = skip)")
    parser.add_argument("--liggghts-ranks", type=comma_list(positive_int, allow_empty=True), default="1,2",
                        help="LIGGGHTS MPI ranks to time, comma separated")
    parser.add_argument("--liggghts-steps", type=positive_int, default=500, help="timed LIGGGHTS steps")
    parser.add_argument("--liggghts-rate", type=positive_float, default=None,
                        help="LIGGGHTS 1-core particle-steps/s measured elsewhere, for the ratio column when "
                        "LIGGGHTS is not run here (docs/performance.md: 6.78e6 lattice, 3.42e6 random bed)")


def main(args) -> int:
    import warp as wp

    from sphdem.devices import default_device

    wp.init()
    device = args.device or default_device()
    steps = args.steps or (2000 if device == "cuda" else 200)
    settle = args.settle if args.settle is not None else (0.3 if args.bed == "lattice" else 2.5)
    sizes = args.sizes
    rows = []
    import shutil

    if args.liggghts_size and shutil.which("liggghts") is None:
        print("LIGGGHTS is not installed here: its rows are left out (see --liggghts-rate)")
    elif args.liggghts_size:
        for ranks in args.liggghts_ranks:
            res = measure(args.liggghts_size, "liggghts", "cpu", args.liggghts_steps, settle, ranks, args.bed)
            res["where"] = f"{ranks} core{'s' if ranks > 1 else ''}"
            rows.append(res)
            _print_row(res, rows)
    for n in sizes:
        res = measure(n, "warp_dem", device, steps, settle, bed=args.bed)
        res["where"] = str(wp.get_device(device).name if device == "cuda" else "cpu (1 thread)")
        rows.append(res)
        _print_row(res, rows)
    print()
    print(f"{'code':<10} {'where':<28} {'spheres':>9} {'steps':>6} {'wall s':>8} {'particle-steps/s':>17} "
          f"{'x LIGGGHTS 1 core':>18}")
    base = next((r["rate"] for r in rows if r["engine"] == "liggghts" and r["where"] == "1 core"),
                args.liggghts_rate)
    for r in rows:
        ratio = f"{r['rate'] / base:.1f}" if base else "-"
        print(f"{r['engine']:<10} {r['where']:<28} {r['n']:>9} {r['steps']:>6} {r['wall']:>8.2f} "
              f"{r['rate']:>17.3e} {ratio:>18}")
    print(f"({args.bed} bed of seed spheres r = {R} m, dt = {DT} s, settled {settle} s before timing)")
    return 0


def _print_row(r, rows) -> None:
    print(f"  {r['engine']} {r['where']}: {r['n']} spheres, {r['steps']} steps in {r['wall']:.2f} s "
          f"(set-up and settling {r['setup']:.1f} s): {r['rate']:.3e} particle-steps/s", flush=True)
