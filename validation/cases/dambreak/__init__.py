"""3D dam break against Martin & Moyce (1952), n^2 = 2: surge front Z = x/a versus T = t sqrt(2g/a).

The experiment's clock has no true zero: the column was not released in an instant, and for
their square-column table Martin & Moyce normalise the time so that the front passes Z = 1.44
at a set T (their table's footnote). The checked comparison therefore sets the simulated clock
by the same convention, at the station Z = 1.44 (T = 1.19 in these n^2 = 2 data), and compares
the front from there to T = 3: that measures how fast the surge runs, which the clock's origin
cannot hide. The raw comparison (both clocks starting at the release) is reported beside it:
this WCSPH scheme runs ahead of the data by 7-18.5 % (a/6 to a/48), more at finer dp, as other
particle codes do (docs/validation.md).
"""
from __future__ import annotations

import dataclasses
import math
from functools import cache
from pathlib import Path

import numpy as np

from sphdem.case import load

from ...metrics import CaseResult, Metric, ValidationCase
from ...runs import figure, run, series, variant

HERE = Path(__file__).parent
REFERENCE = HERE / "martin_moyce_1952_n2_2.csv"
A = 0.05715  # column width a (2.25 in), m
ALIGN_Z = 1.44  # the station at which the experiment's clock is set (Martin & Moyce's convention)
T_MAX = 3.0  # the range, T <= 3
# Each dp halving must shrink the front error; the error is held to the tolerance at the
# resolutions in "checked" (the coarser ones show the convergence).
QUICK = {"resolutions": (6, 12), "checked": (12,), "tolerance": 0.07}  # CI, on the CPU
FULL = {"resolutions": (12, 24, 48), "checked": (24, 48), "tolerance": 0.05}  # the target; meant for the GPU


@cache  # read once: every resolution compares against it three times
def reference() -> tuple[np.ndarray, np.ndarray]:
    rows = [ln for ln in REFERENCE.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    data = np.array([[float(v) for v in ln.split(",")] for ln in rows[1:]])  # rows[0] is "T,Z"
    return data[:, 0], data[:, 1]


def dimensionless(t: np.ndarray, front: np.ndarray, g: float) -> tuple[np.ndarray, np.ndarray]:
    """T = t sqrt(2g/a) and Z = x/a of a front series (s, m)."""
    return t * np.sqrt(2 * g / A), front / A


def passing_time(T: np.ndarray, Z: np.ndarray, z: float) -> float:
    """First T at which the front reaches z (linear between samples); nan if it never does."""
    k = int(np.argmax(Z >= z))
    if Z[k] < z:
        return float("nan")
    if k == 0:
        return float(T[0])
    return float(T[k - 1] + (z - Z[k - 1]) * (T[k] - T[k - 1]) / (Z[k] - Z[k - 1]))


def front_error(T: np.ndarray, Z: np.ndarray, shift: float = 0.0, t_min: float = 0.0) -> tuple[float, np.ndarray]:
    """Largest |Z - Z_exp| / Z_exp over the data with t_min <= T <= 3, the simulated clock moved
    by ``shift`` (its T + shift read against the data's T); also the per-point errors."""
    T_ref, Z_ref = reference()
    sel = (T_ref > 0) & (T_ref >= t_min - 1e-9) & (T_ref <= T_MAX)
    rel = (np.interp(T_ref[sel] - shift, T, Z) - Z_ref[sel]) / Z_ref[sel]
    return float(np.max(np.abs(rel))), rel


def clock_shift(T: np.ndarray, Z: np.ndarray) -> tuple[float, float]:
    """(shift, T_align): the shift that makes the simulated front pass Z = 1.44 when the data's does."""
    T_ref, Z_ref = reference()
    t_align = passing_time(T_ref, Z_ref, ALIGN_Z)
    return t_align - passing_time(T, Z, ALIGN_Z), t_align


def at_resolution(base, n: int):
    """The case at dp = a/n, its periodic slice across y ``across(case)`` particles wide.

    The slice is a whole number of dp at every resolution, so every row of particles across it
    moves alike and the width does not matter (at a/24, 9 and 10 dp give the same front). A
    slice of 0.043 m, 9.03 dp at a/12 and 18.06 at a/24, holds a gap at its seam that seeds noise
    across y and moves the front by 0.6 % (mean, a/24)."""
    case = variant(base, sph={"dp": A / n})
    lo, hi = case.domain.min[1], case.domain.max[1]
    top = lo + case.sph.dp * across(case)

    def fit(box):
        return dataclasses.replace(box, max=(box.max[0], top, box.max[2])) if box.max and box.max[1] == hi else box

    return variant(case, domain={"max": (case.domain.max[0], top, case.domain.max[2])},
                   fluid=[fit(b) for b in case.fluid], walls=[fit(w) for w in case.walls],
                   probes=[dataclasses.replace(p, point=(p.point[0], 0.5 * (lo + top), p.point[2]))
                           for p in case.probes])


SLICE_SUPPORTS = 3.0  #: the periodic slice's width in kernel supports (the validated geometry)


def across(case) -> int:
    """Particles across the periodic slice: three kernel supports and one dp more (10 at a
    support of 3 dp)."""
    return math.ceil(SLICE_SUPPORTS * case.sph.support / case.sph.dp * (1 - 1e-9)) + 1


def solution_change(coarse: tuple[np.ndarray, np.ndarray], fine: tuple[np.ndarray, np.ndarray]) -> float:
    """Mean |Z_fine - Z_coarse| / Z_fine over 0.2 <= T <= 3 (both clocks from the release): how
    much the simulated front itself moves when dp is refined, free of the data's scatter."""
    T = np.linspace(0.2, T_MAX, 200)
    z_fine = np.interp(T, *fine)
    return float(np.mean(np.abs(np.interp(T, *coarse) - z_fine) / z_fine))


def run_case(quick: bool, device: str, work: Path) -> CaseResult:
    cfg = QUICK if quick else FULL
    base = load(HERE / "case.toml")
    g = -base.physics.gravity[2]
    res = CaseResult()
    curves, errors = [], []
    source = "Martin & Moyce (1952), n^2 = 2, digitised"
    for n in cfg["resolutions"]:
        s = series(run(at_resolution(base, n), work, device, name=f"a_over_{n}"))
        T, Z = dimensionless(s["time"], s["front"], g)
        shift, t_align = clock_shift(T, Z)
        err, _ = front_error(T, Z, shift, t_min=t_align)
        raw, _ = front_error(T, Z)
        errors.append(err)
        curves.append((n, T, Z, shift))
        if n in cfg["checked"]:
            res.metrics.append(Metric(f"surge front, max |Z - Z_exp| / Z_exp for {t_align:.2f} <= T <= {T_MAX:g}, "
                                      f"clocks set at Z = {ALIGN_Z}, dp = a/{n}", err, 0.0, cfg["tolerance"],
                                      relative=False, kind="max", source=source))
        # The experiment's release can only delay its front: a negative shift would mean the
        # simulated surge is the slower one, which the alignment must not hide.
        res.metrics.append(Metric(f"clock shift Delta T at Z = {ALIGN_Z} (simulation ahead >= 0), dp = a/{n}",
                                  shift, 0.0, 0.0, relative=False, kind="min",
                                  source="a release that takes time delays the experiment's front"))
        res.notes.append(f"dp = a/{n}: simulated front passes Z = {ALIGN_Z} at T = {t_align - shift:.3f} "
                         f"(data {t_align:.2f}; shift {shift:.3f} = {1e3 * shift / np.sqrt(2 * g / A):.1f} ms); "
                         f"clock-set error {100 * err:.1f} %; unaligned, the largest error for T <= {T_MAX:g} "
                         f"is {100 * raw:.1f} %.")
    ns = cfg["resolutions"]
    for k in range(1, len(ns)):
        res.metrics.append(Metric(f"front error ratio e(a/{ns[k]}) / e(a/{ns[k - 1]})", errors[k] / errors[k - 1],
                                  1.0, 0.0, relative=False, kind="max", source="error must shrink when dp is halved"))
    # The discretisation error on its own (Richardson's view): the change of the simulated front
    # between successive resolutions must shrink too.
    changes = [solution_change(curves[k - 1][1:3], curves[k][1:3]) for k in range(1, len(ns))]
    for k, c in enumerate(changes, start=1):
        res.notes.append(f"the simulated front moves by {100 * c:.1f} % (mean, 0.2 <= T <= {T_MAX:g}) "
                         f"from a/{ns[k - 1]} to a/{ns[k]}")
    for k in range(1, len(changes)):
        res.metrics.append(Metric(f"front change ratio |Z(a/{ns[k + 1]}) - Z(a/{ns[k]})| / "
                                  f"|Z(a/{ns[k]}) - Z(a/{ns[k - 1]})|", changes[k] / changes[k - 1], 1.0, 0.0,
                                  relative=False, kind="max", source="the solution converges as dp is halved"))
    T_ref, Z_ref = reference()
    plt = figure()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for n, T, Z, shift in curves:
        axes[0].plot(T, Z, label=f"sphdem, dp = a/{n}")
        axes[1].plot(T + shift, Z, label=f"sphdem, dp = a/{n}, T + {shift:.2f}")
    for ax, title in zip(axes, ("clocks from the release", f"clocks set at Z = {ALIGN_Z}")):
        ax.plot(T_ref, Z_ref, "ko", label="Martin & Moyce (1952)")
        ax.set(xlabel="T = t sqrt(2g/a)", xlim=(0, 3.2), ylim=(1, 4), title=title)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("Z = x/a")
    png = work / "dambreak_front.png"
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)
    res.plots.append(("surge front versus Martin & Moyce", png))
    return res


CASE = ValidationCase("dambreak", "3D dam break: surge front vs Martin & Moyce (1952)", run_case)
