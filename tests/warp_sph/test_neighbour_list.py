"""A force pass over the sort's neighbour list gives the pass over the cell rows: the same sums
in the same order without a skin, the same result to round-off with one."""
import numpy as np
import pytest

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.adapters.warp_sph.solver import SphSolver
from sphdem.case import loads
from sphdem.errors import SimulationAborted
from test_resume import CASE  # tests are collected as top-level modules


def solver(tmp_path, device, skin: float, search: str, capacity: int = 0) -> SphSolver:
    text = CASE.format(integrator="symplectic", skin=skin).replace(
        f"sort_skin = {skin}", f'sort_skin = {skin}\nneighbour_search = "{search}"\nneighbour_capacity = {capacity}')
    return SphSolver(loads(text, str(tmp_path / "c.toml")), device)


def test_the_list_holds_each_neighbour_once(device, tmp_path):
    s = solver(tmp_path, device, 0.0, "list")
    counts = s.neighbour_list.counts()
    expected = s.cells.neighbour_counts(s.state.x, s.params.support, s.reach)
    assert np.array_equal(counts, expected + 1)  # and itself
    fluid = s.state.kind.numpy() == ParticleKind.FLUID
    assert counts[fluid].mean() > 50  # support 3 dp: about 113 in the bulk, fewer at the free surface
    n, listed = s.n, s.neighbour_list.listed.numpy()
    for i in (0, n // 2, n - 1):
        row = listed[np.arange(counts[i]) * n + i]
        assert len(set(row)) == len(row) and i in row  # itself too, where the walk meets it


def both_searches(tmp_path, device, skin: float, until: float):
    """(state, steps) of the run to ``until`` over the cells, then over the list."""
    runs = []
    for search in ("cells", "list"):
        s = solver(tmp_path, device, skin, search)
        s.advance(until)
        runs.append((s.host_arrays(), s.steps))
    return runs


def test_without_a_skin_the_listed_pass_is_the_cell_pass(device, tmp_path):
    (a, steps), (b, steps_list) = both_searches(tmp_path, device, 0.0, 0.02)
    assert steps == steps_list > 100
    if device == "cpu":  # the same terms in the same order
        for k in ("x", "v", "rho"):
            assert np.array_equal(a[k], b[k]), k
    else:  # the CUDA build may contract the two loops' arithmetic differently
        assert np.abs(a["x"] - b["x"]).max() < 1e-6


def test_with_a_skin_the_listed_pass_agrees_to_round_off(device, tmp_path):
    (a, steps), (b, steps_list) = both_searches(tmp_path, device, 0.1, 0.05)
    assert steps == steps_list > 300
    assert np.array_equal(a["id"], b["id"])
    assert np.abs(a["x"] - b["x"]).max() < 1e-6  # m, dp = 6 mm
    assert np.abs(a["v"] - b["v"]).max() < 1e-4  # m/s, largest speed 0.75 m/s


def test_a_full_list_stops_the_run(device, tmp_path):
    s = solver(tmp_path, device, 0.1, "list", capacity=40)
    with pytest.raises(SimulationAborted, match=r"neighbour list full: a particle has \d+ neighbours .* holds 40"):
        s.advance(0.001)

