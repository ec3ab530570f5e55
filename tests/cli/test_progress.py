"""What a user sees while a run goes: progress on wall time, one last line, Warp quiet unless --verbose,
and the help of `run` and `validate`."""
from __future__ import annotations

import functools
import io
import re
import subprocess
import sys
import time

import numpy as np
import pytest

import sphdem.runner as runner
from sphdem.case import load
from sphdem.cli import build_parser
from sphdem.output.frames import read_frame
from sphdem.progress import Progress
from test_bad_inputs import ONE_SPHERE
from test_case_errors import GOOD as FLUID

FINAL = re.compile(r"s wall$")


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_ticks_on_wall_time_and_ends_with_one_line():
    stream = io.StringIO()
    p = Progress(1.0, stream=stream, log_every=0.05)
    t0 = time.perf_counter()
    p.watch(lambda: (min(1.0, time.perf_counter() - t0), int(1000 * (time.perf_counter() - t0))), poll=0.01)
    time.sleep(0.4)
    p.update(1.0, 400)  # the end is left to finish()
    p.finish(1.0, 400)
    p.finish(1.0, 400)
    lines = stream.getvalue().splitlines()
    assert len(lines) >= 4 and all("ETA" in ln for ln in lines[:-1]), lines
    assert FINAL.search(lines[-1]) and sum(bool(FINAL.search(ln)) for ln in lines) == 1
    assert "ETA -" not in stream.getvalue()


def test_on_a_terminal_the_line_is_redrawn_and_ended_once():
    stream = Terminal()
    p = Progress(2.0, stream=stream, tty_every=0.0)
    p.update(0.5, 10)
    p.update(1.0, 20)
    p.finish(2.0, 40)
    text = stream.getvalue()
    assert text.count("\r[") == 3 and text.endswith("s wall\x1b[K\n") and text.count("\n") == 1
    assert "[" + "#" * 30 + "]" in text


def progress_lines(err: str, end: float) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("t = ") and f"/ {end:.4g} s" in ln]


def test_a_run_without_output_events_shows_progress_while_it_runs(tmp_path, monkeypatch, capsys):
    # frame and probe intervals 0: the loop waits in one advance from t = 0 to the end
    monkeypatch.setattr(runner, "Progress", functools.partial(Progress, log_every=0.05))
    path = tmp_path / "case.toml"
    path.write_text(FLUID.replace("end_time = 0.1", "end_time = 0.3"))
    runner.run_case(load(path), "cpu", tmp_path / "out")
    lines = progress_lines(capsys.readouterr().err, 0.3)
    assert len(lines) >= 2 and "ETA" in lines[0] and not lines[0].startswith("t = 0.3 ")
    assert FINAL.search(lines[-1]) and sum(bool(FINAL.search(ln)) for ln in lines) == 1


@pytest.mark.parametrize("engine", ["warp_dem", pytest.param("liggghts", marks=pytest.mark.liggghts)])
def test_a_dem_only_run_advances_in_pieces_to_the_same_result(tmp_path, monkeypatch, capsys, engine):
    monkeypatch.setattr(runner, "TICK", 0.002)  # pieces of a few steps
    monkeypatch.setattr(runner, "Progress", functools.partial(Progress, log_every=0.0))
    text = ONE_SPHERE.format(engine=engine).replace("end_time = 0.002", "end_time = 0.03").replace(
        "frame_interval = 0.001", "frame_interval = 0.0")
    text = text.replace("[output]", "[[dem.spheres]]\ngroup = \"t\"\nmaterial = \"rock\"\nradius = 0.05\n"
                        "min = [0.4, 0.4, 0.25]\nmax = [0.5, 0.5, 0.35]\nvelocity = [0.0, 0.0, 3.0]\n"
                        '[[dem.walls]]\ntype = "plane"\nmaterial = "rock"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n'
                        "[output]")
    path = tmp_path / "case.toml"
    path.write_text(text)
    runner.run_case(load(path), "cpu", tmp_path / "out")
    ticks = progress_lines(capsys.readouterr().err, 0.03)
    assert len(ticks) >= 5, ticks
    sim = runner.make_simulation(load(path), "cpu", tmp_path / "whole")
    try:
        sim.advance(0.03)  # the whole run in one call
        whole = sim.frame_blocks()["dem"]
    finally:
        sim.close()
    _, pieces = read_frame(tmp_path / "out" / "frames" / "frame_000001.h5")
    assert whole["velocity"][:, 2].min() > 0.5  # the spheres met: the upper one was knocked upwards
    for field in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(pieces["dem"][field], whole[field]), field


def sphdem(*args):
    return subprocess.run([sys.executable, "-m", "sphdem", *args], capture_output=True, text=True, timeout=300)


def test_warp_notices_only_with_verbose(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(ONE_SPHERE.format(engine="warp_dem"))
    quiet = sphdem("run", str(path), "--device", "cpu", "--out", str(tmp_path / "q"))
    loud = sphdem("run", str(path), "--device", "cpu", "--out", str(tmp_path / "v"), "--verbose")
    assert quiet.returncode == loud.returncode == 0, quiet.stderr + loud.stderr
    assert "Module " not in quiet.stdout + quiet.stderr and "initialized" not in quiet.stdout + quiet.stderr
    assert re.search(r"Module \S+ \S+ load on device 'cpu'", loud.stdout + loud.stderr)


def help_of(*command) -> str:
    parser = build_parser()
    sub = parser._subparsers._group_actions[0].choices[command[0]]
    return sub.format_help()


def test_run_help_states_every_exit_code():
    text = help_of("run")
    for code in ("0", "1", "2", "3", "4", "130"):
        assert re.search(rf"^  {code} +\S", text, re.M), code
    assert "--verbose" in text


def test_validate_help_lists_the_registered_cases():
    from sphdem.validation.harness import discover

    text = " ".join(help_of("validate").split())
    names = [c.name for c in discover()]
    assert len(names) > 5 and f"run only this case (repeatable): {', '.join(names)}" in text
