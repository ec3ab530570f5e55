"""The quick hydrostatic case with its tank an stl wall (validation/cases/hydrostatic/quick_stl.toml)
meets the hydrostatic case's criteria: pressure within 2 % of rho0 g (H - z), kinetic energy decaying."""
import pytest

from sphdem.validation.cases import hydrostatic


@pytest.mark.slow(seconds=120)
def test_hydrostatic_column_over_an_stl_tank_keeps_the_2_percent(tmp_path):
    result = hydrostatic.run_case(True, "cpu", tmp_path, hydrostatic.STL_TANK)
    pressures = [m for m in result.metrics if m.name.startswith("pressure")]
    assert len(pressures) >= 5 and all(m.tolerance == 0.02 for m in pressures)
    failed = [f"{m.name}: {m.value:.4g} vs {m.reference:.4g} (error {m.error:.3g} > {m.tolerance:.3g})"
              for m in result.metrics if not m.passed]
    assert not failed, failed
    for m in result.metrics:
        print(f"{m.name}: {m.value:.5g} vs {m.reference:.5g} (error {m.error:.4f})")
