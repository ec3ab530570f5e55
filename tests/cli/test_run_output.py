"""The run folder: resuming with a changed or a corrupt checkpoint, the folder a refused run leaves,
what an engine failure keeps, and frames read back through meshio."""
from __future__ import annotations

import hashlib
import json
import shutil

import h5py
import meshio
import numpy as np
import pytest

from sphdem.case import load
from sphdem.cli import main
from sphdem.errors import EngineFailure
from sphdem.output.frames import read_frame
from sphdem.schema import dumps
from test_bad_inputs import LIG, ONE_SPHERE, SCRIPT, USER_IN, WDEM, _invoke, mesh, message_lines
from test_case_errors import GOOD as FLUID
from test_mesh_files import BOX, binary_stl

DEM_LONG = WDEM.replace("end_time = 0.002", "end_time = 0.004").replace(
    "frame_interval = 0.001", "frame_interval = 0.001\ncheckpoint_interval = 0.002")


def frames_of(out):
    return [read_frame(p) for p in sorted((out / "frames").glob("frame_*.h5"))]


def same_frames(a, b) -> None:
    fa, fb = frames_of(a), frames_of(b)
    assert len(fa) == len(fb)
    for (attrs_a, blocks_a), (attrs_b, blocks_b) in zip(fa, fb):
        assert attrs_a["time"] == attrs_b["time"] and blocks_a.keys() == blocks_b.keys()
        for block in blocks_a:
            for field in blocks_a[block]:
                assert np.array_equal(blocks_a[block][field], blocks_b[block][field]), (block, field)


def run(*args) -> tuple[int, str]:
    return _invoke(["run", *map(str, args), "--device", "cpu"])


def test_a_resume_may_change_run_length_and_output_intervals_and_records_the_case(tmp_path):
    short, longer = tmp_path / "short.toml", tmp_path / "longer.toml"
    short.write_text(WDEM)
    longer.write_text(WDEM.replace("end_time = 0.002", "end_time = 0.004").replace("frame_interval = 0.001",
                                                                                   "frame_interval = 0.0005"))
    out = tmp_path / "out"
    assert run(short, "--out", out)[0] == 0
    with np.load(out / "checkpoint.npz") as z:
        record = json.loads(bytes(z["__meta__"]).decode())["case"]
    text = dumps(load(short), load(short).base_dir)
    assert record == {"sha256": hashlib.sha256(text.encode()).hexdigest(), "toml": text}
    rc, err = run(longer, "--out", out, "--resume")
    assert rc == 0, err
    times = [attrs["time"] for attrs, _ in frames_of(out)]
    assert times == pytest.approx([0.0, 0.001, 0.002, 0.0025, 0.003, 0.0035, 0.004])
    assert (out / "case.toml").read_text() == longer.read_text()  # the folder shows the case that ran


def test_a_resume_with_another_case_is_refused_and_leaves_the_run(tmp_path):
    first, other = tmp_path / "a.toml", tmp_path / "b.toml"
    first.write_text(WDEM)
    other.write_text(WDEM.replace("radius = 0.05", "radius = 0.045").replace('name = "rock"', 'name = "rock"\nfriction = 0.3'))
    out = tmp_path / "out"
    assert run(first, "--out", out)[0] == 0
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    rc, err = run(other, "--out", out, "--resume")
    (line,) = message_lines(err)
    assert rc == 2 and f"the case differs from the one that wrote {out / 'checkpoint.npz'}" in line
    assert "dem.materials[0].friction: 0.58 there, 0.3 here; dem.spheres[0].radius: 0.05 there, 0.045 here" in line
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_a_corrupt_checkpoint_is_refused_then_a_good_one_resumes_to_the_uninterrupted_run(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(DEM_LONG)
    full, cut = tmp_path / "full", tmp_path / "cut"
    assert run(case, "--out", full)[0] == 0
    # the state at t = 0.002 s: a run of the same case stopped there (its checkpoint and frames)
    (tmp_path / "half.toml").write_text(DEM_LONG.replace("end_time = 0.004", "end_time = 0.002"))
    assert run(tmp_path / "half.toml", "--out", cut)[0] == 0
    good = (cut / "checkpoint.npz").read_bytes()
    (cut / "checkpoint.npz").write_bytes(good[: len(good) // 3])
    frames_before = {p.name: p.read_bytes() for p in (cut / "frames").iterdir()}
    rc, err = run(case, "--out", cut, "--resume")
    (line,) = message_lines(err)
    assert rc == 2 and f"{cut / 'checkpoint.npz'} cannot be read" in line
    assert {p.name: p.read_bytes() for p in (cut / "frames").iterdir()} == frames_before
    (cut / "checkpoint.npz").write_bytes(good)
    rc, err = run(case, "--out", cut, "--resume")
    assert rc == 0, err
    same_frames(full, cut)


@pytest.mark.parametrize("engine", ["warp_dem", pytest.param("liggghts", marks=pytest.mark.liggghts)])
def test_a_run_refused_at_start_up_does_not_block_the_corrected_rerun(tmp_path, engine):
    out = tmp_path / "out"
    bad = tmp_path / "bad.toml"
    bad.write_text(mesh(engine, "box.stl"))  # box.stl does not exist yet
    rc, err = run(bad, "--out", out)
    assert rc == 2 and "box.stl not found" in err and (out / "case.toml").exists()
    (tmp_path / "box.stl").write_bytes(binary_stl(BOX))
    rc, err = run(bad, "--out", out)
    assert rc == 0, err
    assert len(list((out / "frames").glob("frame_*.h5"))) == 2


@pytest.mark.liggghts
def test_a_bad_liggghts_script_then_the_fixed_one(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(LIG.replace("[output]", f"[dem.liggghts]\n{SCRIPT}\n[output]"))
    (tmp_path / "user.in").write_text(USER_IN)
    out = tmp_path / "out"
    assert run(case, "--out", out)[0] == 2
    case.write_text(LIG)
    rc, err = run(case, "--out", out)
    assert rc == 0, err


def test_a_case_file_with_a_byte_order_mark_runs(tmp_path):
    case = tmp_path / "bom.toml"
    case.write_bytes(b"\xef\xbb\xbf" + WDEM.encode())
    rc, err = run(case, "--out", tmp_path / "out")
    assert rc == 0, err
    assert load(tmp_path / "out" / "case.toml") == load(case)


def test_force_replaces_a_run_and_foreign_files(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(WDEM)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    assert run(case, "--out", out)[0] == 2 and (out / "keep.txt").exists()
    assert run(case, "--out", out, "--force")[0] == 0 and not (out / "keep.txt").exists()


# ---- an engine failing mid-run ------------------------------------------------------------------------

def test_an_engine_failure_ends_with_exit_4_what_was_kept_and_the_command_that_continues(tmp_path, monkeypatch):
    import sphdem.runner as runner

    case = tmp_path / "case.toml"
    case.write_text(DEM_LONG)
    full, cut = tmp_path / "full", tmp_path / "cut"
    assert run(case, "--out", full)[0] == 0
    real = runner.make_simulation

    def failing(case_, device, out_dir):
        sim = real(case_, device, out_dir)
        advance = sim.advance

        def advance_until_it_dies(until):
            if sim.time > 0.0015:  # the first interval after the checkpoint at 0.002 s
                raise EngineFailure("Test engine", "killed by signal SIGKILL", step=sim.steps, time=sim.time,
                                    log=str(out_dir / "dem" / "engine.log"))
            advance(until)
        sim.advance = advance_until_it_dies
        return sim

    monkeypatch.setattr(runner, "make_simulation", failing)
    rc, err = run(case, "--out", cut)
    lines = message_lines(err)
    assert rc == 4 and "Traceback" not in err, err
    assert lines[0] == "sphdem run: Test engine failed at step 20, t = 0.002 s: killed by signal SIGKILL"
    assert lines[1] == f"  its log: {cut / 'dem' / 'engine.log'}"
    assert lines[2] == (f"  kept in {cut}: 3 frame(s) up to t = 0.002 s, checkpoint.npz at t = 0.002 s; "
                        f"continue with: sphdem run {case} --out {cut} --resume")
    assert len(lines) == 3
    monkeypatch.setattr(runner, "make_simulation", real)
    rc, err = run(case, "--out", cut, "--resume")
    assert rc == 0, err
    same_frames(full, cut)


def test_an_engine_failure_before_any_checkpoint_says_how_to_start_again(tmp_path, monkeypatch):
    import sphdem.runner as runner

    case = tmp_path / "case.toml"
    case.write_text(WDEM)
    real = runner.make_simulation

    def failing(case_, device, out_dir):
        sim = real(case_, device, out_dir)

        def dies(until):
            raise EngineFailure("Warp DEM on cpu", "out of memory")
        sim.advance = dies
        return sim

    monkeypatch.setattr(runner, "make_simulation", failing)
    out = tmp_path / "out"
    rc, err = run(case, "--out", out)
    lines = message_lines(err)
    assert rc == 4 and lines[0] == "sphdem run: Warp DEM on cpu failed: out of memory"
    assert lines[1] == (f"  kept in {out}: 1 frame(s) up to t = 0 s, no checkpoint.npz (output.checkpoint_interval "
                        f"sets how often one is written); start again with: sphdem run {case} --out {out} --force")


def test_an_interrupted_run_says_what_it_kept(tmp_path, monkeypatch):
    import sphdem.runner as runner

    case = tmp_path / "case.toml"
    case.write_text(DEM_LONG)
    real = runner.make_simulation

    def interrupted(case_, device, out_dir):
        sim = real(case_, device, out_dir)
        advance = sim.advance

        def ctrl_c_after_the_checkpoint(until):
            if sim.time > 0.0015:
                raise KeyboardInterrupt
            advance(until)
        sim.advance = ctrl_c_after_the_checkpoint
        return sim

    monkeypatch.setattr(runner, "make_simulation", interrupted)
    out = tmp_path / "out"
    rc, err = run(case, "--out", out)
    assert rc == 130 and message_lines(err) == [
        "sphdem run: interrupted",
        f"  kept in {out}: 3 frame(s) up to t = 0.002 s, checkpoint.npz at t = 0.002 s; "
        f"continue with: sphdem run {case} --out {out} --resume"]


# ---- frames through meshio ----------------------------------------------------------------------------

def check_frames_read_through_meshio(out) -> set[str]:
    """Every block of every frame, read through meshio's XDMF time-series reader, equals the HDF5 arrays."""
    frames = sorted((out / "frames").glob("frame_*.h5"))
    blocks = set()
    for path in frames:
        with h5py.File(path, "r") as f:
            blocks |= {b for b in f if len(f[b]["position"])}
    assert {p.name for p in out.glob("frames_*.xdmf")} == {f"frames_{b}.xdmf" for b in blocks}
    for block in blocks:
        with meshio.xdmf.TimeSeriesReader(out / f"frames_{block}.xdmf") as reader:
            points, cells = reader.read_points_cells()
            assert reader.num_steps == len(frames) and cells == []
            for k, path in enumerate(frames):
                t, point_data, _ = reader.read_data(k)
                with h5py.File(path, "r") as f:
                    assert t == float(f.attrs["time"])
                    if k == 0:
                        assert np.array_equal(points, f[block]["position"][()])
                    assert point_data.keys() == set(f[block].keys())
                    for field, data in point_data.items():
                        assert np.array_equal(data, f[block][field][()]), (block, k, field)
    return blocks


def test_every_block_of_every_frame_reads_back_through_meshio(tmp_path):
    fluid = tmp_path / "fluid.toml"
    # frames every 1/300 s: times that 9 digits do not hold exactly
    fluid.write_text(FLUID.replace("end_time = 0.1", "end_time = 0.01\n[output]\nframe_interval = 0.0033333333333333335"))
    dem = tmp_path / "dem.toml"
    dem.write_text(ONE_SPHERE.format(engine="warp_dem"))
    assert run(fluid, "--out", tmp_path / "f")[0] == 0 and run(dem, "--out", tmp_path / "d")[0] == 0
    assert check_frames_read_through_meshio(tmp_path / "f") == {"fluid", "walls"}
    assert check_frames_read_through_meshio(tmp_path / "d") == {"dem"}
    # a resumed run rewrites the indexes from the frames it keeps
    shutil.copytree(tmp_path / "d", tmp_path / "r")
    (tmp_path / "dem2.toml").write_text(ONE_SPHERE.format(engine="warp_dem").replace("end_time = 0.002", "end_time = 0.003"))
    assert run(tmp_path / "dem2.toml", "--out", tmp_path / "r", "--resume")[0] == 0
    assert check_frames_read_through_meshio(tmp_path / "r") == {"dem"}
