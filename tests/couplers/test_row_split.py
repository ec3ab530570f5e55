"""The sphere-side sums give the same forces whether one thread or one per cell row sums them."""
import math
from pathlib import Path

import numpy as np

from sphdem.case import loads
from sphdem.couplers.simulation import CoupledSimulation

from test_porosity_far_field import CASE  # noqa: E402 (tests are collected as top-level modules)

FLOWING = CASE.replace('max = [0.03, 0.02, 0.03]\nhydrostatic = false',
                       'max = [0.03, 0.02, 0.03]\nhydrostatic = false\nvelocity = [0.05, 0.0, 0.02]')


def forces_after_a_step(tmp_path: Path, threads_per_sphere: int) -> tuple[np.ndarray, np.ndarray]:
    sim = CoupledSimulation(loads(FLOWING, str(tmp_path / "c.toml")), "cpu", tmp_path / str(threads_per_sphere))
    try:
        c = sim.coupler
        c.split_sphere_sums(threads_per_sphere)
        sim.solver.end_steps_at(math.inf)
        sim.stepper.step(0)
        return c.fd.numpy()[: c.n_dem].copy(), c.fp.numpy()[: c.n_dem].copy()
    finally:
        sim.close()


def test_row_split_matches_one_thread_per_sphere(tmp_path: Path):
    fd1, fp1 = forces_after_a_step(tmp_path, 1)
    fdr, fpr = forces_after_a_step(tmp_path, 25)  # as on a GPU: a thread per cell row
    assert np.abs(fd1).max() > 0 and np.abs(fp1).max() > 0
    assert np.abs(fdr - fd1).max() <= 1e-5 * np.abs(fd1).max()
    assert np.abs(fpr - fp1).max() <= 1e-5 * np.abs(fp1).max()
