"""A LIGGGHTS run that fails as a user sees it: `sphdem run` in its own process, the child or the
parent killed mid-run, a script error at a later step. Each ends with its exit code and one message,
keeps its frames and checkpoint, leaves nothing in /dev/shm, and `--resume` then reproduces the
uninterrupted run bit for bit (CPU)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lgcases import shm_segments
from sphdem.output.frames import read_frame

pytestmark = [pytest.mark.liggghts, pytest.mark.slow(seconds=12)]

#: 4,096 spheres falling onto a floor for 0.5 s of 20,000 steps (about 3 s on one core): long
#: enough to be caught between its checkpoints (every 0.125 s)
CASE = """
[case]
name = "fall"
[dem]
engine = "liggghts"
dt = 2.5e-5
end_time = 0.5
gravity = [0.0, 0.0, -9.81]
domain_min = [0.0, 0.0, 0.0]
domain_max = [1.0, 1.0, 2.0]
[[dem.materials]]
name = "rock"
density = 2650.0
stiffness_normal = 4.0e6
restitution = 0.25
friction = 0.58
[[dem.spheres]]
group = "s"
material = "rock"
radius = 0.02
arrangement = "lattice"
spacing = 0.05
min = [0.1, 0.1, 0.3]
max = [0.9, 0.9, 1.1]
[[dem.walls]]
type = "plane"
material = "rock"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[output]
frame_interval = 0.125
checkpoint_interval = 0.125
"""


def sphdem(*args, **kw) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "sphdem", "run", *map(str, args), "--device", "cpu"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, **kw)


def finished(p: subprocess.Popen, timeout: float = 300) -> tuple[int, str]:
    _, err = p.communicate(timeout=timeout)
    return p.returncode, err


def message(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.strip() and not ln.startswith(("Warp ", "Module "))
            and "\r" not in ln and not ln.lstrip().startswith(("t =", "[", "resuming", "done", "note"))]


def last_frame(out: Path) -> dict:
    _, blocks = read_frame(sorted((out / "frames").glob("frame_*.h5"))[-1])
    return blocks["dem"]


def wait_for(path: Path, p: subprocess.Popen, timeout: float = 120) -> None:
    t0 = time.monotonic()
    while not path.exists():
        assert p.poll() is None, "the run ended before its first checkpoint"
        assert time.monotonic() - t0 < timeout, f"no {path.name} after {timeout} s"
        time.sleep(0.05)


def children(pid: int, running: str = "") -> list[int]:
    """The child processes of ``pid`` whose command line holds ``running``."""
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    kids = [int(x) for x in out.split()]
    return [k for k in kids if running in Path(f"/proc/{k}/cmdline").read_bytes().decode(errors="replace")]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("full")
    (folder / "case.toml").write_text(CASE)
    rc, err = finished(sphdem(folder / "case.toml", "--out", folder / "out"))
    assert rc == 0, err
    return last_frame(folder / "out")


def resumed_equals(case: Path, out: Path, reference: dict) -> None:
    rc, err = finished(sphdem(case, "--out", out, "--resume"))
    assert rc == 0, err
    got = last_frame(out)
    for field in ("position", "velocity", "id"):
        assert np.array_equal(got[field], reference[field]), field


def test_the_child_killed_mid_run_ends_with_exit_4_and_resumes_to_the_same_run(tmp_path, uninterrupted):
    (tmp_path / "case.toml").write_text(CASE)
    out = tmp_path / "out"
    p = sphdem(tmp_path / "case.toml", "--out", out)
    wait_for(out / "checkpoint.npz", p)
    (child,) = children(p.pid, "sphdem.adapters.liggghts.child")
    os.kill(child, signal.SIGKILL)
    rc, err = finished(p)
    lines = message(err)
    assert rc == 4, err
    assert lines[0].startswith("sphdem run: LIGGGHTS failed at step "), lines
    assert "killed by signal SIGKILL" in lines[0]
    assert any(ln.strip().startswith(f"its log: {out / 'dem' / 'liggghts.log'}") for ln in lines), lines
    assert any("checkpoint.npz at t = " in ln and "--resume" in ln for ln in lines), lines
    assert not shm_segments(p.pid)
    resumed_equals(tmp_path / "case.toml", out, uninterrupted)
    # the resume started LIGGGHTS afresh: the failed run's log is kept beside the new one
    assert "ERROR" not in (out / "dem" / "liggghts.log").read_text()
    assert (out / "dem" / "liggghts.1.log").stat().st_size > 0


def test_the_parent_killed_mid_run_takes_its_child_and_resumes_to_the_same_run(tmp_path, uninterrupted):
    (tmp_path / "case.toml").write_text(CASE)
    out = tmp_path / "out"
    p = sphdem(tmp_path / "case.toml", "--out", out)
    wait_for(out / "checkpoint.npz", p)
    kids = children(p.pid)
    p.kill()
    p.communicate()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 5.0 and any(os.path.exists(f"/proc/{k}") for k in kids):
        time.sleep(0.05)
    assert kids and not [k for k in kids if os.path.exists(f"/proc/{k}")], "the child outlived its parent by 5 s"
    assert not shm_segments(p.pid)
    resumed_equals(tmp_path / "case.toml", out, uninterrupted)


def test_a_script_error_at_a_later_step_ends_with_exit_4_naming_that_step(tmp_path):
    script = ("units si\natom_style granular\natom_modify map array\nboundary f f f\nnewton off\n"
              "communicate single vel yes\nregion box block 0 1 0 1 0 1 units box\ncreate_box 1 box\n"
              "neighbor 0.01 bin\nneigh_modify delay 0\n"
              "fix m1 all property/global kn peratomtypepair 1 4e6\nfix m2 all property/global kt peratomtypepair 1 1e6\n"
              "fix m3 all property/global gamman_abs peratomtypepair 1 10\n"
              "fix m4 all property/global gammat_abs peratomtypepair 1 10\n"
              "fix m5 all property/global coefficientFriction peratomtypepair 1 0.5\n"
              "pair_style gran model hooke/stiffness tangential history absolute_damping on\npair_coeff * *\n"
              "create_atoms 1 single 0.5 0.5 0.5 units box\nset atom 1 diameter 0.1 density 2000\n"
              "timestep 1e-4\nfix integr all nve/sphere\n"
              "variable g equal 9.81/(step-205)\nfix grav all gravity v_g vector 0 0 -1\n")
    (tmp_path / "user.in").write_text(script)
    case = ("[case]\nname = \"s\"\n[dem]\nengine = \"liggghts\"\ndt = 1e-4\nend_time = 0.05\n"
            "[dem.liggghts]\nscript = \"user.in\"\n[[dem.materials]]\nname = \"rock\"\n"
            "[output]\nframe_interval = 0.01\n")
    (tmp_path / "case.toml").write_text(case)
    p = sphdem(tmp_path / "case.toml", "--out", tmp_path / "out")
    rc, err = finished(p)
    lines = message(err)
    assert rc == 4, err
    assert lines[0].startswith("sphdem run: LIGGGHTS failed at step 205, t = 0.0205 s: "), lines
    assert any("LIGGGHTS said: ERROR: Divide by 0 in variable formula" in ln for ln in lines), lines
    assert any("kept in " in ln and "3 frame(s) up to t = 0.02 s" in ln for ln in lines), lines
    assert not shm_segments(p.pid)
