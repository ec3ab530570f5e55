"""Cross-check 4: granular column collapse in a channel, on Warp DEM and LIGGGHTS.

The settled column behind the gate (a plane at x = L0) is released when the gate moves away;
at the end of the run the deposit is at rest. Compared between each code and LIGGGHTS
(within 3 %): the runout L - L0 and the final height of the deposit (see :func:`deposit`).
The collapse is chaotic particle by particle, so these bulk measures are what two codes can
share; a second Warp DEM run with dt changed by 1e-9 shows their chaotic spread.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sphdem.validation.crosscheck import (CrossCheck, Run, compare_bulk, kinetic_energy, plot_series, spread_run,
                                          validation_run)
from sphdem.validation.metrics import ValidationCase


def gate(case):
    return next(w for w in case.dem.walls if w.name == "gate")


def release_time(case) -> float:
    table = gate(case).velocity_history
    return next(row[0] for row in table if any(row[1:]))


def deposit(traj, k: int, l0: float, width: float) -> dict:
    """Runout L - L0 and final height of the deposit in sample k (m).

    The deposit length L is the 95th percentile of the spheres' front x + r, so the few
    spheres that roll away alone along the floor (the seed law has no rolling resistance)
    do not decide it; the final height is the 98th percentile of z + r of the spheres still
    within L0 of the back wall. ``width`` (m) is the channel's, for the notes' coverage.
    """
    x, z, r = traj.position[k, :, 0], traj.position[k, :, 2], traj.radius
    near = x < l0
    height = float(np.percentile((z + r)[near], 98.0)) if near.any() else 0.0
    return {"runout": float(np.percentile(x + r, 95.0)) - l0, "final height": height}


def channel_width(case) -> float:
    walls = {w.name: w for w in case.dem.walls}
    return walls["right"].point[1] - walls["left"].point[1]


#: spheres of the full-size case; the quick variant's tolerances scale with sqrt(N_FULL / N)
N_FULL = 3700


def size_scale(traj) -> float:
    return max(1.0, (N_FULL / len(traj.id)) ** 0.5)


def analyse(trajs: dict, case, reference: str):
    l0 = gate(case).point[0]
    width = channel_width(case)
    measured = {label: deposit(t, -1, l0, width) for label, t in trajs.items()}
    metrics, notes = compare_bulk(measured, reference, {"runout": 0.03, "final height": 0.03},
                                  {"runout": "m", "final height": "m"}, size_scale(trajs[reference]),
                                  "deposit at the end of the run")
    notes.append(f"column L0 = {l0:g} m released at t = {release_time(case):g} s")
    for label, t in trajs.items():
        k0 = t.at(release_time(case))
        start = deposit(t, k0, l0, width)
        notes.append(f"{label}: column height at release {start['final height']:.3f} m, runout "
                     f"{measured[label]['runout']:.3f} m, final height {measured[label]['final height']:.3f} m, "
                     f"final kinetic energy {kinetic_energy(t)[-1]:.3g} J")
    return metrics, notes


def plots(trajs: dict, case, out_dir: Path):
    l0 = gate(case).point[0]
    width = channel_width(case)
    p1 = plot_series(out_dir / "collapse_runout.png", "column collapse: runout L - L0", "time (s)", "runout (m)",
                     {k: (t.time, [deposit(t, i, l0, width)["runout"] for i in range(len(t.time))])
                      for k, t in trajs.items()})
    profiles = {}
    for k, t in trajs.items():
        x, z, r = t.position[-1, :, 0], t.position[-1, :, 2], t.radius
        edges = np.arange(0.0, float(x.max()) + 4 * r.max(), 2 * r.max())
        top = np.zeros(len(edges) - 1)
        idx = np.clip(np.searchsorted(edges, x) - 1, 0, len(top) - 1)
        np.maximum.at(top, idx, z + r)
        profiles[k] = (0.5 * (edges[1:] + edges[:-1]), top)
    p2 = plot_series(out_dir / "collapse_deposit.png", "final deposit: highest sphere top along the channel",
                     "x (m)", "height (m)", profiles)
    return [("runout history", p1), ("final deposit profile", p2)]


CROSSCHECK = CrossCheck(name="dem_collapse", title="DEM: granular column collapse",
                        folder=Path(__file__).parent, runs=[Run("warp_dem", "warp_dem"), Run("liggghts", "liggghts"), spread_run()],
                        quick_runs=[Run("warp_dem", "warp_dem"), Run("liggghts", "liggghts")],
                        analyse=analyse, plots=plots, interval=0.02)

CASE = ValidationCase(name="dem_collapse", title=CROSSCHECK.title,
                      run=lambda quick, device, work_dir: validation_run(CROSSCHECK, quick, device, work_dir),
                      needs=("liggghts",))
