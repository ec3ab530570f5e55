"""Warp device names on the command line: ``cpu``, ``cuda`` (the default CUDA device) or ``cuda:N``."""
from __future__ import annotations

import argparse
import re


def default_device() -> str:
    import warp as wp

    return "cuda" if wp.is_cuda_available() else "cpu"


def device_arg(text: str) -> str:
    """An argparse ``type``: the name if this machine has that device, else one message (exit 2)."""
    m = re.fullmatch(r"cpu|cuda(?::(\d+))?", text)
    if m is None:
        raise argparse.ArgumentTypeError(f"{text!r}: not a device (choose cpu, cuda or cuda:N)")
    if text == "cpu":
        return text
    import warp as wp

    count = wp.get_cuda_device_count()
    index = int(m.group(1) or 0)
    if count == 0:
        raise argparse.ArgumentTypeError(f"{text!r}: no CUDA device is available on this machine")
    if index >= count:
        have = ", ".join(f"cuda:{i}" for i in range(count))
        raise argparse.ArgumentTypeError(f"{text!r}: this machine's CUDA devices are {have}")
    return text
