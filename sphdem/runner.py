"""``sphdem run CASE.toml``: the time loop around any simulation (fluid, DEM, coupled).

A *simulation* (see :class:`Simulation`) advances itself to a requested time; this
module owns everything around it: output folder, frames, probe series, checkpoints,
``--resume``, the progress display and the run summary.
"""
from __future__ import annotations

import json
import math
import shutil
import time as _time
from pathlib import Path
from typing import Protocol

from .case import Case, load
from .errors import InputError, SimulationAborted
from .output import FrameWriter, SeriesWriter, load_checkpoint, save_checkpoint
from .progress import Progress
from .resources import check_resources
from .schema import dumps


class Simulation(Protocol):
    """What the run loop needs from a simulation."""

    time: float  #: simulated time reached, s
    steps: int  #: time steps taken

    def describe(self) -> str: ...  # printed at start: sizes, derived constants

    def advance(self, until: float) -> None: ...  # step until time == until exactly

    def frame_blocks(self) -> dict: ...  # {block: {field: array}}

    def probe_columns(self) -> list[str]: ...

    def probe_values(self) -> list[float]: ...

    def save_state(self) -> tuple[dict, dict]: ...  # (arrays, json-able meta)

    def load_state(self, arrays: dict, meta: dict) -> None: ...

    # optional: prepare() -> None, called once before t = 0 of a fresh (not resumed) run

    def close(self) -> None: ...


def make_simulation(case: Case, device: str, out_dir: Path) -> Simulation:
    """The simulation a case describes: fluid only, DEM only, or coupled."""
    if case.sph is not None and case.dem is not None and case.dem.engine != "none":
        from sphdem.couplers.simulation import CoupledSimulation

        return CoupledSimulation(case, device, out_dir)
    if case.sph is not None:
        from sphdem.adapters.warp_sph.simulation import FluidSimulation

        return FluidSimulation(case, device)
    from sphdem.adapters.dem_simulation import DemSimulation

    return DemSimulation(case, device, out_dir)


def end_time(case: Case) -> float:
    if case.run is not None:
        return case.run.end_time
    return case.dem.end_time


def default_device() -> str:
    import warp as wp

    return "cuda" if wp.is_cuda_available() else "cpu"


def _events(interval: float, end: float):
    """Times k * interval up to end (end included); interval 0 = end only."""
    if interval <= 0:
        return [end]
    n = int(math.floor(end / interval + 1e-9))
    times = [k * interval for k in range(1, n + 1)]
    if not times or times[-1] < end * (1 - 1e-12):
        times.append(end)
    return times


def write_case(case: Case, path: Path) -> None:
    """The case as it runs, beside its output: the user's file itself when the case is that file,
    else (a variant made in code, e.g. a validation run at another dp) the full TOML of the case."""
    if case.source and Path(case.source).is_file():
        try:
            if load(case.source) == case:
                shutil.copyfile(case.source, path)
                return
        except InputError:
            pass  # the file changed since it was read: write what runs
    origin = f"a variant of {case.source}" if case.source else "made in code"
    path.write_text(f"# The case as run ({origin}); every key written, defaults included.\n"
                    + dumps(case, case.base_dir))


def run_case(case: Case, device: str, out_dir: Path, resume: bool = False, force: bool = False,
             quiet: bool = False) -> dict:
    """Run ``case`` into ``out_dir``; returns the run summary (also written to run.json)."""
    check_resources(case, device)  # before anything is allocated or written
    out_dir = Path(out_dir)
    ckpt = None
    if resume:
        ckpt = load_checkpoint(out_dir)
        if ckpt is None:
            raise InputError(f"--resume: {out_dir} holds no checkpoint to resume from")
    elif out_dir.exists() and any(out_dir.iterdir()):
        if not force:
            raise InputError(f"--out: {out_dir} already holds output; use --resume to continue that run, "
                             "--force to overwrite it, or another --out folder")
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if not resume:
        write_case(case, out_dir / "case.toml")

    sim = make_simulation(case, device, out_dir)
    try:
        return _loop(case, sim, device, out_dir, ckpt, quiet)
    finally:
        sim.close()


def _loop(case, sim, device, out_dir, ckpt, quiet) -> dict:
    log = (lambda *a: None) if quiet else print
    t_end = end_time(case)
    resume_time = None
    if ckpt is not None:
        arrays, meta = ckpt
        sim.load_state(arrays, meta["simulation"])
        resume_time = sim.time
        log(f"resuming at t = {sim.time:.6g} s (step {sim.steps})")
    log(sim.describe())
    if ckpt is None and hasattr(sim, "prepare"):
        sim.prepare()  # e.g. relaxation of the fluid around fixed spheres before t = 0

    frames = FrameWriter(out_dir, resume_time=resume_time)
    columns = sim.probe_columns()
    series = SeriesWriter(out_dir / "probes.csv", columns, resume_time=resume_time) if columns else None
    out = case.output
    schedule = {
        "frame": _events(out.frame_interval, t_end),
        "probe": _events(out.probe_interval or out.frame_interval, t_end),
        "checkpoint": _events(out.checkpoint_interval, t_end),
    }
    tol = 1e-9 * max(t_end, 1e-300)
    pending = {k: [t for t in v if t > sim.time + tol] for k, v in schedule.items()}
    if ckpt is None:
        frames.write(sim.time, sim.steps, sim.frame_blocks())
        if series:
            series.append(sim.time, sim.probe_values())

    progress = Progress(t_end, start_time=sim.time, start_step=sim.steps,
                        stream=open("/dev/null", "w") if quiet else None)
    wall0 = _time.perf_counter()
    steps0 = sim.steps
    try:
        while sim.time < t_end - tol:
            target = min(v[0] for v in pending.values() if v)
            sim.advance(target)
            progress.update(sim.time, sim.steps)
            for kind, times in pending.items():
                while times and times[0] <= sim.time + tol:
                    times.pop(0)
                    if kind == "frame":
                        frames.write(sim.time, sim.steps, sim.frame_blocks())
                    elif kind == "probe" and series:
                        series.append(sim.time, sim.probe_values())
                    elif kind == "checkpoint":
                        _checkpoint(sim, out_dir, log, required=out.checkpoint_interval > 0)
    except SimulationAborted:
        frames.write(sim.time, sim.steps, sim.frame_blocks(), attrs={"aborted": 1})
        raise
    finally:
        progress.finish(sim.time, sim.steps)
        if series:
            series.close()
    wall = _time.perf_counter() - wall0
    summary = {
        "case": case.case.name, "device": device, "time": sim.time, "steps": sim.steps,
        "wall_seconds": wall, "steps_per_second": (sim.steps - steps0) / wall if wall > 0 else None,
        "frames": frames.count, "resumed_from": resume_time,
    }
    (out_dir / "run.json").write_text(json.dumps(summary, indent=2))
    log(f"done: t = {sim.time:.6g} s, {sim.steps} steps, {wall:.1f} s wall; output in {out_dir}")
    return summary


def _checkpoint(sim, out_dir: Path, log, required: bool) -> None:
    """Write a checkpoint; the automatic one at the end is skipped (with a note) for engines that
    cannot save their state, a requested one is an error."""
    try:
        arrays, meta = sim.save_state()
    except NotImplementedError as e:
        if required:
            raise InputError(f"output.checkpoint_interval: {e}") from None
        log(f"note: no checkpoint written ({e})")
        return
    save_checkpoint(out_dir, arrays, {"simulation": meta, "time": sim.time})


def add_arguments(parser):
    parser.add_argument("case", help="case file (TOML)")
    parser.add_argument("--device", choices=["cpu", "cuda"], default=None,
                        help="Warp device (default: cuda when available, else cpu)")
    parser.add_argument("--out", default=None, help="output folder (default: out/<case name>)")
    parser.add_argument("--resume", action="store_true", help="continue from the output folder's checkpoint")
    parser.add_argument("--force", action="store_true", help="overwrite an output folder that holds a run")


def main(args) -> int:
    case = load(args.case)
    device = args.device or default_device()
    if device == "cuda":
        import warp as wp

        if not wp.is_cuda_available():
            raise InputError("--device cuda: no CUDA device is available on this machine")
    out = Path(args.out) if args.out else Path("out") / case.case.name
    run_case(case, device, out, resume=args.resume, force=args.force)
    return 0
