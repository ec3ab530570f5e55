"""Re-sorting only when a particle may have left its skin gives the every-step result to round-off."""
import numpy as np

from sphdem.adapters.warp_sph.solver import SphSolver
from sphdem.case import loads
from test_resume import CASE  # tests are collected as top-level modules



def test_skin_sorts_seldom_and_changes_only_the_summation_order(device, tmp_path):
    runs = {}
    for skin in (0.0, 0.1):
        s = SphSolver(loads(CASE.format(integrator="symplectic", skin=skin), str(tmp_path / "c.toml")), device)
        sorts = [0]
        sort = s.sort

        def counted(in_place=False):
            sorts[0] += in_place  # the conditional re-sorts of the steps
            sort(in_place)

        s.sort = counted
        s.advance(0.05)
        runs[skin] = (s.host_arrays(), s.steps, sorts[0])
    (a, steps, _), (b, steps_skin, sorts) = runs[0.0], runs[0.1]
    assert steps == steps_skin > 300
    assert 0 < sorts <= steps / 5  # measured: 44 sorts in 359 steps (at least every 10, the default cap)
    assert np.array_equal(a["id"], b["id"])
    assert np.abs(a["x"] - b["x"]).max() < 1e-6  # m, dp = 6 mm
    assert np.abs(a["v"] - b["v"]).max() < 1e-4  # m/s, largest speed 0.75 m/s
