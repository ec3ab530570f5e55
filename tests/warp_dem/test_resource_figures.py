"""The figures sphdem.resources plans with: counts equal to what the builders make, and the bytes per
particle of the Warp arrays within 10 % of what the solver and Warp DEM allocate now.

Warp's allocation tracker (wp.ScopedMemoryTracker) gives the peak of the Warp arrays; a figure
that has gone stale (an engine that allocates more, or less) fails here.
"""
from __future__ import annotations

import glob
import re
import subprocess
import sys

import numpy as np
import pytest
import warp as wp

from sphdem import resources
from sphdem.adapters.dem_build import build_particles
from sphdem.adapters.warp_dem.engine import WarpDem
from sphdem.adapters.warp_sph.geometry import build
from sphdem.adapters.warp_sph.parameters import derive
from sphdem.adapters.warp_sph.solver import SphSolver
from sphdem.case import load, loads

UNITS = {"B": 1, "KB": 1 << 10, "MB": 1 << 20, "GB": 1 << 30}

TANK = """
[case]
name = "tank"
[domain]
min = [-0.1, -0.1, -0.1]
max = [0.4, 0.4, 0.5]
[sph]
dp = 0.01
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.3, 0.3]
[[walls]]
type = "tank"
min = [0.0, 0.0, 0.0]
max = [0.3, 0.3, 0.4]
[run]
end_time = 0.1
"""

BED = """
[case]
name = "bed"
[dem]
dt = 1e-5
end_time = 1e-3
domain_min = [0.0, 0.0, 0.0]
domain_max = [1.0, 1.0, 1.0]
[[dem.materials]]
name = "rock"
[[dem.walls]]
type = "box"
material = "rock"
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 1.0]
[[dem.spheres]]
material = "rock"
radius = 0.0125
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 0.5]
"""


def peak_warp_bytes(make) -> int:
    """Peak bytes of Warp arrays on the CPU while ``make()`` runs."""
    report = []
    with wp.ScopedMemoryTracker("figure", print=False, report_func=report.append) as tracker:
        make()
        tracker.report()
    m = re.search(r"Peak usage:\s*\n\s*cpu\s+([\d.]+) (B|KB|MB|GB)", report[-1])
    return int(float(m.group(1)) * UNITS[m.group(2)])


def test_sph_bytes_per_particle():
    case = loads(TANK, "tank.toml")
    held = []

    def make():
        s = SphSolver(case, "cpu")
        for _ in range(2):
            s.step()
        s.sync()
        held.append(s)

    per = peak_warp_bytes(make) / held[0].n
    assert per == pytest.approx(resources.SPH_DEVICE_BYTES, rel=0.1), per


MEASURE_BED = """
import re, sys
import warp as wp
from sphdem.adapters.warp_dem.engine import WarpDem
from sphdem.case import loads
report = []
with wp.ScopedMemoryTracker("figure", print=False, report_func=report.append) as tracker:
    e = WarpDem(loads(sys.stdin.read(), "bed.toml"), "cpu")
    e.step(40)
    tracker.report()
print(e.n, re.search(r"Peak usage:\\s*\\n\\s*cpu\\s+([\\d.]+ [KMG]?B)", report[-1]).group(1))
"""


def test_warp_dem_bytes_per_sphere():
    # in a process of its own: the tracker's peak there is the engine's alone, whatever a test
    # before it in this process left allocated
    run = subprocess.run([sys.executable, "-c", MEASURE_BED], input=BED, capture_output=True, text=True, check=True)
    n, value, unit = run.stdout.split()[-3:]
    per = float(value) * UNITS[unit] / int(n)
    assert per == pytest.approx(resources.WARP_DEM_DEVICE_BYTES, rel=0.1), per


SPH_CASES = sorted(glob.glob("validation/cases/**/*.toml", recursive=True))


@pytest.mark.parametrize("path", SPH_CASES)
def test_counts_are_those_the_builders_make(path):
    case = load(path)
    if case.sph is not None:
        fluid, walls = resources.sph_counts(case)
        kind = build(case, derive(case)).kind
        assert walls == int(np.sum(kind == 1))
        assert fluid == pytest.approx(int(np.sum(kind == 0)), rel=0.1)  # bed lattices: within 10 % of their share
    if case.dem is not None and case.dem.engine != "none":
        assert resources.dem_count(case.dem)[0] == build_particles(case.dem, case.dem.engine).n
