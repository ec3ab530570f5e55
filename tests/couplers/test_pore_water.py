"""The water laid in a bed: with count_density it starts at the density its particle count gives."""
import dataclasses

import numpy as np
import pytest

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.adapters.warp_sph.geometry import bed_totals, build, pore_water_summary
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
    inside = (parts.kind == ParticleKind.FLUID) & np.all((parts.x >= box.min) & (parts.x <= box.max), axis=1)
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
    (box, kept, asked, bed), = parts.pore_water
    assert (box, kept) == (0, 405) and asked == pytest.approx(0.4764 * 0.06 * 0.06 * 0.03 / 0.005**3)
    assert "405 particles in 1 bed box(es) hold 98.4 % of the water" in pore_water_summary(parts.pore_water)
    assert parts.pore_water[0][3] == 0  # its bed
    assert pore_water_summary([]) == ""


def test_a_bed_laid_as_a_staircase_of_thin_boxes_holds_its_porositys_water():
    # the coarse overflow case: mound (0.512) and armour (0.5335) laid as 13 boxes 0.375-12 m wide
    # and 0.375-2 m tall at a 0.9 m spacing; tiled box by box they held -41 % to +169 % each,
    # 91.1 % in all; on one lattice per bed each bed holds its water within 2 %
    from sphdem.validation.cases.overflow import COARSE_DIR

    case = load(COARSE_DIR / "overflow_coarse_permeable.toml")
    parts = build(case, derive(case))
    counts = bed_totals(parts.pore_water)
    assert len(counts) == 2 and len(parts.pore_water) == 13
    for kept, asked in counts:
        assert abs(kept / asked - 1.0) < 0.02, (kept, asked)
    assert "beds -1.4 %, -1.6 %" in pore_water_summary(parts.pore_water)


def test_a_thin_bed_gets_layers_stretched_to_hold_its_water():
    # a bed 2.2 layers thick: two layers at the cubic spacing hold 8 % too little water; the
    # lattice stretches (within BED_ANISOTROPY per axis) so that the count fits
    from sphdem.adapters.warp_sph.geometry import BED_ANISOTROPY, bed_lattices

    box = dataclasses.replace(load(HERE / "case.toml").fluid[0], min=(0.0, 0.0, 0.0), max=(0.2, 0.1, 0.0142))
    dp, eps = 0.005, box.porosity
    s = dp / eps ** (1.0 / 3.0)
    axes = bed_lattices([box], dp)[eps]
    count = np.prod([len(a) for a in axes])
    asked = eps * 0.2 * 0.1 * 0.0142 / dp**3
    # whole layers at the cubic spacing s would give 31 x 16 x 2 = 992 particles, -8.4 %
    assert abs(count / asked - 1.0) < 0.02
    for a, L in zip(axes, (0.2, 0.1, 0.0142)):
        step = L / len(a)
        assert np.allclose(a, (np.arange(len(a)) + 0.5) * step)  # tiles the box exactly
        assert 1.0 / BED_ANISOTROPY <= step / s <= BED_ANISOTROPY
