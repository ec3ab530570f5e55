"""The worked examples of docs/architecture.md: a drag law and a DEM engine added from outside
the package, each chosen by name in a case file, without editing the coupler."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import warp as wp

from sphdem.adapters import dem_engine
from sphdem.adapters.dem_build import build_particles
from sphdem.adapters.dem_engine import DemEngine
from sphdem.case import load, loads
from sphdem.couplers import drag
from sphdem.couplers.simulation import CoupledSimulation
from sphdem.errors import CaseError
from sphdem.schema import dumps
from sphdem.validation.runs import variant

CASES = Path(__file__).parents[2] / "validation" / "cases"


# ---- a drag law --------------------------------------------------------------------------------

@wp.func
def stokes_beta(eps: float, r: float, mu: float, rho_f: float, dv: float):
    """Stokes drag of a lone sphere, 6 pi mu r (v_f - v_p), as beta = 9 mu / (2 eps r^2), kg/(m^3 s)
    (F_d = eps V beta (v_f - v_p) with V = 4/3 pi r^3)."""
    return 9.0 * mu / (2.0 * eps * r * r)


def test_a_registered_drag_law_is_the_one_the_coupler_applies(tmp_path, monkeypatch):
    monkeypatch.setitem(drag.DRAG_LAWS, "stokes", stokes_beta)
    case = variant(load(CASES / "coupled_settling" / "case.toml"), coupling={"drag": "stokes"})
    sim = CoupledSimulation(case, "cpu", tmp_path)
    try:
        sim.advance(100 * case.sph.dt)  # the sphere falls: a slip to drag on
        sim.stepper.step(0)  # the first step of an exchange computes the drag
        got = sim.coupler.sphere_fields()
        v_p = sim.dem.velocities().numpy()[0].astype(float)
        r, mu = float(sim.dem.radii().numpy()[0]), case.physics.viscosity
        # the coupler scales the drag of a sphere not wholly in water by wet = min(1, sum V_a W / eps)
        wet = min(1.0, float(sim.coupler.norm.numpy()[0]) / float(sim.coupler.eps_p.numpy()[0]))
        stokes = wet * 6.0 * math.pi * mu * r * (got["fluid_velocity"][0].astype(float) - v_p)
    finally:
        sim.close()
    assert v_p[2] < -0.01  # falling
    assert np.allclose(got["drag"][0], stokes, rtol=1e-5, atol=1e-6 * np.abs(stokes).max())


# ---- a DEM engine ------------------------------------------------------------------------------

class FixedSpheres(DemEngine):
    """A DEM engine whose spheres never move: the case's spheres, held where they start.

    The smallest complete engine: the particles in id order (from the shared builder, as every
    engine starts), their radii, volumes, positions and velocities as Warp arrays on the coupler's
    device, forces in, steps that only advance the clock, frames and checkpoints.
    """

    name = "fixed_spheres"

    def __init__(self, case, device: str, work_dir: Path):
        parts = build_particles(case.dem, self.name)
        self.ids, self.group, self.group_names, self.body = parts.ids, parts.group, parts.group_names, parts.body
        self._dt, self._time, self.forces_received = case.dem.dt, 0.0, []

        def arr(a, dtype):
            return wp.array(np.ascontiguousarray(a, dtype=np.float32), dtype=dtype, device=device)

        self._r = arr(parts.radius, float)
        self._v_own = arr(4.0 / 3.0 * np.pi * parts.radius**3, float)
        self._x = arr(parts.position, wp.vec3)
        self._zero = arr(np.zeros((parts.n, 3)), wp.vec3)

    n = property(lambda self: len(self.ids))
    dt = property(lambda self: self._dt)
    time = property(lambda self: self._time)

    def radii(self):
        return self._r

    def volumes(self):
        return self._v_own

    def positions(self):
        return self._x

    def velocities(self):
        return self._zero

    def angular_velocities(self):
        return self._zero

    def set_external(self, forces, torques=None):
        self.forces_received.append(forces.numpy()[: self.n].copy())

    def step(self, n: int = 1):
        self._time += n * self._dt

    def frame_fields(self):
        return {"position": self._x.numpy(), "velocity": self._zero.numpy(), "radius": self._r.numpy(),
                "id": self.ids, "group": self.group}

    def save_state(self):
        return {"time": self._time}

    def load_state(self, state):
        self._time = float(state["time"])


def test_a_registered_engine_runs_a_coupled_case_as_a_frozen_warp_dem_does(tmp_path, monkeypatch):
    monkeypatch.setitem(dem_engine.ENGINES, "fixed_spheres", f"{__name__}:FixedSpheres")
    base = variant(load(CASES / "coupled_buoyancy" / "case.toml"), coupling={"settle_time": 0.0})
    forces = {}
    for name, case in (("fixed_spheres", variant(base, dem={"engine": "fixed_spheres"})),
                       ("warp_dem", variant(base, dem={"engine": "warp_dem"}, coupling={"freeze_dem": True}))):
        sim = CoupledSimulation(case, "cpu", tmp_path / name)
        try:
            sim.advance(40 * case.sph.dt * case.coupling.sph_steps_per_exchange)
            forces[name] = sim.coupler.force.numpy()[: sim.dem.n].astype(float)
            if name == "fixed_spheres":
                received = sim.dem.forces_received
                assert len(received) == 40 and np.array_equal(received[-1], forces[name])
        finally:
            sim.close()
    scale = np.abs(forces["warp_dem"]).max()
    assert scale > 0  # the water pushes the bed
    assert np.allclose(forces["fixed_spheres"], forces["warp_dem"], rtol=0, atol=1e-6 * scale)
    text = dumps(base, base.base_dir).replace('engine = "warp_dem"', 'engine = "fixed_spheres"', 1)
    assert loads(text, str(base.source)).dem.engine == "fixed_spheres"  # a case file may name it
    monkeypatch.delitem(dem_engine.ENGINES, "fixed_spheres")
    with pytest.raises(CaseError, match="dem.engine: unknown choice 'fixed_spheres'"):
        loads(text, str(base.source))
