"""``sphdem crosscheck dem CASE...``: one DEM case on several codes, and how they differ.

Each case runs on Warp DEM and on LIGGGHTS (``--engines``), or is read from trajectory
files another DEM code wrote in the layout of docs/crosscheck.md (``--trajectory
LABEL=FILE``). Every code is compared with the reference code (``--reference``, LIGGGHTS by
default): a shipped case (``dem_impact``, ``dem_incline``, ``dem_settling``,
``dem_collapse``, ``dem_stone``) computes its own physical metrics with tolerances; any
other case file gets generic ones (centre-of-mass path of every group and stone, kinetic
energy history, final positions). The report is ``report.json`` + ``report.html`` with
overlaid plots, one folder per case under ``--out``.

This is the command only: it finds a shipped case's ``CROSSCHECK`` in
``sphdem.validation.cases.<name>`` and hands it, or a case file, to the machinery in
:mod:`sphdem.validation.crosscheck`, which imports no case.
"""
from __future__ import annotations

import importlib
import os
from pathlib import Path

import numpy as np

from sphdem.errors import InputError
from sphdem.validation.crosscheck import CrossCheck, Report, Run, run_crosscheck
from sphdem.devices import device_arg

SHIPPED = ("dem_impact", "dem_incline", "dem_settling", "dem_collapse", "dem_stone")


def shipped(name: str) -> CrossCheck | None:
    if name not in SHIPPED:
        return None
    return importlib.import_module(f"sphdem.validation.cases.{name}").CROSSCHECK


def run_case(source: str, runs: list[Run] | None, device: str | None, out_dir: Path, **options) -> Report:
    """Cross-check one case, a shipped name or a case file, on ``device`` (None: CUDA if there is
    one); ``options`` are those of :func:`~sphdem.validation.crosscheck.run_crosscheck`."""
    from sphdem.devices import default_device

    return run_crosscheck(shipped(source) or source, runs, device or default_device(), out_dir, **options)


# ---- command line ------------------------------------------------------------------------

def add_arguments(parser):
    parser.add_argument("target", choices=["dem"], help="what to cross-check (DEM engines)")
    parser.add_argument("cases", nargs="+", help=f"case files, or shipped cases: {', '.join(SHIPPED)}")
    parser.add_argument("--engines", default=None,
                        help="engines to run, comma separated (default: the case's own runs, for a case file "
                        "warp_dem,liggghts; '' = none, e.g. to compare trajectory files only)")
    parser.add_argument("--trajectory", action="append", default=[], metavar="LABEL=FILE",
                        help="add another code's trajectory file (HDF5, docs/crosscheck.md); repeatable")
    parser.add_argument("--reference", default="liggghts", help="label every code is compared with")
    parser.add_argument("--interval", type=float, default=None, help="sampling interval, s")
    parser.add_argument("--tolerance", type=float, default=0.03, help="tolerance of the generic metrics")
    parser.add_argument("--quick", action="store_true", help="the shipped cases' small variants")
    parser.add_argument("--device", type=device_arg, default=None, help="Warp device")
    parser.add_argument("--out", default="out/crosscheck", help="report folder (one sub-folder per case)")
    parser.add_argument("--save-trajectories", action="store_true", help="also write each code's trajectory")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                        help="runs at once: LIGGGHTS, and Warp DEM on the CPU, each in its own process (default: the CPU count)")
    parser.add_argument("--export-initial", metavar="FILE", default=None,
                        help="write the case's initial particles as a one-sample trajectory and stop")


def parse_trajectories(items: list[str]) -> dict:
    from sphdem.adapters.dem_simulation import Trajectory

    out = {}
    for item in items:
        if "=" not in item:
            raise InputError(f"--trajectory {item!r}: expected LABEL=FILE")
        label, path = item.split("=", 1)
        out[label] = Trajectory.load(Path(path), code=label)
    return out


def export_initial(source: str, path: Path, quick: bool) -> Path:
    from sphdem.adapters.dem_build import build_particles
    from sphdem.adapters.dem_simulation import Trajectory
    from sphdem.case import load

    check = shipped(source)
    case = load(check.case_file(quick) if check else source)
    p = build_particles(case.dem, "liggghts" if any(b.representation != "bonded" for b in case.dem.bodies)
                        else "warp_dem", base_dir=case.base_dir)
    t = Trajectory(code="initial", case=case.case.name, time=np.zeros(1), id=p.ids, radius=p.radius,
                   position=p.position[None], velocity=p.velocity[None], angular_velocity=p.angular_velocity[None],
                   mass=p.mass, body=p.body)
    return t.save(path)


def main(args) -> int:
    from sphdem.devices import default_device

    if args.export_initial:
        path = export_initial(args.cases[0], Path(args.export_initial), args.quick)
        print(f"initial particles of {args.cases[0]} written to {path}")
        return 0
    device = args.device or default_device()
    if args.jobs < 1:
        raise InputError(f"--jobs: must be at least 1, got {args.jobs}")
    known = {"warp_dem", "liggghts"}
    runs = None
    if args.engines is not None:
        names = [e for e in args.engines.split(",") if e]
        for e in names:
            if e not in known:
                raise InputError(f"--engines: unknown engine {e!r} (choose from {', '.join(sorted(known))})")
        runs = [Run(e, e) for e in names]
    extra = parse_trajectories(args.trajectory)
    failed = 0
    for source in args.cases:
        name = shipped(source).name if shipped(source) else Path(source).stem
        out = Path(args.out) / name
        rep = run_case(source, runs, device, out, quick=args.quick, trajectories=extra, reference=args.reference,
                       interval=args.interval, save_trajectories=args.save_trajectories, tolerance=args.tolerance,
                       jobs=args.jobs)
        ok = all(m.passed for m in rep.metrics) and bool(rep.metrics)
        failed += not ok
        print(f"{name}: {'pass' if ok else 'FAIL'} ({sum(m.passed for m in rep.metrics)}/{len(rep.metrics)} "
              f"metrics) -> {out / 'report.html'}")
        for m in rep.metrics:
            print(f"  {'ok  ' if m.passed else 'FAIL'} {m.name}: {m.value:.6g} (ref {m.reference:.6g}, "
                  f"error {m.error:.3g}, tol {m.tolerance:.3g})")
    return 1 if failed else 0
