"""A coupled periodic slice down to two coupling supports sees the porosity of a wide one."""
from pathlib import Path

import numpy as np
import pytest

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.case import load, loads
from sphdem.couplers.simulation import CoupledSimulation
from sphdem.runner import make_simulation
from test_porosity_walls import CASE, LATTICE  # tests are collected as top-level modules

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "porous_dam_slice.toml"


def core_porosity(tmp_path: Path, width: float) -> tuple[np.ndarray, int]:
    """Porosity of the fluid particles away from the x and z faces, in a y-periodic slice ``width`` wide
    (the lattice's spheres every 2 mm, the coupling support 5 mm)."""
    text = CASE.format(periodic='"y"', open='"+z", "-y", "+y"', smoothing="none")
    text = text.replace("max = [0.03, 0.03, 0.03]", f"max = [0.03, {width}, 0.03]")
    case = loads(text, str(tmp_path / f"w{width}.toml"))
    sim = CoupledSimulation(case, "cpu", tmp_path / f"w{width}")
    try:
        s = sim.solver.state
        fluid = s.kind.numpy() == ParticleKind.FLUID
        x, eps = s.x.numpy()[fluid], s.eps.numpy()[fluid]
        core = np.all((x[:, [0, 2]] > 0.008) & (x[:, [0, 2]] < 0.022), axis=1)
        return eps[core], int(sim.coupler.dgrid.dims[1])
    finally:
        sim.close()


def test_a_two_support_slice_has_the_porosity_of_a_wide_one(tmp_path: Path):
    thin, cells = core_porosity(tmp_path, 0.012)  # 2.4 coupling supports
    wide, _ = core_porosity(tmp_path, 0.03)  # 6 supports
    assert cells < 2 * 2 + 1  # the DEM cells of the thin slice: fewer than the walk's 2 reach + 1
    assert abs(thin.mean() - LATTICE) < 0.03 * LATTICE, thin.mean()
    assert abs(thin.mean() - wide.mean()) < 0.002 * wide.mean(), (thin.mean(), wide.mean())
    assert thin.std() < 1.5 * wide.std() + 1e-4, (thin.std(), wide.std())


@pytest.mark.slow(seconds=60)
def test_the_porous_dam_slice_example_runs_two_supports_wide(tmp_path: Path):
    case = load(EXAMPLE)
    width = case.domain.max[1] - case.domain.min[1]
    assert abs(width - 2.0 * case.coupling.support) < 1e-9  # the least periodic extent
    sim = make_simulation(case, "cpu", tmp_path)
    try:
        assert int(sim.coupler.dgrid.dims[1]) < 2 * 2 + 1  # the thin walk over the DEM cells
        sim.advance(0.002)
        vals = dict(zip(sim.probe_columns(), sim.probe_values()))
        assert vals["front"] < 0.25 + 0.0053  # released at t = 0: the column has barely moved
        assert vals["removed"] == 0.0
        eps = sim.coupler.sphere_fields()["porosity"]
        assert 0.35 < float(np.median(eps)) < 0.6, np.median(eps)  # the dam packed at 0.45
    finally:
        sim.close()
