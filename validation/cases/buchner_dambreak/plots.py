"""Figures of the Buchner dam break: P1 pressure against the experiment, surge front and run-up."""
from __future__ import annotations

from pathlib import Path

from ...runs import figure


def plot_pressure(runs: dict, reference, work: Path) -> Path:
    """One panel per boundary: p / (rho g H) at P1 at each dp, with the experiment."""
    plt = figure()
    boundaries = sorted({b for _, b in runs}, reverse=True)
    fig, axes = plt.subplots(1, len(boundaries), figsize=(5.5 * len(boundaries), 3.6), sharey=True)
    for ax, b in zip(list(axes) if len(boundaries) > 1 else [axes], boundaries):
        ax.plot(*reference, "k.", ms=4, label="Buchner (2002)")
        for (n, bb), r in sorted(runs.items()):
            if bb == b:
                ax.plot(r["T"], r["P"], lw=1, label=f"SPH, dp = H/{n}")
        ax.set(title=f"boundary = {b}", xlabel="T = t sqrt(g/H)", xlim=(1.5, max(r["T"][-1] for r in runs.values())),
               ylim=(-0.2, 2.0))
        ax.legend(fontsize=8)
    (axes[0] if len(boundaries) > 1 else axes).set_ylabel("p / (rho g H) at P1")
    fig.tight_layout()
    png = Path(work) / "buchner_pressure.png"
    fig.savefig(png, dpi=90)
    plt.close(fig)
    return png


def plot_surge(runs: dict, work: Path) -> Path:
    """Surge front x/H and the water's height at the wall /H against T."""
    plt = figure()
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
    for (n, b), r in sorted(runs.items()):
        ax[0].plot(r["T"], r["front"], lw=1, label=f"{b}, H/{n}")
        ax[1].plot(r["T"], r["runup"], lw=1, label=f"{b}, H/{n}")
    ax[0].set(xlabel="T = t sqrt(g/H)", ylabel="surge front x / H")
    ax[1].set(xlabel="T = t sqrt(g/H)", ylabel="water height at the wall / H")
    ax[0].legend(fontsize=8)
    fig.tight_layout()
    png = Path(work) / "buchner_surge.png"
    fig.savefig(png, dpi=90)
    plt.close(fig)
    return png
