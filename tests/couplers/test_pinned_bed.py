"""The impermeable model on a bed of spheres closer than dp: at rest each sphere gets its buoyancy.

A frozen simple cubic bed of spheres dp/2 apart (radius dp/4) hangs in water at rest. Its pinned
particles stand for dp^3/8 of bed each. With that volume as their mass ([coupling].pinned_mass =
"volume") the pressure term over the bed is a consistent gradient and each sphere away from the
bed's surface (at least one support inside) gets rho g V_dem upward; with the fluid's mass
rho0 dp^3 ("fluid", the seed's) the same term counts the bed (dp / (dp/2))^3 = 8 times.
With [coupling].pinned_force_from = "fluid" only fluid particles push pinned ones: the interior
spheres get nothing and the bed's wetted surface takes the whole bed's buoyancy.
With [coupling].pinned_pressure = "gradient" each sphere gets -V grad p, at the bed's surface too;
with "relative" (the symmetric form less the neighbours' mean pressure) each interior sphere does,
more evenly than with the symmetric form.
"""
from pathlib import Path

import numpy as np
import pytest

from sphdem.case import loads
from sphdem.couplers.simulation import CoupledSimulation

CASE = """
[domain]
min = [0.0, 0.0, -0.1]
max = [0.36, 0.36, 0.5]
periodic = ["x", "y"]
[physics]
density = 1000.0
viscosity = 1.0e-3
[sph]
dp = 0.02
dt = 1.0e-4
artificial_viscosity = 0.05
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.36, 0.36, 0.4]
[[walls]]
type = "tank"
min = [0.0, 0.0, 0.0]
max = [0.36, 0.36, 0.5]
open = ["+z", "-x", "+x", "-y", "+y"]
[dem]
engine = "warp_dem"
dt = 1.0e-4
[[dem.materials]]
name = "rock"
density = 2650.0
stiffness_normal = 1000.0
[[dem.spheres]]
group = "bed"
material = "rock"
radius = 0.005
min = [0.08, 0.08, 0.1]
max = [0.28, 0.28, 0.28]
[coupling]
support = 0.05
default_model = "impermeable"
pinned_mass = "{mass}"
pinned_force_from = "{force_from}"
pinned_pressure = "{pressure}"
freeze_dem = true
[run]
end_time = 0.001
"""


def first_step_forces(tmp_path: Path, mass: str, force_from: str = "all",
                      pressure: str = "symmetric") -> tuple[np.ndarray, float]:
    """Vertical force / buoyancy at the first step: of each sphere at least one SPH support inside
    the bed, and of the whole bed."""
    case = loads(CASE.format(mass=mass, force_from=force_from, pressure=pressure), str(tmp_path / "bed.toml"))
    sim = CoupledSimulation(case, "cpu", tmp_path / f"{mass}_{force_from}_{pressure}")
    try:
        sim.advance(case.sph.dt)
        c = sim.coupler
        buoyancy = case.physics.density * 9.81 * c.volume.numpy()[: c.n_dem]
        fz = c.fpin.numpy()[: c.n_dem, 2]
        x, h = sim.dem.positions().numpy(), sim.solver.params.support
        inner = np.all((x >= x.min(axis=0) + h - 1e-6) & (x <= x.max(axis=0) - h + 1e-6), axis=1)
        assert inner.sum() >= 300  # 8 x 8 x 6 spheres
        return fz[inner] / buoyancy[inner], fz.sum() / buoyancy.sum()
    finally:
        sim.close()


def test_pinned_particles_with_their_bed_volume_give_each_sphere_its_buoyancy(tmp_path: Path):
    ratio, _ = first_step_forces(tmp_path, "volume")
    assert ratio.mean() == pytest.approx(1.0, abs=0.02)  # measured 1.001
    assert np.all(np.abs(ratio - 1.0) < 0.10)  # measured 0.942 - 1.077


def test_pinned_particles_with_the_fluid_mass_count_a_crowded_bed_eight_times(tmp_path: Path):
    ratio, _ = first_step_forces(tmp_path, "fluid")
    assert ratio.mean() == pytest.approx(8.0, rel=0.02)  # measured 7.958


def test_pinned_particles_pushed_by_the_fluid_alone_put_the_buoyancy_on_the_wetted_surface(tmp_path: Path):
    ratio, whole = first_step_forces(tmp_path, "volume", force_from="fluid")
    assert np.all(ratio == 0.0)  # no fluid particle within a support of them
    assert whole == pytest.approx(1.0, abs=0.03)  # measured 1.003 (1.222 with "all")


def test_pinned_particles_with_the_pressure_gradient_give_every_sphere_its_buoyancy(tmp_path: Path):
    ratio, whole = first_step_forces(tmp_path, "volume", pressure="gradient")
    print("gradient: interior", ratio.mean(), ratio.min(), ratio.max(), "whole", whole)
    assert ratio.mean() == pytest.approx(1.0, abs=0.02)
    assert whole == pytest.approx(1.0, abs=0.03)  # 1.222 with the symmetric form


def test_pinned_particles_with_the_relative_pressure_give_each_sphere_its_buoyancy(tmp_path: Path):
    ratio, whole = first_step_forces(tmp_path, "volume", pressure="relative")
    assert ratio.mean() == pytest.approx(1.0, abs=0.01)  # measured 1.003
    assert np.all(np.abs(ratio - 1.0) < 0.02)  # measured 0.9999 - 1.0078 (symmetric: 0.942 - 1.077)
    # the bed's surface, next to the gap where the fluid was removed, still gets too much (measured
    # 1.117), about half of the symmetric form's excess (1.222)
    assert abs(whole - 1.0) < 0.15


def test_pinned_force_held_over_an_exchange_is_the_mean_of_its_steps(tmp_path: Path):
    # sph_steps_per_exchange = 4 (allowed up to dp / c0): the spheres get the mean of the 4 steps'
    # pinned forces; frozen spheres leave the fluid's evolution the same as with an exchange per step
    text = CASE.format(mass="volume", force_from="all", pressure="symmetric").replace("end_time = 0.001", "end_time = 0.0008")
    forces = {}
    for per in (1, 4):
        case = loads(text.replace("freeze_dem = true\n", f"freeze_dem = true\nsph_steps_per_exchange = {per}\n"),
                     str(tmp_path / f"bed{per}.toml"))
        sim = CoupledSimulation(case, "cpu", tmp_path / f"per{per}")
        try:
            steps = []
            for _ in range(4 // per):
                sim.advance(sim.time + per * case.sph.dt)
                steps.append(sim.coupler.fpin.numpy()[: sim.coupler.n_dem].astype(float))
            forces[per] = np.mean(steps, axis=0)
        finally:
            sim.close()
    scale = np.abs(forces[1]).max()
    assert scale > 0
    assert np.abs(forces[4] - forces[1]).max() < 1e-4 * scale  # measured 1.4e-7
