"""``sphdem bench TARGET``: performance figures printed as a table (never timed tests).

Each target is a module of :mod:`sphdem.benches` with ``add_arguments(parser)`` and ``main(args)``.
"""
from __future__ import annotations

import importlib
import importlib.util

TARGETS = {
    "sph": ("sphdem.benches.sph", "SPH step at 1 M and 4 M particles (GPUSPH DamBreak3D)"),
    "liggghts": ("sphdem.benches.liggghts", "LIGGGHTS exchange round trip and particle-steps/s"),
    "dem": ("sphdem.benches.dem", "Warp DEM particle-steps/s beside LIGGGHTS"),
    "coupled": ("sphdem.benches.coupled", "SPH step alone vs coupled step"),
    "overflow": ("sphdem.benches.overflow", "wall time per simulated second of the overflow case"),
}


def add_arguments(parser):
    sub = parser.add_subparsers(dest="target", metavar="TARGET", required=True)
    for name, (module, help_) in TARGETS.items():
        if _find(module) is None:
            continue  # a target whose module this checkout does not have yet
        p = sub.add_parser(name, help=help_, description=help_)
        p.set_defaults(_target_module=module)
        importlib.import_module(module).add_arguments(p)


def _find(module: str):
    try:
        return importlib.util.find_spec(module)
    except ModuleNotFoundError:  # a parent package is missing
        return None


def main(args) -> int:
    return importlib.import_module(args._target_module).main(args)
