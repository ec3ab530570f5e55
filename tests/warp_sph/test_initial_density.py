"""Walls and pinned particles start at the hydrostatic density of the water nearest to them.

Two pools at different levels, split by a block wall (as the overflow case's upstream water and
harbour are by the caisson): the floor under the low pool starts at the low pool's hydrostatic
density, not at that of the highest surface (12.5 m of head too much under the overflow case's
harbour, which lifted the stones on it).
"""
import numpy as np

from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.adapters.warp_sph.geometry import build, hydrostatic_density, with_pinned
from sphdem.adapters.warp_sph.parameters import derive
from sphdem.case import loads

CASE = """
[domain]
min = [-0.2, 0.0, -0.2]
max = [2.2, 0.5, 1.2]
periodic = ["y"]
[physics]
density = 1000.0
[sph]
dp = 0.05
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.9, 0.5, 1.0]
[[fluid]]
min = [1.1, 0.0, 0.0]
max = [2.0, 0.5, 0.4]
[[walls]]
type = "tank"
min = [0.0, 0.0, 0.0]
max = [2.0, 0.5, 1.2]
open = ["+z", "-y", "+y"]
[[walls]]
type = "block"
min = [0.9, 0.0, 0.0]
max = [1.1, 0.5, 1.2]
[run]
end_time = 0.01
"""


def test_walls_and_pinned_particles_take_the_level_of_the_water_beside_them(tmp_path):
    case = loads(CASE, str(tmp_path / "pools.toml"))
    p = derive(case)
    parts = build(case, p)
    x, up = parts.x, parts.x[:, 2]
    floor = (parts.kind == ParticleKind.WALL) & (up < 0.0)
    for lo, hi, surface in ((0.1, 0.8, 1.0), (1.2, 1.9, 0.4)):
        sel = floor & (x[:, 0] > lo) & (x[:, 0] < hi)
        assert sel.sum() > 20
        np.testing.assert_allclose(parts.rho[sel], hydrostatic_density(surface - up[sel], p), rtol=1e-6)
    # a sphere in the low pool: its pinned particle takes that pool's density
    sphere = np.array([[1.5, 0.25, 0.2]])
    pinned = with_pinned(parts, sphere, np.array([0]), p)
    assert pinned.kind[-1] == 2
    assert pinned.rho[-1] == np.float64(hydrostatic_density(np.array([0.4 - 0.2]), p)[0])
    assert pinned.rho[-1] < hydrostatic_density(np.array([1.0 - 0.2]), p)[0] - 1.0  # not the high pool's
