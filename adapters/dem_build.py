"""Turn the ``[dem]`` section into explicit initial particles, the same for every engine.

Both engines start from these arrays, so a cross-check compares engines, not insertion
algorithms. Rows are in id order; ids are ``row + 1`` (LIGGGHTS convention).
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from sphdem.errors import CaseError

from .dem_case import Dem, DemBodies, DemSpheres


@dataclass
class Stone:
    """One placed stone: which rows form it and how it is represented."""

    template: str
    representation: str  # "bonded" or "clump"
    rows: np.ndarray  # member row indices
    group: int


@dataclass
class DemParticles:
    """Initial DEM particles (SI units), one row per sphere, in id order."""

    position: np.ndarray  # (n, 3) m
    velocity: np.ndarray  # (n, 3) m/s
    angular_velocity: np.ndarray  # (n, 3) rad/s
    radius: np.ndarray  # (n,) m
    material: np.ndarray  # (n,) int32 index into Dem.materials
    group: np.ndarray  # (n,) int32 index into group_names
    body: np.ndarray  # (n,) int32 index into stones, -1 for a loose sphere
    group_names: list[str] = field(default_factory=list)
    stones: list[Stone] = field(default_factory=list)
    density: np.ndarray | None = None  # (n,) kg/m^3

    @property
    def n(self) -> int:
        return len(self.radius)

    @property
    def ids(self) -> np.ndarray:
        return np.arange(1, self.n + 1, dtype=np.int64)

    @property
    def mass(self) -> np.ndarray:
        """Mass of each sphere on its own (kg); a stone's mass is the sum over its rows."""
        return self.density * 4.0 / 3.0 * math.pi * self.radius**3


def lattice_counts(s: DemSpheres) -> list[int]:
    """Spheres along x, y, z of the simple cubic lattice filling [min + r, max - r] at the given
    spacing (default 2 r); counted without making it, whatever its size."""
    step = s.spacing or 2.0 * s.radius
    counts = []
    for i in range(3):
        lo, hi = s.min[i] + s.radius, s.max[i] - s.radius
        # a region exactly one sphere wide must give one sphere despite rounding of min + r, max - r
        counts.append(int(math.floor((hi - lo) / step + 1e-9)) + 1 if hi >= lo - 1e-9 * step else 0)
    return counts


def lattice_axes(s: DemSpheres) -> list[np.ndarray]:
    """Centre coordinates along x, y, z of that lattice."""
    step = s.spacing or 2.0 * s.radius
    return [(s.min[i] + s.radius) + step * np.arange(count) for i, count in enumerate(lattice_counts(s))]


def lattice_positions(s: DemSpheres) -> np.ndarray:
    """Simple cubic lattice filling [min + r, max - r] at the given spacing (default 2 r)."""
    axes = lattice_axes(s)
    if any(len(a) == 0 for a in axes):
        return np.zeros((0, 3))
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([c.ravel(order="F") for c in g], axis=1)


#: random sequential insertion of equal spheres jams at solid fraction 0.38278 (Torquato, Uche and
#: Stillinger, Phys. Rev. E 74, 061308, 2006); a bounded region holds fewer, its faces being a gap
RSA_JAMMING_FRACTION = 0.38278
#: candidates in a row that place no sphere before the insertion gives up (a region near jamming)
PACKED_STALL_TRIES = 100 * 1024


def packed_target(s: DemSpheres) -> int:
    """Spheres a packed group asks for: ``count``, else ``volume_fraction`` of the region; a dense
    group's expected count (its porosity over its mean sphere volume)."""
    if s.arrangement == "dense":
        from .packing import expected_count
        return expected_count(s)
    volume = float(np.prod(np.array(s.max) - np.array(s.min)))
    v1 = 4.0 / 3.0 * math.pi * s.radius**3
    return s.count or int(s.volume_fraction * volume / v1)


def check_packed_fraction(s: DemSpheres, path: str) -> None:
    """Refuse, before any insertion, a packed group whose spheres could never fit by random insertion."""
    volume = float(np.prod(np.array(s.max) - np.array(s.min)))
    v1 = 4.0 / 3.0 * math.pi * s.radius**3
    target = packed_target(s)
    fraction = target * v1 / volume
    if fraction > RSA_JAMMING_FRACTION:
        key = f"{path}.count" if s.count else f"{path}.volume_fraction"
        raise CaseError(key, f"{target} spheres of radius {s.radius:g} m fill {fraction:.3g} of the region's "
                        f"{volume:.4g} m^3; random insertion jams at a solid fraction of "
                        f"{RSA_JAMMING_FRACTION:.3f} (at most about {int(RSA_JAMMING_FRACTION * volume / v1)} "
                        "spheres here, fewer in a small region); lower count/volume_fraction, enlarge the region "
                        "or use arrangement = \"lattice\"")


def packed_positions(s: DemSpheres, path: str) -> np.ndarray:
    """Random sequential insertion of non-overlapping spheres in the region (deterministic seed).

    Candidates are drawn in batches of 1024 and taken in order: each is kept unless it
    overlaps a sphere kept before it. The tests against the spheres of earlier batches and
    between the candidates of one batch use k-d trees, with the overlap decided as a one-by-one
    insertion decides it (|x_i - x_j|^2 < d^2, with the nearest sphere kept so far). The
    insertion gives up after 200 candidates per sphere asked, or PACKED_STALL_TRIES candidates in
    a row that place none, saying how far it got.
    """
    from scipy.spatial import cKDTree

    lo = np.array(s.min) + s.radius
    hi = np.array(s.max) - s.radius
    if np.any(hi < lo):
        raise CaseError(f"{path}.max", f"region too small for spheres of radius {s.radius} m")
    check_packed_fraction(s, path)
    target = packed_target(s)
    rng = np.random.default_rng(s.seed)
    d = 2.0 * s.radius
    pts = np.zeros((target, 3))
    n = 0
    tries = 0
    max_tries = 200 * target + 1000
    stalled = 0  # candidates since the last sphere placed

    def overlaps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.sum((a - b) ** 2, axis=-1) < d * d

    while n < target and tries < max_tries and stalled < PACKED_STALL_TRIES:
        batch = lo + rng.random((1024, 3)) * (hi - lo)
        free = np.ones(len(batch), dtype=bool)
        if n:  # the nearest sphere kept so far decides
            dist, j = cKDTree(pts[:n]).query(batch, distance_upper_bound=d * (1.0 + 1e-9))
            close = np.isfinite(dist)
            free[close] = ~overlaps(pts[j[close]], batch[close])
        cand = np.nonzero(free)[0]
        earlier: dict[int, list[int]] = {}  # candidate -> earlier candidates of the batch it overlaps
        for a, b in cKDTree(batch[cand]).query_pairs(r=d * (1.0 + 1e-9)):
            i, j = sorted((int(cand[a]), int(cand[b])))
            if overlaps(batch[i], batch[j]):
                earlier.setdefault(j, []).append(i)
        kept = np.zeros(len(batch), dtype=bool)
        tries += len(batch)
        n_before = n
        for i in cand:
            if any(kept[j] for j in earlier.get(int(i), ())):
                continue
            kept[i] = True
            pts[n] = batch[i]
            n += 1
            if n == target:
                break
        stalled = 0 if n > n_before else stalled + len(batch)
    if n < target:
        raise CaseError(f"{path}.count", _gave_up(s, n, target, tries, stalled))
    return pts


def _gave_up(s: DemSpheres, n: int, target: int, tries: int, stalled: int) -> str:
    volume = float(np.prod(np.array(s.max) - np.array(s.min)))
    fraction = n * 4.0 / 3.0 * math.pi * s.radius**3 / volume
    why = f"the last {stalled} placed none" if stalled >= PACKED_STALL_TRIES else "its limit of 200 per sphere asked"
    return (f"random insertion placed {n} of {target} spheres after {tries} tries ({why}): the region holds "
            f"about {n} at a solid fraction of {fraction:.3g}; lower count/volume_fraction or enlarge the region")


#: dense groups made in this process, by the repr of their section: (centres, radii); the run builds
#: its particles more than once (engine, coupler), the packing is made once
_DENSE_MADE: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def dense_positions(s: DemSpheres, path: str, base_dir=None) -> tuple[np.ndarray, np.ndarray]:
    """Centres (n, 3) and radii (n,) of a dense group (adapters/packing.py, on the CPU whatever the
    run's device, so that a seed gives the same packing everywhere; a ``below`` mesh relative to
    ``base_dir``, the case file's folder); its report goes to the run log."""
    made_key = repr(s)
    if s.below:
        from .packing_surface import mesh_path
        made_key += str(mesh_path(s, base_dir).resolve())
    made = _DENSE_MADE.get(made_key)
    if made is None:
        from .packing import dense_packing, packing_device
        t0 = time.perf_counter()
        res, rep = dense_packing(s, path, packing_device(), base_dir)
        print(f"{path} dense packing: {rep['text']}; {res.iterations} iterations, largest overlap "
              f"{max(res.worst, 0.0):.2g} of a radius, {time.perf_counter() - t0:.1f} s", flush=True)
        made = _DENSE_MADE.setdefault(made_key, (res.x, res.r))
    return made[0].copy(), made[1].copy()


def rotation_matrix(axis, angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def dem_box(spec: Dem, domain=None) -> tuple[np.ndarray, np.ndarray] | None:
    """The DEM domain: ``dem.domain_min``/``domain_max``, each else the fluid's ``[domain]`` (None: no box)."""
    lo = spec.domain_min or (domain.min if domain is not None else None)
    hi = spec.domain_max or (domain.max if domain is not None else None)
    if lo is None or hi is None:
        return None
    return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)


def check_placement(spec: Dem, box, path: str = "dem") -> None:
    """Refuse spheres whose centres lie outside the DEM box, before any is made: a lattice's exact
    centres, a packed region's centre region [min + r, max - r], each stone's member centres.

    LIGGGHTS would lose such spheres and Warp DEM run them outside its grid: both engines refuse them.
    """
    if box is None:
        return
    lo, hi = box
    for i, s in enumerate(spec.spheres):
        if s.arrangement == "lattice":
            axes = lattice_axes(s)
            total = int(np.prod([len(a) for a in axes]))
            inside = int(np.prod([np.count_nonzero((a >= lo[k]) & (a <= hi[k])) for k, a in enumerate(axes)]))
            ends = [(a.min(), a.max()) if len(a) else (lo[k], lo[k]) for k, a in enumerate(axes)]
            what = f"{total - inside} of {total} sphere centres lie"
        elif s.arrangement == "packed":
            ends = [(s.min[k] + s.radius, s.max[k] - s.radius) for k in range(3)]
            what = "the region the packed spheres' centres are drawn from reaches"
        else:
            from .packing import diameter_bounds
            r_small = 0.5 * diameter_bounds(s)[0]
            ends = [(s.min[k] + r_small, s.max[k] - r_small) for k in range(3)]
            what = "the region the dense spheres' centres lie in reaches"
        _refuse_outside(f"{path}.spheres[{i}]", what, ends, lo, hi, sides=True)
    templates = {t.name: t for t in spec.templates}
    for i, b in enumerate(spec.bodies):
        local = np.array([row[:3] for row in templates[b.template].spheres], dtype=float)
        for j, origin in enumerate(b.positions):
            rot = rotation_matrix(b.rotations[j][:3], b.rotations[j][3]) if b.rotations else np.eye(3)
            x = local @ rot.T + np.asarray(origin)
            ends = list(zip(x.min(axis=0), x.max(axis=0)))
            _refuse_outside(f"{path}.bodies[{i}].positions[{j}]", "the stone's member centres reach", ends, lo, hi)


def _refuse_outside(key: str, what: str, ends, lo, hi, sides: bool = False) -> None:
    """CaseError for the first axis on which ``ends`` (lowest, highest centre) leave [lo, hi]; with
    ``sides`` the key gets the region's corner on that side (``.min`` or ``.max``)."""
    for k, c in enumerate("xyz"):
        a, b = ends[k]
        if a < lo[k] or b > hi[k]:
            where = (".min" if a < lo[k] else ".max") if sides else ""
            raise CaseError(key + where, f"{what} outside the DEM box: {c} from {a:.6g} to {b:.6g} m, the box "
                            f"from {lo[k]:.6g} to {hi[k]:.6g} m (dem.domain_min/domain_max, else [domain])")


def build_particles(spec: Dem, engine: str, path: str = "dem", domain=None, base_dir=None) -> DemParticles:
    """Explicit particles of ``spec`` for ``engine`` ('warp_dem' or 'liggghts'); files the case names
    (a dense group's ``below`` mesh) are relative to ``base_dir``, the case file's folder (None: the
    working folder).

    Spheres outside the DEM box (:func:`dem_box` of ``spec`` and the fluid's ``domain``, where one
    is known) are refused first, as is a packed group that cannot fit.
    """
    check_placement(spec, dem_box(spec, domain), path)
    mat_index = {m.name: i for i, m in enumerate(spec.materials)}
    templates = {t.name: t for t in spec.templates}
    group_names: list[str] = []

    def group_id(name: str) -> int:
        if name not in group_names:
            group_names.append(name)
        return group_names.index(name)

    rows: dict[str, list] = {k: [] for k in ("x", "v", "w", "r", "m", "g", "b")}
    stones: list[Stone] = []

    def add(x, v, w, r, m, g, b):
        for k, val in zip(("x", "v", "w", "r", "m", "g", "b"), (x, v, w, r, m, g, b)):
            rows[k].append(val)

    for i, s in enumerate(spec.spheres):
        if s.arrangement == "dense":
            pts, radii = dense_positions(s, f"{path}.spheres[{i}]", base_dir)
        else:
            pts = lattice_positions(s) if s.arrangement == "lattice" else packed_positions(s, f"{path}.spheres[{i}]")
            radii = itertools.repeat(s.radius)
        g = group_id(s.group)
        for p, r in zip(pts, radii):
            add(p, s.velocity, s.angular_velocity, r, mat_index[s.material], g, -1)

    for i, b in enumerate(spec.bodies):
        t = templates[b.template]
        rep = resolve_representation(b, engine, f"{path}.bodies[{i}].representation")
        g = group_id(b.group)
        local = np.array([row[:3] for row in t.spheres], dtype=float)
        radii = [row[3] for row in t.spheres]
        for j, origin in enumerate(b.positions):
            rot = rotation_matrix(b.rotations[j][:3], b.rotations[j][3]) if b.rotations else np.eye(3)
            start = len(rows["r"])
            for p, r in zip(local @ rot.T + np.asarray(origin), radii):
                add(p, b.velocity, (0.0, 0.0, 0.0), r, mat_index[b.material], g, len(stones))
            stones.append(Stone(b.template, rep, np.arange(start, len(rows["r"])), g))

    n = len(rows["r"])
    radius = np.asarray(rows["r"], dtype=float).reshape(n)
    material = np.asarray(rows["m"], dtype=np.int32).reshape(n)
    density = np.array([spec.materials[m].density for m in material], dtype=float).reshape(n)
    return DemParticles(
        position=np.asarray(rows["x"], dtype=float).reshape(n, 3),
        velocity=np.asarray(rows["v"], dtype=float).reshape(n, 3),
        angular_velocity=np.asarray(rows["w"], dtype=float).reshape(n, 3),
        radius=radius, material=material,
        group=np.asarray(rows["g"], dtype=np.int32).reshape(n),
        body=np.asarray(rows["b"], dtype=np.int32).reshape(n),
        group_names=group_names, stones=stones, density=density,
    )


def resolve_representation(b: DemBodies, engine: str, path: str) -> str:
    if b.representation == "auto":
        return "clump" if engine == "liggghts" else "bonded"
    if b.representation == "bonded" and engine == "liggghts":
        raise CaseError(path, "LIGGGHTS has no bonded-particle model; use 'clump' or 'auto' there")
    return b.representation
