"""A case file: one TOML file describing a fluid, DEM, or coupled simulation.

``load(path)`` parses and checks the whole file and returns a :class:`Case`; every problem
is reported as a :class:`~sphdem.errors.CaseError` naming the key and the reason. The
reference of every key is ``docs/case-file.md``, generated from these declarations.
"""
from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass
from pathlib import Path

from sphdem.adapters.dem_case import Dem
from sphdem.couplers.case import Coupling, check_coupled_case
from sphdem.adapters.warp_sph.case import (Domain, FluidBox, Output, Physics, Probe, Recycling, Run, Sph,
                                           Wall)
from sphdem.errors import CaseError, InputError
from sphdem.schema import internal, key, parse


@dataclass(frozen=True, kw_only=True)
class CaseInfo:
    """Name and description of the case."""

    name: str = key("case", doc="short name used in output and reports")
    description: str = key("", doc="free text")


@dataclass(frozen=True, kw_only=True)
class Case:
    """A whole case file. Sections absent from the file are None (or empty lists)."""

    case: CaseInfo = key(CaseInfo(), doc="name and description")
    domain: Domain | None = key(None, doc="simulation box")
    physics: Physics = key(Physics(), doc="fluid properties and gravity")
    sph: Sph | None = key(None, doc="SPH discretisation and models; absent = no fluid")
    fluid: list[FluidBox] = key([], doc="fluid blocks")
    walls: list[Wall] = key([], doc="boundary-particle walls")
    recycling: list[Recycling] = key([], doc="pumps moving fluid from an outflow to an inflow box")
    probes: list[Probe] = key([], doc="measurements written to probes.csv")
    run: Run | None = key(None, doc="run length")
    output: Output = key(Output(), doc="output cadence")
    dem: Dem | None = key(None, doc="DEM side; absent = no DEM")
    coupling: Coupling | None = key(None, doc="SPH-DEM coupling; needed when both [sph] and [dem] are given")
    source: str = internal("")

    @property
    def base_dir(self) -> Path:
        """Folder of the case file: relative paths in it (STL, scripts) start here."""
        return Path(self.source).parent if self.source else Path.cwd()

    def validate(self, path):
        if self.sph is not None:
            for name in ("domain", "run"):
                if getattr(self, name) is None:
                    raise CaseError(name, "section required when [sph] is present")
            if not self.fluid:
                raise CaseError("fluid", "[sph] is present but no [[fluid]] box is given")
            _check_inside(self.domain, self.fluid, "fluid")
            for i, w in enumerate(self.walls):
                if w.type == "tank":
                    t = _wall_thickness(self)
                    lo = [t * (f"-{a}" not in w.open) for a in "xyz"]
                    hi = [t * (f"+{a}" not in w.open) for a in "xyz"]
                    _check_inside(self.domain, [w], f"walls[{i}]", margin=(lo, hi))
                elif w.type == "block":
                    _check_inside(self.domain, [w], f"walls[{i}]")
            for i, pr in enumerate(self.probes):
                if not all(self.domain.min[k] <= pr.point[k] <= self.domain.max[k] for k in range(3)):
                    raise CaseError(f"probes[{i}].point", f"{pr.point} lies outside the domain")
            names = [p.name for p in self.probes]
            for i, n in enumerate(names):
                if n in names[:i]:
                    raise CaseError(f"probes[{i}].name", f"probe name {n!r} used twice")
            from sphdem.adapters.warp_sph.parameters import derive

            derive(self)  # raises CaseError for a fixed dt above the stability limit, etc.
        elif self.dem is None:
            raise CaseError("sph", "the case has neither [sph] (fluid) nor [dem] (particles)")
        if self.dem is not None and self.sph is None and self.dem.end_time <= 0 and self.run is None:
            raise CaseError("dem.end_time", "a DEM-only case needs dem.end_time > 0 or [run].end_time")
        if self.sph is not None and self.dem is not None and self.dem.engine != "none":
            check_coupled_case(self)


def _wall_thickness(case: Case) -> float:
    from sphdem.adapters.warp_sph.parameters import wall_layers

    return wall_layers(case.sph) * case.sph.dp


def _check_inside(domain: Domain, boxes, path: str, margin=((0.0,) * 3, (0.0,) * 3)) -> None:
    """Each box (grown by margin = (below, above) per axis) must lie inside the domain."""
    tol = 1e-9 * max(abs(c) for c in domain.max + domain.min) + 1e-12
    for i, b in enumerate(boxes):
        for k, c in enumerate("xyz"):
            lo, hi = b.min[k] - margin[0][k], b.max[k] + margin[1][k]
            if lo < domain.min[k] - tol or hi > domain.max[k] + tol:
                what = f"{path}[{i}]" if path == "fluid" else path
                extra = " (with its wall layers)" if margin[0][k] or margin[1][k] else ""
                raise CaseError(f"{what}.max" if hi > domain.max[k] + tol else f"{what}.min",
                                f"{c} from {lo:g} to {hi:g} m{extra} reaches outside the domain "
                                f"[{domain.min[k]:g}, {domain.max[k]:g}] m")


def loads(text: str, source: str = "<string>") -> Case:
    """Parse case-file text; ``source`` names the file in messages and anchors relative paths.
    A byte-order mark at the start (as Windows editors write UTF-8) is skipped."""
    try:
        table = tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{source}: not valid TOML: {e}") from None
    try:
        case = parse(Case, table)
    except CaseError as e:
        raise e.with_source(source) from None
    return dataclasses.replace(case, source=source)


def load(path: str | Path) -> Case:
    """Read and check the case file at ``path``."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{p}: case file not found") from None
    except UnicodeDecodeError as e:
        raise InputError(f"{p}: not UTF-8 text (byte {e.start} is 0x{e.object[e.start]:02x}); "
                         "save the case file as UTF-8") from None
    except OSError as e:
        raise InputError(f"{p}: cannot read case file ({e.__class__.__name__}: {e.strerror or e})") from None
    return loads(text, str(p))
