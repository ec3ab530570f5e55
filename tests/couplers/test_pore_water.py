"""The water laid in a bed: with count_density it starts at the density its particle count gives."""
import dataclasses

import numpy as np
import pytest

from sphdem.adapters.warp_sph.geometry import build, pore_water_summary
from sphdem.adapters.warp_sph.parameters import derive
from sphdem.case import load, loads
from sphdem.errors import CaseError
from sphdem.validation.cases.coupled_buoyancy import HERE


def bed_water(count_density):
    case = load(HERE / "case.toml")
    case = dataclasses.replace(case, fluid=[dataclasses.replace(case.fluid[0], count_density=count_density),
                                            *case.fluid[1:]])
    p = derive(case)
    parts = build(case, p)
    box = case.fluid[0]  # the bed's water, porosity 0.4764
    inside = (parts.kind == 0) & np.all((parts.x >= box.min) & (parts.x <= box.max), axis=1)
    inside &= parts.x[:, 2] < box.max[2] - 0.25 * p.dp  # not the clear water's first layer
    return case, p, parts.rho[inside], int(np.sum(inside))


def test_bed_water_with_count_density_holds_the_mass_its_particles_carry():
    case, p, rho_relaxed, n = bed_water(True)
    _, _, rho_at_rest, n_again = bed_water(False)
    box = case.fluid[0]
    volume = float(np.prod(np.subtract(box.max, box.min)))
    assert n == n_again == 9 * 9 * 5  # whole particles per axis: 1.6 % short of porosity 0.4764
    # by default the water starts at rest (hydrostatic); with count_density its superficial density
    # eps rho is the mass per volume of its particles, N m / V, so the relaxation draws in what is missing
    assert np.allclose(rho_relaxed / rho_at_rest, n * p.mass / (p.rho0 * volume) / box.porosity, rtol=1e-6)
    assert np.mean(rho_relaxed / rho_at_rest) < 0.99


def test_count_density_needs_a_bed():
    text = (HERE / "case.toml").read_text().replace("count_density = true", "count_density = false")
    text = text.replace("max = [0.06, 0.06, 0.09]\n", "max = [0.06, 0.06, 0.09]\ncount_density = true\n", 1)
    with pytest.raises(CaseError, match="count_density"):
        loads(text)


def test_the_run_states_how_much_of_the_pore_water_the_particles_hold():
    case = load(HERE / "case.toml")
    parts = build(case, derive(case))
    (box, kept, asked), = parts.pore_water
    assert (box, kept) == (0, 405) and asked == pytest.approx(0.4764 * 0.06 * 0.06 * 0.03 / 0.005**3)
    assert "405 particles in 1 bed box(es) hold 98.4 % of the water" in pore_water_summary(parts.pore_water)
    assert pore_water_summary([]) == ""
