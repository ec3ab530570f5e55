"""Cross-check 5: a stone sliding and tumbling down a slope; bonded spheres (Warp DEM) against a
rigid clump (LIGGGHTS multisphere).

The centre-of-mass path of each code against LIGGGHTS: the largest distance between the two
paths at equal times, over the distance LIGGGHTS's stone travelled, within 3 %. Warp DEM runs
the stone three times: as the seed's bonded spheres (the cross-check the case is for), as
bonded spheres whose bonds are glued (bond_cohesion = 1e12 N: the tangential force is held in
tension too) and 100 times stiffer, the rigid limit of bonded spheres, and as a clump, like
LIGGGHTS. The glued run separates the seed's bond law (no tangential force unless compressed)
from bonding as such, the clump run the engine from the representation. Measured (CPU): seed
bonds 17.3 %; glued bonds 8.3 % at the material's k_n, 3.1 % at 10 k_n, 0.61 % at 100 k_n;
seed bonds at 10 and 100 k_n 14.5 and 14.1 %; clump 4e-14.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from sphdem.validation.crosscheck import CrossCheck, Run, com, path_deviation, plot_series, validation_run
from sphdem.validation.metrics import Metric, ValidationCase

CLUMP = "warp_dem (clump)"
GLUED = "warp_dem (glued bonds, 100 k_n)"
GLUED_STIFFNESS = 100.0  #: bond springs as multiples of the material's: the rigid limit
GLUED_COHESION = 1.0e12  #: N, far above any force on the stone (its weight is 3.5 kN)


def glued(case):
    """The case with every template's bonds glued (bond_cohesion = GLUED_COHESION) and GLUED_STIFFNESS times
    the material's springs (dt = 2e-5 s still resolves a bond's period, 2 ms, by 100 steps)."""
    templates = []
    for t in case.dem.templates:
        used = next(b.material for b in case.dem.bodies if b.template == t.name)  # the stones' material
        mat = next(m for m in case.dem.materials if m.name == used)
        templates.append(dataclasses.replace(t, bond_cohesion=GLUED_COHESION,
                                             bond_stiffness_normal=GLUED_STIFFNESS * mat.stiffness_normal,
                                             bond_stiffness_tangential=GLUED_STIFFNESS * mat.k_t))
    return dataclasses.replace(case, dem=dataclasses.replace(case.dem, templates=templates))


def analyse(trajs: dict, case, reference: str):
    ref = com(trajs[reference])
    metrics = []
    for label, t in trajs.items():
        if label == reference:
            continue
        metrics.append(Metric(f"{label} vs {reference}: centre-of-mass path", path_deviation(com(t), ref), 0.0, 0.03,
                              relative=False, kind="max",
                              source=f"max_t |COM - COM_{reference}| / COM travel of {reference}"))
    travel = float(np.max(np.linalg.norm(ref - ref[0], axis=1)))
    notes = [f"{reference}'s stone travelled {travel:.3f} m in {trajs[reference].time[-1]:g} s",
             "bonded stone: bonds resist tension and compression; their tangential force is limited to "
             "bond_cohesion + bond_friction * max(Fn, 0), cohesion 0 in the seed's bond, so it vanishes in unloaded or "
             "stretched bonds; the glued run sets bond_cohesion = 1e12 N (docs/dem-model.md)"]
    return metrics, notes


def plots(trajs: dict, case, out_dir: Path):
    p1 = plot_series(out_dir / "stone_path_x.png", "stone: centre of mass down the slope", "time (s)", "x (m)",
                     {k: (t.time, com(t)[:, 0]) for k, t in trajs.items()})
    p2 = plot_series(out_dir / "stone_path_z.png", "stone: centre of mass height above the slope", "time (s)",
                     "z (m)", {k: (t.time, com(t)[:, 2]) for k, t in trajs.items()})
    p3 = plot_series(out_dir / "stone_path_xy.png", "stone: path on the slope", "x (m)", "y (m)",
                     {k: (com(t)[:, 0], com(t)[:, 1]) for k, t in trajs.items()})
    return [("centre of mass down the slope", p1), ("centre of mass height", p2), ("path on the slope", p3)]


CROSSCHECK = CrossCheck(name="dem_stone", title="DEM: a stone sliding and tumbling down a slope",
                        folder=Path(__file__).parent,
                        runs=[Run("warp_dem", "warp_dem"), Run("liggghts", "liggghts"),
                              Run(GLUED, "warp_dem", modify=glued), Run(CLUMP, "warp_dem", representation="clump")],
                        analyse=analyse, plots=plots, interval=0.01)

CASE = ValidationCase(name="dem_stone", title=CROSSCHECK.title,
                      run=lambda quick, device, work_dir: validation_run(CROSSCHECK, quick, device, work_dir),
                      needs=("liggghts",))
