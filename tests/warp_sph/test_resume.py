"""A run killed at any moment resumes from its last checkpoint and reproduces the uninterrupted run."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from sphdem.output import load_checkpoint
from sphdem.output.frames import read_frame

CASE = """
[case]
name = "resume"
[domain]
min = [-0.02, 0.0, -0.02]
max = [0.2, 0.06, 0.12]
periodic = ["y"]
[sph]
dp = 0.006
artificial_viscosity = 0.02
integrator = "{integrator}"
sort_skin = {skin}
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.05, 0.06, 0.08]
[[walls]]
type = "tank"
min = [0.0, 0.0, 0.0]
max = [0.18, 0.06, 0.1]
open = ["+z", "-y", "+y"]
[run]
end_time = 0.05
[output]
frame_interval = 0.01
checkpoint_interval = 0.01
probe_interval = 0.005
[[probes]]
name = "front"
type = "front"
point = [0.0, 0.03, 0.0]
"""


def sphdem(*args):
    return [sys.executable, "-m", "sphdem", *args]


@pytest.mark.slow(seconds=120)
def test_killed_run_resumes_to_the_same_result(tmp_path):
    # the skin variants re-sort only now and then: their checkpoints must carry the cells' positions,
    # from which the neighbour list is listed again
    for integrator, skin, search in (("symplectic", 0.0, "cells"), ("verlet", 0.0, "cells"),
                                     ("symplectic", 0.1, "cells"), ("symplectic", 0.1, "list")):
        name = f"{integrator}_{skin:g}_{search}"
        case = tmp_path / f"{name}.toml"
        case.write_text(CASE.format(integrator=integrator, skin=skin).replace(
            "[sph]", f'[sph]\nneighbour_search = "{search}"'))
        full, cut = tmp_path / f"full_{name}", tmp_path / f"cut_{name}"
        subprocess.run(sphdem("run", str(case), "--device", "cpu", "--out", str(full)), check=True,
                       capture_output=True, timeout=600)

        proc = subprocess.Popen(sphdem("run", str(case), "--device", "cpu", "--out", str(cut)),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.time() + 300
        while time.time() < deadline:
            ck = load_checkpoint(cut) if (cut / "checkpoint.npz").exists() else None
            if ck is not None and ck[1]["time"] >= 0.02 - 1e-9:
                break
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert load_checkpoint(cut)[1]["time"] < 0.05, "the run finished before it could be killed"

        out = subprocess.run(sphdem("run", str(case), "--device", "cpu", "--out", str(cut), "--resume"),
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr
        frames_full = sorted((full / "frames").glob("frame_*.h5"))
        frames_cut = sorted((cut / "frames").glob("frame_*.h5"))
        assert len(frames_full) == len(frames_cut) == 6
        for a, b in zip(frames_full, frames_cut):
            attrs_a, blocks_a = read_frame(a)
            attrs_b, blocks_b = read_frame(b)
            assert attrs_a["time"] == attrs_b["time"]
            for field in ("position", "velocity", "density", "id"):
                assert np.array_equal(blocks_a["fluid"][field], blocks_b["fluid"][field]), (name, a.name, field)
        assert (full / "probes.csv").read_text() == (cut / "probes.csv").read_text()
        assert "frame_000005.h5" in (cut / "frames.xdmf").read_text()
