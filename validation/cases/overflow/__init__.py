"""Tsunami overflow of a caisson breakwater (issue 6): permeable against impermeable mound.

The seed's finding: with the permeable model (porosity, drag and pressure share inside the
stones) the overflow moves the mound and the armour downstream; with the impermeable model
(one SPH particle pinned on each sphere: the water cannot enter the stones) they barely move.
This case runs both models of the same settled packing, and a dry control (the same stones,
DEM only, no water) that shows how much the stones move without any fluid, then checks:

- permeable mound: mean downstream displacement at least PERMEABLE_MIN (a fifth) of a mound
  stone's nominal diameter Dm = 0.56 m: the head across the breakwater drives seepage through
  the mound under the caisson. Measured on the coarse case (1.8 s, Warp DEM, CPU): 0.398 m;
- mound: the impermeable mean downstream displacement at most half the permeable one
  (measured 0.036 / 0.398 = 0.09 with the pinned particles' relative pressure term, 0.072 / 0.398
  with the symmetric one);
- impermeable armour: mean downstream displacement at most IMPERMEABLE_MAX = 0.15 D
  (D = 0.90 m). Measured 0.006 m = 0.007 D (symmetric term 0.033 m), no stone moved by a
  diameter;
- full runs only (10 s on the GPU; the coarse run ends before the nappe crosses the 12 m crown
  onto the armour; there the seepage alone moves the permeable armour 0.201 m against the
  impermeable 0.006 m): permeable armour at least D/5 downstream, impermeable armour at most
  half as far;
- dry control: the stones' mean displacement stays below DRY_MAX (what moves, the water moved).

quick = the coarse configuration (committed case files in coarse/, 1.8 s, 2 CPU cores);
full = the GPU configuration, built (settled) on the device first, 10 s.
"""
from __future__ import annotations

import json
from pathlib import Path


from ...metrics import CaseResult, Metric, ValidationCase
from ...runs import run
from .layout import COARSE, FULL

HERE = Path(__file__).parent
COARSE_DIR = HERE / "coarse"
#: thresholds as fractions of the armour stone's nominal diameter D (0.898 m)
PERMEABLE_MIN = 0.2
IMPERMEABLE_MAX = 0.15
DRY_MAX = 0.02
SOURCE = "seed: permeable model moves mound and armour downstream, impermeable barely"


def case_files(quick: bool, device: str, work: Path) -> dict[str, Path]:
    if quick:
        return {m: COARSE_DIR / f"{COARSE.name}_{m}.toml" for m in ("permeable", "impermeable")}
    from .geometry import build

    return build(FULL, work / "case", device)


def dry_control(case_path: Path, device: str, work: Path) -> dict:
    """The run's stones with no water for the run's end time: per-group stone displacements."""
    from sphdem.adapters.dem_engine import make_engine
    from sphdem.case import load

    from .stones import displacement, group_summary

    case = load(case_path)
    eng = make_engine(case.dem.engine, case, device, work / "dry")
    try:
        first = dict(eng.frame_fields())
        eng.step(int(round(case.run.end_time / case.dem.dt)))
        last = dict(eng.frame_fields())
    finally:
        eng.close()
    from sphdem.adapters.dem_build import build_particles

    names = build_particles(case.dem, case.dem.engine).group_names
    return group_summary(displacement(first, last), names)


def run_case(quick: bool, device: str, work: Path) -> CaseResult:
    from .report import compare, make_report

    work = Path(work)
    files = case_files(quick, device, work)
    outs = {m: run(p, work, device, name=m) for m, p in files.items()}
    summaries = {m: make_report(o) for m, o in outs.items()}
    cmp = compare(outs["permeable"], outs["impermeable"], work)
    dry = dry_control(files["permeable"], device, work)
    (work / "dry_control.json").write_text(json.dumps(dry, indent=2))
    perm, imp = cmp["permeable"]["groups"], cmp["impermeable"]["groups"]
    D = perm["armour"]["diameter"]
    Dm = perm["mound"]["diameter"]
    res = CaseResult()
    res.metrics += [
        Metric("permeable mound: (Dm/5) / mean downstream displacement (<= 1: the mound moved at least Dm/5)",
               PERMEABLE_MIN * Dm / max(perm["mound"]["mean_downstream"], 1e-12), 1.0, 0.0, relative=False,
               kind="max", source=SOURCE),
        Metric("mound: impermeable / permeable mean downstream displacement",
               max(imp["mound"]["mean_downstream"], 0.0) / max(perm["mound"]["mean_downstream"], 1e-12), 0.5, 0.0,
               relative=False, kind="max", source=SOURCE),
        Metric("impermeable armour: mean downstream displacement", imp["armour"]["mean_downstream"],
               IMPERMEABLE_MAX * D, 0.0, unit="m", relative=False, kind="max", source=SOURCE),
        Metric("dry control (no water): armour mean displacement", dry["armour"]["mean_magnitude"], DRY_MAX * D, 0.0,
               unit="m", relative=False, kind="max", source="the stones rest when no water acts"),
    ]
    if not quick:  # the coarse 1.8 s run ends before the nappe has crossed the crown onto the armour
        res.metrics += [
            Metric("permeable armour: (D/5) / mean downstream displacement (<= 1: the layer moved at least D/5)",
                   PERMEABLE_MIN * D / max(perm["armour"]["mean_downstream"], 1e-12), 1.0, 0.0, relative=False,
                   kind="max", source=SOURCE),
            Metric("armour: impermeable / permeable mean downstream displacement",
                   max(imp["armour"]["mean_downstream"], 0.0) / max(perm["armour"]["mean_downstream"], 1e-12), 0.5,
                   0.0, relative=False, kind="max", source=SOURCE),
        ]
    for model, r in cmp.items():
        for grp, g in r["groups"].items():
            res.notes.append(f"{model} {grp}: {g['stones']} stones, {100 * g['fraction_moved']:.1f} % moved more than "
                             f"one diameter ({g['diameter']:.2f} m), mean downstream {g['mean_downstream']:+.3f} m, "
                             f"largest {g['max_downstream']:+.2f} m; eroded area {r['eroded_area']:.2f} m^2")
    for model, s in summaries.items():
        lv = ", ".join(f"{k} {v:.2f} m" for k, v in s.get("levels_final", {}).items())
        res.notes.append(f"{model}: final levels {lv}; recycled {s.get('recycled_volume_per_width', 0.0):.1f} m^2 "
                         f"per metre of breakwater")
    res.plots.append(("eroded profile, permeable vs impermeable", work / "compare.png"))
    for m, o in outs.items():
        rep = o / "report"
        res.plots += [(f"{m}: stone displacement", rep / "displacement.png"), (f"{m}: water levels", rep / "levels.png")]
        sides = sorted(rep.glob("side_t*.png"))
        if sides:
            res.plots.append((f"{m}: side view at the end", sides[-1]))
    res.notes.append("dry control: " + ", ".join(f"{k} mean |d| {v['mean_magnitude']:.4f} m" for k, v in dry.items()))
    return res


CASE = ValidationCase("overflow", "Tsunami overflow: permeable vs impermeable rubble mound", run_case)
