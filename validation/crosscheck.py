"""The DEM cross-check's machinery: one DEM case on several codes, and how they differ.

A :class:`CrossCheck` names a case's files, the codes to run (:class:`Run`: an engine,
perhaps a forced stone representation or a change of the case), the sampling and the case's
own physical analysis. :func:`run_crosscheck` records each code's trajectory, compares every
code with the reference code and writes ``report.json`` + ``report.html`` with overlaid
plots. Its helpers (centre-of-mass paths, contact intervals, bulk measures over
realisations, plots) are what the shipped cases (``validation/cases/dem_*``) build their
analyses from; a case file without one gets generic metrics. The cases import this module,
and this module imports no case: the command ``sphdem crosscheck`` (sphdem/crosscheck.py)
finds a shipped case's ``CROSSCHECK`` by name and runs it here.
"""
from __future__ import annotations

import html
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from sphdem.errors import InputError

from .metrics import CaseResult, Metric


@dataclass
class Run:
    """One code to run: a label, the engine, optionally a forced stone representation and a
    change of the case (e.g. an engine option) made before running."""

    label: str
    engine: str
    representation: str | None = None
    modify: Callable | None = None  # case -> case


@dataclass
class CrossCheck:
    """A shipped cross-check case: its case files, runs, sampling and physical analysis."""

    name: str
    title: str
    folder: Path
    runs: list[Run]
    analyse: Callable  # (trajectories: dict[label, Trajectory], case, reference: str) -> (metrics, notes)
    plots: Callable | None = None  # (trajectories, case, out_dir) -> [(title, png path)]
    interval: float | None = None  # sampling interval, s (None = the case's probe/frame interval)
    reference: str = "liggghts"
    quick_runs: list[Run] | None = None  # runs of the quick variant (None = the same runs)

    def case_file(self, quick: bool) -> Path:
        quick_file = self.folder / f"{self.name}_quick.toml"
        return quick_file if quick and quick_file.exists() else self.folder / f"{self.name}.toml"


@dataclass
class Report:
    case: str
    codes: list[str]
    reference: str
    metrics: list = field(default_factory=list)
    plots: list = field(default_factory=list)
    notes: list = field(default_factory=list)


# ---- running -----------------------------------------------------------------------------

def sample_interval(case, given: float | None) -> float:
    end = case.run.end_time if case.run is not None else case.dem.end_time
    interval = given or case.output.probe_interval or case.output.frame_interval or end / 200
    steps = max(1, int(round(interval / case.dem.dt)))
    return steps * case.dem.dt


def collect(case, runs: list[Run], device: str, work_dir: Path, interval: float, quiet: bool = False,
            jobs: int = 1) -> dict:
    """Trajectories of the runs, by label. With ``jobs`` > 1, up to that many runs go at once:
    LIGGGHTS computes in its own processes, Warp DEM on the CPU each run in a worker process
    (its CPU kernels use one core); Warp DEM on CUDA runs one run after another in this one.
    ``device`` is a Warp device the caller has chosen ("cpu", "cuda")."""
    from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
    from multiprocessing import get_context

    from sphdem.adapters.dem_simulation import record_trajectory

    warp_apart = jobs > 1 and str(device).startswith("cpu")
    apart = [r for r in runs if r.engine != "warp_dem" or warp_apart] if jobs > 1 else []
    workers = max(1, min(jobs, len(apart)))
    procs = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) \
        if warp_apart and any(r.engine == "warp_dem" for r in apart) else None

    def one(r: Run):
        if not quiet:
            print(f"  running {case.case.name} on {r.label} ...", flush=True)
        c = r.modify(case) if r.modify else case
        # a folder name LIGGGHTS reads safely ('#' starts a comment in its input)
        args = (c, r.engine, device, work_dir / re.sub(r"[^A-Za-z0-9_.-]", "_", r.label), interval)
        kw = {"label": r.label, "representation": r.representation}
        if procs is not None and r.engine == "warp_dem":
            return procs.submit(record_trajectory, *args, **kw).result()
        return record_trajectory(*args, **kw)

    try:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            pending = {r.label: pool.submit(one, r) for r in apart}
            out = {r.label: one(r) for r in runs if r.label not in pending}
            out.update({label: f.result() for label, f in pending.items()})
    finally:
        if procs is not None:
            procs.shutdown(cancel_futures=True)
    return {r.label: out[r.label] for r in runs}


def run_crosscheck(source: CrossCheck | str, runs: list[Run] | None, device: str, out_dir: Path,
                   quick: bool = False, trajectories: dict | None = None, reference: str = "liggghts",
                   interval: float | None = None, save_trajectories: bool = False, tolerance: float = 0.03,
                   quiet: bool = False, jobs: int = 1) -> Report:
    """Cross-check one case (a shipped case's CrossCheck or a case file); writes its report into out_dir.

    ``runs`` None takes the shipped case's own runs (Warp DEM and LIGGGHTS for a case file);
    ``jobs``: runs at once (see :func:`collect`).
    """
    from sphdem.case import load

    check = source if isinstance(source, CrossCheck) else None
    if check is not None:
        case = load(check.case_file(quick))
        if runs is None:
            runs = check.quick_runs if quick and check.quick_runs is not None else check.runs
        interval = interval or check.interval
    else:
        case = load(source)
        runs = [Run("warp_dem", "warp_dem"), Run("liggghts", "liggghts")] if runs is None else runs
    if case.dem is None:
        raise InputError(f"{check.name if check else source}: the case has no [dem] section to cross-check")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    trajs = collect(case, runs, device, out_dir / "runs", sample_interval(case, interval), quiet, jobs)
    trajs.update(trajectories or {})
    if reference not in trajs:
        raise InputError(f"--reference: no code labelled {reference!r} (have: {', '.join(trajs)})")
    if save_trajectories:
        for label, t in trajs.items():
            t.save(out_dir / f"trajectory_{label}.h5")
    report = Report(case.case.name, list(trajs), reference)
    for label, t in trajs.items():
        if len(t.id) != len(trajs[reference].id) or np.any(t.id != trajs[reference].id):
            raise InputError(f"trajectory {label!r}: its particle ids differ from {reference!r}'s "
                             "(start from the case's initial particles: sphdem crosscheck --export-initial)")
    if check is not None:
        report.metrics, report.notes = check.analyse(trajs, case, reference)
        if check.plots is not None:
            report.plots = check.plots(trajs, case, out_dir)
    else:
        report.metrics, report.notes = generic_metrics(trajs, reference, tolerance)
        report.plots = generic_plots(trajs, out_dir)
    write_report(report, out_dir)
    return report


def validation_run(check: CrossCheck, quick: bool, device: str, work_dir: Path):
    """ValidationCase.run of a shipped cross-check: the report's metrics as a CaseResult."""
    rep = run_crosscheck(check, None, device, Path(work_dir), quick=quick, quiet=True, jobs=os.cpu_count() or 1)
    return CaseResult(metrics=rep.metrics, plots=rep.plots, notes=rep.notes)


# ---- generic metrics -------------------------------------------------------------------

def com(traj, rows=None) -> np.ndarray:
    """Centre of mass (T, 3) of the rows (all when None), m."""
    m = traj.mass if traj.mass is not None else traj.radius**3
    sel = slice(None) if rows is None else rows
    w = m[sel]
    return np.einsum("tnk,n->tk", traj.position[:, sel], w) / w.sum()


def path_deviation(a: np.ndarray, b: np.ndarray) -> float:
    """max_t |a(t) - b(t)| / max_t |b(t) - b(0)|: a path's largest gap relative to b's travel."""
    n = min(len(a), len(b))
    travel = float(np.max(np.linalg.norm(b[:n] - b[0], axis=1)))
    return float(np.max(np.linalg.norm(a[:n] - b[:n], axis=1))) / max(travel, 1e-300)


def warp_option(**options) -> Callable:
    """A Run.modify that sets ``[dem.warp_dem]`` options."""
    import dataclasses

    def modify(case):
        wd = dataclasses.replace(case.dem.warp_dem, **options)
        engine_options = {**case.dem.engine_options, "warp_dem": wd}
        return dataclasses.replace(case, dem=dataclasses.replace(case.dem, engine_options=engine_options))
    return modify


#: label of the Warp DEM run with dt x (1 + 1e-9) that measures a chaotic case's spread
SPREAD = "warp_dem (dt x (1 + 1e-9))"


def spread_run() -> Run:
    """A second Warp DEM run whose time step differs by one part in 10^9: in a chaotic granular
    flow it is another realisation, and its difference from the first is the spread of a bulk
    measure at that size (the floor under any code-to-code difference)."""
    import dataclasses

    def modify(case):
        return dataclasses.replace(case, dem=dataclasses.replace(case.dem, dt=case.dem.dt * (1.0 + 1e-9)))
    return Run(SPREAD, "warp_dem", modify=modify)


#: what separates a run's label from its realisation number (``liggghts#3``)
REALISATION = "#"


def realisation_runs(engine: str, count: int, reseed: Callable) -> list[Run]:
    """``count`` runs of ``engine`` on realisations of a chaotic case: the first on the case as
    written, the k-th (k >= 1) on ``reseed(case, k)`` (another random start). They are labelled
    ENGINE, ENGINE#2, ...; :func:`compare_bulk` compares their mean with the reference's."""
    runs = [Run(engine, engine)]
    for k in range(1, count):
        runs.append(Run(f"{engine}{REALISATION}{k + 1}", engine, modify=lambda case, k=k: reseed(case, k)))
    return runs


def ensemble_of(label: str) -> str:
    return label.split(REALISATION, 1)[0]


def compare_bulk(measured: dict, reference: str, tolerances: dict, units: dict, scale: float, what: str,
                 full_size_only: tuple = ()):
    """Metrics 'code vs reference' of bulk measures of a chaotic case, and notes on their spread.

    Realisations of one code (labels CODE, CODE#2, ...; :func:`realisation_runs`) are averaged
    and their mean is what is compared; the notes give each measure's scatter over them and the
    standard error of the difference of the means. ``scale`` >= 1 widens the tolerances of a
    small variant: a bulk measure averages over the particles, so its chaotic noise grows as
    1/sqrt(N) and a variant with N_quick particles gets the full case's tolerance times
    sqrt(N_full / N_quick). With a SPREAD run the notes give the difference between the two
    Warp DEM realisations, a sample of that noise. Measures in ``full_size_only`` are noted,
    not checked, in a small variant (scale > 1).
    """
    spread = {}
    if SPREAD in measured and "warp_dem" in measured:
        spread = {k: abs(measured[SPREAD][k] - measured["warp_dem"][k]) / max(abs(measured["warp_dem"][k]), 1e-300)
                  for k in tolerances}
    groups: dict[str, list[dict]] = {}
    for label, vals in measured.items():
        groups.setdefault(ensemble_of(label), []).append(vals)
    mean = {g: {k: float(np.mean([v[k] for v in m])) for k in tolerances} for g, m in groups.items()}
    # standard error of each ensemble's mean (nan for a single realisation)
    sem = {g: {k: float(np.std([v[k] for v in m], ddof=1) / math.sqrt(len(m))) if len(m) > 1 else math.nan
               for k in tolerances} for g, m in groups.items()}
    metrics, notes = [], []
    for g, members in groups.items():
        if len(members) > 1:
            notes.append(f"{g}: {len(members)} realisations; scatter (standard deviation over them / mean): " +
                         ", ".join(f"{k} {sem[g][k] * math.sqrt(len(members)) / abs(mean[g][k]):.2%}"
                                   for k in tolerances))
    ref = mean[reference]
    n_ref = len(groups[reference])
    for g, vals in mean.items():
        if g in (reference, SPREAD):
            continue
        n = len(groups[g])
        for key, tol in tolerances.items():
            diff = abs(vals[key] - ref[key]) / abs(ref[key])
            if n > 1 or n_ref > 1:
                se = math.sqrt(np.nansum([sem[g][key] ** 2, sem[reference][key] ** 2])) / abs(ref[key])
                notes.append(f"{g} vs {reference}: {key} means differ by {diff:.2%} +- {se:.2%} (one standard "
                             f"error, {n} and {n_ref} realisations)")
            if scale > 1.0 and key in full_size_only:
                notes.append(f"{g} vs {reference}: {key} {vals[key]:.6g} against {ref[key]:.6g} "
                             f"({diff:.2%}; checked only at full size)")
                continue
            src = f"{reference} on the same case ({what})"
            if n > 1 or n_ref > 1:
                src += f"; means of {n} and {n_ref} realisations"
            if scale > 1.0:
                src += f"; small variant: tolerance {tol:g} x sqrt(N_full / N) = {tol * scale:.3g}"
            metrics.append(Metric(f"{g} vs {reference}: {key}", vals[key], ref[key], tol * scale,
                                  unit=units.get(key, ""), source=src))
    if spread:
        notes.append("chaotic spread (warp_dem against the same run with dt x (1 + 1e-9)): " +
                     ", ".join(f"{k} {v:.2%}" for k, v in spread.items()))
    return metrics, notes


def contact_interval(t: np.ndarray, gap: np.ndarray) -> tuple[float, float]:
    """(start, end) of the first contact, s: where gap (m) first falls to <= 0 and first rises above
    0 again, linearly interpolated between samples; nan when the contact does not close."""
    inside = np.nonzero(gap <= 0.0)[0]
    if len(inside) == 0:
        return math.nan, math.nan
    i = inside[0]
    t_in = t[i] if i == 0 else t[i - 1] + (t[i] - t[i - 1]) * gap[i - 1] / (gap[i - 1] - gap[i])
    after = np.nonzero(gap[i:] > 0.0)[0]
    if len(after) == 0:
        return t_in, math.nan
    j = i + after[0]
    t_out = t[j - 1] + (t[j] - t[j - 1]) * (-gap[j - 1]) / (gap[j] - gap[j - 1])
    return float(t_in), float(t_out)


def kinetic_energy(traj) -> np.ndarray:
    m = traj.mass if traj.mass is not None else traj.radius**3
    return 0.5 * np.einsum("tn,n->t", np.sum(traj.velocity**2, axis=2), m)


def generic_metrics(trajs: dict, reference: str, tolerance: float):
    ref = trajs[reference]
    metrics = []
    groups = {}
    if ref.body is not None:
        for s in np.unique(ref.body[ref.body >= 0]):
            groups[f"stone {int(s)}"] = np.nonzero(ref.body == s)[0]
    groups["all particles"] = None
    for label, t in trajs.items():
        if label == reference:
            continue
        for g, rows in groups.items():
            metrics.append(Metric(f"{label}: centre-of-mass path of {g}", path_deviation(com(t, rows), com(ref, rows)),
                                  0.0, tolerance, relative=False, kind="max",
                                  source=f"max |COM - COM_{reference}| / COM travel of {reference}"))
        ke, ker = kinetic_energy(t), kinetic_energy(ref)
        n = min(len(ke), len(ker))
        metrics.append(Metric(f"{label}: kinetic-energy history", float(np.max(np.abs(ke[:n] - ker[:n])) /
                                                                    max(float(ker.max()), 1e-300)),
                              0.0, tolerance, relative=False, kind="max",
                              source=f"max |KE - KE_{reference}| / max KE_{reference}"))
    return metrics, [f"generic metrics with tolerance {tolerance:g} (no case-specific analysis for this case)"]


# ---- plots and report ---------------------------------------------------------------------

def plot_series(path: Path, title: str, xlabel: str, ylabel: str, series: dict) -> Path:
    """Overlaid line plot of {label: (x, y)} written as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    styles = ["-", "--", ":", "-."]
    for k, (label, (x, y)) in enumerate(series.items()):
        ax.plot(x, y, styles[k % len(styles)], label=label, linewidth=1.6)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def generic_plots(trajs: dict, out_dir: Path) -> list:
    ke = plot_series(out_dir / "kinetic_energy.png", "kinetic energy", "time (s)", "KE (J)",
                     {k: (t.time, kinetic_energy(t)) for k, t in trajs.items()})
    cz = plot_series(out_dir / "com_z.png", "centre of mass height", "time (s)", "z (m)",
                     {k: (t.time, com(t)[:, 2]) for k, t in trajs.items()})
    return [("kinetic energy", ke), ("centre of mass height", cz)]


def write_report(rep: Report, out_dir: Path) -> None:
    data = {"case": rep.case, "codes": rep.codes, "reference": rep.reference,
            "passed": all(m.passed for m in rep.metrics) and bool(rep.metrics),
            "metrics": [m.as_dict() for m in rep.metrics], "notes": rep.notes,
            "plots": [{"title": t, "file": Path(p).name} for t, p in rep.plots]}
    (out_dir / "report.json").write_text(json.dumps(data, indent=2, default=_json))
    rows = []
    for m in rep.metrics:
        tol = f"{m.tolerance:.3g}" + (" (rel.)" if m.relative and m.kind == "equal" else "")
        rows.append(f"<tr class={'ok' if m.passed else 'bad'}><td>{html.escape(m.name)}</td><td>{m.value:.6g}</td>"
                    f"<td>{m.reference:.6g}</td><td>{m.error:.3g}</td><td>{tol}</td><td>{html.escape(m.unit)}</td>"
                    f"<td>{'pass' if m.passed else 'FAIL'}</td><td>{html.escape(m.source)}</td></tr>")
    imgs = "".join(f"<figure><img src='{html.escape(Path(p).name)}'><figcaption>{html.escape(t)}</figcaption>"
                   f"</figure>" for t, p in rep.plots)
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in rep.notes)
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>DEM cross-check: {html.escape(rep.case)}</title>
<style>body{{font-family:sans-serif;margin:2em}} td,th{{padding:3px 8px;border-bottom:1px solid #ddd}}
tr.bad td{{background:#fdd}} tr.ok td:nth-child(7){{color:#070}} figure{{display:inline-block;margin:8px}}</style>
</head><body><h1>DEM cross-check: {html.escape(rep.case)}</h1>
<p>codes: {html.escape(', '.join(rep.codes))}; reference: {html.escape(rep.reference)}; overall:
<b>{'pass' if data['passed'] else 'FAIL'}</b></p>
<table><tr><th>metric</th><th>value</th><th>reference</th><th>error</th><th>tolerance</th><th>unit</th>
<th></th><th>reference source</th></tr>{''.join(rows)}</table><ul>{notes}</ul>{imgs}</body></html>"""
    (out_dir / "report.html").write_text(page)


def _json(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return str(o)
    return str(o)
