"""Post-processing of an overflow run: images, water levels, discharge, stone displacements.

    python -m sphdem.validation.cases.overflow.report OUT_DIR [--times 0 1.2 2.4]
    python -m sphdem.validation.cases.overflow.report PERMEABLE_OUT --compare IMPERMEABLE_OUT

writes into OUT_DIR/report/: side_tX.png and top_tX.png (water shaded by speed, stones
coloured by group), levels.png (gauges, as water-surface elevations), discharge.png
(overflow discharge per metre of breakwater from the pump's recycled mass), caisson.png (the
caisson's horizontal force, overturning moment about its harbour heel and uplift per metre,
from its force probes, beside the hydrostatic estimate from the levels off its two faces),
displacement.png (per-stone downstream displacement against initial position), profile.png
(highest stone surface along the flume, first and last frame), stones.csv (per stone) and
summary.json.
``--compare`` adds compare.png and compare.json for the two models.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .stones import crest_profile, displacement, eroded_area, frame_paths, group_summary, read_frame

#: stone colours (the groups must be told apart at a glance; change to match a photograph)
COLOURS = {"mound": "#c9a66b", "armour": "#7a1f1f"}
COLOUR_NAMES = {"mound": "ochre", "armour": "dark red"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def run_info(out_dir: Path) -> dict:
    """Case facts the report needs, from the run's own copy of its case file (case.toml)."""
    from sphdem.adapters.dem_build import build_particles
    from sphdem.case import load

    case = load(Path(out_dir) / "case.toml")
    parts = build_particles(case.dem, case.dem.engine)
    width = case.domain.max[1] - case.domain.min[1]
    if "y" not in case.domain.periodic:  # flume side walls: the width between them
        width -= 2 * (3 * case.sph.dp + 0.1)
    probes = {p.name: p for p in case.probes}
    density = case.dem.materials[0].density if case.dem.materials else 2650.0
    return {"case": case, "group_names": parts.group_names, "width": width, "probes": probes,
            "rho": case.physics.density, "rock": density}


def series(out_dir: Path) -> dict[str, np.ndarray]:
    import csv

    with open(Path(out_dir) / "probes.csv", newline="") as f:
        rows = list(csv.reader(f))
    data = np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
    return {name: data[:, i] for i, name in enumerate(rows[0])}


def discharge(t: np.ndarray, mass: np.ndarray, rho: float, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Discharge per metre width q = d(mass)/dt / rho / width (m^2/s) at interval midpoints."""
    dt = np.diff(t)
    ok = dt > 0
    q = np.diff(mass)[ok] / dt[ok] / rho / width
    return 0.5 * (t[1:] + t[:-1])[ok], q


def levels(s: dict, info: dict) -> dict[str, np.ndarray]:
    """Water-surface elevations (m above the floor) of the water_height gauges."""
    out = {}
    for name, p in info["probes"].items():
        if p.type == "water_height" and name in s:
            out[name] = s[name] + p.point[2] if name != "h_crown" else s[name]
    return out


def _stones_patches(ax, dem, names, axes=(0, 2)):
    from matplotlib.collections import EllipseCollection

    x = np.asarray(dem["position"])
    r = np.asarray(dem["radius"])
    grp = np.asarray(dem["group"])
    for gi, name in enumerate(names):
        sel = grp == gi
        if not sel.any():
            continue
        ax.add_collection(EllipseCollection(2 * r[sel], 2 * r[sel], 0.0, units="xy", offsets=x[sel][:, list(axes)],
                                            offset_transform=ax.transData, facecolors=COLOURS.get(name, "k"),
                                            edgecolors="k", linewidths=0.2, label=name, zorder=3))


def snapshot(path: Path, out: Path, info: dict, title: str = "") -> list[Path]:
    """Side view (x-z) and top view (x-y) of one frame."""
    plt = _plt()
    from matplotlib.colors import LinearSegmentedColormap

    water = LinearSegmentedColormap.from_list("water", ["#9ecae1", "#2171b5", "#08306b"])
    t, blocks = read_frame(path, ("fluid", "walls", "dem"))
    names = info["group_names"]
    lo, hi = info["case"].domain.min, info["case"].domain.max
    made = []
    for view, axes in (("side", (0, 2)), ("top", (0, 1))):
        span = [hi[k] - lo[k] for k in axes]
        fig, ax = plt.subplots(figsize=(13, max(2.5, 11.0 * span[1] / span[0] + 1.2)))
        if "walls" in blocks:
            wb = blocks["walls"]
            w = wb["position"][wb["wall"] >= 0] if "wall" in wb else wb["position"]  # not the pinned particles
            if view == "side":
                ax.scatter(w[:, 0], w[:, 2], s=2, c="0.55", marker="s", linewidths=0, zorder=1)
            else:  # blocks (caisson, downstream wall) cover what lies below them
                from matplotlib.patches import Rectangle

                for wall in info["case"].walls:
                    if wall.type == "block":
                        ax.add_patch(Rectangle((wall.min[0], wall.min[1]), wall.max[0] - wall.min[0],
                                               wall.max[1] - wall.min[1], facecolor="0.6", edgecolor="0.3",
                                               zorder=6))
        if "fluid" in blocks:
            f = blocks["fluid"]
            speed = np.linalg.norm(f["velocity"], axis=1)
            order = np.argsort(f["position"][:, 1 if view == "side" else 2])
            sc = ax.scatter(f["position"][order, axes[0]], f["position"][order, axes[1]], s=4, c=speed[order],
                            cmap=water, vmin=0, vmax=max(5.0, float(np.percentile(speed, 99)) if len(speed) else 5.0),
                            alpha=0.35 if view == "top" else 0.6, linewidths=0, zorder=2 if view == "side" else 4)
            fig.colorbar(sc, ax=ax, pad=0.01, label="water speed (m/s)")
        if "dem" in blocks:
            _stones_patches(ax, blocks["dem"], names, axes)
        ax.set_aspect("equal")
        ax.set_xlim(lo[axes[0]], hi[axes[0]])
        ax.set_ylim(lo[axes[1]], hi[axes[1]])
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)" if view == "side" else "y (m)")
        ax.set_title(f"{title} t = {t:.2f} s ({view} view; stones: " +
                     ", ".join(f"{n} {COLOUR_NAMES.get(n, '')}" for n in names) + ")", fontsize=9)
        fig.tight_layout()
        p = out / f"{view}_t{t:06.2f}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        made.append(p)
    return made


def make_report(out_dir: Path, times: list[float] | None = None) -> dict:
    """All images and numbers of one run; returns the summary (also summary.json)."""
    out_dir = Path(out_dir)
    rep = out_dir / "report"
    rep.mkdir(exist_ok=True)
    info = run_info(out_dir)
    frames = frame_paths(out_dir)
    if not frames:
        raise FileNotFoundError(f"{out_dir}: no frames")
    frame_times = [read_frame(p, ())[0] for p in frames]
    chosen = frames if not times else [frames[int(np.argmin(np.abs(np.array(frame_times) - t)))] for t in times]
    images = []
    for p in dict.fromkeys(chosen):
        images += snapshot(p, rep, info, info["case"].case.name)
    t0, first = read_frame(frames[0])
    t1, last = read_frame(frames[-1])
    disp = displacement(first["dem"], last["dem"], info["rock"])
    summary = {"case": info["case"].case.name, "t_first": t0, "t_last": t1,
               "groups": group_summary(disp, info["group_names"])}
    _stones_csv(disp, info["group_names"], rep / "stones.csv")
    s = series(out_dir)
    summary.update(_levels_plot(s, info, rep))
    if "recycled_mass_0" in s:
        summary.update(_discharge_plot(s, info, rep))
    if "caisson_fx" in s:
        summary.update(_caisson_plot(s, info, rep))
    _displacement_plot(disp, info["group_names"], t0, t1, rep)
    summary["profile"] = _profile_plot(first["dem"], last["dem"], t0, t1, rep)
    summary["images"] = [p.name for p in images]
    (rep / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _levels_plot(s: dict, info: dict, rep: Path) -> dict:
    """levels.png (gauge water levels against time); returns their final and second-half mean values."""
    plt = _plt()
    lv = levels(s, info)
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, v in lv.items():
        ax.plot(s["time"], v, label=name + (" (depth on the crown)" if name == "h_crown" else ""))
    ax.set(xlabel="t (s)", ylabel="water surface above the floor (m)", title="water levels")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(rep / "levels.png", dpi=110)
    plt.close(fig)
    return {"levels_final": {k: float(v[-1]) for k, v in lv.items()},
            "levels_mean_second_half": {k: float(np.mean(v[len(v) // 2:])) for k, v in lv.items()}}


def _discharge_plot(s: dict, info: dict, rep: Path) -> dict:
    """discharge.png (overflow discharge from the pump's recycled mass); returns the recycled
    volume per width (m^2) and the second-half mean discharge (m^2/s)."""
    plt = _plt()
    tq, q = discharge(s["time"], s["recycled_mass_0"], info["rho"], info["width"])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(tq, q)
    ax.set(xlabel="t (s)", ylabel="q (m$^2$/s per m)", title="overflow discharge over the downstream wall (pump)")
    fig.tight_layout()
    fig.savefig(rep / "discharge.png", dpi=110)
    plt.close(fig)
    return {"recycled_volume_per_width": float(s["recycled_mass_0"][-1] / info["rho"] / info["width"]),
            "discharge_mean_second_half": float(np.mean(q[len(q) // 2:])) if len(q) else 0.0}


def _displacement_plot(disp, names, t0: float, t1: float, rep: Path) -> None:
    """displacement.png: each stone's downstream displacement against its initial x."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for gi, name in enumerate(names):
        sel = disp.of_group(gi)
        ax.scatter(disp.before.com[sel, 0], disp.d[sel, 0], s=6, c=COLOURS.get(name, "k"), label=name)
    ax.axhline(0, c="k", lw=0.5)
    ax.set(xlabel="initial x of the stone (m)", ylabel="downstream displacement (m)",
           title=f"stone displacement, t = {t0:.2f} -> {t1:.2f} s")
    ax.legend()
    fig.tight_layout()
    fig.savefig(rep / "displacement.png", dpi=110)
    plt.close(fig)


def _profile_plot(dem0: dict, dem1: dict, t0: float, t1: float, rep: Path) -> dict:
    """profile.png: the highest stone surface along the flume at t0 and t1; returns the eroded
    and deposited areas (m^2) between them."""
    plt = _plt()
    edges, p0, p1 = profiles(dem0, dem1)
    lost, gained = eroded_area(p0, p1, edges[1] - edges[0])
    fig, ax = plt.subplots(figsize=(8, 3.5))
    mid = 0.5 * (edges[1:] + edges[:-1])
    ax.plot(mid, p0, "k-", label=f"t = {t0:.2f} s")
    ax.plot(mid, p1, "r-", label=f"t = {t1:.2f} s")
    ax.set(xlabel="x (m)", ylabel="highest stone surface (m)", title="mound and armour profile")
    ax.legend()
    fig.tight_layout()
    fig.savefig(rep / "profile.png", dpi=110)
    plt.close(fig)
    return {"eroded_area": lost, "deposited_area": gained}


def profiles(dem0: dict, dem1: dict, dx: float = 0.5):
    x = np.concatenate([dem0["position"][:, 0], dem1["position"][:, 0]])
    edges = np.arange(np.floor(x.min()) - dx, np.ceil(x.max()) + 2 * dx, dx)
    return edges, crest_profile(dem0, edges), crest_profile(dem1, edges)


def _stones_csv(disp, names, path: Path) -> None:
    b, a, d = disp.before, disp.after, disp.d
    lines = ["stone,group,mass_kg,diameter_m,x0,y0,z0,x1,y1,z1,dx,dy,dz,distance"]
    for i in range(b.n):
        g = names[b.group[i]] if b.group[i] < len(names) else str(b.group[i])
        row = [*b.com[i], *a.com[i], *d[i], float(np.linalg.norm(d[i]))]
        lines.append(f"{b.body[i]},{g},{b.mass[i]:.1f},{b.diameter[i]:.4f}," + ",".join(f"{v:.5f}" for v in row))
    path.write_text("\n".join(lines) + "\n")


def compare(perm_dir: Path, imp_dir: Path, out: Path | None = None) -> dict:
    """The two models side by side: per-group numbers and both eroded profiles."""
    out = Path(out or Path(perm_dir) / "report")
    out.mkdir(parents=True, exist_ok=True)
    result = {}
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for label, d in (("permeable", perm_dir), ("impermeable", imp_dir)):
        info = run_info(d)
        frames = frame_paths(d)
        t0, first = read_frame(frames[0])
        t1, last = read_frame(frames[-1])
        disp = displacement(first["dem"], last["dem"], info["rock"])
        edges, p0, p1 = profiles(first["dem"], last["dem"])
        lost, gained = eroded_area(p0, p1, edges[1] - edges[0])
        result[label] = {"t_last": t1, "groups": group_summary(disp, info["group_names"]),
                         "eroded_area": lost, "deposited_area": gained}
        mid = 0.5 * (edges[1:] + edges[:-1])
        if label == "permeable":
            ax.plot(mid, p0, "k-", lw=1, label="initial")
        ax.plot(mid, p1, "-" if label == "permeable" else "--", label=f"{label}, t = {t1:.2f} s")
    ax.set(xlabel="x (m)", ylabel="highest stone surface (m)", title="eroded profile: permeable vs impermeable")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "compare.png", dpi=110)
    plt.close(fig)
    (out / "compare.json").write_text(json.dumps(result, indent=2))
    return result


# ---- the caisson: force, moment and uplift beside the hydrostatic (Goda-type) estimate ----------------

def _simpson(f, a: float, b: float) -> np.ndarray:
    """Integral of f over [a, b]; exact for the quadratics integrated here (a, b may be arrays)."""
    return (b - a) / 6.0 * (f(a) + 4.0 * f(0.5 * (a + b)) + f(b))


def face_load(level: np.ndarray, z_base: float, z_top: float, z_ref: float, rho_g: float):
    """Hydrostatic force (N/m) of water standing at ``level`` on a vertical face from z_base to
    z_top, and its moment (N m/m) about the height z_ref (force times lever z - z_ref)."""
    level = np.asarray(level, dtype=float)
    top = np.clip(level, z_base, z_top)
    force = _simpson(lambda z: rho_g * (level - z), z_base, top)
    moment = _simpson(lambda z: rho_g * (level - z) * (z - z_ref), z_base, top)
    return force, moment


def caisson_estimate(sea: np.ndarray, harbour: np.ndarray, box, ref, rho_g: float) -> dict[str, np.ndarray]:
    """Hydrostatic (Goda-type) load per metre on a caisson [x0, x1] x [z_base, z_top] (``box`` =
    (x0, x1, z_base, z_top)) from the water levels off its seaward and harbour faces: each face's
    hydrostatic pressure up to the crown, and an uplift under the base linear from the seaward
    base pressure to the harbour one. Moments about ``ref`` = (x, z) (M_y = r_z F_x - r_x F_z, so
    > 0 tips the caisson landward about its harbour heel). Dynamic pressures and the overflow's
    weight on the crown are left out."""
    x0, x1, zb, zc = box
    xr, zr = ref
    f_sea, m_sea = face_load(sea, zb, zc, zr, rho_g)
    f_hb, m_hb = face_load(harbour, zb, zc, zr, rho_g)
    p0, p1 = rho_g * np.maximum(np.asarray(sea) - zb, 0.0), rho_g * np.maximum(np.asarray(harbour) - zb, 0.0)
    uplift = 0.5 * (p0 + p1) * (x1 - x0)

    def lever_times_uplift(x):  # the uplift pressure at x, linear between the toe and the heel
        return -(x - xr) * (p0 + (p1 - p0) * (x - x0) / (x1 - x0))

    m_up = _simpson(lever_times_uplift, x0, x1)
    return {"force_x": f_sea - f_hb, "moment_y": m_sea - m_hb + m_up, "uplift": uplift}


def caisson_loads(s: dict, info: dict) -> dict:
    """The caisson's probes per metre of breakwater against time (N/m, N m/m), the estimate from
    the levels off its faces, and the levels themselves (m)."""
    case, w = info["case"], info["width"]
    pr = info["probes"]
    wall = next(x for x in case.walls if x.name == pr["caisson"].wall)
    lv = levels(s, info)
    ref = pr["caisson"].point
    est = caisson_estimate(lv["h_caisson_sea"], lv["h_caisson_harbour"],
                           (wall.min[0], wall.max[0], wall.min[2], wall.max[2]), (ref[0], ref[2]),
                           info["rho"] * -case.physics.gravity[2])
    probe = {"force_x": s["caisson_fx"] / w, "moment_y": s["caisson_my"] / w, "force_z": s["caisson_fz"] / w}
    if "caisson_base_fz" in s:
        probe["uplift"] = s["caisson_base_fz"] / w
    return {"probe": probe, "estimate": est, "sea": lv["h_caisson_sea"], "harbour": lv["h_caisson_harbour"]}


def _caisson_plot(s: dict, info: dict, rep: Path) -> dict:
    """caisson.png (force, overturning moment, uplift per metre against time, each beside its
    hydrostatic estimate); returns their final and second-half mean values."""
    plt = _plt()
    loads = caisson_loads(s, info)
    rows = [("force_x", "horizontal force (kN/m)", 1e-3),
            ("moment_y", "overturning moment\nabout the heel (kN m/m)", 1e-3),
            ("uplift", "uplift on the base (kN/m)", 1e-3)]
    rows = [r for r in rows if r[0] in loads["probe"]]
    fig, axes = plt.subplots(len(rows), 1, figsize=(7, 2.4 * len(rows)), sharex=True)
    out = {"levels": {"sea_final": float(loads["sea"][-1]), "harbour_final": float(loads["harbour"][-1])}}
    for ax, (key, label, scale) in zip(np.atleast_1d(axes), rows):
        got, est = loads["probe"][key], loads["estimate"][key]
        ax.plot(s["time"], scale * got, label="SPH (force probe)")
        ax.plot(s["time"], scale * est, "--", label="hydrostatic estimate from the levels")
        ax.set_ylabel(label, fontsize=8)
        half = len(got) // 2
        out[key] = {"final": float(got[-1]), "estimate_final": float(est[-1]),
                    "mean_second_half": float(np.mean(got[half:])),
                    "estimate_mean_second_half": float(np.mean(est[half:]))}
    np.atleast_1d(axes)[0].legend(fontsize=7)
    np.atleast_1d(axes)[0].set_title("caisson, per metre of breakwater")
    np.atleast_1d(axes)[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(rep / "caisson.png", dpi=110)
    plt.close(fig)
    return {"caisson": out}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sphdem.validation.cases.overflow.report",
                                 description="images, levels, discharge and stone displacements of an overflow run")
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--times", type=float, nargs="*", default=None, help="image times (s); default: every frame")
    ap.add_argument("--compare", type=Path, default=None, help="run folder of the other (impermeable) model")
    args = ap.parse_args(argv)
    summary = make_report(args.out_dir, args.times)
    for name, g in summary["groups"].items():
        print(f"{name}: {g['stones']} stones, {100 * g['fraction_moved']:.1f} % moved > 1 diameter "
              f"({g['diameter']:.2f} m), mean downstream displacement {g['mean_downstream']:.3f} m")
    for key, c in summary.get("caisson", {}).items():
        if key != "levels":
            print(f"caisson {key}: final {c['final']:.4g} per metre (hydrostatic estimate {c['estimate_final']:.4g}), "
                  f"second-half mean {c['mean_second_half']:.4g} ({c['estimate_mean_second_half']:.4g})")
    if args.compare:
        res = compare(args.out_dir, args.compare)
        for model, r in res.items():
            for name, g in r["groups"].items():
                print(f"{model:12s} {name:7s} moved > 1 D: {100 * g['fraction_moved']:5.1f} %, mean downstream "
                      f"{g['mean_downstream']:+.3f} m; eroded area {r['eroded_area']:.2f} m^2")
    print(f"report: {args.out_dir / 'report'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

