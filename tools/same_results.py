"""Do two versions of the code give the same results? Runs a fixed set of cases on the CPU and
writes, or compares exactly (bit for bit), what their output frames would hold.

    python tools/same_results.py write REF.npz [--only NAME,...]   # with one version of the code
    python tools/same_results.py check REF.npz [--only NAME,...]   # with another: exit 1 if any array differs

The set covers the paths a refactoring of the step can break: the coarse dam break (symplectic,
adaptive dt), the hydrostatic tank with the Verlet integrator, the coarse overflow case with both
coupling models (a short relaxation, then 200 SPH steps), the settling sphere on Warp DEM and on
LIGGGHTS (overlapped exchange), the packed Ergun bed, the submerged bed with an exchange every
4 SPH steps and the impermeable cluster in a stream. Each case runs through the same
:func:`sphdem.runner.make_simulation` a user's run goes through; what is compared is every array of
its frame blocks (fluid, walls, pinned particles, DEM spheres with their coupling forces).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "validation" / "cases"


def _cases():
    """name -> (case, what to run after the case's own preparation: SPH steps (int) at a fixed dt,
    or simulated seconds (float) at an adaptive one)."""
    from sphdem.case import load
    from sphdem.validation.runs import variant

    def coupled(path, steps, **coupling):
        case = load(path)
        if "settle_time" not in coupling and case.coupling.settle_time > 0:
            coupling["settle_time"] = 10 * case.sph.dt * case.coupling.sph_steps_per_exchange
        return variant(case, coupling=coupling), steps

    overflow = CASES / "overflow" / "coarse"
    return {
        "dambreak": (load(CASES / "dambreak" / "case.toml"), 0.05),
        "hydrostatic_verlet": (variant(load(CASES / "hydrostatic" / "quick.toml"), sph={"integrator": "verlet"}), 0.02),
        "overflow_permeable": coupled(overflow / "overflow_coarse_permeable.toml", 200),
        "overflow_impermeable": coupled(overflow / "overflow_coarse_impermeable.toml", 200),
        "settling_warp_dem": coupled(CASES / "coupled_settling" / "case.toml", 200),
        "settling_liggghts": (variant(load(CASES / "coupled_settling" / "case.toml"), dem={"engine": "liggghts"}), 200),
        "ergun_packed_bed": coupled(CASES / "coupled_ergun" / "case.toml", 100),
        "buoyancy_N4": coupled(CASES / "coupled_buoyancy" / "case.toml", 200, sph_steps_per_exchange=4),
        "impermeable_cluster": coupled(CASES / "coupled_impermeable" / "case.toml", 100),
    }


def run(case, length, work: Path) -> dict[str, np.ndarray]:
    """Frame-block arrays (flattened names) after the case's preparation and ``length``."""
    from sphdem.runner import make_simulation

    sim = make_simulation(case, "cpu", work)
    try:
        if hasattr(sim, "prepare"):
            sim.prepare()
        sim.advance(sim.time + (length * case.sph.dt if isinstance(length, int) else length))
        out = {"steps": np.array([sim.steps]), "time": np.array([sim.time])}
        for block, fields in sim.frame_blocks().items():
            for name, a in fields.items():
                out[f"{block}/{name}"] = np.asarray(a)
        return out
    finally:
        sim.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=["write", "check"])
    ap.add_argument("ref", type=Path)
    ap.add_argument("--only", default="", help="comma list of case names")
    args = ap.parse_args(argv)
    import warp as wp

    wp.config.quiet = True
    cases = _cases()
    names = [n for n in args.only.split(",") if n] or list(cases)
    ref = dict(np.load(args.ref, allow_pickle=False)) if args.mode == "check" else {}
    got, bad = {}, 0
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            case, length = cases[name]
            arrays = run(case, length, Path(tmp) / name)
            got.update({f"{name}:{k}": v for k, v in arrays.items()})
            if args.mode == "check":
                for k, v in arrays.items():
                    r = ref.get(f"{name}:{k}")
                    same = r is not None and r.shape == v.shape and r.dtype == v.dtype and np.array_equal(r, v)
                    if not same:
                        bad += 1
                        diff = np.abs(r.astype(float) - v.astype(float)).max() if r is not None and r.shape == v.shape \
                            else "shape/dtype/missing"
                        print(f"  DIFFERS {name}:{k}: max |diff| {diff}")
            print(f"{name}: {int(arrays['steps'][0])} steps to t = {float(arrays['time'][0]):.6g} s, "
                  f"{len(arrays)} arrays", flush=True)
    if args.mode == "write":
        np.savez(args.ref, **got)
        print(f"wrote {args.ref}")
        return 0
    missing = [k for k in ref if k.split(":")[0] in names and k not in got]
    for k in missing:
        print(f"  MISSING {k}")
    print("same results" if not bad and not missing else f"{bad + len(missing)} array(s) differ")
    return 0 if not bad and not missing else 1


if __name__ == "__main__":
    sys.exit(main())
