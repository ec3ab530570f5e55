"""The quick coupled validation cases on CPU (settling, packed bed, free bed, submerged bed, impermeable
stream, and LIGGGHTS vs Warp DEM), each asserting its physical metrics against the stated
references and tolerances (validation/cases/coupled_*/__init__.py)."""
import pytest

from sphdem.validation.cases import (coupled_buoyancy, coupled_engines, coupled_ergun, coupled_fluidisation,
                                     coupled_impermeable, coupled_settling)

CASES = [coupled_settling.CASE, coupled_ergun.CASE, coupled_fluidisation.CASE, coupled_buoyancy.CASE,
         coupled_impermeable.CASE,
         pytest.param(coupled_engines.CASE, marks=pytest.mark.liggghts)]


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_quick_coupled_case(case, tmp_path):
    result = case.run(True, "cpu", tmp_path)
    assert result.metrics
    failed = [f"{m.name}: {m.value:.4g} vs {m.reference:.4g} (error {m.error:.3g} > {m.tolerance:.3g})"
              for m in result.metrics if not m.passed]
    assert not failed, failed
