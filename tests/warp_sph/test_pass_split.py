"""A force pass whose particles' sums are split over several threads (each over every T-th cell
row or list entry, the parts added in order) gives the one-thread pass to round-off."""
import numpy as np
import pytest

from test_neighbour_list import solver  # tests are collected as top-level modules


def run(tmp_path, device, search: str, threads: int):
    s = solver(tmp_path, device, 0.0, search)
    s.split_pass(threads)
    s.advance(0.02)
    return s.host_arrays(), s.steps


@pytest.mark.parametrize("search", ["cells", "list"])
def test_a_split_pass_agrees_with_one_thread_per_particle(device, tmp_path, search):
    (a, steps), (b, steps_split) = run(tmp_path, device, search, 1), run(tmp_path, device, search, 5)
    assert steps == steps_split > 100
    assert np.array_equal(a["id"], b["id"])
    assert np.abs(a["x"] - b["x"]).max() < 1e-6  # m, dp = 6 mm
    assert np.abs(a["v"] - b["v"]).max() < 1e-4  # m/s, largest speed 0.75 m/s
    assert np.abs(a["rho"] - b["rho"]).max() < 0.05  # kg/m^3
    assert np.abs(a["v"]).max() > 0.1  # the column has collapsed: the sums did work
