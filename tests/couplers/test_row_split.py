"""The coupling's sums give the same forces and porosity whether one thread or several per point
(each over every T-th cell row, as on a GPU) sum them."""
import math
from pathlib import Path

import numpy as np
import pytest

from sphdem.case import loads
from sphdem.couplers.simulation import CoupledSimulation

from test_porosity_far_field import CASE  # noqa: E402 (tests are collected as top-level modules)

FLOWING = CASE.replace('max = [0.03, 0.02, 0.03]\nhydrostatic = false',
                       'max = [0.03, 0.02, 0.03]\nhydrostatic = false\nvelocity = [0.05, 0.0, 0.02]')


def forces_after_a_step(tmp_path: Path, threads_per_sphere: int, per_point=(1, 1)) -> tuple[np.ndarray, np.ndarray]:
    return after_a_step(tmp_path, threads_per_sphere, per_point)[:2]


def after_a_step(tmp_path: Path, threads_per_sphere: int, per_point=(1, 1), text: str = FLOWING) -> tuple[np.ndarray, ...]:
    """Drag and pressure force on the spheres (N), the fluid's porosity and drag reaction (m/s^2),
    the spheres' porosity, after one coupled step."""
    out = tmp_path / "_".join(str(t) for t in (threads_per_sphere, *per_point))
    sim = CoupledSimulation(loads(text, str(tmp_path / "c.toml")), "cpu", out)
    try:
        c = sim.coupler
        c.split_sphere_sums(threads_per_sphere)
        c.split_point_sums(*per_point)
        sim.solver.end_steps_at(math.inf)
        sim.stepper.step(0)
        s = sim.solver.state
        return (c.fd.numpy()[: c.n_dem].copy(), c.fp.numpy()[: c.n_dem].copy(), s.eps.numpy().copy(),
                s.ext.numpy().copy(), c.eps_p.numpy()[: c.n_dem].copy())
    finally:
        sim.close()


def test_row_split_matches_one_thread_per_sphere(tmp_path: Path):
    fd1, fp1 = forces_after_a_step(tmp_path, 1)
    fdr, fpr = forces_after_a_step(tmp_path, 25)  # a thread per cell row, as for a few spheres on a GPU
    assert np.abs(fd1).max() > 0 and np.abs(fp1).max() > 0
    assert np.abs(fdr - fd1).max() <= 1e-5 * np.abs(fd1).max()
    assert np.abs(fpr - fp1).max() <= 1e-5 * np.abs(fp1).max()


@pytest.mark.parametrize("smoothing", ["none", "shepard"])
def test_point_sums_split_by_rows_match_one_thread_per_point(tmp_path: Path, smoothing: str):
    text = FLOWING.replace("[coupling]\n", f'[coupling]\nporosity_smoothing = "{smoothing}"\n')
    one = after_a_step(tmp_path, 1, (1, 1), text)
    split = after_a_step(tmp_path, 1, (7, 25), text)  # a fluid particle's rows over 7 threads, a sphere's over 25
    # (the pressure force after one step of a still column is round-off noise: not compared)
    for name, a, b in zip(("drag", "fluid porosity", "drag reaction", "sphere porosity"), one[:1] + one[2:],
                          split[:1] + split[2:]):
        assert np.abs(a).max() > 0, name
        assert np.abs(b - a).max() <= 1e-5 * np.abs(a).max(), name
    assert one[2].min() < 0.9 and one[4].min() < 0.9  # the porosity is the bed's, not 1 everywhere


def test_the_split_follows_the_neighbours_per_support():
    from types import SimpleNamespace

    from sphdem.adapters.neighbours.split import CROWDED, neighbours_per_support, split_for, threads_per_sphere

    a, h = 0.1, 0.25  # a lattice of spacing a: (4/3) pi h^3 / a^3 = 65.4 points per support
    g = np.arange(0.0, 3.0, a) + a / 2
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    assert abs(neighbours_per_support(x, (0.0, 0.0, 0.0), (h / 2,) * 3, h) / (4 / 3 * np.pi * h ** 3 / a ** 3) - 1) < 0.05
    gpu, cpu = SimpleNamespace(is_cuda=True), SimpleNamespace(is_cuda=False)
    assert split_for(80_000, 25, gpu, 65.4) == 1  # few neighbours: one thread per point
    assert split_for(80_000, 25, gpu, 700.0) == 25 and split_for(20_000, 8, gpu, 700.0) == 8
    assert split_for(1_000_000, 25, gpu, 700.0) == 3  # many points fill the card with fewer threads each
    assert split_for(80_000, 25, cpu, 700.0) == 1 and CROWDED > 65.4
    # a sphere's sums over its tens of fluid neighbours: shared only where the spheres are few
    assert threads_per_sphere(47_000, 25, gpu) == 1 and threads_per_sphere(19_500, 25, gpu) == 4
    assert threads_per_sphere(1_000, 25, gpu) == 25 and threads_per_sphere(1_000, 25, cpu) == 1
