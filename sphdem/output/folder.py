"""The output folder of a run: is it usable, does it hold a run, what does it keep.

A folder *holds a run* when it has a frame file, a checkpoint or a ``run.json``: that is the
output a later run must not overwrite unless asked to (``--force``). What a run refused at
start-up leaves (``case.toml``, the engine's ``dem/`` folder with its log, an empty
``frames/``) is not a run: the corrected rerun clears it and starts. Anything else in the
folder is someone's own files, never deleted without ``--force``.
"""
from __future__ import annotations

import json
import shutil
import tempfile
import zipfile
from pathlib import Path

import h5py
import numpy as np

from sphdem.errors import InputError

from .checkpoint import NAME as CHECKPOINT

#: what a run writes into its folder (and the temporary names it writes them under first)
RUN_ENTRIES = ("case.toml", "dem", "frames", "frames.xdmf", "probes.csv", "run.json", CHECKPOINT)


def _ours(name: str) -> bool:
    base = name[:-len(".tmp")] if name.endswith(".tmp") else name
    return base in RUN_ENTRIES or (base.startswith("frames_") and base.endswith(".xdmf"))


def frame_files(out_dir: Path) -> list[Path]:
    folder = Path(out_dir) / "frames"
    return sorted(folder.glob("frame_*.h5")) if folder.is_dir() else []


def holds_run(out_dir: Path) -> bool:
    """Whether the folder holds a run's results (a frame, a checkpoint or run.json)."""
    out = Path(out_dir)
    return bool(frame_files(out)) or (out / CHECKPOINT).exists() or (out / "run.json").exists()


def check_writable(out_dir: Path, must_exist: bool = False) -> None:
    """Raise InputError (naming the path and the reason) unless ``out_dir`` is, or can be made, a
    folder this process may write into. Creates the folder when it does not exist."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: {out} is a file, not a folder")
    if must_exist and not out.is_dir():
        raise InputError(f"--resume: {out} does not exist: there is no run to continue there")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"--out: {out}: {parent} is a file, not a folder")
            break
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as e:
        raise InputError(f"--out: {out}: cannot write there ({e.strerror or e})") from None


def clear_for_new_run(out_dir: Path, force: bool) -> None:
    """Empty the folder for a fresh run: leftovers of a run refused at start-up go; a run or
    foreign files stay unless ``force``."""
    out = Path(out_dir)
    entries = sorted(p.name for p in out.iterdir())
    if not entries:
        return
    foreign = [n for n in entries if not _ours(n)]
    if not force:
        if holds_run(out):
            raise InputError(f"--out: {out} already holds a run ({kept(out)}); use --resume to continue it, "
                             "--force to overwrite it, or another --out folder")
        if foreign:
            shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
            raise InputError(f"--out: {out} already holds output that is not a run of sphdem ({shown}); "
                             "use another --out folder, or --force to delete it")
    for name in entries:
        path = out / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()


def kept(out_dir: Path) -> str:
    """What the folder holds of a run, read from disk: frames (up to which time) and checkpoint."""
    out = Path(out_dir)
    frames = frame_files(out)
    parts = [f"{len(frames)} frame(s)" + (f" up to t = {_frame_time(frames[-1])}" if frames else "")]
    t = checkpoint_time(out)
    parts.append(f"{CHECKPOINT} at t = {t:.6g} s" if t is not None else f"no {CHECKPOINT}")
    return ", ".join(parts)


def _frame_time(path: Path) -> str:
    try:
        with h5py.File(path, "r") as f:
            return f"{float(f.attrs['time']):.6g} s"
    except (OSError, KeyError):
        return "? s (its last file is unreadable)"


def checkpoint_time(out_dir: Path) -> float | None:
    """The simulated time of the folder's checkpoint (only its small record is read), or None."""
    try:
        with zipfile.ZipFile(Path(out_dir) / CHECKPOINT) as z:
            with z.open("__meta__.npy") as f:
                meta = json.loads(bytes(np.lib.format.read_array(f)).decode())
        return float(meta["time"])
    except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile):
        return None
