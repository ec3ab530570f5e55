"""Cell-sorted neighbour search against brute force, bounded and periodic."""
import numpy as np
import pytest
import warp as wp

from sphdem.adapters.neighbours.cell_list import CellList, make_grid


@pytest.mark.parametrize("periodic", [(False, False, False), (True, False, True), (True, True, True)])
@pytest.mark.parametrize("reach", [1, 2])
def test_neighbour_counts_match_brute_force(device, periodic, reach):
    rng = np.random.default_rng(7)
    hi = np.array([1.0, 0.5, 0.4])
    h = 0.11
    x = (rng.random((2500, 3)) * hi).astype(np.float32)
    cells = CellList(make_grid(np.zeros(3), hi, h, reach, periodic), len(x), device)
    cells.build(wp.array(x, dtype=wp.vec3, device=device), len(x))
    perm = cells.perm.numpy()[: len(x)]
    xs = x[perm]
    counts = cells.neighbour_counts(wp.array(xs, dtype=wp.vec3, device=device), h, reach)
    d = xs[:, None, :].astype(float) - xs[None, :, :]
    for k in range(3):
        if periodic[k]:
            d[..., k] -= hi[k] * np.round(d[..., k] / hi[k])
    r2 = (d**2).sum(-1)
    np.fill_diagonal(r2, np.inf)
    expect = (r2 < h * h).sum(axis=1)
    assert expect.mean() > 20  # a meaningful neighbourhood
    assert np.array_equal(counts, expect)


def test_sort_is_by_cell_and_offsets_bound_each_cell(device):
    rng = np.random.default_rng(3)
    hi = np.array([0.6, 0.6, 0.6])
    x = (rng.random((3000, 3)) * hi).astype(np.float32)
    grid = make_grid(np.zeros(3), hi, 0.1, 2, (False, False, False))
    cells = CellList(grid, len(x), device)
    cells.build(wp.array(x, dtype=wp.vec3, device=device), len(x))
    keys = cells.keys.numpy()[: len(x)]
    offsets = cells.offsets.numpy()
    assert np.all(np.diff(keys) >= 0)
    assert offsets[0] == 0 and offsets[-1] == len(x)
    for c in np.unique(keys)[:50]:
        assert np.all(keys[offsets[c]:offsets[c + 1]] == c)
    # stable: within a cell the original order is kept
    perm = cells.perm.numpy()[: len(x)]
    for c in np.unique(keys)[:50]:
        assert np.all(np.diff(perm[offsets[c]:offsets[c + 1]]) > 0)


def test_offsets_of_empty_cells_below_and_above_the_particles(device):
    # particles in a middle slab only: the empty bottom and top of the grid point at 0 and n
    rng = np.random.default_rng(5)
    hi = np.array([0.5, 0.4, 1.0])
    x = (rng.random((1500, 3)) * [0.5, 0.4, 0.2] + [0.0, 0.0, 0.45]).astype(np.float32)
    cells = CellList(make_grid(np.zeros(3), hi, 0.1, 2, (False, False, False)), len(x), device)
    cells.build(wp.array(x, dtype=wp.vec3, device=device), len(x))
    keys = cells.keys.numpy()[: len(x)]
    expect = np.searchsorted(keys, np.arange(cells.ncells + 1), side="left")
    assert keys[0] > 100 and keys[-1] < cells.ncells - 100
    assert np.array_equal(cells.offsets.numpy(), expect)


@pytest.mark.parametrize("periodic", [(False, False, False), (True, False, True)])
def test_stale_cells_with_a_skin_still_find_every_neighbour(device, periodic):
    # sorted into cells, then moved by up to the skin: the search (h + skin) misses no neighbour
    rng = np.random.default_rng(11)
    hi = np.array([1.0, 0.5, 0.4])
    h, skin = 0.11, 0.02
    x = (rng.random((2500, 3)) * hi).astype(np.float32)
    cells = CellList(make_grid(np.zeros(3), hi, h, 2, periodic, skin), len(x), device)
    cells.build(wp.array(x, dtype=wp.vec3, device=device), len(x))
    xs = x[cells.perm.numpy()[: len(x)]]
    step = rng.normal(size=xs.shape)
    step *= (0.999 * skin * rng.random(len(xs)) / np.linalg.norm(step, axis=1))[:, None]
    moved = np.clip(xs + step, 0.0, hi - 1e-6).astype(np.float32)
    for k in range(3):
        if periodic[k]:
            moved[:, k] = (xs[:, k] + step[:, k]) % hi[k]
    counts = cells.neighbour_counts(wp.array(moved, dtype=wp.vec3, device=device), h, 2)
    d = moved[:, None, :].astype(float) - moved[None, :, :]
    for k in range(3):
        if periodic[k]:
            d[..., k] -= hi[k] * np.round(d[..., k] / hi[k])
    r2 = (d**2).sum(-1)
    np.fill_diagonal(r2, np.inf)
    assert np.array_equal(counts, (r2 < h * h).sum(axis=1))
    # the same stale cells searched without the skin miss neighbours: the skin is what finds them
    blind = CellList(make_grid(np.zeros(3), hi, h + skin, 2, periodic), len(x), device)
    blind.build(wp.array(x, dtype=wp.vec3, device=device), len(x))
    missed = counts - blind.neighbour_counts(wp.array(moved, dtype=wp.vec3, device=device), h, 2)
    assert missed.min() >= 0 and missed.sum() > 0
