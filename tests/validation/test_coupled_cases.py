"""The quick coupled validation cases on CPU (settling, packed bed, free bed, submerged bed, impermeable
stream, and LIGGGHTS vs Warp DEM), each asserting its physical metrics against the stated
references and tolerances (validation/cases/coupled_*/__init__.py)."""
import pytest

from sphdem.validation.cases import (coupled_buoyancy, coupled_engines, coupled_ergun, coupled_fluidisation,
                                     coupled_impermeable, coupled_settling)

# slow(seconds=...): each case's expected wall time on 2 vCPUs, by which the suite starts the longest
# first (tests/conftest.py)
CASES = [pytest.param(coupled_settling.CASE, marks=pytest.mark.slow(seconds=200)),
         pytest.param(coupled_ergun.CASE, marks=pytest.mark.slow(seconds=46)),
         pytest.param(coupled_fluidisation.CASE, marks=pytest.mark.slow(seconds=346)),
         pytest.param(coupled_buoyancy.CASE, marks=pytest.mark.slow(seconds=300)),
         pytest.param(coupled_impermeable.CASE, marks=pytest.mark.slow(seconds=144)),
         pytest.param(coupled_engines.CASE, marks=[pytest.mark.liggghts, pytest.mark.slow(seconds=185)])]


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_quick_coupled_case(case, tmp_path):
    result = case.run(True, "cpu", tmp_path)
    assert result.metrics
    failed = [f"{m.name}: {m.value:.4g} vs {m.reference:.4g} (error {m.error:.3g} > {m.tolerance:.3g})"
              for m in result.metrics if not m.passed]
    assert not failed, failed
