"""validation.runs.sharing: a measurement repeated with an equal case is made once, only inside the block."""
from pathlib import Path

from sphdem.case import load
from sphdem.validation import runs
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
        assert again is first and calls == ["a"] and runs.reused[-1] == "measured"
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


def test_a_case_that_reuses_a_run_says_so_in_its_report_entry(tmp_path):
    from sphdem.validation.harness import _run_one
    from sphdem.validation.metrics import CaseResult, Metric, ValidationCase

    case = load(HYDROSTATIC)

    def dp_case(quick, device, work):
        got = measured(case, device, work)["dp"]
        return CaseResult(metrics=[Metric("dp", got, case.sph.dp, 1e-12, "m")])

    calls.clear()
    with sharing():
        first = _run_one(ValidationCase("first", "runs it", dp_case), True, "cpu", tmp_path, lambda *a: None)
        second = _run_one(ValidationCase("second", "reuses it", dp_case), True, "cpu", tmp_path, lambda *a: None)
    assert len(calls) == 1 and first["status"] == second["status"] == "passed"
    assert not first["notes"] and "1 measurement(s) taken from an earlier case" in second["notes"][-1]
