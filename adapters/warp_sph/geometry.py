"""Initial particles from the case file: fluid lattices and boundary-particle walls (numpy).

Every particle sits on a cubic lattice of spacing dp. Fluid fills each [[fluid]] box at
min + (i + 1/2) dp. A tank's layers lie outside its inner box at (k + 1/2) dp, so the wall
surface is the box itself; a block is a shell of layers inside its box; a plane panel has
its layers behind the panel (opposite to u x v); an stl wall fills a mesh's solid side
(mesh_walls.py). Fluid particles closer than 0.75 dp to a
wall particle are removed, so walls may cut through fluid boxes, and so are those inside a solid
at any depth (a block's box, an stl wall's solid side): a caisson standing in a fluid box
displaces its water.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from sphdem.adapters.fluid_solver import ParticleKind

from .mesh_walls import mesh_solid, mesh_wall_points
from .parameters import SphParameters, wall_layers

FACES = {"-x": (0, -1), "+x": (0, 1), "-y": (1, -1), "+y": (1, 1), "-z": (2, -1), "+z": (2, 1)}


@dataclass
class Particles:
    """Initial particles in id order (id = row). kind: a :class:`ParticleKind`; body: moving wall or -1."""

    x: np.ndarray
    v: np.ndarray
    rho: np.ndarray
    kind: np.ndarray
    body: np.ndarray
    wall: np.ndarray  #: index of the [[walls]] entry a wall particle belongs to, -1 for fluid
    #: per particle, the height (m, along -gravity) of the free surface over the open water
    #: (porosity 1) it starts in (its box's, stacked) or, for walls and a bed's water, nearest to it
    surface: np.ndarray
    motion: list[list[list[float]]] = field(default_factory=list)  #: velocity history per body
    #: per [[fluid]] box with porosity < 1: (box index, fluid particles kept, particles its porosity
    #: asks, bed = index of its porosity among the case's distinct porosities < 1)
    pore_water: list[tuple[int, int, float, int]] = field(default_factory=list)
    #: per block or stl wall that stands in a [[fluid]] box: (wall index, fluid lattice points inside it)
    displaced: list[tuple[int, int]] = field(default_factory=list)

    @property
    def n(self) -> int:
        return len(self.rho)


def _axis_points(lo: float, hi: float, dp: float) -> np.ndarray:
    """Lattice coordinates at (i + 1/2) dp from lo, as many as round((hi - lo) / dp) (at least one)."""
    n = max(1, int(round((hi - lo) / dp)))
    return lo + (np.arange(n) + 0.5) * dp


def lattice_box(lo, hi, dp: float) -> np.ndarray:
    """Points at lo + (i + 1/2) dp filling [lo, hi] (extent rounded to whole dp)."""
    axes = [_axis_points(lo[k], hi[k], dp) for k in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([c.ravel() for c in g], axis=1)


#: a bed lattice's spacing may differ from dp / porosity^(1/3) by at most this factor per axis
BED_ANISOTROPY = 1.25
#: weight of the lattice's stretch against the miss in its water: a 1 % miss weighs as much as a
#: 4 % stretch, since the water's amount sets the force at rest on the bed for the whole run,
#: while a stretched start rearranges within the first steps
BED_STRETCH_WEIGHT = 0.25


def bed_lattices(boxes, dp: float) -> dict[float, list[np.ndarray]]:
    """Per porosity < 1: the lattice axes (x, y, z coordinates) that tile the bounding box of its
    boxes exactly and put in the boxes the particles its porosity asks.

    Whole layers per axis at dp / porosity^(1/3) miss that count where a bed is a few layers
    thick (2.2 layers in a 2 m mound at 0.9 m: -10 %). Among the layer counts that keep each
    spacing within BED_ANISOTROPY of it, the lattice minimises |ln(count / asked)| +
    BED_STRETCH_WEIGHT max_k |ln(spacing_k / (dp / porosity^(1/3)))|.
    """
    lattices = {}
    for eps in sorted({b.porosity for b in boxes if b.porosity < 1.0}):
        bed = [b for b in boxes if b.porosity == eps]
        lo = np.min([b.min for b in bed], axis=0)
        hi = np.max([b.max for b in bed], axis=0)
        s = dp / eps ** (1.0 / 3.0)
        asked = sum(eps * float(np.prod(np.subtract(b.max, b.min))) for b in bed) / dp**3
        layers, counts, stretch = [], [], []  # per axis: layer counts tried, per-box points, |ln(spacing / s)|
        for k in range(3):
            L = hi[k] - lo[k]
            ns = range(max(1, int(np.ceil(L / (BED_ANISOTROPY * s)))), max(1, int(np.floor(L * BED_ANISOTROPY / s))) + 1)
            ns = np.array(sorted(set(ns) | {max(1, int(round(L / s)))}))
            layers.append(ns)
            counts.append(np.array([[len(_inside(_axis_points(lo[k], hi[k], L / n), b.min[k], b.max[k]))
                                     for b in bed] for n in ns], dtype=float))
            stretch.append(np.abs(np.log(L / ns / s)))
        count = np.einsum("ib,jb,kb->ijk", *counts)
        miss = np.where(count > 0, np.abs(np.log(np.maximum(count, 1.0) / asked)), np.inf)
        worst = np.maximum(np.maximum(stretch[0][:, None, None], stretch[1][None, :, None]), stretch[2][None, None, :])
        best = np.unravel_index(np.argmin(miss + BED_STRETCH_WEIGHT * worst), count.shape)
        layers = [int(layers[k][best[k]]) for k in range(3)]
        lattices[eps] = [_axis_points(lo[k], hi[k], (hi[k] - lo[k]) / layers[k]) for k in range(3)]
    return lattices


def _inside(a: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Coordinates of ``a`` in [lo, hi); one on a face (a layer on a staircase step) goes to the
    box above it, whatever the round-off."""
    tol = 1e-9 * max(1.0, abs(hi - lo))
    return a[(a >= lo - tol) & (a < hi - tol)]


def bed_box_points(axes: list[np.ndarray], lo, hi) -> np.ndarray:
    """The points of a bed's lattice (``axes``) inside the box [lo, hi)."""
    g = np.meshgrid(*[_inside(a, lo[k], hi[k]) for k, a in enumerate(axes)], indexing="ij")
    return np.stack([c.ravel() for c in g], axis=1)


def tank_points(lo, hi, dp: float, layers: int, open_faces) -> np.ndarray:
    """Layers around the inner box [lo, hi], leaving out the slabs beyond open faces."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    n = np.maximum(1, np.round((hi - lo) / dp).astype(int))
    hi_l = lo + n * dp  # lattice-aligned inner top corner
    axes = [lo[k] + (np.arange(-layers, n[k] + layers) + 0.5) * dp for k in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    p = np.stack([c.ravel() for c in g], axis=1)
    outside = np.any((p < lo) | (p > hi_l), axis=1)
    keep = outside
    for face in open_faces:
        k, s = FACES[face]
        keep &= ~(p[:, k] > hi_l[k]) if s > 0 else ~(p[:, k] < lo[k])
    return p[keep]


def block_points(lo, hi, dp: float, layers: int) -> np.ndarray:
    """The outer ``layers`` of a lattice filling [lo, hi] (the inside never meets fluid)."""
    p = lattice_box(lo, hi, dp)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    depth = np.minimum(p - lo, hi - p).min(axis=1)
    return p[depth < layers * dp]


def plane_points(origin, u, v, dp: float, layers: int) -> np.ndarray:
    """Panel origin + s u + t v with layers at (k + 1/2) dp behind it (opposite to u x v)."""
    origin, u, v = (np.asarray(a, dtype=float) for a in (origin, u, v))
    nrm = np.cross(u, v)
    nrm /= np.linalg.norm(nrm)
    lu, lv = np.linalg.norm(u), np.linalg.norm(v)
    su = _axis_points(0.0, lu, dp) / lu
    sv = _axis_points(0.0, lv, dp) / lv
    sk = (np.arange(layers) + 0.5) * dp
    S, T, K = np.meshgrid(su, sv, sk, indexing="ij")
    return origin + S.reshape(-1, 1) * u + T.reshape(-1, 1) * v - K.reshape(-1, 1) * nrm


def rotate_about_z(pts: np.ndarray, centre, angle: float) -> np.ndarray:
    """Points rotated by ``angle`` (rad) about the vertical line through ``centre``."""
    c, s = np.cos(angle), np.sin(angle)
    d = pts - centre
    out = pts.copy()
    out[:, 0] = centre[0] + c * d[:, 0] - s * d[:, 1]
    out[:, 1] = centre[1] + s * d[:, 0] + c * d[:, 1]
    return out


def hydrostatic_density(depth: np.ndarray, p: SphParameters) -> np.ndarray:
    """Density at ``depth`` (m) below the surface of Tait fluid at rest (dp/dz = rho g exactly).

    Integrating dp = rho(p) g dz with rho = rho0 (1 + p/B)^(1/gamma) gives
    rho = rho0 [1 + (gamma - 1) rho0 g depth / (gamma B)]^(1/(gamma - 1)).
    """
    g = float(np.linalg.norm(p.gravity))
    gm = p.gamma
    return p.rho0 * (1.0 + (gm - 1.0) * p.rho0 * g * np.maximum(depth, 0.0) / (gm * p.B)) ** (1.0 / (gm - 1.0))


def wall_particles(case, dp: float, layers: int):
    """Boundary particles of every [[walls]] entry: positions (n, 3), moving body (-1 fixed) and wall
    index per particle, and the velocity history of each moving body."""
    walls_x, walls_body, walls_id, motion = [], [], [], []
    for i, w in enumerate(case.walls):
        if w.type == "tank":
            pts = tank_points(w.min, w.max, dp, layers, w.open)
        elif w.type == "block":
            pts = block_points(w.min, w.max, dp, layers)
            if w.rotation_z:
                pts = rotate_about_z(pts, 0.5 * (np.asarray(w.min) + np.asarray(w.max)), w.rotation_z)
        elif w.type == "stl":
            pts = mesh_wall_points(case, i, dp, layers)
        else:
            pts = plane_points(w.origin, w.u, w.v, dp, layers)
        body = -1
        if w.velocity_history:
            body = len(motion)
            motion.append(w.velocity_history)
        walls_x.append(pts)
        walls_body.append(np.full(len(pts), body, dtype=np.int32))
        walls_id.append(np.full(len(pts), i, dtype=np.int32))
    wx = np.concatenate(walls_x) if walls_x else np.zeros((0, 3))
    body = np.concatenate(walls_body) if walls_body else np.zeros(0, dtype=np.int32)
    wall = np.concatenate(walls_id) if walls_id else np.zeros(0, dtype=np.int32)
    return wx, body, wall, motion


def fluid_boxes(case, p: SphParameters, down: np.ndarray):
    """The particles of every [[fluid]] box, per box: positions, velocities, densities; with the
    free-surface height over each box and, per bed box, (box, particles its porosity asks, bed)."""
    dp = p.dp
    surfaces = stacked_surfaces(case.fluid, -down)
    lattices = bed_lattices(case.fluid, dp)
    beds = list(lattices)
    # a bed's fluid (porosity < 1) lies on its bed's lattice: its number density is what matters
    pts_of = [bed_box_points(lattices[b.porosity], b.min, b.max) if b.porosity < 1.0 else lattice_box(b.min, b.max, dp)
              for b in case.fluid]
    asked_of = [b.porosity * float(np.prod(np.subtract(b.max, b.min))) / dp**3 for b in case.fluid]
    bed_ratio = {eps: sum(len(q) for q, b in zip(pts_of, case.fluid) if b.porosity == eps)
                 / sum(a for a, b in zip(asked_of, case.fluid) if b.porosity == eps) for eps in beds}
    fx, fv, frho, pore_water = [], [], [], []
    for k, (b, top, pts, asked) in enumerate(zip(case.fluid, surfaces, pts_of, asked_of)):
        rho = hydrostatic_density(top - pts @ -down, p) if b.hydrostatic else np.full(len(pts), p.rho0)
        if b.porosity < 1.0:
            pore_water.append((k, asked, beds.index(b.porosity)))
        if b.count_density:
            # whole particles per axis miss the porosity (9 x 9 x 5 for 0.4764 in the buoyancy case:
            # 1.6 % fewer): the pore water starts that much thinner (or denser), by its bed's count
            # (one box's share of a shared lattice is meaningless), and a relaxation draws in (or
            # drives out) the water the tiling missed; the fluid force at rest counts the pore
            # water (docs/coupling.md). Opt-in: a bed far off its porosity's count starts far off
            # its rest density (c0 = 200 m/s and a blow-up in the overflow case at -40 %).
            rho = rho * bed_ratio[b.porosity]
        fx.append(pts)
        fv.append(np.tile(np.asarray(b.velocity, dtype=float), (len(pts), 1)))
        frho.append(rho)
    return fx, fv, frho, surfaces, pore_water


def solid_fluid(case, fx_all: np.ndarray, dp: float) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Which fluid points lie inside a solid: strictly inside a block's box (turned by its
    rotation_z), or on the solid side of an stl wall; and (wall index, points inside it) per wall
    holding any."""
    inside, displaced = np.zeros(len(fx_all), dtype=bool), []
    for i, w in enumerate(case.walls):
        if w.type == "block":
            lo, hi = np.asarray(w.min, dtype=float), np.asarray(w.max, dtype=float)
            q = rotate_about_z(fx_all, 0.5 * (lo + hi), -w.rotation_z) if w.rotation_z else fx_all
            here = np.all((q > lo) & (q < hi), axis=1)
        elif w.type == "stl":
            here = mesh_solid(case, i, fx_all, dp)
        else:
            continue
        if here.any():
            displaced.append((i, int(np.sum(here))))
        inside |= here
    return inside, displaced


def displaced_summary(case, displaced: list[tuple[int, int]]) -> str:
    """One line on the fluid particles the solids standing in [[fluid]] boxes displaced ("" if none)."""
    names = [f"walls[{i}]" + (f" ({case.walls[i].name})" if case.walls[i].name else "") for i, _ in displaced]
    return "; ".join(f"{name} displaced {n} fluid particles" for name, (_, n) in zip(names, displaced))


def kept_fluid(fx_all: np.ndarray, wx: np.ndarray, dp: float, solid: np.ndarray | None = None) -> np.ndarray:
    """Which fluid particles stay: none within 0.75 dp of a wall particle nor inside a solid (``solid``,
    from :func:`solid_fluid`), and of two closer than dp/2 (overlapping boxes) the first (list a bed's
    box before the water above it)."""
    keep = np.ones(len(fx_all), dtype=bool)
    if len(wx):
        dist, _ = cKDTree(wx).query(fx_all, k=1, distance_upper_bound=0.75 * dp)
        keep = ~np.isfinite(dist)
    if solid is not None:
        keep &= ~solid
    tree = cKDTree(fx_all)
    for i, j in sorted(tree.query_pairs(0.5 * dp)):
        if keep[i]:
            keep[j] = False
    return keep


def build(case, p: SphParameters) -> Particles:
    """All initial particles of ``case``: fluid first, then walls, in id order."""
    g = np.asarray(p.gravity, dtype=float)
    gn = np.linalg.norm(g)
    down = g / gn if gn > 0 else np.array([0.0, 0.0, -1.0])
    wx, w_body, w_wall, motion = wall_particles(case, p.dp, wall_layers(case.sph))
    fx, fv, frho, surfaces, pore_water = fluid_boxes(case, p, down)
    fx_all = np.concatenate(fx)
    solid, displaced = solid_fluid(case, fx_all, p.dp)
    keep = kept_fluid(fx_all, wx, p.dp, solid)
    fx_all = fx_all[keep]
    nf, nw = len(fx_all), len(wx)
    kept_box = np.concatenate([np.full(len(q), k) for k, q in enumerate(fx)])[keep]
    pore_water = [(k, int(np.sum(kept_box == k)), asked, bed) for k, asked, bed in pore_water]
    # walls start with the hydrostatic density at their depth below the surface of the water
    # nearest to them, the density dynamic boundary particles settle to beside fluid at rest (the
    # highest surface would start a floor under a lower pool, e.g. the overflow case's harbour
    # 12.5 m below its upstream water, that much too dense, and lift the stones on it)
    f_surface = np.concatenate([np.full(len(q), top) for q, top in zip(fx, surfaces)])[keep]
    f_open = np.concatenate([np.full(len(q), b.porosity >= 1.0) for q, b in zip(fx, case.fluid)])[keep]
    if f_open.any():  # a bed under a caisson has its own low top: take the open water's
        f_surface[~f_open] = nearest_surface(fx_all[~f_open], fx_all[f_open], f_surface[f_open])
    w_surface = nearest_surface(wx, fx_all, f_surface)
    w_rho = hydrostatic_density(w_surface - wx @ -down, p) if nw else np.zeros(0)
    return Particles(
        x=np.concatenate([fx_all, wx]), v=np.concatenate([np.concatenate(fv)[keep], np.zeros((nw, 3))]),
        rho=np.concatenate([np.concatenate(frho)[keep], w_rho]),
        kind=np.concatenate([np.full(nf, ParticleKind.FLUID, dtype=np.int32),
                             np.full(nw, ParticleKind.WALL, dtype=np.int32)]),
        body=np.concatenate([np.full(nf, -1, dtype=np.int32), w_body]),
        wall=np.concatenate([np.full(nf, -1, dtype=np.int32), w_wall]),
        motion=motion, pore_water=pore_water, surface=np.concatenate([f_surface, w_surface]), displaced=displaced,
    )


def nearest_surface(points: np.ndarray, fluid_x: np.ndarray, fluid_surface: np.ndarray) -> np.ndarray:
    """The free-surface height of the fluid particle nearest to each of ``points`` (m)."""
    if len(points) == 0 or len(fluid_x) == 0:
        return np.full(len(points), fluid_surface.max() if len(fluid_surface) else 0.0)
    _, nearest = cKDTree(fluid_x).query(points, k=1)
    return fluid_surface[nearest]


def bed_totals(rows: list[tuple[int, int, float, int]]) -> list[tuple[int, float]]:
    """(particles kept, particles asked) per bed, in bed order, from ``Particles.pore_water`` rows."""
    return [(sum(r[1] for r in rows if r[3] == d), sum(r[2] for r in rows if r[3] == d))
            for d in sorted({r[3] for r in rows})]


def pore_water_summary(rows: list[tuple[int, int, float, int]]) -> str:
    """One line on how much of the beds' water (porosity x box volume) their particles hold.

    At rest the fluid force on a bed counts its pore water (docs/coupling.md), so a user sees it
    before the run: whole particles per axis (and the boxes' overlaps and walls) miss it.
    """
    if not rows:
        return ""
    kept = sum(r[1] for r in rows)
    asked = sum(r[2] for r in rows)
    beds = bed_totals(rows)
    misses = [100.0 * (k / a - 1.0) for k, a in beds]
    worst = f"; beds {', '.join(f'{m:+.1f} %' for m in misses)}" if len(beds) > 1 else ""
    return (f"pore water at the start: {kept} particles in {len(rows)} bed box(es) hold {100.0 * kept / asked:.1f} % of the water "
            f"their porosity asks ({asked:.1f} particles){worst}")


def stacked_surfaces(boxes, up: np.ndarray) -> list[float]:
    """Free-surface height (along ``up``) over each fluid box: the top of the highest box stacked
    on it (touching or overlapping it, with overlapping horizontal extent), found transitively."""
    tops = [max(float(np.dot(c, up)) for c in _corners(b.min, b.max)) for b in boxes]
    bottoms = [min(float(np.dot(c, up)) for c in _corners(b.min, b.max)) for b in boxes]
    horizontal = [k for k in range(3) if abs(up[k]) < 0.5]

    def overlaps(a, b):
        return all(a.min[k] < b.max[k] and b.min[k] < a.max[k] for k in horizontal)

    surface = list(tops)
    for _ in boxes:  # propagate up the stack
        for i, a in enumerate(boxes):
            for j, b in enumerate(boxes):
                if i != j and overlaps(a, b) and bottoms[j] <= surface[i] + 1e-9 and surface[j] > surface[i]:
                    surface[i] = surface[j]
    return surface


def _corners(lo, hi):
    return [np.array([x, y, z]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]


def pinned_volumes(x: np.ndarray, pinned: np.ndarray, support: float, dp: float, box=None) -> np.ndarray:
    """Volume (m^3) each pinned particle stands for: 1 / sum_b W(|x_a - x_b|, support) over all
    particles ``x`` (itself included), at most dp^3, for the rows ``pinned`` of ``x``.

    The number-density volume of multiphase SPH (Hu & Adams 2006): where spheres lie closer than
    the fluid's dp, particles of the fluid's mass rho0 dp^3 would make the bed several times
    denser than the water and their pressure term push it apart at uniform pressure. ``box``:
    (lower corner, lengths) of a periodic box (lengths inf along open axes), or None.
    """
    x = np.asarray(x, dtype=float)
    q = x[pinned]
    if box is not None:
        lo, size = (np.asarray(v, dtype=float) for v in box)
        size = np.where(np.isfinite(size), size, 4.0 * (np.ptp(x, axis=0) + support) + 1.0)
        x, q = np.mod(x - lo, size), np.mod(q - lo, size)
        tree, tq = cKDTree(x, boxsize=size), cKDTree(q, boxsize=size)
    else:
        tree, tq = cKDTree(x), cKDTree(q)
    pairs = tq.sparse_distance_matrix(tree, support, output_type="ndarray")  # self pairs at r = 0 included
    r = pairs["v"] / support
    alpha = 21.0 / (2.0 * np.pi * support**3)
    w = alpha * (1.0 - r) ** 4 * (4.0 * r + 1.0)
    total = np.bincount(pairs["i"], weights=w, minlength=len(q))
    return np.minimum(1.0 / total, dp**3)


def with_pinned(parts: Particles, positions: np.ndarray, rows: np.ndarray, p: SphParameters) -> Particles:
    """``parts`` plus SPH particles pinned to DEM spheres (kind PINNED, body = DEM row), fluid removed
    where it overlaps them (closer than 0.75 dp). Their density is the fluid's at rest at their depth
    below the surface of the water nearest to them."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    n = len(positions)
    keep = np.ones(parts.n, dtype=bool)
    if n:
        dist, _ = cKDTree(positions).query(parts.x, k=1, distance_upper_bound=0.75 * p.dp)
        keep = ~np.isfinite(dist) | (parts.kind != ParticleKind.FLUID)
    g = np.asarray(p.gravity, dtype=float)
    down = g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.array([0.0, 0.0, -1.0])
    fluid = parts.kind == ParticleKind.FLUID
    surface = nearest_surface(positions, parts.x[fluid], parts.surface[fluid])
    rho = hydrostatic_density(surface - positions @ -down, p) if n else np.zeros(0)
    return Particles(
        x=np.concatenate([parts.x[keep], positions]), v=np.concatenate([parts.v[keep], np.zeros((n, 3))]),
        rho=np.concatenate([parts.rho[keep], rho]),
        kind=np.concatenate([parts.kind[keep], np.full(n, ParticleKind.PINNED, dtype=np.int32)]),
        body=np.concatenate([parts.body[keep], np.asarray(rows, dtype=np.int32)]),
        wall=np.concatenate([parts.wall[keep], np.full(n, -1, dtype=np.int32)]), motion=parts.motion,
        surface=np.concatenate([parts.surface[keep], surface]),
        displaced=parts.displaced,
    )
