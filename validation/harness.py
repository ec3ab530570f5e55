"""``sphdem validate``: run the registered cases and write report.html and report.json.

Cases are discovered in ``sphdem.validation.cases`` (each sub-package defines ``CASE``).
A case whose requirement is missing (e.g. LIGGGHTS) is listed as not run, with the reason.
The exit code is 0 only if every case that ran passed.
"""
from __future__ import annotations

import importlib
import json
import pkgutil
import platform
import shutil
import time
import traceback
from pathlib import Path

from sphdem.errors import InputError

from . import cases as cases_pkg
from .metrics import CaseResult, ValidationCase
from .report import write_html
from . import runs
from sphdem.devices import device_arg


def discover() -> list[ValidationCase]:
    found = []
    for info in sorted(pkgutil.iter_modules(cases_pkg.__path__), key=lambda m: m.name):
        if not info.ispkg:
            continue
        mod = importlib.import_module(f"{cases_pkg.__name__}.{info.name}")
        if hasattr(mod, "CASE"):
            found.append(mod.CASE)
    return found


def case_names() -> list[str]:
    """Names of the registered cases, from the package's folders (for the help: nothing imported)."""
    return sorted(m.name for m in pkgutil.iter_modules(cases_pkg.__path__) if m.ispkg)


def _missing(needs) -> str | None:
    for need in needs:
        if need == "liggghts":
            import ctypes.util

            if shutil.which("liggghts") is None or ctypes.util.find_library("liggghts") is None:
                return "needs Debian's LIGGGHTS (make test installs it)"
        elif need == "cuda":
            import warp as wp

            if not wp.is_cuda_available():
                return "needs a CUDA device"
    return None


def versions(device: str) -> dict:
    import numpy
    import warp as wp

    import sphdem

    out = {"sphdem": sphdem.__version__, "warp": wp.config.version, "numpy": numpy.__version__,
           "python": platform.python_version(), "machine": platform.machine(), "host": platform.node()}
    out["device"] = f"{device}: {wp.get_device(device).name}"
    try:
        import subprocess

        q = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "liggghts"], capture_output=True, text=True)
        out["liggghts"] = q.stdout.strip() or "not installed"
    except OSError:
        out["liggghts"] = "unknown"
    return out


def _run_one(case: ValidationCase, quick: bool, device: str, out_dir: Path, log) -> dict:
    """Run one registered case into out_dir/<name> and return its report entry."""
    entry = {"name": case.name, "title": case.title}
    reason = _missing(case.needs)
    if reason:
        entry.update(status="not run", reason=reason)
        log(f"{case.name}: not run ({reason})")
        return entry
    work = out_dir / case.name
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    log(f"{case.name}: running ({'quick' if quick else 'full'}) ...")
    t0 = time.perf_counter()
    before = len(runs.reused)
    try:
        result: CaseResult = case.run(quick, device, work)
        notes = list(result.notes)
        if len(runs.reused) > before:
            shared = runs.reused[before:]
            notes.append(f"{len(shared)} measurement(s) taken from an earlier case of this report, not run again "
                         f"({', '.join(sorted(set(shared)))}); the wall time counts only what ran")
        entry.update(status="passed" if result.passed else "failed",
                     metrics=[m.as_dict() for m in result.metrics],
                     plots=[{"title": t, "file": str(Path(p).relative_to(out_dir))} for t, p in result.plots],
                     notes=notes)
    except Exception as e:  # a crash is a failed case, reported, not a crashed report
        entry.update(status="error", reason=f"{type(e).__name__}: {e}", traceback=traceback.format_exc())
    entry["wall_seconds"] = time.perf_counter() - t0
    log(f"{case.name}: {entry['status']} ({entry['wall_seconds']:.0f} s)")
    for m in entry.get("metrics", []):
        mark = "ok  " if m["passed"] else "FAIL"
        log(f"  {mark} {m['name']}: {m['value']:.6g} vs {m['reference']:.6g} {m['unit']} "
            f"(error {m['error']:.3g}, tolerance {m['tolerance']:.3g})")
    return entry


def run_all(quick: bool, device: str, out_dir: Path, only: list[str] | None = None, log=print) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    registered = discover()
    names = [c.name for c in registered]
    for name in only or []:
        if name not in names:
            raise InputError(f"--case: no validation case named {name!r} (known: {', '.join(names)})")
    selected = [c for c in registered if (not only or c.name in only) and (c.quick or not quick or only)]
    entries = []
    with runs.sharing():  # a run repeated by a later case (coupled_engines) is made once
        for case in selected:
            entries.append(_run_one(case, quick, device, out_dir, log))
    report = {"mode": "quick" if quick else "full", "versions": versions(device), "cases": entries,
              "passed": all(e["status"] in ("passed", "not run") for e in entries)}
    (out_dir / "report.json").write_text(json.dumps(report, indent=2, default=float))
    write_html(report, out_dir / "report.html")
    return report


def add_arguments(parser):
    parser.add_argument("--quick", action="store_true", help="coarse versions that fit 2 CPU cores (CI)")
    parser.add_argument("--device", type=device_arg, default=None, help="Warp device")
    parser.add_argument("--out", default="report", help="report folder (default: report)")
    parser.add_argument("--case", action="append", metavar="NAME",
                        help="run only this case (repeatable): " + ", ".join(case_names()))


def main(args) -> int:
    from sphdem.devices import default_device

    device = args.device or default_device()
    report = run_all(args.quick, device, Path(args.out), args.case)
    print(f"report: {Path(args.out) / 'report.html'}")
    return 0 if report["passed"] else 1
