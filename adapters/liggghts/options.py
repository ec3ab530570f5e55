"""``[dem.liggghts]``: options only the LIGGGHTS engine reads (its entry in dem_engine.ENGINE_OPTIONS)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from sphdem.schema import in_range, key, positive


@dataclass(frozen=True, kw_only=True)
class LiggghtsOptions:
    """LIGGGHTS-only options (ignored by other engines)."""

    summary = "LIGGGHTS-only options"  # its row in the [dem] table of the case-file reference

    ranks: int = key(1, doc="MPI ranks LIGGGHTS runs on (mpirun -np ranks)", check=positive)
    script: str = key("", doc="a user's own LIGGGHTS input script, relative to the case file; "
                      "the adapter adds only its coupling fixes", path=True)
    skin: float = key(0.2, doc="neighbour-list skin as a fraction of the largest sphere diameter",
                      check=in_range(0.0, 2.0, lo_open=True))
    on_lost: Literal["stop", "keep"] = key(
        "stop", doc="a particle leaving the DEM box: stop the run naming it, or keep going with its row "
        "frozen at the last state and flagged lost (named once in the log)")
    timeout: float = key(120.0, doc="seconds LIGGGHTS may take to start (self-test, input, set-up)", unit="s",
                         check=positive)
