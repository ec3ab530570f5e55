"""Cross-check 1: sphere-wall and sphere-sphere impacts, normal and oblique, on Warp DEM and LIGGGHTS.

Restitution and contact time of the head-on impacts against shared/reference/dem_formulas.md
(within 1 %, each code); rebound velocities, spins and contact times of all four impacts
between each code and LIGGGHTS (within 0.5 %).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from sphdem.validation.crosscheck import CrossCheck, Run, contact_interval, plot_series, validation_run
from sphdem.validation.metrics import Metric, ValidationCase

FORMULAS = "shared/reference/dem_formulas.md"
ROWS = {"A": 0, "B": 1, "C": 2, "D": 3, "E": 4, "F": 5}


def formula_contact(m_eff: float, k: float, e: float) -> tuple[float, float]:
    """(restitution, contact time s) of the linear spring-dashpot with the damping derived from e."""
    le = math.log(e)
    c = -2.0 * le * math.sqrt(m_eff * k) / math.sqrt(math.pi**2 + le**2)
    gamma = c / (2.0 * m_eff)
    tc = math.pi / math.sqrt(k / m_eff - gamma**2)
    return math.exp(-gamma * tc), tc


def impacts(traj) -> dict[str, float]:
    """Measured quantities of the four impacts of one trajectory (SI units)."""
    t, x, v, w, r = traj.time, traj.position, traj.velocity, traj.angular_velocity, traj.radius
    a, b, c, d, e, f = (ROWS[k] for k in "ABCDEF")
    out = {}
    for key, row in (("wall normal", a), ("wall oblique", b)):
        t_in, t_out = contact_interval(t, x[:, row, 2] - r[row])
        out[f"{key}: restitution"] = -v[-1, row, 2] / v[0, row, 2]
        out[f"{key}: contact time"] = t_out - t_in
    out["wall oblique: rebound velocity along x"] = v[-1, b, 0]
    out["wall oblique: spin"] = w[-1, b, 1]
    for key, (i, j) in (("pair normal", (c, d)), ("pair oblique", (e, f))):
        sep = x[:, i] - x[:, j]
        dist = np.linalg.norm(sep, axis=1)
        t_in, t_out = contact_interval(t, dist - (r[i] + r[j]))
        k_in, k_out = int(np.searchsorted(t, t_in)), int(np.searchsorted(t, t_out))
        n_in, n_out = sep[k_in] / dist[k_in], sep[k_out] / dist[k_out]
        vn_in = float(np.dot(v[0, i] - v[0, j], n_in))
        vn_out = float(np.dot(v[-1, i] - v[-1, j], n_out))
        out[f"{key}: restitution"] = -vn_out / vn_in
        out[f"{key}: contact time"] = t_out - t_in
    vrel = v[-1, e] - v[-1, f]
    out["pair oblique: relative velocity |v_E - v_F|"] = float(np.linalg.norm(vrel))
    out["pair oblique: spin of E"] = float(np.linalg.norm(w[-1, e]))
    return out


def analyse(trajs: dict, case, reference: str):
    mat = case.dem.materials[0]
    k, e = mat.stiffness_normal, mat.restitution
    m = trajs[reference].mass[0]
    wall_e, wall_tc = formula_contact(m, k, e)
    pair_e, pair_tc = formula_contact(m / 2.0, k, e)
    expected = {"wall normal: restitution": wall_e, "wall normal: contact time": wall_tc,
                "wall oblique: restitution": wall_e, "wall oblique: contact time": wall_tc,
                "pair normal: restitution": pair_e, "pair normal: contact time": pair_tc}
    measured = {label: impacts(t) for label, t in trajs.items()}
    metrics = []
    for label, vals in measured.items():
        for key, ref in expected.items():
            unit = "s" if "time" in key else ""
            metrics.append(Metric(f"{label}: {key}", vals[key], ref, 0.01, unit=unit,
                                  source=f"{FORMULAS} (m_eff = {'m' if key.startswith('wall') else 'm/2'})"))
    for label, vals in measured.items():
        if label == reference:
            continue
        for key, ref in measured[reference].items():
            unit = "s" if "time" in key else ("rad/s" if "spin" in key else ("m/s" if "velocity" in key else ""))
            metrics.append(Metric(f"{label} vs {reference}: {key}", vals[key], ref, 0.005, unit=unit,
                                  source=f"{reference} on the same case"))
    notes = [f"gravity off; seed material k_n = {k:g} N/m, e = {e:g}, mu = {mat.friction:g}; dt = {case.dem.dt:g} s "
             f"= t_c(wall)/{wall_tc / case.dem.dt:.0f}",
             "oblique impacts slide throughout; their spin follows LIGGGHTS's tangential history law, whose "
             "dashpot acts on top of the Coulomb-limited spring (docs/dem-model.md), so it is checked between "
             "codes, not against a rigid-body formula"]
    return metrics, notes


def plots(trajs: dict, case, out_dir: Path):
    a, b = ROWS["A"], ROWS["B"]
    p1 = plot_series(out_dir / "impact_wall_normal.png", "sphere A on the floor: vertical velocity", "time (s)",
                     "v_z (m/s)", {k: (t.time, t.velocity[:, a, 2]) for k, t in trajs.items()})
    p2 = plot_series(out_dir / "impact_wall_oblique_spin.png", "sphere B: spin", "time (s)", "omega_y (rad/s)",
                     {k: (t.time, t.angular_velocity[:, b, 1]) for k, t in trajs.items()})
    c, d = ROWS["C"], ROWS["D"]
    p3 = plot_series(out_dir / "impact_pair_normal.png", "spheres C-D: gap", "time (s)", "gap (mm)",
                     {k: (t.time, 1e3 * (np.linalg.norm(t.position[:, c] - t.position[:, d], axis=1)
                                        - t.radius[c] - t.radius[d])) for k, t in trajs.items()})
    return [("sphere-wall normal impact", p1), ("sphere-wall oblique impact: spin", p2),
            ("sphere-sphere normal impact: gap", p3)]


CROSSCHECK = CrossCheck(name="dem_impact", title="DEM impacts: sphere-wall and sphere-sphere, normal and oblique",
                        folder=Path(__file__).parent, runs=[Run("warp_dem", "warp_dem"), Run("liggghts", "liggghts")],
                        analyse=analyse, plots=plots, interval=2.0e-5)

CASE = ValidationCase(name="dem_impact", title=CROSSCHECK.title,
                      run=lambda quick, device, work_dir: validation_run(CROSSCHECK, quick, device, work_dir),
                      needs=("liggghts",))
