"""Parameters and geometry of the tsunami overflow case (prototype scale, SI units).

The seed's experiment was a 1/40 flume model of a caisson breakwater; everything here is at
prototype scale. Axes: x along the flume (the flow goes +x, from the sea to the harbour),
y across it, z up; the flume floor is z = 0 and the upstream end wall x = 0. Along x:

    upstream end wall | reservoir | mound seaward slope | seaward berm | caisson on the mound |
    harbour berm with the armour layer | mound harbour slope | harbour basin | downstream wall

The seed fixes: caisson 11.5 m high on a 2.0 m mound, a 1.5 m armour layer on the harbour
side of the mound top, mound stones of ~200-300 kg and armour stones of ~1,000 kg, the
upstream water 7 m above the overflow level (the caisson crown) at t = 0, particle radius
0.36 m, mu = 1.0e-3 Pa s, k_n = 4.0e6 N/m, e = 0.25, friction 0.58, dt = 2.0e-4 s.
Everything else below is a documented choice (see docs/tutorial-overflow.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np


@dataclass(frozen=True)
class StoneShape:
    """A stone of three mutually touching spheres (a rigid triangle once bonded).

    Radii are chosen so that the sum of the sphere masses is the stone mass the seed asks
    for; the spheres touch (their bonds have zero initial force) and the template is placed
    with its centre of mass at the origin.
    """

    radii: tuple[float, float, float]

    def spheres(self) -> list[list[float]]:
        """Template rows [x, y, z, r] about the centre of mass (sphere masses ~ r^3)."""
        r1, r2, r3 = self.radii
        a, b, c = r1 + r2, r1 + r3, r2 + r3  # centre distances 1-2, 1-3, 2-3
        x3 = (a * a + b * b - c * c) / (2.0 * a)
        y3 = math.sqrt(max(b * b - x3 * x3, 0.0))
        pts = np.array([[0.0, 0.0, 0.0], [a, 0.0, 0.0], [x3, y3, 0.0]])
        w = np.array(self.radii) ** 3
        pts -= (w[:, None] * pts).sum(axis=0) / w.sum()
        return [[float(p[0]), float(p[1]), float(p[2]), float(r)] for p, r in zip(pts, self.radii)]

    def mass(self, density: float) -> float:
        """Stone mass (kg): the sum of its spheres' masses."""
        return density * 4.0 / 3.0 * math.pi * sum(r**3 for r in self.radii)

    @property
    def diameter(self) -> float:
        """Diameter of the sphere of the stone's volume (the nominal stone size), m."""
        return 2.0 * sum(r**3 for r in self.radii) ** (1.0 / 3.0)

    @property
    def extent(self) -> float:
        """Radius of the smallest ball about the centre of mass holding the whole stone, m."""
        return max(math.sqrt(x * x + y * y + z * z) + r for x, y, z, r in self.spheres())


#: 3 x (0.22, 0.19, 0.17) m spheres: 249 kg, nominal diameter 0.57 m (the seed's 200-300 kg).
#: A single 0.36 m sphere of rock weighs 518 kg, so mound stones cannot be built from the
#: seed's 0.36 m spheres; their smaller spheres keep the mass.
MOUND_STONE = StoneShape((0.22, 0.19, 0.17))
#: 0.36 m (the seed's particle radius) + 2 x 0.28 m spheres: 1,005 kg (the seed's ~1,000 kg).
ARMOUR_STONE = StoneShape((0.36, 0.28, 0.28))


@dataclass(frozen=True)
class Overflow:
    """All parameters of one configuration of the overflow case (m, s, kg)."""

    name: str = "overflow"
    # --- SPH fluid and walls -------------------------------------------------------------
    dp: float = 0.72  #: SPH spacing: twice the seed's particle radius 0.36 m
    width: float = 6.48  #: slice width across the flume (y); periodic: >= 3 SPH supports
    lateral: str = "periodic"  #: "periodic": a slice of a long breakwater; "walls": flume side walls
    viscosity: float = 1.0e-3  #: seed, Pa s
    sph_dt: float = 2.0e-4  #: seed
    integrator: str = "symplectic"
    artificial_viscosity: float = 0.02  #: a small alpha for the free-falling nappe (choice)
    # --- flume along x -------------------------------------------------------------------
    upstream_length: float = 4.0  #: upstream end wall to the mound's seaward toe
    mound_height: float = 2.0  #: seed
    mound_slope: float = 2.0  #: horizontal run per unit rise of both mound slopes (1:2)
    seaside_berm: float = 2.0  #: mound top in front of the caisson
    caisson_width: float = 12.0  #: caisson length along the flume
    caisson_height: float = 11.5  #: seed
    harbour_berm: float = 8.0  #: mound top behind the caisson (carries the armour)
    armour_thickness: float = 1.5  #: seed
    armour_crest: float = 4.5  #: full-thickness armour behind the caisson's harbour face
    armour_slope: float = 2.0  #: the armour's harbour end slope (1:2) down to the berm
    basin_length: float = 3.0  #: mound harbour toe to the downstream wall
    wall_thickness: float = 2.16  #: downstream wall (weir) thickness: 3 dp, all boundary layers
    # --- water ---------------------------------------------------------------------------
    overflow_head: float = 7.0  #: seed: upstream water above the caisson crown at t = 0
    downstream_level: float = 8.0  #: harbour level held by the downstream wall (weir crest)
    # --- stones --------------------------------------------------------------------------
    mound_stone: StoneShape = MOUND_STONE
    armour_stone: StoneShape = ARMOUR_STONE
    rock_density: float = 2650.0
    stiffness: float = 4.0e6  #: seed k_n, N/m
    restitution: float = 0.25  #: seed
    friction: float = 0.58  #: seed
    bond_friction: float = 10.0  #: compressed bonds hold a stone's shape (as in dem_stone)
    #: "clump": rigid stones on both engines; "auto": the seed's bonded spheres on Warp DEM, clumps on
    #: LIGGGHTS. Measured: bonded trimers creep on the harbour slope under the armour (stones still
    #: > 0.1 m/s after 1.6 s of settling) where clumps come to rest within 1.5 s (docs/tutorial-overflow.md)
    representation: str = "clump"
    dem_dt: float = 2.0e-4  #: seed
    #: the SPH support (3 dp), 2.4 armour-sphere diameters. Measured on the coarse permeable case:
    #: with 1.44 m (2 dp) the kernel porosity is too noisy and fluid reaches 29 m/s and the bed
    #: 4.5e5 J of kinetic energy by t = 0.36 s; with 2.16 m 6.7 m/s and 6.6e3 J (docs/tutorial-overflow.md)
    coupling_support: float = 2.16
    #: measured on the coarse permeable case at t = 0.9 s: fluid 26.6 m/s (jets in the mound under
    #: the caisson, whose face is not imaged), bed 1.4e5 J without; 9.9 m/s and 2.6e4 J with "shepard"
    porosity_smoothing: str = "shepard"
    drag: str = "tsuji"  #: the seed's Ergun / Wen-Yu drag
    fluid_settle_time: float = 0.15  #: damped relaxation of the water around the fixed stones before t = 0
    porosity_min: float = 0.4  #: kernel porosity kept above this (rubble ~0.45); sets the bed's sound speed
    # --- settling before the coupled run (Warp DEM, in air) ------------------------------
    settle_times: tuple[float, float, float] = (1.6, 1.6, 1.6)  #: mound, armour, final stage, s
    seed: int = 20240610
    # --- run -----------------------------------------------------------------------------
    end_time: float = 2.4
    frame_interval: float = 0.4
    probe_interval: float = 0.04
    image_times: tuple[float, ...] = ()  #: report images; empty = every frame
    floor_velocity: list = field(default_factory=list)  #: [t, vx, vy, vz] rows; empty = fixed (base run)
    downstream_wall_velocity: list = field(default_factory=list)  #: same for the downstream wall

    # ---- levels ---------------------------------------------------------------------------
    @property
    def crown(self) -> float:
        """Overflow level: the caisson crown, m above the floor."""
        return self.mound_height + self.caisson_height

    @property
    def upstream_level(self) -> float:
        return self.crown + self.overflow_head

    # ---- stations along x -----------------------------------------------------------------
    @property
    def x_toe_sea(self) -> float:
        return self.upstream_length

    @property
    def x_caisson(self) -> tuple[float, float]:
        x0 = self.x_toe_sea + self.mound_slope * self.mound_height + self.seaside_berm
        return x0, x0 + self.caisson_width

    @property
    def x_berm_end(self) -> float:
        """Harbour end of the mound's flat top."""
        return self.x_caisson[1] + self.harbour_berm

    @property
    def x_toe_harbour(self) -> float:
        return self.x_berm_end + self.mound_slope * self.mound_height

    @property
    def x_armour(self) -> tuple[float, float, float]:
        """Armour: caisson face, end of its full-thickness crest, toe of its end slope."""
        x0 = self.x_caisson[1]
        x1 = x0 + self.armour_crest
        return x0, x1, x1 + self.armour_slope * self.armour_thickness

    @property
    def x_weir(self) -> float:
        """Upstream face of the downstream wall."""
        return self.x_toe_harbour + self.basin_length

    @property
    def outflow_box(self) -> tuple[list[float], list[float]]:
        """The pump's intake: behind the downstream wall, from 2 dp below its crest to 5 m above."""
        x0 = self.x_weir + self.wall_thickness
        return ([x0, 0.0, self.downstream_level - 2 * self.dp],
                [x0 + 4 * self.dp, self.width, self.downstream_level + 5.0])

    @property
    def inflow_box(self) -> tuple[list[float], list[float]]:
        """Where the pump puts the water: air above the reservoir's upstream end, 1 m over the water."""
        lo, hi = self.outflow_box
        size = [h - l for l, h in zip(lo, hi)]
        z0 = self.upstream_level + 1.0
        x0 = 0.5 * self.dp
        return [x0, 0.0, z0], [x0 + size[0], self.width, z0 + size[2]]

    # ---- surfaces -------------------------------------------------------------------------
    def mound_surface(self, x) -> np.ndarray:
        """Height of the mound's top surface above the floor at x (0 outside the mound), m."""
        x = np.asarray(x, dtype=float)
        h, s = self.mound_height, self.mound_slope
        rise = np.clip((x - self.x_toe_sea) / s, 0.0, h)
        fall = np.clip((self.x_toe_harbour - x) / s, 0.0, h)
        return np.minimum(rise, fall)

    def armour_surface(self, x) -> np.ndarray:
        """Height of the armour layer's top above the floor at x (the mound's where there is none), m."""
        x = np.asarray(x, dtype=float)
        a0, a1, a2 = self.x_armour
        top = self.mound_height + self.armour_thickness
        z = np.where((x >= a0) & (x <= a1), top,
                     np.where((x > a1) & (x < a2), top - (x - a1) / self.armour_slope, 0.0))
        return np.maximum(z, self.mound_surface(x))

    def check(self) -> None:
        """Relations the layout needs; ValueError naming the parameter."""
        if self.x_armour[2] > self.x_berm_end + 1e-9:
            raise ValueError(f"armour_crest + armour_slope x armour_thickness = "
                             f"{self.x_armour[2] - self.x_armour[0]:g} m exceeds harbour_berm = {self.harbour_berm:g} m")
        if self.downstream_level >= self.crown:
            raise ValueError("downstream_level must lie below the caisson crown")
        if self.lateral not in ("periodic", "walls"):
            raise ValueError(f"lateral = {self.lateral!r}: expected 'periodic' or 'walls'")
        if self.lateral == "periodic" and self.width < 3 * 3.0 * self.dp - 1e-9:
            raise ValueError(f"width = {self.width:g} m: a periodic slice needs at least 3 SPH supports "
                             f"({9 * self.dp:g} m)")

    def with_(self, **changes) -> "Overflow":
        return replace(self, **changes)


#: The README's main job: a 6.48 m wide periodic slice with a 4 m reservoir, the first 1.8 s of
#: the overflow; Verlet at sph dt = 6e-4 s (3 DEM steps of the seed's 2e-4 s per SPH step; the
#: CFL limit inside the bed, where sound runs at c0/sqrt(porosity_min), is 6.4e-4 s) keeps it
#: to minutes on 2 CPU cores.
COARSE = Overflow(name="overflow_coarse", sph_dt=6.0e-4, integrator="verlet", end_time=1.8, frame_interval=0.3,
                  probe_interval=0.03)

#: The GPU configuration: a 21.6 m wide slice, a 30 m reservoir, a 20 m harbour basin, the
#: seed's dt = 2e-4 s for SPH and DEM, 10 s of overflow.
FULL = Overflow(name="overflow_full", width=21.6, upstream_length=30.0, seaside_berm=5.0, harbour_berm=10.0,
                armour_crest=6.5, basin_length=20.0, end_time=10.0, frame_interval=0.5, probe_interval=0.05,
                image_times=(0.0, 2.0, 5.0, 10.0))

CONFIGS = {"coarse": COARSE, "full": FULL}
