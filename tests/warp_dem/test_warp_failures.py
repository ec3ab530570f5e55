"""Warp's errors of a failing device end as EngineFailure naming the engine, its step and time.

A CUDA error cannot happen on the CPU, so each test injects the RuntimeError that Warp raises
(its own wording: an allocation, a synchronisation, a copy or a graph launch that failed) where
Warp would raise it, and checks what reaches the caller; any other RuntimeError passes unchanged.
The SPH solver's instability report (SimulationAborted) is checked here too: counts and times agree.
"""
from __future__ import annotations

import pickle

import numpy as np
import pytest

from sphdem.adapters.warp_dem.engine import WarpDem
from sphdem.adapters.warp_sph.solver import SphSolver
from sphdem.case import loads
from sphdem.errors import EngineFailure, SimulationAborted

DEM = """
[case]
name = "f"
[dem]
dt = 1e-5
end_time = 1e-3
domain_min = [0.0, 0.0, 0.0]
domain_max = [1.0, 1.0, 1.0]
[[dem.materials]]
name = "rock"
[[dem.spheres]]
material = "rock"
radius = 0.1
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 0.4]
"""

#: fluid shot upwards out of the top of the domain: every particle leaves it, step after step
ESCAPE = """
[case]
name = "escape"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.2, 0.2]
[physics]
gravity = [0.0, 0.0, 0.0]
[sph]
dp = 0.02
max_velocity = 20.0
sync_every = 40
[[fluid]]
min = [0.04, 0.04, 0.12]
max = [0.16, 0.16, 0.16]
velocity = [0.0, 0.0, 20.0]
[run]
end_time = 0.01
"""

LAUNCH_FAILED = "Failed to synchronize device cuda:0: an illegal memory access was encountered"


def raiser(text: str):
    def fail(*args, **kwargs):
        raise RuntimeError(text)
    return fail


@pytest.fixture
def engine():
    e = WarpDem(loads(DEM, "f.toml"), "cpu")
    e.step(40)  # past the first displacement checks
    return e


def test_warp_dem_failed_kernel_surfaces_at_the_flags_read(engine, monkeypatch):
    monkeypatch.setattr(engine.stepper.flag_host, "numpy", raiser(LAUNCH_FAILED))
    with pytest.raises(EngineFailure) as err:
        engine.step(64)  # the next read of the flags, at most MAX_BATCH steps on
    f = err.value
    assert f.exit_code == 4 and f.engine == "Warp DEM on cpu"
    assert 40 < f.step <= 40 + 64 and f.time == pytest.approx(f.step * 1e-5)
    assert "a kernel failed on the device" in f.detail and LAUNCH_FAILED in f.detail
    assert isinstance(f.__cause__, RuntimeError)


def test_warp_dem_out_of_memory_when_the_lists_grow(engine, monkeypatch):
    from sphdem.adapters.warp_dem import neighbours

    monkeypatch.setattr(neighbours, "_grow", raiser("Failed to allocate 123456789 bytes on device 'cuda:0'"))
    with pytest.raises(EngineFailure, match=r"^Warp DEM on cpu failed at step 40, t = 0\.0004 s: out of memory "
                                            r"on the device: .*Failed to allocate 123456789 bytes"):
        engine.lists.rebuild()


def test_warp_dem_graph_launch_error(engine, monkeypatch):
    class Failing:
        def launch(self):
            raise RuntimeError("Graph launch error: unspecified launch failure")

    engine.stepper.invalidate()
    monkeypatch.setattr(engine.stepper, "_record", lambda phase: [Failing()])
    with pytest.raises(EngineFailure, match="Warp DEM on cpu failed at step 40.*Graph launch error"):
        engine.step(1)


def test_other_runtime_errors_pass_unchanged(engine, monkeypatch):
    monkeypatch.setattr(engine.stepper.flag_host, "numpy", raiser("Invalid number of arguments for kernel k"))
    with pytest.raises(RuntimeError, match="Invalid number of arguments") as err:
        engine.step(64)
    assert not isinstance(err.value, EngineFailure)


def test_sph_failed_kernel_surfaces_at_the_sync(monkeypatch):
    s = SphSolver(loads(ESCAPE, "escape.toml"), "cpu")
    s.advance(5e-4)
    steps, t = s.steps, s.time
    monkeypatch.setattr(s.time_d, "numpy", raiser(LAUNCH_FAILED))
    with pytest.raises(EngineFailure) as err:
        s.advance(1e-3)
    f = err.value
    assert (f.engine, f.step, f.time) == ("SPH on cpu", steps, t)  # the last synchronised state
    assert LAUNCH_FAILED in f.detail and str(f).startswith(f"SPH on cpu failed at step {steps}, t = ")


def test_engine_failure_survives_a_worker_process():
    f = EngineFailure("LIGGGHTS", "its process was killed", 205, 0.0205, "/x/liggghts.log").with_kept("kept: frames")
    g = pickle.loads(pickle.dumps(f))
    assert (g.engine, g.detail, g.step, g.time, g.log, g.kept) == (f.engine, f.detail, 205, 0.0205, f.log, f.kept)
    assert str(g) == str(f) and g.exit_code == 4


def test_sph_instability_report_counts_and_times_agree():
    s = SphSolver(loads(ESCAPE, "escape.toml"), "cpu")
    with pytest.raises(SimulationAborted) as err:
        s.advance(0.01)
    e = err.value
    assert (e.time, e.step) == (s.time, s.steps)  # where the run stopped: the state of the last frame
    assert e.first_time == min(p["time"] for p in e.particles) < e.time
    assert e.reports > len(e.particles) == 16  # every report counted, the first 16 kept
    lines = str(e).splitlines()
    assert lines[0] == f"run stopped at t = {e.time:.6g} s (step {e.step}): left the domain"
    assert lines[1] == (f"  first fault at t = {e.first_time:.6g} s; {e.reports} reports in all (a particle is "
                        "reported at every step it stays so), the first 16 kept; 10 of the 16 listed:")
    assert sum(ln.startswith("  particle id ") for ln in lines) == 10 and lines[-1] == "  ... and 6 more kept"
    assert np.all(np.array([p["position"][2] for p in e.particles]) > 0.2)
    again = pickle.loads(pickle.dumps(e))
    assert (again.first_time, again.reports, str(again)) == (e.first_time, e.reports, str(e))
