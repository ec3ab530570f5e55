"""Dense random packing of a box region at a requested porosity (``arrangement = "dense"``).

1. Sizes: diameters are drawn (seeded) from the group's size distribution until their solid
   volume is the region's volume times (1 - porosity), so the sphere count follows from the
   porosity; the distributions are defined by mass, D50 being the mass-median diameter
   (:func:`draw_diameters`).
2. Positions: uniform at random in the region (seeded), overlapping freely.
3. Collective rearrangement: FIRE minimisation (Bitzek et al., Phys. Rev. Lett. 97, 170201, 2006)
   of a soft-sphere energy, the spheres' radii grown by each of ``INFLATIONS`` in turn and the
   region's six faces acting as walls (kernels_packing.py), until, at the last growth, the largest
   overlap at the true radii, of any pair or of a sphere with a face, is at most
   ``OVERLAP_TOLERANCE`` of the smaller radius. As in
   O'Hern et al. (Phys. Rev. E 68, 011306, 2003), a random start relaxes to a random packing
   whenever the solid fraction is below jamming (about 0.64 for equal spheres in bulk).

With ``below`` the region is the part of the box under a surface mesh, the mesh a wall like the
faces (packing_surface.py).

The porosity is that of the region: 1 - (solid volume) / (region volume), every sphere lying
within the region (its faces are walls), so its layers next to the faces are looser and its core
denser than the average; :func:`packing_report` gives both, the coordination number and the
fabric's isotropy (packing_report.py).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from sphdem.errors import CaseError

from . import kernels_packing as kp
from .packing_report import packing_report

#: the radii are relaxed grown by these fractions in turn (force-biased style: a packing jammed at a
#: grown size relaxes quickly, and each smaller growth lets it rearrange further); the true spheres
#: part sooner than at their own size
INFLATIONS = (5.0e-3, 2.0e-3, 1.0e-3)
#: a growth gives way to the next once the true overlaps are within tolerance, or once the largest
#: of them has not fallen below STALL_DROP of its lowest value for STALL iterations
STALL, STALL_DROP = 300, 0.99
#: the relaxation ends once no overlap exceeds this fraction of the smaller radius of the two
OVERLAP_TOLERANCE = 1.0e-4
#: relaxation iterations before the packing gives up (a porosity below what the region can hold)
MAX_ITERATIONS = 10_000
#: porosity_in = "core": packings made at most, the miss of the core's porosity that ends them, and
#: the first packing's region porosity above the core's asked, per unit volume fraction of the layers
#: along the faces (two D50 thick; loose on purpose, later packings correct it)
CORE_TRIES, CORE_MISS, CORE_START = 4, 0.003, 0.15
#: lognormal: the distribution is cut at this many standard deviations of ln D either side of D50
LOGNORMAL_CUT = 2.0
#: FIRE's constants (Bitzek et al. 2006): delay, dt growth, dt cut, start mixing, mixing decay;
#: time steps in units of 1/sqrt(unit stiffness / unit mass)
FIRE_DELAY, FIRE_GROW, FIRE_CUT, FIRE_ALPHA, FIRE_ALPHA_DECAY = 5, 1.1, 0.5, 0.1, 0.99
FIRE_DT, FIRE_DT_MAX = 0.05, 0.25
#: the Verlet list reaches this fraction of the largest radius beyond contact
SKIN = 0.5


def diameter_bounds(s) -> tuple[float, float]:
    """Smallest and largest diameter the group's size distribution can draw (m)."""
    d50 = 2.0 * s.radius
    if s.size_distribution == "uniform":
        return d50 * (1.0 - s.size_spread), d50 * (1.0 + s.size_spread)
    if s.size_distribution == "lognormal":
        cut = LOGNORMAL_CUT * s.size_spread
        return d50 * math.exp(-cut), d50 * math.exp(cut)
    return d50, d50


def sample_diameters(s, u: np.ndarray) -> np.ndarray:
    """Diameters (m) by number for uniform variates u in [0, 1), from the distribution by mass.

    single: D50. uniform: mass uniform in diameter on [D50 (1 - spread), D50 (1 + spread)], so the
    number density goes as D^-3 there. lognormal: mass lognormal, ln D normal with median ln D50 and
    standard deviation ``spread``, cut at LOGNORMAL_CUT spreads either side; by number ln D is then
    normal about ln D50 - 3 spread^2 with the same cut.
    """
    from scipy.special import ndtr, ndtri

    a, b = diameter_bounds(s)
    if s.size_distribution == "uniform":
        return (a**-2 - u * (a**-2 - b**-2)) ** -0.5
    if s.size_distribution == "lognormal":
        sigma = s.size_spread
        mu = math.log(2.0 * s.radius) - 3.0 * sigma**2
        lo, hi = ndtr((math.log(a) - mu) / sigma), ndtr((math.log(b) - mu) / sigma)
        return np.exp(mu + sigma * ndtri(lo + u * (hi - lo)))
    return np.full(len(u), 2.0 * s.radius)


def region_volume(s) -> float:
    return float(np.prod(np.array(s.max, dtype=float) - np.array(s.min, dtype=float)))


def draw_diameters(s, rng: np.random.Generator, volume: float | None = None) -> np.ndarray:
    """Diameters drawn in order until the solid volume is nearest (1 - porosity) of the region's
    (``volume``, m^3; None: the box's)."""
    target = (1.0 - s.porosity) * (region_volume(s) if volume is None else volume)
    d = np.zeros(0)
    while True:
        d = np.concatenate([d, sample_diameters(s, rng.random(max(1024, len(d))))])
        solid = np.cumsum(math.pi / 6.0 * d**3)
        if solid[-1] >= target:
            n = int(np.searchsorted(solid, target)) + 1
            if n > 1 and target - solid[n - 2] < solid[n - 1] - target:
                n -= 1
            return d[:n]


def expected_count(s) -> int:
    """Spheres a dense group makes, to about a percent (the mean sphere volume of its distribution); under
    a mesh (``below``), those of its whole box, an upper bound (the mesh is read only when packing)."""
    u = (np.arange(4096) + 0.5) / 4096
    mean_volume = float(np.mean(math.pi / 6.0 * sample_diameters(s, u) ** 3))
    return int(round((1.0 - s.porosity) * region_volume(s) / mean_volume))


@dataclass
class Relaxed:
    """A relaxed packing: centres (n, 3), radii (n,), iterations taken and the largest overlap left."""

    x: np.ndarray
    r: np.ndarray
    iterations: int
    worst: float


def verlet_list(x: np.ndarray, reach: np.ndarray, skin: float) -> tuple[np.ndarray, np.ndarray]:
    """Full CSR list (start (n + 1,), partner) of the pairs closer than reach_i + reach_j + skin,
    partners ascending."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2.0 * float(reach.max()) + skin, output_type="ndarray")
    near = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1) < reach[pairs[:, 0]] + reach[pairs[:, 1]] + skin
    pairs = pairs[near]
    i = np.concatenate([pairs[:, 0], pairs[:, 1]])
    j = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.lexsort((j, i))
    start = np.concatenate([[0], np.cumsum(np.bincount(i, minlength=len(x)))])
    return start.astype(np.int32), j[order].astype(np.int32)


class Fire:
    """FIRE's state between iterations: time step, mixing and uphill-free iterations."""

    def __init__(self):
        self.dt, self.alpha, self.downhill = FIRE_DT, FIRE_ALPHA, 0

    def update(self, fv: float, ff: float, vv: float) -> tuple[float, float]:
        """(keep, mix) of the velocities for power fv = f.v and the norms ff = f.f, vv = v.v."""
        if fv <= 0.0:  # uphill: stop, smaller steps, mixing back to its start
            self.downhill, self.dt, self.alpha = 0, self.dt * FIRE_CUT, FIRE_ALPHA
            return 0.0, 0.0
        self.downhill += 1
        if self.downhill > FIRE_DELAY:
            self.dt, self.alpha = min(self.dt * FIRE_GROW, FIRE_DT_MAX), self.alpha * FIRE_ALPHA_DECAY
        return 1.0 - self.alpha, self.alpha * math.sqrt(vv / ff) if ff > 0.0 else 0.0


def relax(x: np.ndarray, r: np.ndarray, lo, hi, device: str = "cpu", surface=None) -> Relaxed:
    """FIRE relaxation of spheres (x, r) in the box [lo, hi] until the overlaps are within tolerance
    (or MAX_ITERATIONS pass); see the module's docstring. The Verlet list reaches SKIN r_max beyond
    contact and is built again once a sphere has moved half that far. With a ``surface``
    (packing_surface.py, made on ``device``) the spheres lie under its mesh too, a wall like the faces."""
    n = len(r)
    skin = SKIN * float(r.max())
    with wp.ScopedDevice(device):
        wx, wr = wp.array(x, dtype=wp.vec3d), wp.array(r, dtype=wp.float64)
        v, f, power = (wp.zeros(n, dtype=wp.vec3d) for _ in range(3))
        worst, moved = wp.zeros(n, dtype=wp.float64), wp.zeros(n, dtype=wp.float64)
        box = (wp.vec3d(*map(float, lo)), wp.vec3d(*map(float, hi)))
        fire, listed = Fire(), None
        stage, best, best_it = 0, math.inf, 0
        for it in range(MAX_ITERATIONS + 1):
            grow = 1.0 + INFLATIONS[stage]
            if listed is None or float(moved.numpy().max()) > 0.5 * skin:
                listed = wp.clone(wx)
                reach = (1.0 + INFLATIONS[0]) * r
                start, partner = (wp.array(a, dtype=wp.int32) for a in verlet_list(listed.numpy(), reach, skin))
            wp.launch(kp.overlap_pushes, n, inputs=[start, partner, wx, wr, wp.float64(grow), *box, v, f, worst, power])
            if surface is not None:
                wp.launch(kp.surface_pushes, n, inputs=[surface.mesh.id, wp.vec3d(*map(float, surface.corner)), wx, wr,
                                                        wp.float64(grow), v, f, worst, power])
            w = float(worst.numpy().max())
            last = stage + 1 == len(INFLATIONS)
            if (w <= OVERLAP_TOLERANCE and last) or it == MAX_ITERATIONS:
                return Relaxed(wx.numpy().copy(), r, it, w)
            if w < STALL_DROP * best:
                best, best_it = w, it
            if not last and (w <= OVERLAP_TOLERANCE or it - best_it > STALL):
                stage, best, best_it, fire = stage + 1, math.inf, it, Fire()
            keep, mix = fire.update(*(float(c) for c in power.numpy().sum(axis=0)))
            wp.launch(kp.fire_move, n, inputs=[wx, listed, v, f, wp.float64(keep), wp.float64(mix),
                                               wp.float64(fire.dt), moved])


def spatial_order(x: np.ndarray, cell: float) -> np.ndarray:
    """Row order that sorts centres by cell (x fastest, then y, then z), ties by row: neighbours near
    in memory."""
    c = np.floor((x - x.min(axis=0)) / cell).astype(np.int64)
    dims = c.max(axis=0) + 1
    return np.argsort((c[:, 2] * dims[1] + c[:, 1]) * dims[0] + c[:, 0], kind="stable")


def packing_device() -> str:
    """The CPU, where Warp can compile for it (so that a seed gives the same packing on every
    machine), else Warp's preferred device (a GPU machine without a CPU compiler)."""
    wp.init()
    return "cpu" if wp.is_cpu_available() else str(wp.get_preferred_device())


def dense_packing(s, path: str, device: str = "cpu", base_dir=None) -> tuple[Relaxed, dict]:
    """Centres and radii of a dense group (rows in spatial order) and its :func:`packing_report`;
    CaseError naming ``path``'s keys where the region cannot hold the porosity.

    ``porosity_in = "core"``: packings of the whole region in turn, the first at a region porosity
    CORE_START x (the faces' layers' volume fraction) above ``porosity``, each next one at the last
    one's plus the miss of its core porosity (the looser layers along the faces keep about the same
    excess of void; one the region cannot hold goes back halfway), until the core's porosity is
    within CORE_MISS of ``porosity``; after CORE_TRIES packings the one whose core came nearest.

    ``below``: the region under that mesh (relative to ``base_dir``, the case file's folder), at
    ``porosity`` over that region (packing_surface.py).
    """
    if s.below:
        if s.porosity_in != "region":
            raise CaseError(f"{path}.porosity_in", "a region under a mesh (below) holds its porosity over the "
                            "whole region only: leave porosity_in = \"region\"")
        from .packing_surface import surface_region
        return pack_region(s, path, device, surface_region(s, path, base_dir, device))
    if s.porosity_in == "region":
        return pack_region(s, path, device)
    lo, hi = np.array(s.min, dtype=float), np.array(s.max, dtype=float)
    if np.any(hi - lo <= 8.0 * s.radius):
        raise CaseError(f"{path}.porosity_in", "the region is no wider than 4 D50 on some axis: it has no core")
    shell = 1.0 - float(np.prod(hi - lo - 8.0 * s.radius) / np.prod(hi - lo))
    region, made = s.porosity + CORE_START * shell, []
    for _ in range(CORE_TRIES):
        try:
            res, rep = pack_region(dataclasses.replace(s, porosity=region), path, device)
        except CaseError as e:
            if not made:
                raise CaseError(e.key, f"core porosity {s.porosity:g}: {e.reason}") from None
            region = 0.5 * (region + made[-1][3])  # too dense: back halfway to the last packing made
            continue
        miss = s.porosity - rep["core_porosity"]
        made.append((abs(miss), res, rep, region))
        if abs(miss) <= CORE_MISS or not 0.0 < region + miss < 1.0:
            break
        region += miss
    return min(made, key=lambda m: m[0])[1:3]


def pack_region(s, path: str, device: str = "cpu", surface=None) -> tuple[Relaxed, dict]:
    """:func:`dense_packing` at ``s.porosity`` over the whole region (the box, or the part of it under
    ``surface``)."""
    lo, hi = np.array(s.min, dtype=float), np.array(s.max, dtype=float)
    a, b = diameter_bounds(s)
    if np.any(hi - lo < b):
        raise CaseError(f"{path}.max", f"region narrower than the largest diameter {b:g} m")
    rng = np.random.default_rng(s.seed)
    if surface is None:
        r = 0.5 * draw_diameters(s, rng)
        x = lo + r[:, None] + rng.random((len(r), 3)) * (hi - lo - 2.0 * r[:, None])
    else:
        from .packing_surface import random_centres
        r = 0.5 * draw_diameters(s, rng, surface.volume)
        x = random_centres(surface, r, lo, hi, rng, f"{path}.below")
    order = spatial_order(x, b)
    res = relax(x[order], r[order], lo, hi, device, surface)
    if res.worst > OVERLAP_TOLERANCE:
        raise CaseError(f"{path}.porosity", _jammed(s, res))
    if surface is None:
        return res, packing_report(res.x, res.r, lo, hi, 2.0 * s.radius)
    return res, packing_report(res.x, res.r, lo, hi, 2.0 * s.radius, surface.volume, surface.heights_at)


def _jammed(s, res: Relaxed) -> str:
    return (f"{len(res.r)} spheres at porosity {s.porosity:g} still overlap by {res.worst:.3g} of a radius after "
            f"{res.iterations} iterations: the region holds no random packing this dense (equal spheres in bulk "
            "jam near porosity 0.36, and the layer along the region's faces is looser, so a region a few "
            "diameters wide holds less); raise porosity, enlarge the region or widen the size distribution")
