"""Checkpoints: the whole state in one .npz, replaced atomically, with the case that made it.

The record of the case is its full TOML as :func:`sphdem.schema.dumps` writes it (every key,
defaults included, file names absolute) and that text's SHA-256: a resume compares it with
the case it is given and refuses a different one, naming the keys that differ. Only the run
length and the output cadence (:func:`may_change_on_resume`) may change between the two.
"""
from __future__ import annotations

import hashlib
import json
import os
import tomllib
import zipfile
from pathlib import Path

import numpy as np

from sphdem.errors import InputError
from sphdem.schema import dumps

NAME = "checkpoint.npz"


def save_checkpoint(out_dir: str | Path, arrays: dict[str, np.ndarray], meta: dict) -> Path:
    """Write ``arrays`` and the JSON-able ``meta`` to out_dir/checkpoint.npz (atomic rename)."""
    out = Path(out_dir)
    tmp = out / (NAME + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, __meta__=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)
    os.replace(tmp, out / NAME)
    return out / NAME


def load_checkpoint(out_dir: str | Path) -> tuple[dict[str, np.ndarray], dict] | None:
    """(arrays, meta) of out_dir's checkpoint, or None if there is none; InputError naming the
    file if it cannot be read whole (garbage, truncated, not a checkpoint)."""
    path = Path(out_dir) / NAME
    if not path.exists():
        return None
    if path.is_file() and not zipfile.is_zipfile(path):
        raise _unreadable(path, "not an .npz archive: truncated, or not a checkpoint")
    try:
        with np.load(path, allow_pickle=False) as z:
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise ValueError("an .npy array, not an .npz archive")
            if "__meta__" not in z.files:
                raise ValueError("it holds no __meta__ record")
            meta = json.loads(bytes(z["__meta__"]).decode())
            arrays = {k: z[k] for k in z.files if k != "__meta__"}  # reads (and CRC-checks) every member
        if not isinstance(meta, dict) or not isinstance(meta.get("simulation"), dict) or "time" not in meta:
            raise ValueError("its __meta__ record lacks the simulation state or the time")
    except AttributeError:  # np.load gave an array, which is no context manager
        raise _unreadable(path, "an .npy array, not an .npz archive") from None
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, UnicodeDecodeError) as e:
        raise _unreadable(path, f"{type(e).__name__}: {e}") from None
    return arrays, meta


def _unreadable(path: Path, reason: str) -> InputError:
    return InputError(f"--resume: {path} cannot be read ({reason}); the frames in {path.parent} are left as "
                      "they are; rerun with --force to start the run again")


# ---- the case that made a checkpoint --------------------------------------------------------

def case_record(case) -> dict:
    """What a checkpoint records of the case that wrote it: its full TOML and that text's SHA-256."""
    text = dumps(case, case.base_dir)
    return {"sha256": hashlib.sha256(text.encode()).hexdigest(), "toml": text}


def may_change_on_resume(key: str) -> bool:
    """Keys a resumed run may change: how long it runs and how often it writes output."""
    return key in ("run.end_time", "dem.end_time") or (key.startswith("output.") and key.endswith("_interval"))


def changed_keys(record: dict, case) -> list[tuple[str, object, object]]:
    """(key, value in the recorded case, value in ``case``) for every key that differs."""
    now = case_record(case)
    if now["sha256"] == record.get("sha256"):
        return []
    old, new = _flatten(tomllib.loads(record["toml"])), _flatten(tomllib.loads(now["toml"]))
    missing = object()
    return [(k, old.get(k, missing), new.get(k, missing)) for k in sorted(old.keys() | new.keys())
            if old.get(k, missing) != new.get(k, missing)]


def check_same_case(meta: dict, case, path: Path) -> list[str]:
    """Raise InputError unless the checkpoint's case is ``case`` up to the keys that may change on
    resume; returns those changed keys. A checkpoint without a record gives ["(no record)"]."""
    record = meta.get("case")
    if not isinstance(record, dict) or "toml" not in record:
        return ["(no record)"]
    changes = changed_keys(record, case)
    refused = [c for c in changes if not may_change_on_resume(c[0])]
    if refused:
        shown = "; ".join(f"{k}: {_show(a)} there, {_show(b)} here" for k, a, b in refused[:5])
        more = f" and {len(refused) - 5} more key(s)" if len(refused) > 5 else ""
        raise InputError(f"--resume: the case differs from the one that wrote {path} ({shown}{more}); a resumed "
                         "run may change only run.end_time, dem.end_time and output.*_interval: run the changed "
                         "case into another --out folder, or overwrite this run with --force")
    return [k for k, _, _ in changes]


def _flatten(table: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in table.items():
        path = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, f"{path}."))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for i, x in enumerate(v):
                out.update(_flatten(x, f"{path}[{i}]."))
        else:
            out[path] = v
    return out


def _show(v) -> str:
    if not isinstance(v, (str, int, float, bool, list)):
        return "absent"
    text = json.dumps(v) if isinstance(v, (str, list, bool)) else repr(v)
    return text if len(text) <= 60 else text[:57] + "..."
