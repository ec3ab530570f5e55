"""Small case builders shared by the Warp DEM tests."""
from __future__ import annotations

import meshio
import numpy as np

from sphdem.case import loads

HEADER = """
[case]
name = "{name}"
[dem]
engine = "warp_dem"
dt = {dt}
gravity = {gravity}
end_time = {end}
domain_min = [-3.0, -3.0, -1.0]
domain_max = [3.0, 3.0, 4.0]
[[dem.materials]]
name = "rock"
"""


def case(body: str, name: str = "t", dt: float = 2e-5, gravity=(0.0, 0.0, -9.81), end: float = 0.1, extra: str = ""):
    """A Warp DEM case: the seed material 'rock', a 6 x 6 x 5 m domain, plus ``body``."""
    g = "[" + ", ".join(repr(float(c)) for c in gravity) + "]"
    return loads(HEADER.format(name=name, dt=dt, gravity=g, end=end) + extra + body, f"<{name}>")


def sphere(centre, radius=0.36, velocity=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), group="s", material="rock"):
    """One sphere as a one-point lattice group."""
    lo = [float(c) - radius for c in centre]
    hi = [float(c) + radius + 1e-6 for c in centre]
    return f"""
[[dem.spheres]]
group = "{group}"
material = "{material}"
radius = {radius}
min = {lo}
max = {hi}
velocity = {[float(c) for c in velocity]}
angular_velocity = {[float(c) for c in omega]}
"""


def plane(point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0), velocity_history=None, name="floor"):
    vh = f"velocity_history = {velocity_history}\n" if velocity_history else ""
    return f"""
[[dem.walls]]
type = "plane"
name = "{name}"
material = "rock"
point = {list(point)}
normal = {list(normal)}
{vh}"""


def write_stl(path, tris) -> None:
    """The triangles (n, 3, 3) as a binary STL file (float32 coordinates; the normals, unread, are zero)."""
    tris = np.asarray(tris, dtype=float)
    meshio.write_points_cells(path, tris.reshape(-1, 3), [("triangle", np.arange(3 * len(tris)).reshape(-1, 3))],
                              cell_data={"facet_normals": [np.zeros((len(tris), 3))]}, binary=True)
