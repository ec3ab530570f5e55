"""The impermeable model exchanges with the DEM every SPH step: a longer interval is refused."""
from pathlib import Path

import pytest

from sphdem.case import loads
from sphdem.errors import CaseError

from test_momentum import CASE  # tests are collected as top-level modules


def test_impermeable_groups_refuse_an_exchange_interval_above_one_step(tmp_path: Path):
    with pytest.raises(CaseError, match="impermeable group") as e:
        loads(CASE.format(model="impermeable", per=2), str(tmp_path / "c.toml"))
    assert e.value.key == "coupling.sph_steps_per_exchange"


def test_impermeable_groups_accept_one_step_and_held_spheres(tmp_path: Path):
    assert loads(CASE.format(model="impermeable", per=1), str(tmp_path / "a.toml")).coupling.sph_steps_per_exchange == 1
    held = CASE.format(model="impermeable", per=4).replace("[coupling]\n", "[coupling]\nfreeze_dem = true\n", 1)
    assert loads(held, str(tmp_path / "b.toml")).coupling.freeze_dem
    assert loads(CASE.format(model="permeable", per=4), str(tmp_path / "p.toml")).coupling.sph_steps_per_exchange == 4
