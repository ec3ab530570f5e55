"""``sphdem bench overflow``: wall time per simulated second of an overflow case, and its split.

The split times each part of a coupled step on its own (device synchronised): the SPH step
(the coupled step less the parts below), the coupler's kernels, the exchange with the DEM
engine (forces out, positions and velocities in) and the DEM steps themselves.
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import warp as wp

from sphdem.case import load
from sphdem.errors import CaseError
from sphdem.validation.cases import overflow as overflow_case
from sphdem.validation.runs import variant

from .coupled import ENGINES, graph_modes, time_case
from .options import case_file, comma_list, positive_int
from sphdem.devices import device_arg

DEFAULT = Path(overflow_case.__file__).parent / "coarse" / "overflow_coarse_permeable.toml"


def add_arguments(parser):
    parser.add_argument("--case", type=case_file, default=str(DEFAULT),
                        help="overflow case file (default: the coarse permeable one)")
    parser.add_argument("--device", type=device_arg, default=None, help="Warp device (default: cuda if available)")
    parser.add_argument("--engine", type=comma_list(choices=ENGINES), default="warp_dem",
                        help="warp_dem, liggghts or both (comma list)")
    parser.add_argument("--steps", type=positive_int, default=100, help="timed SPH steps")
    parser.add_argument("--exchange", type=comma_list(positive_int), default=None,
                        help="SPH steps per exchange, comma list (default: the case's)")
    parser.add_argument("--graph", type=comma_list(choices=("off", "on")), default="off",
                        help="CUDA graphs of the coupled steps: off, on, or off,on")


def main(args) -> int:
    from sphdem.devices import default_device

    device = args.device or default_device()
    base = load(args.case)
    print(f"sphdem bench overflow: {Path(args.case).name} on {device} ({wp.get_device(device).name})")
    print(f"{'engine':>9} {'SPH':>8} {'DEM':>7} {'exch':>5} {'graph':>5} {'ms/step':>8} {'s wall / s sim':>15} "
          f"{'SPH':>7} {'coupler':>8} {'exchange':>9} {'DEM':>7}")
    pers = args.exchange or [base.coupling.sph_steps_per_exchange]
    work = Path(tempfile.mkdtemp(prefix="sphdem-bench-"))
    try:
        for engine in args.engine:
            for per in pers:
                for graph in graph_modes(args.graph, device):
                    try:
                        case = variant(base, dem={"engine": engine}, coupling={
                            "settle_time": 0.0, "sph_steps_per_exchange": per, "cuda_graph": graph})
                    except CaseError as e:  # e.g. an impermeable case needs an exchange every step
                        print(f"{engine:>9} {per:>5d}: not run: {e}", flush=True)
                        break
                    t = time_case(case, device, work / f"{engine}_{per}_{int(graph)}", args.steps, 10)
                    if t is None:
                        break
                    t_sph = t["step"] - t["coupler"] - t["exchange"] - t["dem"]
                    per_second = t["step"] * 1e-3 / case.sph.dt
                    print(f"{engine:>9} {t['n_sph']:>8d} {t['n_dem']:>7d} {per:>5d} {'on' if graph else 'off':>5} "
                          f"{t['step']:>8.3f} {per_second:>15.1f} {t_sph:>7.3f} {t['coupler']:>8.3f} "
                          f"{t['exchange']:>9.3f} {t['dem']:>7.3f}", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0
