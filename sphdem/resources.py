"""Before anything is allocated: the particles a case makes and the memory they need, against what
the device has free.

Counts come from the case alone, by arithmetic (no particle is made): SPH fluid and wall particles
from the lattices of the boxes, walls and ``dp`` (walls exactly; fluid that walls cut away is
counted, and a bed's lattice, tuned to its porosity, differs from its share by a few %), DEM
spheres from the lattice sizes, the packed counts and the stones.
A case that would need more than MEMORY_SHARE of the free memory is refused with the key that
sets the count, so that a tiny ``dp`` or sphere radius ends in one message within a second
instead of minutes of allocation and an out-of-memory traceback.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import CaseError

# Bytes per particle, measured on the CPU with Warp 1.19 at two sizes each and fitted (slope):
# Warp's allocations counted at its CPU allocator, the host's peak resident memory of a whole run
# (``run_case``: build, steps, frames, probes, checkpoints; for LIGGGHTS the rank's peak too).
#: SPH, Warp arrays per particle, symplectic (state, its sort spare, pass arrays, cell sort):
#: 207 B/particle at 0.29 M and 0.92 M particles
SPH_DEVICE_BYTES = 207
#: SPH arrays that Verlet (previous velocity and density) or porous fluid (pressure sum, 1/eps)
#: add, each with its sort spare
SPH_VERLET_BYTES = 32
SPH_POROUS_BYTES = 32
#: SPH, host peak of a run on the CPU (the Warp arrays included): 312 B/particle at 0.29 M and
#: 0.92 M particles (290 B for the solver's build alone, up to 2.9 M)
SPH_HOST_BYTES = 312
#: Warp DEM, Warp arrays per sphere (particle sets, wall-contact slots, pair lists): 2034 B/sphere
#: on a lattice at 62 k and 500 k spheres (1872 B packed at a solid fraction 0.25)
WARP_DEM_DEVICE_BYTES = 2034
#: Warp DEM, host peak of a run on the CPU: 2363 B/sphere (same runs)
WARP_DEM_HOST_BYTES = 2363
#: LIGGGHTS, host memory per atom of the rank (1019 B, peak resident at 62 k and 282 k atoms)
#: and of the engine process (682 B: shared arrays, device copies, frames)
LIGGGHTS_HOST_BYTES = 1019 + 682
#: Python, numpy, Warp and their kernels in one process (about 0.2 GB measured), and each
#: LIGGGHTS rank's start-up (about 0.07 GB)
BASE_BYTES = 200e6
LIGGGHTS_RANK_BYTES = 70e6

#: the share of the free memory a run may plan to take: the figures above are fits to a few cases
#: (options, probes and output buffers move them), and a run that makes the machine swap is lost
MEMORY_SHARE = 0.75


def check_resources(case, device: str) -> None:
    """Raise CaseError (exit code 2) when the case's particles need more memory than ``device`` has
    free: host memory (MemAvailable) for ``cpu`` and for LIGGGHTS, the card's as well for CUDA.

    The DEM spheres' own checks that need no particle made come first, so that both engines refuse
    alike before either starts: spheres outside the DEM box, packed groups that cannot fit.
    """
    check_dem_placement(case)
    parts = [p for p in (sph_estimate(case), dem_estimate(case)) if p is not None]
    if not parts:
        return
    cuda = device.startswith("cuda")
    if cuda:
        _check(case, parts, [p.device for p in parts], *device_free(device))
    # on a card the host keeps what a CPU run holds beyond the Warp arrays (the build, output copies)
    _check(case, parts, [p.cpu - (p.device if cuda else 0.0) + (BASE_BYTES if i == 0 else 0.0)
                         for i, p in enumerate(parts)], *host_free())


@dataclass(frozen=True)
class Estimate:
    """Particles of one side of a case: the key and setting that make them, what they are, how many,
    and the bytes they need on the host in a CPU run (``cpu``, Warp arrays included) and in Warp
    arrays (``device``)."""

    key: str
    setting: str
    what: str
    count: int
    cpu: float
    device: float


def _check(case, parts: list[Estimate], need: list[float], free: float, label: str) -> None:
    if sum(need) <= MEMORY_SHARE * free:
        return
    k = max(range(len(parts)), key=lambda i: need[i])
    worst = parts[k]
    others = [f"{_count(p.count)} {p.what}" for i, p in enumerate(parts) if i != k]
    also = f" (with {', '.join(others)})" if others else ""
    raise CaseError(worst.key, f"{worst.setting} makes about {_count(worst.count)} {worst.what}{also}, which "
                    f"need about {_gb(sum(need))} of {label}; {_gb(free)} is free and a run may plan on at most "
                    f"{MEMORY_SHARE:.0%} of it: fewer or larger particles, or a machine with more memory",
                    case.source or None)


def _count(n: float) -> str:
    return f"{int(n):,}" if n < 1e12 else f"{n:.3g}"


def _gb(b: float) -> str:
    return f"{b / 1e9:.3g} GB"


# ---- SPH ---------------------------------------------------------------------------------------

def _cells(lo, hi, dp: float) -> list[int]:
    """Lattice points per axis of a box at spacing dp (as the SPH builder rounds them)."""
    return [max(1, int(round((hi[k] - lo[k]) / dp))) for k in range(3)]


def _prod(values) -> int:
    return math.prod(int(v) for v in values)


def wall_count(w, dp: float, layers: int) -> int:
    """Boundary particles of one [[walls]] entry (tank layers outside its box less the slabs beyond
    its open faces; a block's outer layers; a plane panel's layers)."""
    if w.type == "plane":
        lu = math.sqrt(sum(c * c for c in w.u))
        lv = math.sqrt(sum(c * c for c in w.v))
        return max(1, int(round(lu / dp))) * max(1, int(round(lv / dp))) * layers
    n = _cells(w.min, w.max, dp)
    if w.type == "block":
        return _prod(n) - _prod(max(0, c - 2 * layers) for c in n)
    span = [c + 2 * layers - layers * ((f"-{a}" in w.open) + (f"+{a}" in w.open)) for c, a in zip(n, "xyz")]
    return _prod(span) - _prod(n)


def sph_counts(case) -> tuple[int, int]:
    """(fluid, wall) particles of the case's SPH lattices; a bed box (porosity < 1) holds about its
    porosity's share of the lattice. An stl wall is counted by filling its mesh."""
    from sphdem.adapters.warp_sph.mesh_walls import mesh_wall_points
    from sphdem.adapters.warp_sph.parameters import wall_layers

    dp = case.sph.dp
    fluid = 0
    for b in case.fluid:
        n = _prod(_cells(b.min, b.max, dp))
        fluid += n if b.porosity >= 1.0 else int(round(b.porosity * n))
    layers = wall_layers(case.sph)
    return fluid, sum(len(mesh_wall_points(case, i, dp, layers)) if w.type == "stl" else wall_count(w, dp, layers)
                      for i, w in enumerate(case.walls))


def sph_estimate(case) -> Estimate | None:
    if case.sph is None:
        return None
    fluid, walls = sph_counts(case)
    coupled = case.dem is not None and case.dem.engine != "none"
    pinned = dem_count(case.dem)[0] if coupled else 0  # at most one pinned particle per sphere
    n = fluid + walls + pinned
    extra = SPH_VERLET_BYTES * (case.sph.integrator == "verlet") + SPH_POROUS_BYTES * coupled
    kinds = [f"{_count(fluid)} fluid", f"{_count(walls)} wall"] + ([f"up to {_count(pinned)} pinned"] if pinned else [])
    return Estimate("sph.dp", f"dp = {case.sph.dp:g} m", f"SPH particles ({', '.join(kinds)})", n,
                    (SPH_HOST_BYTES + extra) * n, (SPH_DEVICE_BYTES + extra) * n) if n else None


# ---- DEM ---------------------------------------------------------------------------------------

def dem_count(spec) -> tuple[int, str, str]:
    """(spheres, key of the entry that makes the most, its setting) of the ``[dem]`` section."""
    from sphdem.adapters.dem_build import lattice_counts, packed_target

    rows = []
    for i, s in enumerate(spec.spheres):
        if s.arrangement == "lattice":
            n = _prod(lattice_counts(s))
            key, setting = (("spacing", f"spacing = {s.spacing:g} m") if s.spacing else
                            ("radius", f"radius = {s.radius:g} m"))
        elif s.arrangement == "dense":
            n = packed_target(s)
            sizes = "" if s.size_distribution == "single" else f", {s.size_distribution} sizes"
            key, setting = "porosity", f"radius = {s.radius:g} m (D50 / 2{sizes}) at porosity = {s.porosity:g}"
        else:
            n = packed_target(s)
            key, setting = (("count", f"count = {s.count}") if s.count else
                            ("radius", f"radius = {s.radius:g} m at volume_fraction = {s.volume_fraction:g}"))
        rows.append((n, f"dem.spheres[{i}].{key}", setting))
    members = {t.name: len(t.spheres) for t in spec.templates}
    for i, b in enumerate(spec.bodies):
        rows.append((len(b.positions) * members.get(b.template, 0), f"dem.bodies[{i}].positions",
                     f"{len(b.positions)} stones of template {b.template!r}"))
    if not rows:
        return 0, "", ""
    worst = max(rows, key=lambda r: r[0])
    return sum(r[0] for r in rows), worst[1], worst[2]


def dem_estimate(case) -> Estimate | None:
    spec = case.dem
    if spec is None or spec.engine == "none" or (spec.engine == "liggghts" and spec.liggghts.script):
        return None  # a user's own LIGGGHTS script makes its atoms itself
    n, key, setting = dem_count(spec)
    if not n:
        return None
    if spec.engine == "liggghts":
        ranks = spec.liggghts.ranks
        return Estimate(key, setting, f"DEM spheres (LIGGGHTS, {ranks} rank(s))", n,
                        LIGGGHTS_HOST_BYTES * n + LIGGGHTS_RANK_BYTES * ranks, 0.0)
    return Estimate(key, setting, "DEM spheres (Warp DEM)", n, WARP_DEM_HOST_BYTES * n, WARP_DEM_DEVICE_BYTES * n)


def check_dem_placement(case) -> None:
    """Spheres outside the DEM box and packed groups beyond what random insertion can place."""
    spec = case.dem
    if spec is None or spec.engine == "none" or (spec.engine == "liggghts" and spec.liggghts.script):
        return
    from sphdem.adapters.dem_build import check_packed_fraction, check_placement, dem_box

    try:
        check_placement(spec, dem_box(spec, case.domain))
        for i, s in enumerate(spec.spheres):
            if s.arrangement == "packed":
                check_packed_fraction(s, f"dem.spheres[{i}]")
    except CaseError as e:
        raise e.with_source(case.source) if case.source else e from None


# ---- free memory ---------------------------------------------------------------------------------

def host_free() -> tuple[float, str]:
    """Host memory the kernel says a new process can take without swapping (MemAvailable)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0, "host memory (MemAvailable)"
    except OSError:
        pass
    return math.inf, "host memory"


def device_free(device: str) -> tuple[float, str]:
    """Free memory of a CUDA device, as the driver reports it."""
    import warp as wp

    d = wp.get_device(device)
    return float(d.free_memory), f"memory on {d} ({d.name})"
