"""[domain].on_exit = "remove": fluid leaving the domain leaves the run, counted, and resumes bit for bit."""
import csv
import json
from pathlib import Path

import numpy as np
import pytest

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.case import load
from sphdem.errors import SimulationAborted
from sphdem.output import load_checkpoint
from sphdem.output.frames import read_frame
from sphdem.runner import make_simulation, run_case
from sphdem.validation.runs import variant

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "open_flume.toml"


def probes(out: Path) -> list[dict]:
    with open(out / "probes.csv") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow(seconds=60)
@pytest.mark.parametrize("integrator", ["symplectic", "verlet"])
def test_removed_particles_leave_every_pass_and_are_counted(tmp_path, integrator):
    case = variant(load(EXAMPLE), sph={"integrator": integrator})
    sim = make_simulation(case, "cpu", tmp_path)
    n_fluid = sim.solver.n_fluid
    sim.advance(0.16)
    s = sim.solver
    kind = s.state.kind.numpy()
    counts = sim.removed()
    gone = int(np.sum(kind == ParticleKind.REMOVED))
    assert gone > 0 and counts["total"] == gone
    assert counts["total"] == sum(v for k, v in counts.items() if k != "total")
    assert set(counts) == {"total", "-x", "+x", "-z", "+z"}  # y is periodic
    assert counts["+x"] + counts["-z"] == gone  # over the open end, or off it and down
    assert np.sum(kind == ParticleKind.FLUID) + gone == n_fluid
    # no cell holds a removed particle: the neighbour ranges end before them
    assert int(s.cells.offsets.numpy()[s.cells.ncells]) == s.n - gone
    fluid = sim.frame_blocks()["fluid"]
    assert len(fluid["id"]) == n_fluid - gone
    lo, hi = np.array(case.domain.min), np.array(case.domain.max)
    assert np.all((fluid["position"] >= lo) & (fluid["position"] <= hi))
    assert np.all(np.isfinite(sim.probe_values()))
    # the same case with the default stops where the first particle leaves
    stop = variant(case, domain={"on_exit": "stop"})
    with pytest.raises(SimulationAborted, match="left the domain"):
        make_simulation(stop, "cpu", tmp_path / "stop").advance(0.16)


@pytest.mark.slow(seconds=90)
@pytest.mark.parametrize("skin, search", [(0.0, "cells"), (0.1, "cells"), (0.1, "list")])
def test_removed_counts_in_the_log_run_json_and_probes_and_resume_bit_for_bit(tmp_path, capsys, skin, search):
    # with a skin the cells (and a list) outlive a step: a removal asks for the next sort, and the
    # checkpoint carries that request
    case = variant(load(EXAMPLE), sph={"sort_skin": skin, "neighbour_search": search})
    full, cut = tmp_path / "full", tmp_path / "cut"
    summary = run_case(case, "cpu", full)
    log = capsys.readouterr().out
    removed = summary["removed"]
    assert removed["total"] > 0
    assert json.loads((full / "run.json").read_text())["removed"] == removed
    assert f"removed: {removed['total']} fluid particle(s)" in log and "removed so far" in log
    rows = probes(full)
    last = rows[-1]
    assert int(float(last["removed"])) == removed["total"]
    assert all(int(float(last[f"removed_{f}"])) == removed[f] for f in ("-x", "+x", "-z", "+z"))
    series = [float(r["removed"]) for r in rows]
    assert series[0] == 0 and np.all(np.diff(series) >= 0)

    # cut after the first removals, then resumed to the end: the same frames and probes
    first = float(rows[int(np.argmax(np.array(series) > 0))]["time"])
    t_cut = 0.025 * (int(first / 0.025) + 1)
    assert t_cut < case.run.end_time
    run_case(variant(case, run={"end_time": t_cut}), "cpu", cut, quiet=True)
    assert load_checkpoint(cut)[0]["sph_removed"].sum() > 0
    again = run_case(case, "cpu", cut, resume=True, quiet=True)
    assert again["removed"] == removed
    assert (full / "probes.csv").read_text() == (cut / "probes.csv").read_text()
    frames_full = sorted((full / "frames").glob("frame_*.h5"))
    frames_cut = sorted((cut / "frames").glob("frame_*.h5"))
    assert len(frames_full) == len(frames_cut) == 9
    for a, b in zip(frames_full, frames_cut):
        blocks_a, blocks_b = read_frame(a)[1], read_frame(b)[1]
        for field in ("position", "velocity", "density", "id"):
            assert np.array_equal(blocks_a["fluid"][field], blocks_b["fluid"][field]), (a.name, field)
