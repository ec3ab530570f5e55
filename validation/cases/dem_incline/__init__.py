"""Cross-check 2: a sphere sliding then rolling down an incline, on Warp DEM and LIGGGHTS.

The velocity history (centre speed and contact-point spin speed omega c_r) of each code
against LIGGGHTS within 0.5 % of the largest speed. Warp DEM also runs with the Coulomb
limit on spring plus dashpot (``tangential_limit = "total"``), where friction is exactly
mu |Fn| while sliding: that run is checked against the rigid-body solution (slide with
a = g (sin - mu cos), spin-up, then roll with a = g sin / (1 + I / (m c_r^2))) within 1 %.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from sphdem.validation.crosscheck import CrossCheck, Run, plot_series, validation_run, warp_option
from sphdem.validation.metrics import Metric, ValidationCase

TOTAL = "warp_dem (Coulomb cap on spring + dashpot)"


def rigid_body(case, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(v, omega c_r) of a sphere started at v0 without spin: Coulomb sliding, then rolling."""
    spec = case.dem
    mat = spec.materials[0]
    g = np.asarray(spec.gravity)
    g_t, g_n = g[0], -g[2]
    s = spec.spheres[0]
    r = s.radius
    m = mat.density * 4.0 / 3.0 * math.pi * r**3
    delta = m * g_n / mat.stiffness_normal
    cr = r - 0.5 * delta  # lever arm of LIGGGHTS's surface model
    inertia = 0.4 * m * r * r
    v0 = s.velocity[0]
    a_slide = g_t - mat.friction * g_n
    alpha_cr = mat.friction * m * g_n * cr * cr / inertia  # d(omega c_r)/dt while sliding
    t_roll = v0 / (alpha_cr - a_slide)
    v_roll = v0 + a_slide * t_roll
    a_roll = g_t / (1.0 + inertia / (m * cr * cr))
    v = np.where(t < t_roll, v0 + a_slide * t, v_roll + a_roll * (t - t_roll))
    spin = np.where(t < t_roll, alpha_cr * t, v)
    return v, spin


def history(traj) -> tuple[np.ndarray, np.ndarray]:
    r = traj.radius[0]
    delta = r - traj.position[:, 0, 2]
    return traj.velocity[:, 0, 0], traj.angular_velocity[:, 0, 1] * (r - 0.5 * delta)


def analyse(trajs: dict, case, reference: str):
    metrics = []
    v_ref, s_ref = history(trajs[reference])
    scale = float(np.max(np.abs(v_ref)))
    for label, t in trajs.items():
        v, s = history(t)
        if label == TOTAL:
            v_rb, s_rb = rigid_body(case, t.time)
            scale_rb = float(np.max(np.abs(v_rb)))
            metrics.append(Metric(f"{label}: velocity history vs rigid-body solution",
                                  float(np.max(np.abs(v - v_rb))) / scale_rb, 0.0, 0.01, relative=False, kind="max",
                                  source="Coulomb sliding then rolling (docs/dem-model.md)"))
            metrics.append(Metric(f"{label}: spin history vs rigid-body solution",
                                  float(np.max(np.abs(s - s_rb))) / scale_rb, 0.0, 0.01, relative=False, kind="max",
                                  source="Coulomb sliding then rolling (docs/dem-model.md)"))
            continue
        if label == reference:
            continue
        n = min(len(v), len(v_ref))
        metrics.append(Metric(f"{label} vs {reference}: velocity history", float(np.max(np.abs(v[:n] - v_ref[:n])))
                              / scale, 0.0, 0.005, relative=False, kind="max",
                              source=f"max |v - v_{reference}| / max |v_{reference}|"))
        metrics.append(Metric(f"{label} vs {reference}: spin history", float(np.max(np.abs(s[:n] - s_ref[:n])))
                              / scale, 0.0, 0.005, relative=False, kind="max",
                              source=f"max |omega c_r - (omega c_r)_{reference}| / max |v_{reference}|"))
        metrics.append(Metric(f"{label} vs {reference}: final speed", float(v[n - 1]), float(v_ref[n - 1]), 0.005,
                              unit="m/s", source=f"{reference} on the same case"))
    notes = ["with LIGGGHTS's tangential history law the dashpot acts on top of the Coulomb-limited spring "
             "while the spring builds up, so the first millisecond of sliding loses more slip than mu |Fn| "
             "allows; the rigid-body solution is therefore checked on the 'total' variant only"]
    return metrics, notes


def plots(trajs: dict, case, out_dir: Path):
    t0 = next(iter(trajs.values())).time
    v_rb, s_rb = rigid_body(case, t0)
    series = {k: (t.time, history(t)[0]) for k, t in trajs.items()}
    series["rigid body"] = (t0, v_rb)
    p1 = plot_series(out_dir / "incline_velocity.png", "sphere on a 20 degree incline: speed", "time (s)",
                     "v (m/s)", series)
    series = {k: (t.time, history(t)[1]) for k, t in trajs.items()}
    series["rigid body"] = (t0, s_rb)
    p2 = plot_series(out_dir / "incline_spin.png", "contact-point spin speed omega c_r", "time (s)",
                     "omega c_r (m/s)", series)
    return [("speed down the incline", p1), ("spin speed", p2)]


CROSSCHECK = CrossCheck(name="dem_incline", title="DEM: sphere sliding then rolling on an incline",
                        folder=Path(__file__).parent,
                        runs=[Run("warp_dem", "warp_dem"), Run("liggghts", "liggghts"),
                              Run(TOTAL, "warp_dem", modify=warp_option(tangential_limit="total"))],
                        analyse=analyse, plots=plots)

CASE = ValidationCase(name="dem_incline", title=CROSSCHECK.title,
                      run=lambda quick, device, work_dir: validation_run(CROSSCHECK, quick, device, work_dir),
                      needs=("liggghts",))
