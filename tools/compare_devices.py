"""Same SPH steps on two Warp devices: ``write REF.npz`` on one (cpu), ``check REF.npz`` on another (cuda).

The GPU machine has no CPU JIT, so the CPU result travels as a file. Prints the largest
differences of position, velocity and density after a fixed number of fixed-dt steps.
"""
import math
import sys
from pathlib import Path

import numpy as np
import warp as wp

from sphdem.case import load
from sphdem.adapters.warp_sph.solver import SphSolver
from sphdem.validation.runs import variant

CASE = Path(__file__).resolve().parents[1] / "validation" / "cases" / "dambreak" / "case.toml"
STEPS = 200


def simulate(device: str) -> dict:
    case = variant(load(CASE), sph={"dp": 0.05715 / 12, "dt": 5.0e-5})
    s = SphSolver(case, device)
    s.end_steps_at(math.inf)
    for _ in range(STEPS):
        s.step()
    s.sync()
    h = s.host_arrays()
    return {k: h[k] for k in ("x", "v", "rho", "id")}


def main(mode: str, path: str) -> None:
    wp.config.quiet = True
    if mode == "write":
        np.savez(path, **simulate("cpu"))
        print(f"wrote {path}")
        return
    ref = np.load(path)
    got = simulate("cuda:0")
    assert np.array_equal(ref["id"], got["id"])
    fluid_speed = np.abs(ref["v"]).max()
    print(f"CPU vs CUDA after {STEPS} steps of the a/12 dam break ({len(ref['id'])} particles, float32):")
    print(f"  max |dx| = {np.abs(ref['x'] - got['x']).max():.3e} m (dp = {0.05715 / 12:.3e} m)")
    print(f"  max |dv| = {np.abs(ref['v'] - got['v']).max():.3e} m/s (max speed {fluid_speed:.3f} m/s)")
    print(f"  max |drho|/rho = {np.abs(ref['rho'] - got['rho']).max() / 1000:.3e}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
