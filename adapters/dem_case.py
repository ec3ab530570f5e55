"""Engine-neutral case-file section of the DEM side (``[dem]``).

The same section drives every DEM engine; ``engine`` picks one by name, so a case runs
on LIGGGHTS or Warp DEM by changing that one line. This section knows no engine: the
names come from the engine registry (``dem_engine.ENGINES``), and each engine's own knobs
are its section ``[dem.<engine>]``, the class it enters in ``dem_engine.ENGINE_OPTIONS``,
ignored by the other engines. All quantities are SI.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from sphdem.errors import CaseError
from sphdem.schema import Vec3, in_range, key, non_negative, positive, sections

from .dem_engine import engine_names, engine_option_classes

#: a box wall's faces: (axis, inward normal sign)
FACE_NORMALS = {"-x": (0, 1.0), "+x": (0, -1.0), "-y": (1, 1.0), "+y": (1, -1.0), "-z": (2, 1.0), "+z": (2, -1.0)}


@dataclass(frozen=True, kw_only=True)
class DemMaterial:
    """Contact properties of one material; pair values are the mean of the two materials'.

    The normal dashpot is derived per contact kind (sphere-sphere with m_eff = m1 m2/(m1+m2),
    sphere-wall with m_eff = m) so that ``restitution`` holds for both.
    """

    name: str = key(doc="material label referred to by spheres, bodies and walls")
    density: float = key(2650.0, doc="particle density", unit="kg/m^3", check=positive)
    stiffness_normal: float = key(4.0e6, doc="linear normal spring k_n", unit="N/m", check=positive)
    stiffness_tangential: float = key(0.0, doc="tangential spring k_t; 0 = 2/7 k_n", unit="N/m",
                                      check=non_negative)
    restitution: float = key(0.25, doc="normal coefficient of restitution e",
                             check=in_range(0.0, 1.0, lo_open=True))
    tangential_restitution: float = key(0.0, doc="sets the tangential dashpot like e does the normal one; "
                                        "0 = same as restitution", check=in_range(0.0, 1.0))
    friction: float = key(0.58, doc="Coulomb friction coefficient mu (0.58 = 30 degrees)", check=non_negative)

    @property
    def k_t(self) -> float:
        return self.stiffness_tangential or 2.0 / 7.0 * self.stiffness_normal

    @property
    def e_t(self) -> float:
        return self.tangential_restitution or self.restitution


@dataclass(frozen=True, kw_only=True)
class DemSpheres:
    """A group of loose spheres on a lattice or packed at random in a box region.

    ``dense`` packs the region at a requested porosity (docs/dem-model.md, "Dense random
    packing"): as many spheres as the porosity asks, drawn from a size distribution defined by
    mass (D50 = 2 radius the mass-median diameter), relaxed from a random start until no two
    overlap and all lie within the region; with ``below`` the region is the part of the box
    under a surface mesh.
    """

    group: str = key("spheres", doc="body group name (coupling model and output are chosen per group)")
    material: str = key(doc="name of a [[dem.materials]] entry")
    radius: float = key(doc="sphere radius; dense: D50 / 2, the mass-median radius", unit="m", check=positive)
    arrangement: Literal["lattice", "packed", "dense"] = key(
        "lattice", doc="simple cubic lattice, random insertion (packed, up to solid fraction 0.38), or a "
        "dense random packing at a porosity (dense)")
    min: Vec3 = key(doc="region lower corner", unit="m")
    max: Vec3 = key(doc="region upper corner", unit="m")
    spacing: float = key(0.0, doc="lattice: centre spacing; 0 = one diameter", unit="m", check=non_negative)
    count: int = key(0, doc="packed: number of spheres; 0 = fill to volume_fraction", check=non_negative)
    volume_fraction: float = key(0.3, doc="packed: solid fraction to insert when count = 0",
                                 check=in_range(0.0, 0.6, lo_open=True))
    velocity: Vec3 = key((0.0, 0.0, 0.0), doc="initial velocity", unit="m/s")
    angular_velocity: Vec3 = key((0.0, 0.0, 0.0), doc="initial angular velocity", unit="rad/s")
    seed: int = key(12347, doc="packed, dense: random seed", check=positive)
    porosity: float = key(0.4, doc="dense: void fraction of the region, 1 - (sphere volume) / (region volume), "
                          "the spheres lying within the region", check=in_range(0.0, 1.0, lo_open=True, hi_open=True))
    porosity_in: Literal["region", "core"] = key(
        "region", doc="dense: where porosity holds: the whole region (its faces acting as walls, the layers along "
        "them looser), or its core, the region less 2 D50 along every face (the bulk of the bed; up to 4 packings "
        "find the count, the core within 0.003 of porosity where they can)")
    size_distribution: Literal["single", "uniform", "lognormal"] = key(
        "single", doc="dense: diameters by mass: single = all D50; uniform = uniform between D50 (1 - size_spread) "
        "and D50 (1 + size_spread); lognormal = ln D normal about ln D50 with standard deviation size_spread, "
        "cut at 2 size_spread either side")
    size_spread: float = key(0.0, doc="dense: the width of size_distribution (uniform: half-width over D50, below 1; "
                             "lognormal: standard deviation of ln D)", check=non_negative)
    below: str = key("", doc="dense: a surface mesh (STL or OBJ, in m, relative to the case file): the region is the "
                     "part of the box under it (whose points' upward vertical rays meet it), the mesh a wall the "
                     "spheres lie under; porosity holds over that region; empty = the whole box", path=True)

    def validate(self, path):
        for i, c in enumerate("xyz"):
            if not self.max[i] > self.min[i]:
                raise CaseError(f"{path}.max", f"{c} = {self.max[i]} must exceed min {c} = {self.min[i]}")
        if self.arrangement == "lattice" and 0 < self.spacing < 2 * self.radius:
            raise CaseError(f"{path}.spacing", f"{self.spacing} m overlaps spheres of radius {self.radius} m")
        if self.arrangement == "dense":
            self._validate_sizes(path)
        elif self.below:
            raise CaseError(f"{path}.below", "only a dense group (arrangement = \"dense\") fills the region under a mesh")

    def _validate_sizes(self, path):
        if self.size_distribution == "single" and self.size_spread:
            raise CaseError(f"{path}.size_spread", "a single size has no spread (choose size_distribution = "
                            "\"uniform\" or \"lognormal\", or leave size_spread out)")
        if self.size_distribution != "single" and not self.size_spread > 0:
            raise CaseError(f"{path}.size_spread", f"a {self.size_distribution} distribution needs size_spread > 0")
        if self.size_distribution == "uniform" and self.size_spread >= 1:
            raise CaseError(f"{path}.size_spread", f"{self.size_spread:g} >= 1 makes diameters down to zero or below")


@dataclass(frozen=True, kw_only=True)
class DemWall:
    """A wall the spheres collide with: an infinite plane, a box's faces, or an STL mesh."""

    type: Literal["plane", "box", "stl"] = key(doc="wall geometry")
    name: str = key("", doc="label")
    material: str = key(doc="name of a [[dem.materials]] entry")
    point: Vec3 | None = key(None, doc="plane: a point on it", unit="m")
    normal: Vec3 | None = key(None, doc="plane: normal pointing to the spheres' side")
    min: Vec3 | None = key(None, doc="box: lower corner (spheres inside)", unit="m")
    max: Vec3 | None = key(None, doc="box: upper corner", unit="m")
    open: list[Literal["-x", "+x", "-y", "+y", "-z", "+z"]] = key(["+z"], doc="box: faces left out")
    file: str = key("", doc="stl: mesh file, relative to the case file", path=True)
    scale: float = key(1.0, doc="stl: factor applied to the file's coordinates", check=positive)
    offset: Vec3 = key((0.0, 0.0, 0.0), doc="stl: translation applied after scaling", unit="m")
    velocity_history: list[list[float]] = key(
        [], doc="prescribed motion: rows [t, vx, vy, vz], linear in between, held outside; empty = fixed",
        unit="s, m/s")

    def validate(self, path):
        need = {"plane": ("point", "normal"), "box": ("min", "max"), "stl": ("file",)}[self.type]
        for k in need:
            if not getattr(self, k):
                raise CaseError(f"{path}.{k}", f"required for a {self.type} wall")
        if self.type == "plane" and not any(self.normal):
            raise CaseError(f"{path}.normal", "must not be the zero vector")
        from .warp_sph.case import check_velocity_history
        check_velocity_history(f"{path}.velocity_history", self.velocity_history)


@dataclass(frozen=True, kw_only=True)
class StoneTemplate:
    """A stone made of several spheres, in its own frame (centre of mass need not be at 0).

    Warp DEM joins touching member spheres by bonds (springs that resist tension and
    compression; the tangential bond force is zero once the normal force is not
    compressive). LIGGGHTS, which has no bonds, represents the same stone as a rigid
    multisphere clump.
    """

    name: str = key(doc="template label referred to by [[dem.bodies]]")
    spheres: list[list[float]] = key(doc="member spheres as rows [x, y, z, r]", unit="m")
    bond_stiffness_normal: float = key(0.0, doc="bond normal spring; 0 = the material's k_n", unit="N/m",
                                       check=non_negative)
    bond_stiffness_tangential: float = key(0.0, doc="bond tangential spring; 0 = the material's k_t",
                                           unit="N/m", check=non_negative)
    bond_damping_ratio: float = key(0.4, doc="bond dashpot as a fraction of critical damping",
                                    check=in_range(0.0, 2.0))
    bond_friction: float = key(0.0, doc="Coulomb limit of a bond's tangential force, abs(Ft) <= bond_cohesion + "
                               "bond_friction * max(Fn, 0); 0 = the material's friction", check=non_negative)
    bond_cohesion: float = key(0.0, doc="tangential force a bond holds whatever its normal force (Mohr-Coulomb "
                               "cohesion of the bond); 0 = the seed's bond, whose tangential force is zero once it "
                               "is not compressed; far above the stone's forces (e.g. 1e12) = a glued bond (the stone rigid up to its springs)", unit="N",
                               check=non_negative)
    bond_gap: float = key(0.0, doc="members whose surfaces are at most this far apart are bonded "
                          "(0 = touching or overlapping members only)", unit="m", check=non_negative)

    def validate(self, path):
        if not self.spheres:
            raise CaseError(f"{path}.spheres", "a template needs at least one sphere")
        for i, row in enumerate(self.spheres):
            if len(row) != 4 or row[3] <= 0:
                raise CaseError(f"{path}.spheres[{i}]", f"expected [x, y, z, r > 0] (got {row})")


@dataclass(frozen=True, kw_only=True)
class DemBodies:
    """Stones placed from a template, each at a given position (and optional rotation)."""

    group: str = key("stones", doc="body group name (coupling model and output are chosen per group)")
    template: str = key(doc="name of a [[dem.templates]] entry")
    material: str = key(doc="name of a [[dem.materials]] entry")
    representation: Literal["auto", "bonded", "clump"] = key(
        "auto", doc="bonded spheres or rigid clump; auto = bonded on warp_dem, clump on liggghts")
    positions: list[list[float]] = key(doc="template origin of each stone, rows [x, y, z]", unit="m")
    rotations: list[list[float]] = key(
        [], doc="optional rotation of each stone as rows [axis_x, axis_y, axis_z, angle_rad]; empty = none")
    velocity: Vec3 = key((0.0, 0.0, 0.0), doc="initial velocity", unit="m/s")

    def validate(self, path):
        for i, row in enumerate(self.positions):
            if len(row) != 3:
                raise CaseError(f"{path}.positions[{i}]", f"expected [x, y, z] (got {row})")
        if self.rotations and len(self.rotations) != len(self.positions):
            raise CaseError(f"{path}.rotations", f"{len(self.rotations)} rows for {len(self.positions)} positions")
        for i, row in enumerate(self.rotations):
            if len(row) != 4 or not any(row[:3]):
                raise CaseError(f"{path}.rotations[{i}]", f"expected [axis_x, axis_y, axis_z, angle] (got {row})")


@dataclass(frozen=True, kw_only=True)
class Dem:
    """The DEM side of a case; ``engine`` chooses LIGGGHTS or Warp DEM.

    An engine reads its own section as the attribute of its name (``spec.warp_dem.skin`` is
    ``[dem.warp_dem] skin``); ``engine_options`` holds them all, by engine name.
    """

    engine: str = key("warp_dem", doc="DEM engine", choices=engine_names)
    dt: float = key(doc="DEM time step", unit="s", check=positive)
    gravity: Vec3 | None = key(None, doc="gravity on the spheres; default [physics].gravity", unit="m/s^2")
    end_time: float = key(0.0, doc="DEM-only runs: simulated time to reach; coupled runs use [run]",
                          unit="s", check=non_negative)
    domain_min: Vec3 | None = key(None, doc="DEM domain lower corner; default [domain].min", unit="m")
    domain_max: Vec3 | None = key(None, doc="DEM domain upper corner; default [domain].max", unit="m")
    materials: list[DemMaterial] = key([], doc="materials")
    spheres: list[DemSpheres] = key([], doc="loose sphere groups")
    walls: list[DemWall] = key([], doc="walls")
    templates: list[StoneTemplate] = key([], doc="stone templates")
    bodies: list[DemBodies] = key([], doc="stones placed from templates")
    engine_options: dict[str, Any] = sections(engine_option_classes)

    def __getattr__(self, name: str):
        # only names that are not fields get here; __dict__ is read directly, so an object still being
        # unpickled (no fields yet) answers AttributeError instead of recursing
        options = self.__dict__.get("engine_options", {})
        if name in options:
            return options[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def validate(self, path):
        names = [m.name for m in self.materials]
        for i, n in enumerate(names):
            if n in names[:i]:
                raise CaseError(f"{path}.materials[{i}].name", f"material {n!r} defined twice")
        templates = [t.name for t in self.templates]
        for kind, items in (("spheres", self.spheres), ("walls", self.walls), ("bodies", self.bodies)):
            for i, item in enumerate(items):
                if item.material not in names:
                    raise CaseError(f"{path}.{kind}[{i}].material",
                                    f"no material named {item.material!r} (defined: {', '.join(names) or 'none'})")
        for i, b in enumerate(self.bodies):
            if b.template not in templates:
                raise CaseError(f"{path}.bodies[{i}].template",
                                f"no template named {b.template!r} (defined: {', '.join(templates) or 'none'})")

    def fixed_planes(self) -> list[tuple[tuple[float, float, float], float]]:
        """The fixed plane walls (planes, and the closed faces of boxes) as (n, d): n . x = d, with
        the unit normal n pointing towards the spheres. Moving walls and meshes are left out."""
        rows = []
        for w in self.walls:
            if w.velocity_history:
                continue
            if w.type == "plane":
                norm = sum(float(c) ** 2 for c in w.normal) ** 0.5
                n = tuple(float(c) / norm for c in w.normal)
                rows.append((n, sum(c * float(p) for c, p in zip(n, w.point))))
            elif w.type == "box":
                for face, (k, sign) in FACE_NORMALS.items():
                    if face in w.open:
                        continue
                    n = [0.0, 0.0, 0.0]
                    n[k] = sign
                    corner = w.min if face.startswith("-") else w.max
                    rows.append((tuple(n), sign * float(corner[k])))
        return rows

    def closed_by_walls(self, axis: str, lo, hi) -> bool:
        """Whether fixed walls (planes, or closed box faces) stand on both faces of the box [lo, hi]
        across ``axis``, facing in.

        Such an axis, periodic for the fluid, is closed for the spheres: no contact may reach
        across it, so neither engine treats it as periodic.
        """
        k = "xyz".index(axis)
        tol = 1e-9 * max(1.0, float(hi[k] - lo[k]))
        faces = set()
        for n, d in self.fixed_planes():
            if abs(abs(n[k]) - 1.0) > 1e-9:
                continue
            if n[k] > 0 and abs(d - lo[k]) <= tol:
                faces.add("lo")
            if n[k] < 0 and abs(-d - hi[k]) <= tol:
                faces.add("hi")
        return faces == {"lo", "hi"}

    def material(self, name: str) -> DemMaterial:
        return next(m for m in self.materials if m.name == name)
