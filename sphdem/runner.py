"""``sphdem run CASE.toml``: the time loop around any simulation (fluid, DEM, coupled).

A *simulation* (see :class:`Simulation`) advances itself to a requested time; this
module owns everything around it: output folder, frames, probe series, checkpoints,
``--resume``, the progress display and the run summary.
"""
from __future__ import annotations

import io
import json
import math
import shlex
import shutil
import time as _time
from pathlib import Path
from typing import Protocol

from .case import Case, load
from .errors import EngineFailure, InputError, SimulationAborted, raise_if_device_error
from .output import FrameWriter, SeriesWriter, load_checkpoint, save_checkpoint
from .output.checkpoint import NAME as CHECKPOINT, case_record, check_same_case
from .output.folder import check_writable, checkpoint_time, clear_for_new_run, frame_files, kept
from .progress import Progress
from .resources import check_resources
from .schema import dumps
from sphdem.devices import default_device, device_arg

#: wall time between the progress ticks of a run advanced in pieces, s
TICK = 1.0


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
    # optional: removed() -> {"total": n, face: n, ...} | None, the fluid particles removed so far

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
    ckpt = _prepare_output(case, out_dir, resume, force, (lambda *a: None) if quiet else print)

    try:
        sim = _built_simulation(case, device, out_dir)
        try:
            return _loop(case, sim, device, out_dir, ckpt, quiet)
        finally:
            sim.close()
    except EngineFailure as e:
        raise e.with_kept(_kept_note(case, out_dir)) from None
    except KeyboardInterrupt:
        raise KeyboardInterrupt(_kept_note(case, out_dir)) from None


def _built_simulation(case: Case, device: str, out_dir: Path):
    """The case's simulation; a device that cannot hold it (out of memory) is an engine failure."""
    try:
        return make_simulation(case, device, out_dir)
    except RuntimeError as e:
        raise_if_device_error(e, f"building the simulation on {device}")
        raise


def _prepare_output(case: Case, out_dir: Path, resume: bool, force: bool, log):
    """Check the output folder before any work and write the case that runs into it; on resume
    also read the checkpoint and check that it was written by this case. Returns the checkpoint."""
    if not resume:
        check_writable(out_dir)
        clear_for_new_run(out_dir, force)
        write_case(case, out_dir / "case.toml")
        return None
    check_writable(out_dir, must_exist=True)
    ckpt = load_checkpoint(out_dir)
    if ckpt is None:
        raise InputError(f"--resume: {out_dir} holds no checkpoint to resume from")
    changed = check_same_case(ckpt[1], case, out_dir / CHECKPOINT)
    t_end, t_ckpt = end_time(case), float(ckpt[1]["time"])
    if t_end < t_ckpt * (1 - 1e-12):
        key = "run.end_time" if case.run is not None else "dem.end_time"
        raise InputError(f"{case.source or 'the case'}: {key}: {t_end:g} s lies before the time of the "
                         f"checkpoint to resume from, t = {t_ckpt:.6g} s ({out_dir / CHECKPOINT})")
    if changed == ["(no record)"]:
        log(f"note: {out_dir / CHECKPOINT} does not record the case that wrote it: the case is not compared")
    elif changed:
        log(f"resuming with changed {', '.join(changed)}")
    write_case(case, out_dir / "case.toml")
    return ckpt


def _kept_note(case: Case, out_dir: Path) -> str:
    """What a run that failed left in its folder, and the command that goes on from there."""
    what = f"kept in {out_dir}: {kept(out_dir)}"
    command = f"sphdem run {shlex.quote(case.source) if case.source else 'CASE'} --out {shlex.quote(str(out_dir))}"
    if checkpoint_time(out_dir) is not None:
        return f"{what}; continue with: {command} --resume"
    if frame_files(out_dir):
        return f"{what} (output.checkpoint_interval sets how often one is written); start again with: {command} --force"
    return f"{what}; run again with: {command}"


def _loop(case, sim, device, out_dir, ckpt, quiet) -> dict:
    log = (lambda *a: None) if quiet else print
    t_end = end_time(case)
    resume_time = _restore(sim, ckpt, out_dir, log) if ckpt is not None else None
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

    progress, advance = _start_progress(sim, t_end, quiet)
    removals = _Removals(sim, log)
    wall0 = _time.perf_counter()
    steps0 = sim.steps
    try:
        while sim.time < t_end - tol:
            target = min(v[0] for v in pending.values() if v)
            advance(target)
            progress.update(sim.time, sim.steps)
            for kind, times in pending.items():
                while times and times[0] <= sim.time + tol:
                    times.pop(0)
                    if kind == "frame":
                        frames.write(sim.time, sim.steps, sim.frame_blocks())
                        removals.report(sim.time)
                    elif kind == "probe" and series:
                        series.append(sim.time, sim.probe_values())
                    elif kind == "checkpoint":
                        _checkpoint(case, sim, out_dir, log, required=out.checkpoint_interval > 0)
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
    if removals.counts() is not None:
        summary["removed"] = removals.counts()
        log(f"removed: {removals.line()}")
    (out_dir / "run.json").write_text(json.dumps(summary, indent=2))
    log(f"done: t = {sim.time:.6g} s, {sim.steps} steps, {wall:.1f} s wall; output in {out_dir}")
    return summary


class _Removals:
    """The fluid particles a run has removed (``[domain].on_exit = "remove"``): a log line at each
    frame by which more have gone, and the totals for run.json."""

    def __init__(self, sim, log):
        self.sim, self.log = sim, log
        self.last = self.counts()

    def counts(self) -> dict | None:
        return self.sim.removed() if hasattr(self.sim, "removed") else None

    def line(self) -> str:
        c = self.counts()
        faces = ", ".join(f"{k} {n}" for k, n in c.items() if k != "total" and n)
        return f"{c['total']} fluid particle(s)" + (f" ({faces})" if faces else "")

    def report(self, t: float) -> None:
        now = self.counts()
        if now is not None and now != self.last:
            self.log(f"t = {t:.6g} s: removed so far {self.line()}")
            self.last = now


def _restore(sim, ckpt, out_dir: Path, log) -> float:
    """Load the checkpoint's state into ``sim``; returns the time it resumes from."""
    arrays, meta = ckpt
    try:
        sim.load_state(arrays, meta["simulation"])
    except (KeyError, ValueError, IndexError, TypeError) as e:
        raise InputError(f"--resume: {out_dir / CHECKPOINT} does not hold the state this case's simulation "
                         f"saves ({type(e).__name__}: {e}); its frames and checkpoint are left as they are") from None
    log(f"resuming at t = {sim.time:.6g} s (step {sim.steps})")
    return sim.time


def _start_progress(sim, t_end: float, quiet: bool):
    """The progress display and the advance that lets it tick on wall time: in pieces of whole steps
    where that is exact, else one call per output time with a thread reading the clock."""
    progress = Progress(t_end, start_time=sim.time, start_step=sim.steps, stream=io.StringIO() if quiet else None)
    dt = _whole_step(sim)
    if dt is not None:
        pieces = _Pieces(sim, dt)
        return progress, lambda target: pieces.advance(target, progress)
    if not quiet:
        progress.watch(lambda: (sim.time, sim.steps))
    return progress, sim.advance


def _whole_step(sim) -> float | None:
    """The DEM step of a DEM-only run, which the run loop may advance in pieces of whole steps (the
    engines step the same whether asked for n steps at once or in parts); None for any other."""
    from sphdem.adapters.dem_simulation import DemSimulation

    return sim.dt if isinstance(sim, DemSimulation) else None


class _Pieces:
    """Advances a simulation of fixed step ``dt`` in pieces of whole steps of about TICK s of wall
    time each, so that progress ticks while a long interval between outputs runs. The piece size
    is learnt as it goes and kept from one interval to the next."""

    def __init__(self, sim, dt: float):
        self.sim, self.dt, self.size = sim, dt, 1

    def advance(self, target: float, progress: Progress) -> None:
        sim = self.sim
        left = int(round((target - sim.time) / self.dt))
        while left > 0:
            k = min(self.size, left)
            t0 = _time.perf_counter()
            sim.advance(target if k == left else sim.time + k * self.dt)
            left -= k
            progress.update(sim.time, sim.steps)
            spent = _time.perf_counter() - t0
            if k == self.size:  # a whole piece: its time says how large the next may be
                self.size = max(1, min(4 * k, int(k * TICK / spent) if spent > 0 else 4 * k))


def _checkpoint(case: Case, sim, out_dir: Path, log, required: bool) -> None:
    """Write a checkpoint; the automatic one at the end is skipped (with a note) for engines that
    cannot save their state, a requested one is an error."""
    try:
        arrays, meta = sim.save_state()
    except NotImplementedError as e:
        if required:
            raise InputError(f"output.checkpoint_interval: {e}") from None
        log(f"note: no checkpoint written ({e})")
        return
    save_checkpoint(out_dir, arrays, {"simulation": meta, "time": sim.time, "case": case_record(case)})


EXIT_CODES = """\
exit codes (docs/cli.md says what is kept in each case):
  0    the run reached its end time
  2    bad input: a case-file key, a file, an option or the output folder (one message naming it);
       nothing already in --out is lost
  3    the run stopped because the solution became unphysical; the state at that moment is
       written as a last frame
  4    an engine failed while running (LIGGGHTS died or erred, a Warp/CUDA error); the frames and
       the checkpoint written so far are kept, and the message gives the command that continues
  130  interrupted (Ctrl-C); the frames and the checkpoint written so far are kept
  1    an error in sphdem itself (a traceback): please report it"""


def add_arguments(parser):
    import argparse

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXIT_CODES
    parser.add_argument("case", help="case file (TOML)")
    parser.add_argument("--device", type=device_arg, default=None,
                        help="Warp device (default: cuda when available, else cpu)")
    parser.add_argument("--out", default=None, help="output folder (default: out/<case name>)")
    again = parser.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true",
                       help="continue from the output folder's checkpoint (the same case; only run.end_time, "
                       "dem.end_time and output.*_interval may change)")
    again.add_argument("--force", action="store_true", help="overwrite an output folder that holds a run")


def main(args) -> int:
    case = load(args.case)
    device = args.device or default_device()
    out = Path(args.out) if args.out else Path("out") / case.case.name
    run_case(case, device, out, resume=args.resume, force=args.force)
    return 0
