"""Impermeable groups: the spheres may be held between exchanges for at most dp / c0."""
from pathlib import Path

import pytest

from sphdem.adapters.warp_sph.parameters import derive
from sphdem.case import loads
from sphdem.couplers.case import pinned_hold_limit
from sphdem.errors import CaseError

from test_momentum import CASE  # tests are collected as top-level modules


def _text(model: str, per: int) -> str:
    """CASE with its run a whole number of exchange intervals long."""
    return CASE.format(model=model, per=per).replace("end_time = 0.005", f"end_time = {10 * per * 2.5e-5!r}")


def _longest_hold(tmp_path: Path) -> int:
    """The largest sph_steps_per_exchange with n dt <= dp / c0 for CASE (from its own numbers)."""
    case = loads(CASE.format(model="permeable", per=1), str(tmp_path / "ref.toml"))
    limit = case.sph.dp / derive(case).c0
    assert pinned_hold_limit(case) == pytest.approx(limit)
    return int(limit / case.sph.dt)


def test_impermeable_groups_refuse_a_hold_longer_than_dp_over_c0(tmp_path: Path):
    n_max = _longest_hold(tmp_path)
    assert n_max > 1  # the test means something only if some n > 1 is allowed
    with pytest.raises(CaseError, match=f"impermeable group.*at most {n_max} here") as e:
        loads(_text("impermeable", n_max + 1), str(tmp_path / "c.toml"))
    assert e.value.key == "coupling.sph_steps_per_exchange"


def test_impermeable_groups_accept_holds_up_to_dp_over_c0_and_held_spheres(tmp_path: Path):
    n_max = _longest_hold(tmp_path)
    for per in (1, n_max):
        case = loads(_text("impermeable", per), str(tmp_path / f"a{per}.toml"))
        assert case.coupling.sph_steps_per_exchange == per
    held = _text("impermeable", 4 * n_max).replace("[coupling]\n", "[coupling]\nfreeze_dem = true\n", 1)
    assert loads(held, str(tmp_path / "b.toml")).coupling.freeze_dem
    assert loads(_text("permeable", 4 * n_max), str(tmp_path / "p.toml")).coupling.sph_steps_per_exchange == 4 * n_max


def test_with_overlap_the_spheres_lag_two_exchanges_so_half_the_interval_is_allowed(tmp_path: Path):
    n_max = _longest_hold(tmp_path)
    overlapped = lambda per: _text("impermeable", per).replace('overlap = "off"', 'overlap = "on"')  # noqa: E731
    half = n_max // 2
    assert loads(overlapped(half), str(tmp_path / "h.toml")).coupling.sph_steps_per_exchange == half
    with pytest.raises(CaseError, match=f"one exchange late.*at most {half} here"):
        loads(overlapped(half + 1), str(tmp_path / "o.toml"))
