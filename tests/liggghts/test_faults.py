"""Faults end cleanly: the right message, no hanging process, no shared memory left behind."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import warp as wp

from lgcases import dem_case, one_sphere, shm_segments, sphere_mass
from sphdem.adapters.liggghts.engine import LiggghtsDem
from sphdem.adapters.liggghts.process import LiggghtsError
from sphdem.errors import CaseError, EngineFailure, InputError, SimulationAborted

pytestmark = pytest.mark.liggghts

SCRIPT = """\
units si
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
region box block 0 1 0 1 0 1 units box
create_box 1 box
neighbor 0.01 bin
neigh_modify delay 0
fix m1 all property/global kn peratomtypepair 1 4e6
fix m2 all property/global kt peratomtypepair 1 1e6
fix m3 all property/global gamman_abs peratomtypepair 1 10
fix m4 all property/global gammat_abs peratomtypepair 1 10
fix m5 all property/global coefficientFriction peratomtypepair 1 0.5
pair_style gran model hooke/stiffness tangential history absolute_damping on
pair_coeff * *
create_atoms 1 single 0.5 0.5 0.5 units box
set atom 1 diameter 0.1 density 2000
timestep 1e-4
fix integr all nve/sphere
"""


def script_case(tmp_path, script: str | None, name: str = "user.in"):
    if script is not None:
        (tmp_path / name).write_text(script)
    return dem_case(tmp_path, "", dt=1e-4, extra=f'[dem.liggghts]\nscript = "{name}"\n')


def test_user_script_runs_with_coupling(tmp_path, no_leak):
    case = script_case(tmp_path, SCRIPT)
    with LiggghtsDem(case, "cpu", tmp_path / "work") as e:
        assert e.n == 1 and e.group_names == ["type1"]
        e.set_external(wp.array(np.array([[0.0, 0.0, 2.0]], np.float32), dtype=wp.vec3))
        e.step(10)
        m = 2000 * 4 / 3 * np.pi * 0.05**3
        assert e.frame_fields()["velocity"][0, 2] == pytest.approx(2.0 * 10 * 1e-4 / m, rel=1e-9)


def test_bad_script_line_is_an_input_error(tmp_path, no_leak):
    case = script_case(tmp_path, SCRIPT + "fix oops all no_such_style 1 2\nrun 10\n")
    t0 = time.monotonic()
    with pytest.raises(InputError) as err:
        LiggghtsDem(case, "cpu", tmp_path / "work")
    assert time.monotonic() - t0 < 15.0
    msg = str(err.value)
    assert "while reading its input" in msg
    assert "user.in:22: `fix oops all no_such_style 1 2`" in msg
    assert "ERROR" in msg and "no_such_style" in msg
    assert f"log: {tmp_path / 'work' / 'liggghts.log'}" in msg


def test_missing_files(tmp_path, no_leak):
    with pytest.raises(CaseError, match=r"dem\.liggghts\.script: LIGGGHTS script .*nope\.in not found"):
        LiggghtsDem(script_case(tmp_path, None, "nope.in"), "cpu", tmp_path / "work")
    stl = '[[dem.walls]]\ntype = "stl"\nmaterial = "rock"\nfile = "missing.stl"\n'
    with pytest.raises(CaseError, match=r"dem\.walls\[0\]\.file: STL file .*missing\.stl not found"):
        LiggghtsDem(dem_case(tmp_path, one_sphere([0.5, 0.5, 0.5]) + stl), "cpu", tmp_path / "work")
    case = script_case(tmp_path, SCRIPT.replace("create_atoms 1 single 0.5 0.5 0.5 units box",
                                                "read_data no_such.data add"))
    with pytest.raises(InputError, match=r"(?s)user\.in:18: `read_data no_such\.data add`.*Cannot open file"):
        LiggghtsDem(case, "cpu", tmp_path / "work")


def test_error_while_running_reaches_the_parent(tmp_path, no_leak):
    script = SCRIPT + "variable g equal 9.81/(step-5)\nfix grav all gravity v_g vector 0 0 -1\n"
    with LiggghtsDem(script_case(tmp_path, script), "cpu", tmp_path / "work") as e:
        e.step(2)
        with pytest.raises(LiggghtsError, match=r"(?s)while running.*ERROR: Divide by 0 in variable formula"):
            e.step(10)
        with pytest.raises(LiggghtsError, match="closed"):
            e.step(1)


@pytest.mark.parametrize("ranks", [1, 2])
def test_error_at_a_later_step_names_that_step_its_time_the_error_and_the_log(tmp_path, no_leak, ranks):
    script = SCRIPT + "variable g equal 9.81/(step-205)\nfix grav all gravity v_g vector 0 0 -1\n"
    case = dem_case(tmp_path, "", dt=1e-4, extra=f'[dem.liggghts]\nscript = "user.in"\nranks = {ranks}\n')
    (tmp_path / "user.in").write_text(script)
    with LiggghtsDem(case, "cpu", tmp_path / "work") as e:
        e.step(100)
        t0 = time.monotonic()
        with pytest.raises(EngineFailure) as err:
            e.step(500)  # steps 101 to 600; LIGGGHTS divides by zero in step 205
        assert time.monotonic() - t0 < 2.0
    f = err.value
    assert f.exit_code == 4 and f.engine == "LIGGGHTS"
    assert f.step == 205 and f.time == pytest.approx(205 * 1e-4, rel=1e-12)
    # one rank: its process exits; two: the first rank found gone (or mpirun, if it went first)
    assert re.match(r"(its process|mpirun) \(pid \d+\) exited with status 1|rank [01] of 2 \(pid \d+\) died",
                    f.detail), f.detail
    assert " while running DEM steps 101 to 600\n" in f.detail
    assert "LIGGGHTS said: ERROR: Divide by 0 in variable formula" in f.detail
    assert f.log == str(tmp_path / "work" / "liggghts.log") and os.path.isfile(f.log)
    first = str(f).splitlines()[0]
    assert first.startswith("LIGGGHTS failed at step 205, t = 0.0205 s: "), first
    assert f"its log: {f.log}" in str(f)


@pytest.mark.parametrize("ranks", [1, 2])
def test_kill_mid_run_names_what_died_when_and_not_the_restart_file(tmp_path, no_leak, ranks):
    body = one_sphere([0.3, 0.5, 0.5]) + one_sphere([0.7, 0.5, 0.5])
    case = dem_case(tmp_path, body, dt=1e-4, extra=f"[dem.liggghts]\nranks = {ranks}\n")
    with LiggghtsDem(case, "cpu", tmp_path / "work") as e:
        e.step(100)
        e.save_state()  # a checkpoint passes its restart file's path through the message buffer
        e.step_begin(10**8)  # steps 101 on, one long LIGGGHTS run
        time.sleep(0.8)
        pid, launcher = e._ctl.slots[ranks - 1].pid, e._proc.proc.pid
        os.kill(pid, signal.SIGKILL)
        t0 = time.monotonic()
        with pytest.raises(EngineFailure) as err:
            e.step_end()
        assert time.monotonic() - t0 < 1.0
    f = err.value
    who = f"its process (pid {launcher}) was killed by signal SIGKILL" if ranks == 1 else \
        f"rank 1 of 2 (pid {pid}) died"  # found within 20 ms; mpirun takes about a second
    assert f.detail.startswith(who), f.detail
    assert f"while running DEM steps 101 to {10**8 + 100}" in f.detail
    assert f.step > 100 and f"step {f.step} is the last it was seen at" in f.detail  # 0.8 s in: far past 100
    assert f.time == pytest.approx(f.step * 1e-4, rel=1e-12)
    assert "restart" not in str(f)
    assert f.log == str(tmp_path / "work" / "liggghts.log")


@pytest.mark.parametrize("ranks,sig", [(1, signal.SIGKILL), (1, signal.SIGSEGV), (2, signal.SIGKILL)])
def test_killed_rank_is_reported_within_a_second(tmp_path, no_leak, ranks, sig):
    body = one_sphere([0.3, 0.5, 0.5]) + one_sphere([0.7, 0.5, 0.5])
    case = dem_case(tmp_path, body, extra=f"[dem.liggghts]\nranks = {ranks}\n")
    with LiggghtsDem(case, "cpu", tmp_path / "work") as e:
        e.step(1)
        os.kill(e._ctl.slots[ranks - 1].pid, sig)
        t0 = time.monotonic()
        how = f"killed by signal {sig.name}" if ranks == 1 else f"rank {ranks - 1} .* died"
        with pytest.raises(LiggghtsError, match=how) as err:
            e.step(1)
        assert time.monotonic() - t0 < 1.0
        assert "log: " in str(err.value)


PARENT = """
import sys, time
from sphdem.case import load
from sphdem.adapters.liggghts.engine import LiggghtsDem
e = LiggghtsDem(load(sys.argv[1]), "cpu", sys.argv[2])
print(" ".join(str(e._ctl.slots[r].pid) for r in range(e.ranks)), e._proc.proc.pid, flush=True)
if sys.argv[3] == "long":
    e.step(10 ** 8)  # killed during one long LIGGGHTS run
time.sleep(60)
"""


@pytest.mark.parametrize("when,ranks", [("idle", 1), ("long", 1), ("long", 2)])
def test_killed_parent_ends_the_ranks(tmp_path, no_leak, when, ranks):
    body = one_sphere([0.3, 0.5, 0.5]) + one_sphere([0.7, 0.5, 0.5])
    case = dem_case(tmp_path, body, extra=f"[dem.liggghts]\nranks = {ranks}\n")
    parent = subprocess.Popen([sys.executable, "-c", textwrap.dedent(PARENT), case.source,
                               str(tmp_path / "work"), when], stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(p) for p in parent.stdout.readline().split()]  # the ranks, then their launcher
        assert not shm_segments(parent.pid), "the names must be unlinked once the ranks have mapped them"
        time.sleep(0.3)
        parent.kill()
        parent.wait()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 5.0 and any(os.path.exists(f"/proc/{p}") for p in pids):
            time.sleep(0.05)
        assert not [p for p in pids if os.path.exists(f"/proc/{p}")], "a rank outlived its parent by 5 s"
        assert not shm_segments(parent.pid)
    finally:
        parent.kill()


def test_particle_leaving_the_box_is_named(tmp_path, no_leak):
    body = one_sphere([0.9, 0.5, 0.5], 0.05, (20.0, 0.0, 0.0)) + one_sphere([0.3, 0.5, 0.5], 0.05)
    with LiggghtsDem(dem_case(tmp_path, body, dt=1e-4), "cpu", tmp_path / "work") as e:
        with pytest.raises(SimulationAborted, match=r"(?s)1 DEM particle.*left.*particle id 1 at") as err:
            for _ in range(20):
                e.step(5)
        assert [p["id"] for p in err.value.particles] == [1]
    keep = dem_case(tmp_path, body, dt=1e-4, extra='[dem.liggghts]\non_lost = "keep"\n')
    with LiggghtsDem(keep, "cpu", tmp_path / "work2") as e:
        with pytest.warns(RuntimeWarning, match=r"1 particle\(s\) left the box .* ids 1"):
            for _ in range(20):
                e.step(5)
        ff = e.frame_fields()
        assert ff["lost"].tolist() == [1, 0]
        f = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], np.float32)
        e.set_external(wp.array(f, dtype=wp.vec3))
        e.step(10)
        v = e.frame_fields()["velocity"]
        assert v[1, 0] == pytest.approx(10 * 1e-4 / sphere_mass(0.05), rel=1e-9)
        assert np.all(v[0] == 0.0)


def test_script_time_step_must_match_the_case(tmp_path, no_leak):
    case = script_case(tmp_path, SCRIPT.replace("timestep 1e-4", "timestep 2e-4"))
    with pytest.raises(CaseError, match=r"dem\.dt: 0\.0001 s, but the LIGGGHTS input runs with timestep 0\.0002 s"):
        LiggghtsDem(case, "cpu", tmp_path / "work")


def test_device_error_in_the_loads_passed_in_names_warp(tmp_path, no_leak):
    class FailedOnTheCard:  # a device array whose copy to the host meets a kernel that failed on it
        def numpy(self):
            raise RuntimeError("Warp copy error: an illegal memory access was encountered")

    with LiggghtsDem(dem_case(tmp_path, one_sphere([0.5, 0.5, 0.5])), "cpu", tmp_path / "work") as e:
        e.step(3)
        with pytest.raises(EngineFailure, match=r"^Warp on cpu \(the arrays LIGGGHTS exchanges with it\) failed at "
                                                r"step 3, t = 1\.5e-05 s: a kernel failed on the device.*copy error"):
            e.set_external(FailedOnTheCard())
