"""The water laid in a bed: with a relaxation it starts at the density its particle count gives."""
import numpy as np

from sphdem.adapters.warp_sph.geometry import build
from sphdem.adapters.warp_sph.parameters import derive
from sphdem.case import load
from sphdem.validation.cases.coupled_buoyancy import HERE
from sphdem.validation.runs import variant


def bed_water(settle_time):
    case = variant(load(HERE / "case.toml"), coupling={"settle_time": settle_time})
    p = derive(case)
    parts = build(case, p)
    box = case.fluid[0]  # the bed's water, porosity 0.4764
    inside = (parts.kind == 0) & np.all((parts.x >= box.min) & (parts.x <= box.max), axis=1)
    inside &= parts.x[:, 2] < box.max[2] - 0.25 * p.dp  # not the clear water's first layer
    return case, p, parts.rho[inside], int(np.sum(inside))


def test_relaxed_bed_water_holds_the_mass_its_particles_carry():
    case, p, rho_relaxed, n = bed_water(0.3)
    _, _, rho_at_rest, n_again = bed_water(0.0)
    box = case.fluid[0]
    volume = float(np.prod(np.subtract(box.max, box.min)))
    assert n == n_again == 9 * 9 * 5  # whole particles per axis: 1.6 % short of porosity 0.4764
    # without a relaxation the water starts at rest (hydrostatic); with one, its superficial density
    # eps rho is the mass per volume of its particles, N m / V, so the relaxation draws in what is missing
    assert np.allclose(rho_relaxed / rho_at_rest, n * p.mass / (p.rho0 * volume) / box.porosity, rtol=1e-6)
    assert np.mean(rho_relaxed / rho_at_rest) < 0.99
