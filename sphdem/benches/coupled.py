"""``sphdem bench coupled``: the SPH step alone vs the coupled step, and where the time goes.

The GPUSPH-matched dam break (``sphdem bench sph``'s case) with a permeable bed of DEM spheres
on the tank floor under the water column: ~1 M SPH and ~50 k DEM particles at the default
sizes. The bed is submerged from the start, so every sphere, and the fluid in and above the
bed, does its full coupling work in the timed steps (a bed downstream of the column stays dry
while they run). Each phase is timed on its own with device synchronisation.
"""
from __future__ import annotations

import dataclasses
import math
import shutil
import tempfile
from pathlib import Path

import warp as wp

from sphdem.adapters.dem_case import Dem, DemMaterial, DemSpheres
from sphdem.adapters.warp_sph.solver import SphSolver
from sphdem.case import load
from sphdem.couplers.case import Coupling
from sphdem.couplers.simulation import CoupledSimulation
from sphdem.couplers.step import CoupledStep
from sphdem.timing import ms_per_call

from .sph import CASE as SPH_CASE
from sphdem.devices import device_arg

from .options import case_choices, comma_list, positive_float, positive_int

ENGINES = ("warp_dem", "liggghts")  #: the DEM engines a bench compares


def add_arguments(parser):
    parser.add_argument("--device", type=device_arg, default=None, help="Warp device (default: cuda if available)")
    parser.add_argument("--dp", type=positive_float, default=0.0058, help="SPH spacing, m (5.8 mm ~ 1 M particles)")
    parser.add_argument("--spheres", type=positive_int, default=50_000, help="DEM spheres in the bed (about)")
    parser.add_argument("--engine", type=comma_list(choices=ENGINES), default="warp_dem",
                        help="warp_dem, liggghts or both (comma list)")
    parser.add_argument("--exchange", type=comma_list(positive_int), default="1",
                        help="SPH steps per exchange ([coupling].sph_steps_per_exchange), comma list")
    parser.add_argument("--graph", type=comma_list(choices=("off", "on")), default="off",
                        help="CUDA graphs ([coupling].cuda_graph) for both the SPH step alone and the coupled "
                        "steps: off, on, or off,on")
    parser.add_argument("--porous-pressure", type=comma_list(choices=case_choices(Coupling, "porous_pressure")),
                        default="volume", help="[coupling].porous_pressure of the bed: volume, density, or both "
                        "(comma list)")
    parser.add_argument("--steps", type=positive_int, default=20, help="timed steps")


def bed_case(dp: float, n_spheres: int, engine: str, per_exchange: int = 1, graph: bool = True,
             porous_pressure: str = "volume"):
    """The benchmark dam break with a lattice bed of ~n_spheres of diameter dp under its water column."""
    base = load(SPH_CASE)
    d = dp
    length, width = 0.4, 0.67
    per_layer = int(length / d) * int(width / d)
    layers = max(1, round(n_spheres / per_layer))
    dem = Dem(engine=engine, dt=1.0e-5, gravity=(0.0, 0.0, -9.81),
              materials=[DemMaterial(name="rock", density=2650.0, stiffness_normal=1.0e3)],
              spheres=[DemSpheres(group="bed", material="rock", radius=d / 2, arrangement="lattice",
                                  min=(0.0, 0.0, 0.0), max=(length, width, layers * d))])
    coupling = Coupling(support=2.5 * d, porosity_min=0.3, sph_steps_per_exchange=per_exchange, cuda_graph=graph,
                        porous_pressure=porous_pressure)
    sph = dataclasses.replace(base.sph, dp=dp, dt=1.0e-5)
    return dataclasses.replace(base, sph=sph, dem=dem, coupling=coupling)


def sph_alone(case, device: str, steps: int, graph: bool) -> tuple[float, int]:
    """ms per step of the SPH solver alone on the same fluid, and its particle count."""
    s = SphSolver(dataclasses.replace(case, dem=None, coupling=None), device)
    s.end_steps_at(math.inf)
    s.step()
    step = s.step
    if graph:
        with wp.ScopedCapture(device=device) as capture:
            s.step()
        step = lambda: wp.capture_launch(capture.graph)  # noqa: E731
    return ms_per_call(device, step, steps), s.n


class FluidPhasesSkipped:
    """A fluid solver whose own phases do nothing: the coupled sequence over it runs the coupler's
    phases alone, on the fluid's current state."""

    def __init__(self, fluid):
        self.fluid = fluid
        self.device, self.passes = fluid.device, fluid.passes

    def sort_if_due(self) -> None:
        pass

    def interact(self, p: int, restart_pressure_sum: bool = True) -> None:
        pass

    def integrate(self, p: int) -> None:
        pass

    def advance_clock(self) -> None:
        pass


def graph_modes(modes: list[str], device: str) -> list[bool]:
    """The --graph list (off, on, or off,on) as flags; CUDA graphs exist on CUDA devices only."""
    return [g == "on" for g in modes] if wp.get_device(device).is_cuda else [False]


def time_case(case, device: str, out_dir: Path, steps: int, part_calls: int) -> dict | None:
    """split_times of a fresh coupled simulation of ``case``, with its SPH and DEM counts; None
    (and a line saying why) when its DEM engine cannot start, e.g. no LIGGGHTS on this machine."""
    try:
        sim = CoupledSimulation(case, device, out_dir)
    except Exception as e:  # noqa: BLE001 - reported, the other rows still run
        print(f"{case.dem.engine:>9}: not run ({type(e).__name__}: {e})")
        return None
    try:
        return dict(split_times(sim, device, steps, part_calls), n_sph=sim.solver.n, n_dem=sim.dem.n)
    finally:
        sim.close()


def split_times(sim: CoupledSimulation, device: str, steps: int, part_calls: int) -> dict:
    """ms per SPH step of a coupled simulation's step and of its parts, each timed on its own.

    ``step``: the whole coupled step (one exchange interval divided by its SPH steps, replayed
    as a CUDA graph where [coupling].cuda_graph says so); ``coupler``: the coupler's phases of an
    interval alone (the coupled sequence run over the fluid with its own phases skipped);
    ``exchange``: forces to the engine and positions/velocities back, ``dem``: the engine's DEM
    steps, both per SPH step (an exchange serves steps_per_exchange).
    """
    s, c, dem, stepper = sim.solver, sim.coupler, sim.dem, sim.stepper
    per = stepper.per
    s.end_steps_at(math.inf)
    for _ in range(2):  # modules loaded; with graph, the second interval records it
        stepper.interval()
    intervals = max(1, steps // per)
    total = ms_per_call(device, stepper.interval, intervals) / per
    c.finish()
    coupler_only = CoupledStep(FluidPhasesSkipped(s), c)

    def exchange():
        dem.set_external(c.force)
        c.receive_dem_data()

    return {"step": total, "coupler": ms_per_call(device, coupler_only.steps, max(1, part_calls // per)) / per,
            "exchange": ms_per_call(device, exchange, part_calls) / per,
            "dem": ms_per_call(device, lambda: (dem.step_begin(c.dem_steps), dem.step_end()), part_calls) / per}


def main(args) -> int:
    from sphdem.devices import default_device

    device = args.device or default_device()
    print(f"sphdem bench coupled on {device} ({wp.get_device(device).name}), warp {wp.config.version}")
    print(f"{'engine':>9} {'SPH':>9} {'DEM':>7} {'exch':>5} {'graph':>5} {'pressure':>8} {'SPH alone':>10} "
          f"{'coupled':>9} {'added':>7} "
          f"{'coupler':>8} {'exchange':>9} {'DEM step':>9}   (ms per SPH step)")
    work = Path(tempfile.mkdtemp(prefix="sphdem-bench-"))
    try:
        for engine in args.engine:
            for graph in graph_modes(args.graph, device):
                t_alone = None
                for per, form in ((p, f) for p in args.exchange for f in args.porous_pressure):
                    case = bed_case(args.dp, args.spheres, engine, per, graph, form)
                    if t_alone is None:
                        t_alone, n_sph = sph_alone(case, device, args.steps, graph)
                    t = time_case(case, device, work / f"{engine}_{per}_{int(graph)}_{form}", args.steps, args.steps)
                    if t is None:
                        break
                    print(f"{engine:>9} {n_sph:>9d} {t['n_dem']:>7d} {per:>5d} {'on' if graph else 'off':>5} {form:>8} "
                          f"{t_alone:>10.3f} {t['step']:>9.3f} {100 * (t['step'] / t_alone - 1):>6.1f}% "
                          f"{t['coupler']:>8.3f} {t['exchange']:>9.3f} {t['dem']:>9.3f}", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0
