"""Geometry builder of the tsunami overflow case: writes the case files from layout.py.

    python -m sphdem.validation.cases.overflow.geometry --config coarse --out DIR [--device cuda]

settles the stones (Warp DEM, DEM only, in air; see packing.py) and writes into DIR

    <name>_permeable.toml     the coupled case, permeable mound and armour (seed model 4-2)
    <name>_impermeable.toml   the same with the impermeable model (4-1); only [coupling].groups differs
    caisson.stl               the caisson as the DEM sees it (both files refer to it)
    stones.npz                the settled stones (centres, rotations) to rewrite the files without settling

``--engine liggghts`` writes ``engine = "liggghts"`` instead of "warp_dem" (the stones are then
rigid clumps); ``--from-stones`` reuses a stones.npz. Any layout parameter can be changed
with ``--set name=value`` (e.g. ``--set caisson_width=15 --set end_time=5``).
"""
from __future__ import annotations

import argparse
import ast
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from .casefile import CAISSON_STL, GROUPS, Packing, coupled_case
from .layout import CONFIGS, Overflow
from .meshes import write_caisson_stl
from .packing import build_packing

MODELS = ("permeable", "impermeable")


def save_stones(packing: Packing, g: Overflow, path: Path) -> None:
    arrays = {}
    for grp in GROUPS:
        arrays[f"{grp}_positions"] = packing.positions.get(grp, np.zeros((0, 3)))
        arrays[f"{grp}_rotations"] = packing.rotations.get(grp, np.zeros((0, 4)))
    np.savez(path, layout=json.dumps(layout_dict(g)), **arrays)


def load_stones(path: Path) -> Packing:
    with np.load(path) as f:
        p = Packing()
        for grp in GROUPS:
            p.positions[grp] = f[f"{grp}_positions"]
            p.rotations[grp] = f[f"{grp}_rotations"]
    return p


def layout_dict(g: Overflow) -> dict:
    out = {}
    for f in dataclasses.fields(g):
        v = getattr(g, f.name)
        out[f.name] = dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v
    return out


def write_cases(g: Overflow, packing: Packing, out: Path, engine: str = "warp_dem") -> dict[str, Path]:
    """Write both models' case files and the caisson mesh into ``out``; returns {model: path}."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_caisson_stl(g, out / CAISSON_STL)
    paths = {}
    for model in MODELS:
        p = out / f"{g.name}_{model}.toml"
        p.write_text(coupled_case(g, packing, model, engine))
        paths[model] = p
    return paths


def build(g: Overflow, out: Path, device: str = "cpu", engine: str = "warp_dem", log=print,
          stones: Path | None = None) -> dict[str, Path]:
    """Settle the stones (or read them from ``stones``) and write the case files."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if stones is not None:
        packing = load_stones(stones)
    else:
        packing = build_packing(g, device, out / "settle", log)
        save_stones(packing, g, out / "stones.npz")
    paths = write_cases(g, packing, out, engine)
    log(f"{g.name}: {packing.count('mound')} mound + {packing.count('armour')} armour stones; wrote "
        + ", ".join(str(p) for p in paths.values()))
    return paths


def parse_set(g: Overflow, items: list[str]) -> Overflow:
    changes = {}
    names = {f.name for f in dataclasses.fields(g)}
    for item in items:
        name, _, value = item.partition("=")
        if name not in names:
            raise SystemExit(f"--set {item}: no layout parameter {name!r} (see layout.py)")
        try:
            changes[name] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            changes[name] = value
    return g.with_(**changes)


def counts(paths: dict[str, Path]) -> str:
    """SPH (fluid, wall, pinned) and DEM sphere counts of written case files (no run)."""
    from sphdem.adapters.dem_build import build_particles
    from sphdem.adapters.warp_sph.geometry import build as build_sph, with_pinned
    from sphdem.adapters.warp_sph.parameters import derive
    from sphdem.case import load

    lines = []
    for model, path in paths.items():
        case = load(path)
        p = derive(case)
        parts = build_sph(case, p)
        dem = build_particles(case.dem, case.dem.engine)
        if model == "impermeable":
            parts = with_pinned(parts, dem.position, np.arange(dem.n), p)
        kinds = np.bincount(parts.kind, minlength=3)
        lines.append(f"{path.name}: {kinds[0]} fluid + {kinds[1]} wall + {kinds[2]} pinned SPH particles, "
                     f"{dem.n} DEM spheres in {len(dem.stones)} stones")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sphdem.validation.cases.overflow.geometry",
                                 description="write the overflow case files (settling the stones first)")
    ap.add_argument("--config", choices=sorted(CONFIGS), default="coarse")
    ap.add_argument("--out", required=True, help="folder for the case files")
    ap.add_argument("--device", default="cpu", help="Warp device of the settling runs (cpu, cuda)")
    ap.add_argument("--engine", choices=["warp_dem", "liggghts"], default="warp_dem",
                    help="[dem].engine written into the case files")
    ap.add_argument("--from-stones", type=Path, default=None, help="reuse a stones.npz instead of settling")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="change a layout parameter")
    ap.add_argument("--counts", action="store_true", help="print particle counts of the written files")
    args = ap.parse_args(argv)
    g = parse_set(CONFIGS[args.config], args.set)
    try:
        g.check()
    except ValueError as e:
        print(f"layout: {e}", file=sys.stderr)
        return 2
    paths = build(g, Path(args.out), args.device, args.engine, stones=args.from_stones)
    if args.counts:
        print(counts(paths))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
