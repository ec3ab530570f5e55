"""geometry.pinned_volumes: the number-density volume 1 / sum W of pinned particles."""
import numpy as np
import pytest

from sphdem.adapters.warp_sph.geometry import lattice_box, pinned_volumes


def lattice(n: int, s: float) -> np.ndarray:
    """n^3 points at (i + 1/2) s: the box [0, n s) tiled exactly, in meshgrid (ij) order."""
    return lattice_box((0.0, 0.0, 0.0), (n * s,) * 3, s)


def test_a_lattice_point_stands_for_one_cell():
    s, h = 0.01, 0.03  # support 3 spacings, as the SPH's 3 dp
    x = lattice(9, s)
    centre = np.array([4 * 81 + 4 * 9 + 4])
    assert pinned_volumes(x, centre, h, dp=1.0)[0] == pytest.approx(s**3, rel=0.01)


def test_a_lone_particle_keeps_the_fluid_volume():
    x = np.zeros((1, 3))
    assert pinned_volumes(x, np.array([0]), support=0.06, dp=0.02)[0] == pytest.approx(0.02**3)


def test_periodic_images_count_across_the_box():
    s, h, n = 0.01, 0.03, 8
    x = lattice(n, s)
    corner = np.array([0])
    wrapped = pinned_volumes(x, corner, h, dp=1.0, box=((0.0, 0.0, 0.0), (n * s, n * s, n * s)))
    open_box = pinned_volumes(x, corner, h, dp=1.0)
    assert wrapped[0] == pytest.approx(s**3, rel=0.01)
    assert open_box[0] > 2 * s**3  # an open corner lacks over half of its neighbours (2.37 s^3)
