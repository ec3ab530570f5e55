"""The plain SPH pass outside the coupler's porous region changes nothing: results are bit-identical."""
from pathlib import Path

import numpy as np
import pytest

from sphdem.case import loads
from sphdem.couplers.simulation import CoupledSimulation

from test_momentum import CASE  # tests are collected as top-level modules

# a column three times as tall, the bed at its foot: the fluid above it is outside the region
TALL = CASE.replace("max = [0.03, 0.03, 0.03]", "max = [0.03, 0.03, 0.09]")


def run(tmp_path: Path, device: str, per: int, split: bool):
    case = loads(TALL.format(model="permeable", per=per), str(tmp_path / f"r{per}{int(split)}.toml"))
    sim = CoupledSimulation(case, device, tmp_path / f"r{per}{int(split)}")
    try:
        sim.solver.split = split
        s, c = sim.solver, sim.coupler
        x = s.state["x"].numpy()
        cells = np.floor((x - np.asarray(case.domain.min)) * np.array(c.rgrid.inv_cell)).astype(int)
        dims = np.array(c.rgrid.dims)
        cells = np.minimum(np.maximum(cells, 0), dims - 1)
        inside = c.region.numpy()[cells[:, 0] + dims[0] * (cells[:, 1] + dims[1] * cells[:, 2])] != 0
        sim.advance(0.002)  # 80 steps
        h = sim.solver.host_arrays()
        return h, sim.dem.positions().numpy(), c.sphere_fields()["pressure_force"], inside.mean()
    finally:
        sim.close()


@pytest.mark.parametrize("per", [1, 4])
def test_plain_pass_outside_the_region_is_exact(tmp_path: Path, device: str, per: int):
    h0, d0, f0, _ = run(tmp_path, device, per, split=False)
    h1, d1, f1, inside = run(tmp_path, device, per, split=True)
    assert 0.2 < inside < 0.8  # both passes really ran on part of the fluid
    assert np.abs(f0).max() > 0.0
    for k in ("x", "v", "rho", "eps"):
        assert np.array_equal(h1[k], h0[k]), k
    assert np.array_equal(d1, d0)
    assert np.array_equal(f1, f0)
