"""``[dem.warp_dem]``: options only the Warp DEM engine reads (its entry in dem_engine.ENGINE_OPTIONS)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from sphdem.schema import in_range, key


@dataclass(frozen=True, kw_only=True)
class WarpDemOptions:
    """Warp DEM-only options (ignored by other engines)."""

    summary = "Warp DEM-only options"  # its row in the [dem] table of the case-file reference

    skin: float = key(0.2, doc="neighbour-list skin as a fraction of the largest diameter",
                      check=in_range(0.0, 2.0))
    tangential_limit: Literal["spring", "total"] = key(
        "spring", doc="what the Coulomb limit mu abs(Fn) caps: the tangential spring force, with the dashpot "
        "added on top (LIGGGHTS tangential history), or spring plus dashpot (LAMMPS gran/hooke/history)")
    bonded_damping_mass: Literal["stone", "sphere"] = key(
        "stone", doc="mass m_eff takes for a member of a bonded stone when its contact dashpot is derived "
        "from the restitution: the whole stone's (as a clump's, so e is the stone's restitution) or the "
        "member sphere's own")
    cuda_graphs: bool = key(True, doc="on CUDA, replay each half step as a captured CUDA graph "
                            "(fewer launches; off = plain kernel launches)")
