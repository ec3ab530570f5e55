"""``sphdem bench sph``: ms per step of the GPUSPH-matched DamBreak3D at ~1 M and ~4 M particles.

Prints one row per configuration: particles, neighbours per fluid particle, ms/step,
particle-steps/s, and the split of a step (sort, interaction passes, the rest) measured
with synchronised timers on a separate pass. Speed is shown here, never in timed tests.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import warp as wp

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.adapters.warp_sph.case import Sph
from sphdem.adapters.warp_sph.geometry import build
from sphdem.adapters.warp_sph.parameters import derive
from sphdem.adapters.warp_sph.solver import SphSolver
from sphdem.case import load
from sphdem.timing import ms_per_call
from sphdem.devices import device_arg

from .options import case_choices, comma_list, number_in, positive_float, positive_int

CASE = Path(__file__).parent / "gpusph_dambreak3d.toml"
SIZES = {"1M": 0.0058, "4M": 0.0034}


def add_arguments(parser):
    parser.add_argument("--device", type=device_arg, default=None, help="Warp device (default: cuda if available)")
    parser.add_argument("--sizes", type=comma_list(size_arg), default="1M,4M",
                        help=f"comma list of {', '.join(SIZES)} or dp values in m")
    parser.add_argument("--steps", type=positive_int, default=50, help="timed steps per configuration")
    parser.add_argument("--reach", type=comma_list(int, choices=(1, 2, 3)), default="2,3",
                        help="cells per support to compare (comma list of 1, 2, 3)")
    parser.add_argument("--integrator", type=comma_list(choices=case_choices(Sph, "integrator")),
                        default="symplectic", help="symplectic, verlet or both (comma list)")
    parser.add_argument("--graph", type=comma_list(choices=("off", "on")), default="off,on",
                        help="CUDA graph capture of the timed steps: off, on")
    parser.add_argument("--sort-skin", type=comma_list(number_in(0.0, 1.0, lo_open=False)), default="0,0.1",
                        help="[sph].sort_skin values to compare, in dp (comma list; "
                        "0 = re-sort every step; > 0 re-sorts when a particle may leave the skin and at least "
                        "every sort_interval_max = 10 steps, as GPUSPH rebuilds its list)")
    parser.add_argument("--neighbours", type=comma_list(choices=case_choices(Sph, "neighbour_search")),
                        default="cells,list", help="[sph].neighbour_search values to compare "
                        "(comma list of cells, list)")


def size_arg(text: str) -> tuple[str, float]:
    """A --sizes item: its label in the table and its spacing dp, m (a name of SIZES or a dp > 0)."""
    if text in SIZES:
        return text, SIZES[text]
    try:
        return text, positive_float(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r}: not {', '.join(SIZES)} or a dp in m > 0") from None


def measure(case, device: str, reach: int, steps: int, graph: bool, particles) -> dict:
    s = SphSolver(case, device, reach=reach, particles=particles)
    s.end_steps_at(math.inf)
    for _ in range(3):  # compile and warm up
        s.step()
    wp.synchronize_device(device)
    if graph and wp.get_device(device).is_cuda:
        with wp.ScopedCapture(device=device) as capture:
            s.step()
        g = capture.graph
        ms = ms_per_call(device, lambda: wp.capture_launch(g), steps)
    else:
        ms = ms_per_call(device, s.step, steps)
    # the split of a step, each phase synchronised on its own
    st = s.state
    t_sort = ms_per_call(device, s.sort, 5) * 1e-3
    s.pack()
    t_int = ms_per_call(device, lambda: s.interact(1), 5) * 1e-3  # a pass of the packed state
    passes = 2 if case.sph.integrator == "symplectic" else 1
    fluid = st.kind.numpy() == ParticleKind.FLUID
    neigh = s.cells.neighbour_counts(st.x, s.params.support, reach)[fluid].mean()
    return {"n": s.n, "neighbours": float(neigh), "ms": ms, "sort_ms": 1e3 * t_sort,
            "interact_ms": 1e3 * t_int * passes, "passes": passes}


def main(args) -> int:
    from sphdem.devices import default_device

    device = args.device or default_device()
    base = load(CASE)
    dev = wp.get_device(device)
    print(f"sphdem bench sph: {CASE.name} on {device} ({dev.name}), warp {wp.config.version}, float32, "
          f"support {base.sph.support_factor} dp, {base.sph.density_diffusion} diffusion")
    print("GPUSPH on the same H100: 8.77 ms/step at 4.11 M (4.68e8 particle-steps/s), 2.81 ms at 1.03 M")
    head = (f"{'size':>5} {'particles':>10} {'neigh':>6} {'integrator':>10} {'reach':>5} {'skin':>5} {'search':>6} "
            f"{'graph':>5} "
            f"{'ms/step':>8} {'part-steps/s':>12} {'sort ms':>8} {'force ms':>9} {'other ms':>9}")
    print(head)
    for size, dp in args.sizes:
        particles = None
        for integ, skin, search in ((i, k, m) for i in args.integrator for k in args.sort_skin
                                    for m in args.neighbours):
            case = dataclasses.replace(base, sph=dataclasses.replace(base.sph, dp=dp, integrator=integ,
                                                                     sort_skin=skin, neighbour_search=search))
            particles = particles or build(case, derive(case))
            for reach in args.reach:
                for graph in (g == "on" for g in args.graph):
                    if graph and not dev.is_cuda:
                        continue
                    r = measure(case, device, reach, args.steps, graph, particles)
                    # with a skin the sort runs every few steps: "other" then holds its share
                    other = r["ms"] - r["interact_ms"] - (r["sort_ms"] if skin == 0 else 0.0)
                    print(f"{size:>5} {r['n']:>10d} {r['neighbours']:>6.1f} {integ:>10} {reach:>5d} {skin:>5g} "
                          f"{search:>6} {'on' if graph else 'off':>5} {r['ms']:>8.3f} {r['n'] / r['ms'] * 1e3:>12.3e} "
                          f"{r['sort_ms']:>8.3f} {r['interact_ms']:>9.3f} {other:>9.3f}", flush=True)
    return 0
