"""The quick validation cases of the SPH solver on CPU, asserting their physical metrics.

Each metric compares a simulated number with its reference (stated in the case) within the
case's tolerance; see validation/cases/*/__init__.py.
"""
import pytest

from sphdem.validation.cases import dambreak, hydrostatic


@pytest.mark.parametrize("case", [pytest.param(hydrostatic.CASE, marks=pytest.mark.slow(seconds=116)),
                                  pytest.param(dambreak.CASE, marks=pytest.mark.slow(seconds=140))],
                         ids=lambda c: c.name)
def test_quick_validation_case(case, tmp_path):
    result = case.run(True, "cpu", tmp_path)
    assert result.metrics
    failed = [f"{m.name}: {m.value:.4g} vs {m.reference:.4g} (error {m.error:.3g} > {m.tolerance:.3g})"
              for m in result.metrics if not m.passed]
    assert not failed, failed
    for _, png in result.plots:
        assert png.exists() and png.stat().st_size > 1000
