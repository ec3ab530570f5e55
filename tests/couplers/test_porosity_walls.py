"""Kernel porosity beside DEM walls: wall images restore it, periodic axes must not be imaged twice."""
from pathlib import Path

import numpy as np
import pytest

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.case import loads
from sphdem.couplers.coupler import mirror_planes
from sphdem.couplers.simulation import CoupledSimulation

# A simple cubic lattice of spheres (porosity 1 - pi/6 = 0.476) filling a DEM box; the fluid's
# y axis is periodic, the box has faces at y = 0 and y = 0.03 as in the overflow case's slice.
CASE = """
[domain]
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.03]
periodic = [{periodic}]
[physics]
density = 1000.0
gravity = [0.0, 0.0, 0.0]
[sph]
dp = 0.001
max_velocity = 0.5
dt = 2.5e-5
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.03]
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
max = [0.03, 0.03, 0.03]
[[dem.walls]]
type = "box"
material = "rock"
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.03]
open = [{open}]
[coupling]
support = 0.005
porosity_smoothing = "{smoothing}"
[run]
end_time = 0.001
"""
LATTICE = 1.0 - np.pi / 6.0


def _porosity_by_y(tmp_path: Path, periodic: str, open_faces: str, smoothing: str = "none"):
    case = loads(CASE.format(periodic=periodic, open=open_faces, smoothing=smoothing), str(tmp_path / "p.toml"))
    sim = CoupledSimulation(case, "cpu", tmp_path)
    try:
        s = sim.solver.state
        fluid = s.kind.numpy() == ParticleKind.FLUID
        x = s.x.numpy()[fluid]
        eps = s.eps.numpy()[fluid]
        # away from the x and z faces (imaged, not under test) so only y varies
        core = np.all((x[:, [0, 2]] > 0.008) & (x[:, [0, 2]] < 0.022), axis=1)
        near = core & ((x[:, 1] < 0.003) | (x[:, 1] > 0.027))
        middle = core & (np.abs(x[:, 1] - 0.015) < 0.005)
        return eps[near].mean(), eps[middle].mean()
    finally:
        sim.close()


def test_mirror_planes_skip_periodic_axes():
    case = loads(CASE.format(periodic='"y"', open='"+z"', smoothing="none"), "p.toml")
    normals = {tuple(r[:3]) for r in mirror_planes(case.dem, (False, True, False))}
    assert (0.0, 1.0, 0.0) not in normals and (0.0, -1.0, 0.0) not in normals
    assert {(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)} <= normals
    assert len(mirror_planes(case.dem)) == 5  # without periodic axes: every closed face


@pytest.mark.parametrize("smoothing", ["none", "shepard"])
def test_porosity_uniform_across_a_periodic_axis_with_dem_side_walls(tmp_path: Path, smoothing: str):
    near, middle = _porosity_by_y(tmp_path, '"y"', '"+z"', smoothing)
    assert abs(middle - LATTICE) < 0.03 * LATTICE, middle
    assert abs(near - middle) < 0.03 * middle, (near, middle)


def test_wall_images_restore_porosity_beside_a_closed_wall(tmp_path: Path):
    near, middle = _porosity_by_y(tmp_path, "", '"+z"')
    assert abs(near - middle) < 0.03 * middle, (near, middle)


def test_shepard_smoothing_keeps_the_mean_and_lowers_the_noise(tmp_path: Path):
    """A random packing (solid fraction 0.3), coupling support = SPH support: same mean, less scatter."""
    stats = {}
    for smoothing in ("none", "shepard"):
        text = CASE.format(periodic='"x", "y", "z"', open='"-x", "+x", "-y", "+y", "-z", "+z"', smoothing=smoothing)
        text = text.replace('radius = 0.001\n', 'radius = 0.001\narrangement = "packed"\nvolume_fraction = 0.3\n')
        text = text.replace("support = 0.005", "support = 0.003")  # as in the overflow case: the SPH support
        case = loads(text, str(tmp_path / f"{smoothing}.toml"))
        sim = CoupledSimulation(case, "cpu", tmp_path / smoothing)
        try:
            s = sim.solver.state
            eps = s.eps.numpy()[s.kind.numpy() == ParticleKind.FLUID]
            stats[smoothing] = (eps.mean(), eps.std())
        finally:
            sim.close()
    (m0, s0), (m1, s1) = stats["none"], stats["shepard"]
    assert abs(m1 - m0) < 0.005 * m0, (m0, m1)
    assert s1 < 0.7 * s0, (s0, s1)
    print(f"porosity mean {m0:.4f} -> {m1:.4f}, scatter {s0:.4f} -> {s1:.4f}")
