"""Helpers shared by validation cases: run a case file (or a variant of it) and read its series."""
from __future__ import annotations

import dataclasses
import functools
import inspect
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from sphdem.case import Case, load
from sphdem.runner import run_case


def variant(case: Case, **sections) -> Case:
    """A copy of ``case`` with fields of its sections replaced: variant(c, sph={"dp": 0.01})."""
    changes = {}
    for name, fields in sections.items():
        current = getattr(case, name)
        changes[name] = dataclasses.replace(current, **fields) if isinstance(fields, dict) else fields
    return dataclasses.replace(case, **changes)


_shared: list | None = None  # (function, arguments, result) of the runs made while sharing() is on
reused: list[str] = []  #: names of the measurements returned from an earlier run, in call order


@contextmanager
def sharing():
    """Within this block a run repeated with equal arguments returns the first run's result.

    A full `sphdem validate` measures the Warp DEM side of the packed, free and submerged beds in
    their own cases and again in coupled_engines. The runs are deterministic, so the repeat is the
    first run, and sharing it saves that run's time. Arguments are equal
    when the case's fields, the device and the other parameters are; the work folder is not
    compared. Outside the block (tests, single calls) every call runs.
    """
    global _shared
    before, _shared = _shared, [] if _shared is None else _shared
    try:
        yield
    finally:
        _shared = before


def shareable(*unshared: str):
    """Make a measurement reusable under sharing(); `unshared` names the arguments (work folders,
    run names) that may differ between calls whose results are the same."""

    def wrap(fn):
        signature = inspect.signature(fn)

        @functools.wraps(fn)
        def measured(*args, **kwargs):
            if _shared is None:
                return fn(*args, **kwargs)
            bound = signature.bind(*args, **kwargs)
            bound.apply_defaults()
            key = {n: v for n, v in bound.arguments.items() if n not in unshared}
            for f, k, result in _shared:
                if f is fn and k == key:
                    reused.append(fn.__qualname__)
                    return result
            result = fn(*args, **kwargs)
            _shared.append((fn, key, result))
            return result

        return measured

    return wrap


@shareable("work_dir", "name")
def run(case: Case | str | Path, work_dir: Path, device: str, name: str = "run") -> Path:
    """Run ``case`` into work_dir/name quietly and return that folder."""
    if not isinstance(case, Case):
        case = load(case)
    out = Path(work_dir) / name
    run_case(case, device, out, force=True, quiet=True)
    return out


def series(out_dir: Path) -> dict[str, np.ndarray]:
    """probes.csv of a run as columns."""
    import csv

    with open(Path(out_dir) / "probes.csv", newline="") as f:
        rows = list(csv.reader(f))
    data = np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
    return {name: data[:, i] for i, name in enumerate(rows[0])}


def figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
