"""A gate: walls held through a relaxation before t = 0, a wall removed (remove_at) or lifted at t = 0."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.case import load
from sphdem.runner import make_simulation
from sphdem.validation.cases.dambreak import A, at_resolution
from sphdem.validation.runs import variant

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "docs" / "examples" / "gate_release.toml"
DAMBREAK = ROOT / "validation" / "cases" / "dambreak" / "case.toml"


def gate(case, **fields):
    """The example's gate wall with ``fields`` replaced."""
    walls = [dataclasses.replace(w, **fields) if w.name == "gate" else w for w in case.walls]
    return variant(case, walls=walls)


def fluid_x(sim):
    h = sim.solver.host_arrays()
    return h["x"][h["kind"] == ParticleKind.FLUID]


def fronts(sim, until, every=0.01):
    """The front probe every ``every`` s from the simulation's time to ``until`` (m)."""
    col = sim.probe_columns().index("front")
    out = [sim.probe_values()[col]]
    for k in range(1, int(round((until - sim.time) / every)) + 1):
        sim.advance(k * every)
        out.append(sim.probe_values()[col])
    return np.array(out)


def test_a_gate_removed_at_zero_leaves_the_dam_break_as_it_is(tmp_path):
    # fluid only: the gate goes at the first step, before any pass sees it, and the particles it
    # leaves in the cells are the dam break's in the dam break's order: the same run, bit for bit
    plain = at_resolution(load(DAMBREAK), 6)
    example = load(EXAMPLE)
    gated = variant(plain, walls=[*plain.walls, next(w for w in example.walls if w.name == "gate")])
    runs = []
    for case in (plain, gated):
        sim = make_simulation(case, "cpu", tmp_path)
        sim.advance(0.02)
        runs.append((sim.frame_blocks(), sim.steps))
    (a, steps_a), (b, steps_b) = runs
    assert steps_a == steps_b
    for field in ("position", "velocity", "density", "id"):
        assert np.array_equal(a["fluid"][field], b["fluid"][field]), field
    assert len(b["walls"]["id"]) == len(a["walls"]["id"])  # the gate's particles are gone from the frames


@pytest.mark.slow(seconds=120)
def test_a_gated_column_stays_at_rest_through_the_relaxation_and_then_runs_as_the_dam_break(tmp_path):
    case = load(EXAMPLE)
    dp = case.sph.dp
    sim = make_simulation(case, "cpu", tmp_path / "gated")
    try:
        x0 = fluid_x(sim)
        walls0 = sim.solver.host_arrays()["x"][sim.solver.wall_of_id >= 0]
        sim.prepare()
        assert sim.time == 0.0
        moved = np.linalg.norm(fluid_x(sim) - x0, axis=1)
        # the relaxation's noise: particles shift a little around their lattice sites
        assert moved.max() < 0.02 * dp, moved.max()
        assert np.array_equal(sim.solver.host_arrays()["x"][sim.solver.wall_of_id >= 0], walls0)
        gated = fronts(sim, 0.09)
    finally:
        sim.close()
    assert abs(gated[0] - A) < 0.1 * dp  # the last column at a - dp/2, the probe adds dp/2
    dam = variant(at_resolution(load(DAMBREAK), 6), sph={"dt": case.sph.dt})
    ref = fronts(make_simulation(dam, "cpu", tmp_path / "dam"), 0.09)
    assert np.max(np.abs(gated - ref)) < 0.02 * dp, (gated, ref)
    # without the gate the same relaxation lets the column slump (by a third of dp): the gate held it
    open_ = variant(case, walls=[w for w in case.walls if w.name != "gate"])
    sim = make_simulation(open_, "cpu", tmp_path / "open")
    try:
        sim.prepare()
        assert fronts(sim, 0.0)[0] > A + 0.2 * dp
    finally:
        sim.close()


@pytest.mark.slow(seconds=60)
def test_a_lifted_gate_is_held_through_the_relaxation_and_moves_from_t_0(tmp_path):
    case = gate(load(EXAMPLE), remove_at=None, velocity_history=[[0.0, 0.0, 0.0, 1.0]])
    case = variant(case, coupling={"settle_time": 0.005})
    sim = make_simulation(case, "cpu", tmp_path)
    try:
        h = sim.solver.host_arrays()
        is_gate = sim.solver.wall_of_id[h["id"]] == 1
        z0 = h["x"][is_gate, 2]
        sim.prepare()
        h = sim.solver.host_arrays()
        assert np.array_equal(h["x"][is_gate, 2], z0)  # held through the relaxation
        sim.advance(0.01)
        lift = sim.solver.host_arrays()["x"][is_gate, 2] - z0
        assert np.allclose(lift, 0.01, rtol=1e-4), (lift.min(), lift.max())
    finally:
        sim.close()
