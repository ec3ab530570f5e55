"""Cross-check 3: settling of a bed of spheres in a box, on Warp DEM and LIGGGHTS.

After the rain has settled, averaged over the last ``AVERAGE`` seconds:
- bed height: mean over columns of 2 diameters of the highest sphere top (within 1 %);
- packing fraction: solid fraction of a core box 2 diameters from the walls and floor and
  3 below the surface, from a 41^3 point lattice (within 1 %);
- bottom and side-wall pressure: the elastic normal force k_n delta of the spheres touching
  the floor, and the four side walls over their wetted area (within 2 %); at rest the
  dashpot force is nil, so any code with the linear law gives the same measure from
  positions alone.
Granular settling is chaotic: the codes agree in distribution, not particle by particle, so
these are bulk measures, and the full case compares their means over REALISATIONS random
starts (the packing seed + k) on each code (sphdem.validation.crosscheck.compare_bulk):
one realisation of the side-wall pressure scatters by a few per cent, as much as the
tolerance. The quick variant (2 500 spheres, one realisation each) checks them with
tolerances x sqrt(20 000 / 2 500) and only notes the side-wall pressure: with ~600 wall
contacts its scatter is ~5-10 % (measured), far above any tolerance worth asserting.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sphdem.validation.crosscheck import (CrossCheck, Run, compare_bulk, ensemble_of, kinetic_energy,
                                          plot_series, realisation_runs, validation_run)
from sphdem.validation.metrics import ValidationCase

AVERAGE = 0.3  # s

#: random starts per code in the full case
REALISATIONS = 8


def reseed(case, k: int):
    """The case with every packed sphere group's seed moved on by k: another random start."""
    import dataclasses

    spheres = [dataclasses.replace(g, seed=g.seed + k) for g in case.dem.spheres]
    return dataclasses.replace(case, dem=dataclasses.replace(case.dem, spheres=spheres))


def box_of(case):
    """(lower corner, upper corner, wall material) of the box the axis-aligned plane walls enclose
    (open sides take the DEM domain's extent)."""
    lo = np.asarray(case.dem.domain_min, float).copy()
    hi = np.asarray(case.dem.domain_max, float).copy()
    mat = None
    for w in case.dem.walls:
        axis = int(np.argmax(np.abs(w.normal)))
        (lo if w.normal[axis] > 0 else hi)[axis] = w.point[axis]
        mat = w.material
    return lo, hi, mat


def bed_measures(x: np.ndarray, r: np.ndarray, lo: np.ndarray, hi: np.ndarray, k_wall: float) -> dict:
    """Bed height (m), core packing fraction, bottom and side-wall pressure (Pa) of one configuration."""
    from scipy.spatial import cKDTree

    d = 2.0 * float(r.max())
    span = hi[:2] - lo[:2]
    nc = np.maximum(1, (span / (2.0 * d)).astype(int))
    ix = np.clip(((x[:, 0] - lo[0]) / span[0] * nc[0]).astype(int), 0, nc[0] - 1)
    iy = np.clip(((x[:, 1] - lo[1]) / span[1] * nc[1]).astype(int), 0, nc[1] - 1)
    top = np.full((nc[0], nc[1]), -np.inf)
    np.maximum.at(top, (ix, iy), x[:, 2] + r)
    height = float(top[np.isfinite(top)].mean()) - lo[2]
    core_lo = lo + np.array([2 * d, 2 * d, 2 * d])
    core_hi = np.array([hi[0] - 2 * d, hi[1] - 2 * d, lo[2] + height - 3 * d])
    grid = np.stack(np.meshgrid(*[np.linspace(core_lo[k], core_hi[k], 41) for k in range(3)], indexing="ij"),
                    axis=-1).reshape(-1, 3)
    dist, idx = cKDTree(x).query(grid)
    packing = float(np.mean(dist < r[idx]))
    force = 0.0
    for axis in (0, 1):
        force += k_wall * (np.clip(r - (x[:, axis] - lo[axis]), 0, None).sum()
                           + np.clip(x[:, axis] + r - hi[axis], 0, None).sum())
    pressure = force / (2.0 * (span[0] + span[1]) * height)
    bottom = k_wall * np.clip(r - (x[:, 2] - lo[2]), 0, None).sum() / (span[0] * span[1])
    return {"bed height": height, "packing fraction": packing, "bottom pressure": bottom,
            "side-wall pressure": pressure, "area": float(span[0] * span[1])}


def averaged(traj, case) -> dict:
    lo, hi, wall_mat = box_of(case)
    mats = {m.name: m for m in case.dem.materials}
    k_wall = 0.5 * (mats[wall_mat].stiffness_normal + case.dem.materials[0].stiffness_normal)
    sel = np.nonzero(traj.time >= traj.time[-1] - AVERAGE - 1e-12)[0]
    vals = [bed_measures(traj.position[k], traj.radius, lo, hi, k_wall) for k in sel]
    return {key: float(np.mean([v[key] for v in vals])) for key in vals[0]}


#: spheres of the full-size case; the quick variant's tolerances scale with sqrt(N_FULL / N)
N_FULL = 20000


def size_scale(traj) -> float:
    return max(1.0, (N_FULL / len(traj.id)) ** 0.5)


def analyse(trajs: dict, case, reference: str):
    tol = {"bed height": 0.01, "packing fraction": 0.01, "bottom pressure": 0.02, "side-wall pressure": 0.02}
    units = {"bed height": "m", "bottom pressure": "Pa", "side-wall pressure": "Pa"}
    measured = {label: averaged(t, case) for label, t in trajs.items()}
    metrics, notes = compare_bulk(measured, reference, tol, units, size_scale(trajs[reference]),
                                  f"mean of the last {AVERAGE:g} s", full_size_only=("side-wall pressure",))
    for label, t in trajs.items():
        v = measured[label]
        notes.append(f"{label}: {len(t.id)} spheres, final kinetic energy {kinetic_energy(t)[-1]:.3g} J; height "
                     f"{v['bed height']:.4f} m, packing {v['packing fraction']:.4f}, bottom pressure "
                     f"{v['bottom pressure']:.1f} Pa (weight / area {float(t.mass.sum()) * 9.81 / v['area']:.1f} Pa), "
                     f"side pressure {v['side-wall pressure']:.1f} Pa")
    return metrics, notes


def plots(trajs: dict, case, out_dir: Path):
    trajs = {k: t for k, t in trajs.items() if ensemble_of(k) == k}  # the first realisation of each code
    p1 = plot_series(out_dir / "settling_kinetic_energy.png", "settling: kinetic energy", "time (s)", "KE (J)",
                     {k: (t.time, kinetic_energy(t)) for k, t in trajs.items()})
    lo, hi, _ = box_of(case)
    profiles = {}
    for k, t in trajs.items():
        z = t.position[-1, :, 2]
        edges = np.linspace(lo[2], float(z.max()) + t.radius.max(), 40)
        counts, _ = np.histogram(z, edges)
        vol = 4.0 / 3.0 * np.pi * t.radius.mean() ** 3
        profiles[k] = (0.5 * (edges[1:] + edges[:-1]), counts * vol / ((hi[0] - lo[0]) * (hi[1] - lo[1])
                                                                        * np.diff(edges)))
    p2 = plot_series(out_dir / "settling_profile.png", "final solid fraction by height (centres binned)",
                     "z (m)", "solid fraction", profiles)
    return [("kinetic energy while settling", p1), ("final solid-fraction profile", p2)]


CROSSCHECK = CrossCheck(name="dem_settling", title="DEM: settling of a bed of spheres in a box",
                        folder=Path(__file__).parent,
                        runs=realisation_runs("warp_dem", REALISATIONS, reseed)
                        + realisation_runs("liggghts", REALISATIONS, reseed),
                        quick_runs=[Run("warp_dem", "warp_dem"), Run("liggghts", "liggghts")],
                        analyse=analyse, plots=plots, interval=0.02)

CASE = ValidationCase(name="dem_settling", title=CROSSCHECK.title,
                      run=lambda quick, device, work_dir: validation_run(CROSSCHECK, quick, device, work_dir),
                      needs=("liggghts",))
