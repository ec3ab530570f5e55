"""Total momentum of fluid + spheres changes only by gravity (no walls), to round-off; impermeable
spheres get the seed's share of the push the fluid takes back."""
from pathlib import Path

import numpy as np
import pytest

from sphdem.adapters.dem_build import build_particles
from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.case import loads
from sphdem.couplers.simulation import CoupledSimulation

CASE = """
[domain]
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.03]
periodic = ["x", "y", "z"]
[physics]
density = 1000.0
viscosity = 1.0e-3
gravity = [0.0, 0.0, -9.81]
[sph]
dp = 0.002
max_velocity = 0.5
dt = 2.5e-5
artificial_viscosity = 0.05
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.03]
hydrostatic = false
[dem]
engine = "warp_dem"
dt = 2.5e-5
gravity = [0.0, 0.0, -9.81]
[[dem.materials]]
name = "rock"
density = 2650.0
stiffness_normal = 500.0
[[dem.spheres]]
group = "bed"
material = "rock"
radius = 0.001
min = [0.008, 0.008, 0.008]
max = [0.022, 0.022, 0.016]
velocity = [0.05, -0.02, 0.0]
[coupling]
support = 0.006
default_model = "{model}"
overlap = "off"
sph_steps_per_exchange = {per}
[run]
end_time = 0.005
"""


def momenta(sim, mass_dem):
    s = sim.solver
    fluid = s.state.kind.numpy() == ParticleKind.FLUID
    p_f = s.params.mass * s.state.v.numpy()[fluid].astype(float).sum(axis=0)
    p_d = (mass_dem[:, None] * sim.dem.velocities().numpy().astype(float)).sum(axis=0)
    return p_f, p_d, s.params.mass * fluid.sum() + mass_dem.sum()


@pytest.mark.parametrize("per", [1, 4])
def test_permeable_coupling_conserves_momentum(tmp_path: Path, per: int):
    # per > 1: porosity and drag held over an exchange, the pressure share gathered once at its end
    case = loads(CASE.format(model="permeable", per=per), str(tmp_path / "m.toml"))
    sim = CoupledSimulation(case, "cpu", tmp_path)
    try:
        mass_dem = build_particles(case.dem, "warp_dem").mass
        p_f0, p_d0, total_mass = momenta(sim, mass_dem)
        sim.advance(0.005)
        p_f, p_d, _ = momenta(sim, mass_dem)
        exchanged = np.abs(p_d - p_d0 - mass_dem.sum() * np.array(case.dem.gravity) * sim.time)
        assert exchanged.max() > 1e-5  # the fluid really pushed the spheres around
        balance = (p_f + p_d) - (p_f0 + p_d0) - total_mass * np.array(case.physics.gravity) * sim.time
        scale = np.abs(p_f).sum() + np.abs(p_d).sum() + total_mass * 9.81 * sim.time
        assert np.all(np.abs(balance) < 1e-5 * scale), (balance, scale)
    finally:
        sim.close()


@pytest.mark.parametrize("form", ["symmetric", "relative"])
def test_impermeable_spheres_get_the_seeds_share_of_the_push_the_fluid_takes_back(tmp_path: Path, form: str):
    # F = rho V_dem f_ff (the seed's rule) hands a sphere V_dem / (m / rho0) of what its pinned
    # particle pushes the fluid with: here spheres dp apart, m = rho0 dp^3, so 0.5236 of it. The
    # relative term departs from the pair's antisymmetry only by p_ref times the kernel sum's
    # truncation, which a full periodic neighbourhood does not have.
    text = CASE.format(model="impermeable", per=1).replace(
        "[coupling]\n", f'[coupling]\npinned_pressure = "{form}"\npinned_mass = "fluid"\n', 1)
    case = loads(text, str(tmp_path / "m.toml"))
    sim = CoupledSimulation(case, "cpu", tmp_path)
    try:
        dem = build_particles(case.dem, "warp_dem")
        p_f0, p_d0, total_mass = momenta(sim, dem.mass)
        sim.advance(0.005)
        p_f, p_d, _ = momenta(sim, dem.mass)
        g = np.array(case.physics.gravity)
        to_spheres = p_d - p_d0 - dem.mass.sum() * g * sim.time
        to_fluid = p_f - p_f0 - (total_mass - dem.mass.sum()) * g * sim.time
        share = (4.0 / 3.0 * np.pi * dem.radius**3).mean() / case.sph.dp**3
        assert np.linalg.norm(to_spheres) > 1e-5  # the spheres, launched at 5 cm/s, were slowed down
        assert np.linalg.norm(to_spheres + share * to_fluid) < 0.02 * np.linalg.norm(to_spheres), \
            (to_spheres, -share * to_fluid)
    finally:
        sim.close()
