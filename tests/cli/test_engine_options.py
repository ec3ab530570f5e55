"""Each DEM engine brings its own [dem.<engine>] section through the registry, not through [dem]."""
from __future__ import annotations

import dataclasses

import pytest

from sphdem.adapters import dem_engine
from sphdem.adapters.dem_case import Dem
from sphdem.case import loads
from sphdem.errors import CaseError
from sphdem.schema import describe, dumps, key, positive

TOY_CASE = """
[case]
name = "toy"
[dem]
engine = "toy"
dt = 1e-4
end_time = 0.1
[dem.toy]
knob = 3
[[dem.materials]]
name = "rock"
"""


@dataclasses.dataclass(frozen=True, kw_only=True)
class ToyOptions:
    """Toy-engine options, declared by the test alone."""

    summary = "toy-engine options"

    knob: int = key(1, doc="a toy knob", check=positive)


@pytest.fixture
def toy_engine(monkeypatch):
    monkeypatch.setitem(dem_engine.ENGINES, "toy", "sphdem.adapters.dem_engine:NullDem")
    monkeypatch.setitem(dem_engine.ENGINE_OPTIONS, "toy", f"{__name__}:ToyOptions")


def test_a_registered_engine_is_chosen_read_written_and_documented(toy_engine):
    case = loads(TOY_CASE, "toy.toml")
    assert case.dem.engine == "toy" and case.dem.toy == ToyOptions(knob=3)
    assert case.dem.warp_dem.skin == 0.2 and case.dem.liggghts.ranks == 1  # the others' defaults
    text = dumps(case)
    assert "[dem.toy]\nknob = 3\n" in text and loads(text, "toy.toml") == case
    doc = "\n".join(describe(Dem, "[dem]"))
    assert "| `engine` | one of 'none', 'warp_dem', 'liggghts', 'toy' |" in doc
    assert "| `toy` | table |  |  | toy-engine options |" in doc and "### `[dem].toy`" in doc
    assert "| `knob` | integer |  | 1 | a toy knob |" in doc


def test_a_registered_engine_s_keys_are_checked(toy_engine):
    with pytest.raises(CaseError, match=r"dem\.toy\.knob: must be > 0 \(got 0\)"):
        loads(TOY_CASE.replace("knob = 3", "knob = 0"), "toy.toml")
    with pytest.raises(CaseError, match=r"dem\.toy\.bolt: unknown key \(known keys here: knob\)"):
        loads(TOY_CASE.replace("knob = 3", "bolt = 3"), "toy.toml")


def test_an_engine_nobody_registered_is_unknown():
    with pytest.raises(CaseError, match=r"dem\.engine: unknown choice 'toy'; choose one of 'none', 'warp_dem', "
                                        r"'liggghts'$"):
        loads(TOY_CASE.replace("[dem.toy]\nknob = 3\n", ""), "toy.toml")
    with pytest.raises(CaseError, match=r"dem\.toy: unknown key \(known keys here: engine, dt, .*, bodies, "
                                        r"liggghts, warp_dem\)"):
        loads(TOY_CASE, "toy.toml")


def test_a_dem_section_built_in_python_holds_every_engine_s_defaults():
    spec = Dem(dt=1e-4)
    assert spec.engine_options == {name: cls() for name, cls in dem_engine.engine_option_classes().items()}
    assert spec.warp_dem.cuda_graphs is True
    with pytest.raises(AttributeError, match="no attribute 'toy'"):
        spec.toy
