"""A periodic axis down to two supports: each neighbour counted once, at its nearest image."""
import numpy as np
import pytest
import warp as wp

from sphdem.adapters.neighbours.cell_list import CellList, make_grid
from sphdem.adapters.warp_sph.solver import SphSolver
from sphdem.case import loads
from test_resume import CASE  # tests are collected as top-level modules


def brute_counts(x: np.ndarray, box: np.ndarray, periodic: np.ndarray, h: float) -> np.ndarray:
    d = x[:, None, :] - x[None, :, :]
    d -= np.where(periodic, box * np.round(d / box), 0.0)
    r2 = np.einsum("ijk,ijk->ij", d, d)
    np.fill_diagonal(r2, np.inf)
    return (r2 < h * h).sum(axis=1)


@pytest.mark.parametrize("reach", [1, 2, 3])
@pytest.mark.parametrize("supports", [2.0, 2.3, 2.7, 3.5])
def test_thin_periodic_axes_count_each_neighbour_once(device, reach, supports):
    rng = np.random.default_rng(7)
    h = 1.0
    box = np.array([supports * h, supports * h, 4.0 * h])  # x and y periodic and thin, z bounded
    periodic = np.array([True, True, False])
    x = rng.random((600, 3)) * box
    grid = make_grid((0.0, 0.0, 0.0), tuple(box), h, reach, tuple(bool(p) for p in periodic), skin=0.05 * h)
    cells = CellList(grid, len(x), device)
    xs = wp.array(x.astype(np.float32), dtype=wp.vec3, device=device)
    cells.build(xs, len(x))
    sorted_x = x[cells.perm.numpy()[: len(x)]]
    got = cells.neighbour_counts(wp.array(sorted_x.astype(np.float32), dtype=wp.vec3, device=device), h, reach)
    expected = brute_counts(sorted_x.astype(np.float32).astype(float), box, periodic, h)
    assert int(grid.dims[0]) < 2 * reach + 1 or supports > 2.5  # the thin branch is taken
    assert np.array_equal(got, expected)


def column(tmp_path, width_dp: int):
    dp = 0.006
    text = CASE.format(integrator="symplectic", skin=0.0).replace("0.06", f"{width_dp * dp:.3f}")
    return SphSolver(loads(text, str(tmp_path / f"c{width_dp}.toml")), "cpu")


def test_a_two_support_slice_flows_as_a_wide_one(tmp_path):
    # support 3 dp: a slice of 6 dp is two supports (3 cells at reach 2), one of 12 dp four
    thin, wide = column(tmp_path, 6), column(tmp_path, 12)
    assert int(thin.grid.dims[1]) < 2 * thin.reach + 1
    for s in (thin, wide):
        s.advance(0.02)
    a, b = thin.host_arrays(), wide.host_arrays()

    def layer(h):  # the fluid particles of the first y layer, in x-z order
        keep = (h["kind"] == 0) & (np.abs(h["x"][:, 1] - 0.003) < 1e-3)
        order = np.lexsort((h["x"][keep, 2].round(4), h["x"][keep, 0].round(4)))
        return h["x"][keep][order], h["v"][keep][order]

    (xa, va), (xb, vb) = layer(a), layer(b)
    assert len(xa) == len(xb) > 50
    assert np.abs(xa - xb).max() < 1e-5  # m (dp = 6 mm): the same flow to round-off
    assert np.abs(va - vb).max() < 1e-3  # m/s
