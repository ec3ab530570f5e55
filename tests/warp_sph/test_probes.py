"""Probes: the hydrostatic force and moment on a tank wall, the wall force as the exact reaction of
what the fluid feels, pressure lines, the energy columns summed on the device, and bad probes."""
from pathlib import Path

import numpy as np
import pytest

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.adapters.warp_sph.simulation import FluidSimulation
from sphdem.case import load, loads
from sphdem.errors import CaseError

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "tank_wall_force.toml"
RHO, G, H, W = 1000.0, 9.81, 1.0, 0.45  # the example's water: density, gravity, depth, slice width


@pytest.fixture(scope="module")
def tank():
    """The example run for 0.1 s (the water released at rest, its walls settled)."""
    sim = FluidSimulation(load(EXAMPLE), "cpu")
    sim.advance(0.1)
    return sim


def test_hydrostatic_force_and_moment_on_a_tank_wall(tank):
    v = dict(zip(tank.probe_columns(), tank.probe_values()))
    force = RHO * G * H**2 / 2 * W  # N on the slice: rho g H^2 / 2 per metre
    moment = RHO * G * H**3 / 6 * W  # N m about the wall's foot, y component (r x F with r up, F along +x)
    assert v["wall_x_fx"] == pytest.approx(force, rel=0.01)  # measured -0.43 %
    assert v["wall_x_my"] == pytest.approx(moment, rel=0.01)  # measured -0.46 %
    # the slice is uniform in y and the moment point mid-slice: no force across it, no moment about x or z
    assert abs(v["wall_x_fy"]) < 1e-5 * force
    assert abs(v["wall_x_mx"]) < 1e-4 * moment and abs(v["wall_x_mz"]) < 1e-4 * moment
    # the whole tank carries the water's weight, and no net horizontal force
    weight = RHO * G * H * W * 0.5
    assert v["tank_fz"] == pytest.approx(-weight, rel=0.01)  # measured -0.40 %
    assert abs(v["tank_fx"]) < 1e-3 * weight
    # the pressure line one dp from the wall: hydrostatic away from the free surface
    z = np.linspace(0.05, 0.95, 10)
    p = np.array([v[f"p_wall_{k}"] for k in range(10)])
    assert p[:-1] == pytest.approx(RHO * G * (H - z[:-1]), rel=0.01)


@pytest.mark.parametrize("listed", [False, True])
def test_wall_force_is_the_reaction_of_what_the_fluid_feels_from_the_walls(tank, listed):
    # sum over the fluid of m (a - g) = the walls' pressure and viscous pull on it (the fluid's own
    # pairs cancel): minus the tank's force, when both come from one packed state; also where the
    # pass reads a neighbour list (the probe walks the cells: the same pairs)
    if listed:
        from sphdem.validation.runs import variant

        tank = FluidSimulation(variant(load(EXAMPLE), sph={"neighbour_search": "list", "sort_skin": 0.1}), "cpu")
        tank.advance(0.05)
        assert tank.solver.neighbour_list is not None
    s = tank.solver
    s.interact(0)
    kind = s.state.kind.numpy()
    acc = s.acc.numpy()[kind == ParticleKind.FLUID].astype(np.float64)
    pull = s.params.mass * (acc - np.asarray(s.params.gravity)).sum(axis=0)
    v = dict(zip(tank.probe_columns(), tank.probe_values()))
    tank_force = np.array([v["tank_fx"], v["tank_fy"], v["tank_fz"]])
    assert np.abs(pull + tank_force).max() < 1e-4 * RHO * G * H * W * 0.5


def test_probes_do_not_change_the_run():
    a, b = FluidSimulation(load(EXAMPLE), "cpu"), FluidSimulation(load(EXAMPLE), "cpu")
    for k in range(1, 6):
        a.advance(0.004 * k)
        a.probe_values()
        b.advance(0.004 * k)
    ha, hb = a.solver.host_arrays(), b.solver.host_arrays()
    assert a.steps == b.steps > 5
    for key in ("x", "v", "rho"):
        assert np.array_equal(ha[key], hb[key])


def test_energy_columns_summed_on_the_device_match_the_host_sums(tank):
    v = dict(zip(tank.probe_columns(), tank.probe_values()))
    h = tank.solver.host_arrays()
    u = h["v"][h["kind"] == ParticleKind.FLUID].astype(np.float64)
    u2 = np.einsum("ij,ij->i", u, u)
    assert v["kinetic_energy"] == pytest.approx(0.5 * tank.solver.params.mass * u2.sum(), rel=1e-6)
    assert v["max_speed"] == pytest.approx(np.sqrt(u2.max()), rel=1e-6)
    assert v["kinetic_energy"] > 0.0


def _case_with_probe(probe: str):
    text = EXAMPLE.read_text()
    return loads(text[:text.index("[[probes]]")] + probe + text[text.index("[run]"):], str(EXAMPLE))


@pytest.mark.parametrize("probe, key", [
    ('[[probes]]\nname = "f"\ntype = "force"\nwall = "caisson"\npoint = [0, 0, 0]\n', "probes[0].wall"),
    ('[[probes]]\nname = "f"\ntype = "force"\npoint = [0, 0, 0]\n', "probes[0].wall"),
    ('[[probes]]\nname = "f"\ntype = "force"\nwall = "tank"\npoint = [0, 0, 0]\nmin = [0, 0, 0]\n', "probes[0].max"),
    ('[[probes]]\nname = "p"\ntype = "pressure_line"\npoint = [0.1, 0.1, 0.1]\n', "probes[0].end"),
    ('[[probes]]\nname = "p"\ntype = "pressure_line"\npoint = [0.1, 0.1, 0.1]\nend = [0.1, 0.1, 9]\n',
     "probes[0].end"),
])
def test_bad_probes_name_their_key(probe, key):
    with pytest.raises(CaseError) as e:
        FluidSimulation(_case_with_probe(probe), "cpu")
    assert e.value.key == key


def test_sphere_sums_on_the_device_match_numpy():
    import warp as wp

    from sphdem.adapters.warp_sph import kernels_probes as kp

    rng = np.random.default_rng(3)
    v, f = rng.normal(size=(500, 3)).astype(np.float32), rng.normal(size=(500, 3)).astype(np.float32)
    m = rng.uniform(0.1, 2.0, 500)
    out = wp.zeros(4, dtype=wp.float64, device="cpu")
    wp.launch(kp.sphere_sums, dim=500, inputs=[wp.array(v, dtype=wp.vec3), wp.array(m, dtype=wp.float64),
                                               wp.array(f, dtype=wp.vec3)], outputs=[out], device="cpu")
    vd = v.astype(np.float64)
    want = [0.5 * np.sum(m * np.einsum("ij,ij->i", vd, vd)), *f.astype(np.float64).sum(axis=0)]
    assert out.numpy() == pytest.approx(want, rel=1e-6, abs=1e-9)


def test_coupled_probe_columns_sum_the_spheres(tmp_path):
    from sphdem.case import load as load_case
    from sphdem.couplers.simulation import CoupledSimulation
    from sphdem.validation.runs import variant

    path = Path(__file__).resolve().parents[2] / "validation" / "cases" / "coupled_settling" / "case.toml"
    case = variant(load_case(path), coupling={"settle_time": 0.0})
    sim = CoupledSimulation(case, "cpu", tmp_path)
    try:
        sim.advance(20 * case.sph.dt)
        v = dict(zip(sim.probe_columns(), sim.probe_values()))
        u = sim.dem.velocities().numpy().astype(np.float64)
        force = sim.coupler.force.numpy()[: sim.dem.n].astype(np.float64).sum(axis=0)
        assert v["dem_kinetic_energy"] == pytest.approx(0.5 * np.sum(sim.sphere_mass * np.einsum("ij,ij->i", u, u)),
                                                        rel=1e-6)
        assert [v["fluid_force_x"], v["fluid_force_y"], v["fluid_force_z"]] == pytest.approx(force, rel=1e-6, abs=1e-12)
        assert v["dem_kinetic_energy"] > 0.0
    finally:
        sim.close()


def test_force_on_an_stl_wall_carries_the_water(tmp_path):
    # the hydrostatic column over the floor of a mesh wall (validation/cases/hydrostatic/quick_stl.toml):
    # at rest the mesh carries the water's weight
    src = Path(__file__).resolve().parents[2] / "validation" / "cases" / "hydrostatic" / "quick_stl.toml"
    text = src.read_text().replace('type = "stl"\n', 'type = "stl"\nname = "box"\n', 1)
    text += '\n[[probes]]\nname = "box"\ntype = "force"\nwall = "box"\npoint = [0.045, 0.045, 0.0]\n'
    sim = FluidSimulation(loads(text, str(src)), "cpu")
    sim.advance(0.02)
    v = dict(zip(sim.probe_columns(), sim.probe_values()))
    weight = RHO * G * 0.09 * 0.09 * 0.2
    assert v["box_fz"] == pytest.approx(-weight, rel=0.01)
    assert abs(v["box_fx"]) < 1e-3 * weight and abs(v["box_fy"]) < 1e-3 * weight
