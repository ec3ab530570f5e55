"""Kernel porosity beside DEM walls: wall images restore it, periodic axes must not be imaged twice."""
from pathlib import Path

import numpy as np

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
[run]
end_time = 0.001
"""
LATTICE = 1.0 - np.pi / 6.0


def _porosity_by_y(tmp_path: Path, periodic: str, open_faces: str):
    case = loads(CASE.format(periodic=periodic, open=open_faces), str(tmp_path / "p.toml"))
    sim = CoupledSimulation(case, "cpu", tmp_path)
    try:
        s = sim.solver.state
        fluid = s["kind"].numpy() == 0
        x = s["x"].numpy()[fluid]
        eps = s["eps"].numpy()[fluid]
        # away from the x and z faces (imaged, not under test) so only y varies
        core = np.all((x[:, [0, 2]] > 0.008) & (x[:, [0, 2]] < 0.022), axis=1)
        near = core & ((x[:, 1] < 0.003) | (x[:, 1] > 0.027))
        middle = core & (np.abs(x[:, 1] - 0.015) < 0.005)
        return eps[near].mean(), eps[middle].mean()
    finally:
        sim.close()


def test_mirror_planes_skip_periodic_axes():
    case = loads(CASE.format(periodic='"y"', open='"+z"'), "p.toml")
    normals = {tuple(r[:3]) for r in mirror_planes(case.dem, (False, True, False))}
    assert (0.0, 1.0, 0.0) not in normals and (0.0, -1.0, 0.0) not in normals
    assert {(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)} <= normals
    assert len(mirror_planes(case.dem)) == 5  # without periodic axes: every closed face


def test_porosity_uniform_across_a_periodic_axis_with_dem_side_walls(tmp_path: Path):
    near, middle = _porosity_by_y(tmp_path, '"y"', '"+z"')
    assert abs(middle - LATTICE) < 0.03 * LATTICE, middle
    assert abs(near - middle) < 0.03 * middle, (near, middle)


def test_wall_images_restore_porosity_beside_a_closed_wall(tmp_path: Path):
    near, middle = _porosity_by_y(tmp_path, "", '"+z"')
    assert abs(near - middle) < 0.03 * middle, (near, middle)
