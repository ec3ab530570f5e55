"""validation.runs.sharing: a measurement repeated with an equal case is made once, only inside the block."""
from pathlib import Path

from sphdem.case import load
from sphdem.validation.runs import shareable, sharing, variant

HYDROSTATIC = Path(__file__).parents[2] / "validation" / "cases" / "hydrostatic" / "case.toml"
calls = []


@shareable("work")
def measured(case, device, work, factor=1.0):
    calls.append(work)
    return {"dp": case.sph.dp * factor, "work": work}


def test_equal_arguments_share_one_run_inside_the_block_only():
    calls.clear()
    case = load(HYDROSTATIC)
    with sharing():
        first = measured(case, "cpu", "a")
        again = measured(load(HYDROSTATIC), "cpu", "b")  # equal fields, another folder: shared
        assert again is first and calls == ["a"]
        measured(variant(case, sph={"dp": case.sph.dp / 2}), "cpu", "c")  # another case
        measured(case, "cuda", "d")  # another device
        measured(case, "cpu", "e", factor=2.0)  # another parameter
        assert calls == ["a", "c", "d", "e"]
        with sharing():  # nested blocks keep the outer block's runs
            measured(case, "cpu", "f")
        assert calls == ["a", "c", "d", "e"]
    measured(case, "cpu", "g")  # outside: every call runs
    with sharing():  # a new block starts empty
        measured(case, "cpu", "h")
    assert calls == ["a", "c", "d", "e", "g", "h"]
