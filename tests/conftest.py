"""Shared test fixtures: the Warp devices to run on, and the LIGGGHTS requirement."""
from __future__ import annotations

import shutil

import pytest


def _devices() -> list[str]:
    import warp as wp

    wp.config.quiet = True
    wp.init()
    return ["cpu"] + (["cuda:0"] if wp.is_cuda_available() else [])


def pytest_generate_tests(metafunc):
    # Tests taking a `device` argument run once per available Warp device (cpu always).
    if "device" in metafunc.fixturenames:
        metafunc.parametrize("device", _devices())


def liggghts_available() -> bool:
    import ctypes.util

    return shutil.which("liggghts") is not None and ctypes.util.find_library("liggghts") is not None


def _expected_seconds(item) -> float:
    mark = item.get_closest_marker("slow")
    return float(mark.kwargs.get("seconds", 60.0)) if mark else 0.0


def pytest_collection_modifyitems(config, items):
    # The longest tests first (stable otherwise): with `-n 2 --maxschedchunk 1` (make test) each worker
    # takes the next one as it finishes, the short ones fill the gaps at the end, and neither ends on a
    # long test alone (xdist's default hands each worker a chunk of 23 consecutive tests at first).
    items.sort(key=_expected_seconds, reverse=True)
    if liggghts_available():
        return
    skip = pytest.mark.skip(reason="Debian's LIGGGHTS is not installed (make test installs it)")
    for item in items:
        if "liggghts" in item.keywords:
            item.add_marker(skip)
