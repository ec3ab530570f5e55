"""Porosity at every SPH particle against a brute-force kernel sum, with a bed in one corner.

The coupler skips particles farther than one coupling cell from every sphere (the dilated
cell occupancy); this checks that the skipped ones are exactly those with no solid, across a
periodic axis too.
"""
from pathlib import Path

import numpy as np

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.case import loads
from sphdem.couplers.simulation import CoupledSimulation

CASE = """
[domain]
min = [0.0, 0.0, 0.0]
max = [0.03, 0.02, 0.03]
periodic = ["x", "y"]
[physics]
density = 1000.0
gravity = [0.0, 0.0, 0.0]
[sph]
dp = 0.001
max_velocity = 0.5
dt = 2.5e-5
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.03, 0.02, 0.03]
hydrostatic = false
[dem]
engine = "warp_dem"
dt = 2.5e-5
gravity = [0.0, 0.0, 0.0]
[[dem.materials]]
name = "rock"
density = 2650.0
stiffness_normal = 500.0
[[dem.spheres]]
material = "rock"
radius = 0.001
min = [0.0, 0.0, 0.0]
max = [0.008, 0.02, 0.008]
[coupling]
support = 0.005
porosity_min = 0.3
[run]
end_time = 0.001
"""


def wendland(r, h):
    q = np.minimum(r / h, 1.0)
    return 21.0 / (2.0 * np.pi * h**3) * (1.0 - q) ** 4 * (4.0 * q + 1.0)


def test_porosity_matches_brute_force_everywhere(tmp_path: Path):
    case = loads(CASE, str(tmp_path / "p.toml"))
    sim = CoupledSimulation(case, "cpu", tmp_path)
    try:
        s = sim.solver.state
        fluid = s.kind.numpy() == ParticleKind.FLUID
        x = s.x.numpy()[fluid].astype(float)
        eps = s.eps.numpy()[fluid]
        xs = sim.dem.positions().numpy().astype(float)
        vol = 4.0 / 3.0 * np.pi * 0.001**3
    finally:
        sim.close()
    box = np.array([0.03, 0.02, 0.03])
    solid = np.zeros(len(x))
    for p in xs:
        d = x - p
        d[:, :2] -= box[:2] * np.round(d[:, :2] / box[:2])  # x and y periodic
        solid += vol * wendland(np.linalg.norm(d, axis=1), 0.005)
    expect = np.clip(1.0 - solid, 0.3, 1.0)
    far = solid == 0.0
    assert 0.3 < far.mean() < 0.9  # both kinds of particle are tested
    assert np.all(eps[far] == 1.0)
    assert np.max(np.abs(eps - expect)) < 1e-4
    # the bed reaches across x = 0: particles near x = 0.03 see it through the periodic axis
    wrapped = (x[:, 0] > 0.027) & (x[:, 2] < 0.005)
    assert wrapped.sum() > 50 and np.all(eps[wrapped] < 1.0)
