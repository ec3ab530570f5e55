"""Keep a GPU check's record (``gpu-check.json`` of tools/gpu_check.py) in docs/bench and make the
current-figures table of docs/performance.md from it.

    python tools/gpu_record.py add RECORD.json   # docs/bench/gpu-<date>-<commit>.json + gpu-latest.json
    python tools/gpu_record.py table             # rewrite the table in docs/performance.md
    python tools/gpu_record.py check             # exit 1 where the table differs from gpu-latest.json

The table sits between the two ``gpu-latest`` markers of docs/performance.md; nothing else there
is touched.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "docs" / "bench"
LATEST = BENCH / "gpu-latest.json"
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- gpu-latest: begin (tools/gpu_record.py table) -->", "<!-- gpu-latest: end -->"
GPUSPH_ACROSS_RUNS = 8.77  #: ms per step, GPUSPH DamBreak3D at 4.11 M on an H100 (../shared/gpu/PERF-FACTS.md)

#: (label, key, unit, target) of each row
ROWS = [
    ("bench sph, 4.11 M particles: ms per step (faster search)", "sph_4M_ms_per_step", "ms", "<= 5.85"),
    ("  ... over the cell rows", "sph_4M_cells_ms", "ms", ""),
    ("  ... over the neighbour list", "sph_4M_list_ms", "ms", ""),
    ("bench coupled, N = 1: SPH step alone", "coupled_N1_sph_ms", "ms", ""),
    ("bench coupled, N = 1: coupled step", "coupled_N1_ms", "ms", ""),
    ("bench coupled, N = 1: added by the coupling", "coupled_N1_added_percent", "%", "<= 15"),
    ("bench coupled, N = 1: coupler kernels", "coupled_N1_coupler_ms", "ms", ""),
    ("bench coupled, N = 1: exchange", "coupled_N1_exchange_ms", "ms", ""),
    ("bench overflow (full), permeable: ms per SPH step", "overflow_permeable_ms_per_step", "ms", "<= 1.0"),
    ("bench overflow (full), impermeable: ms per SPH step", "overflow_impermeable_ms_per_step", "ms", "<= 1.0"),
    ("CPU vs CUDA, dam break: largest position difference", "cpu_cuda_max_dx_m", "m", ""),
    ("CUDA tests passed / failed", "cuda_tests_passed", "", ""),
]


def cell(value, unit: str) -> str:
    if value is None:
        return "not measured"
    if isinstance(value, float):
        return f"{value:.3g} {unit}".strip() if unit != "%" else f"{value:.1f} %"
    return f"{value}"


def table(record: dict) -> str:
    base = record.get("baseline") or {}
    gpusph = record.get("gpusph_4M_ms_per_step")
    lines = [f"{record['card']}, warp-lang {record['warp']}, {record['date']}, commit {record['commit']}"
             + (f" beside commit {base['commit']}" if base.get("commit") else "")
             + ": `tools/gpu_check.sh` (docs/bench/gpu-latest.json).", "",
             "| figure | this commit |" + (" baseline |" if base else "") + " target |",
             "|---|---:|" + ("---:|" if base else "") + "---:|"]
    for label, key, unit, target in ROWS:
        mine = record.get(key)
        if key == "cuda_tests_passed" and mine is not None:
            mine = f"{mine} / {record.get('cuda_tests_failed', 0)}"
        theirs = f" {cell(base.get(key), unit)} |" if base else ""
        lines.append(f"| {label} | {cell(mine, unit)} |{theirs} {target} |")
    if gpusph is None:
        lines += ["", f"GPUSPH was not rebuilt in this check: the 1.5x target is taken against its "
                  f"{GPUSPH_ACROSS_RUNS} ms per step measured on an H100 in an earlier run (a ratio across runs)."]
    else:
        lines += ["", f"GPUSPH on the same card in the same check: {gpusph:.3g} ms per step."]
    return "\n".join(lines)


def with_table(doc: str, text: str) -> str:
    if BEGIN not in doc or END not in doc:
        raise SystemExit(f"{DOC}: the markers {BEGIN!r} and {END!r} are missing")
    head, rest = doc.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{text}\n{END}{tail}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["add", "table", "check"])
    ap.add_argument("record", nargs="?", type=Path)
    a = ap.parse_args(argv)
    if a.what == "add":
        if a.record is None or not a.record.is_file():
            print(f"gpu_record: add needs a record file (got {a.record})", file=sys.stderr)
            return 2
        rec = json.loads(a.record.read_text())
        BENCH.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(a.record, BENCH / f"gpu-{rec['date']}-{rec['commit']}.json")
        shutil.copyfile(a.record, LATEST)
        a.what = "table"
    rec = json.loads(LATEST.read_text())
    doc = DOC.read_text()
    new = with_table(doc, table(rec))
    if a.what == "check":
        if new != doc:
            print(f"{DOC}: the table differs from {LATEST} (run tools/gpu_record.py table)", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
