"""The one small interface through which the coupler talks to any DEM engine.

Particles in, forces out, step. Every array is in **id order** for the whole run: row i
is always the particle with id ``ids[i]``, whatever the engine does internally (LIGGGHTS
sorts and migrates atoms; Warp DEM re-sorts by cell). Device arrays live on the
coupler's Warp device; SI units throughout.

Engines are chosen by name (``[dem].engine``) through :func:`make_engine`; ``"none"``
is a null engine with no particles, a test double for fluid-only runs of the coupler.
"""
from __future__ import annotations

import abc
import importlib
from pathlib import Path
from typing import Any

import numpy as np


class DemEngine(abc.ABC):
    """A DEM engine as the coupler sees it.

    Lifetime: construct (builds and starts the engine), then any number of
    ``set_external`` / ``step`` rounds, then ``close`` (also via ``with``).
    """

    #: engine name as written in the case file
    name: str = ""
    #: True if step_begin returns before the steps are done (overlap is worth it)
    runs_concurrently: bool = False

    #: id of each row, int64, shape (n,)
    ids: np.ndarray
    #: body-group index of each row (into ``group_names``), int32, shape (n,)
    group: np.ndarray
    #: names of the body groups ([dem.spheres].group, [dem.bodies].group)
    group_names: list[str]
    #: stone index of each row, -1 for loose spheres, int32, shape (n,)
    body: np.ndarray

    @property
    @abc.abstractmethod
    def n(self) -> int:
        """Number of particles (rows)."""

    @property
    @abc.abstractmethod
    def dt(self) -> float:
        """DEM time step, s."""

    @property
    @abc.abstractmethod
    def time(self) -> float:
        """Simulated time reached, s."""

    @abc.abstractmethod
    def radii(self):
        """Sphere radii, m: wp.array(dtype=float32), shape (n,)."""

    @abc.abstractmethod
    def volumes(self):
        """Volume of each sphere on its own (4/3 pi r^3), m^3: wp.array(dtype=float32), shape (n,)."""

    @abc.abstractmethod
    def positions(self):
        """Sphere centres now, m: wp.array(dtype=wp.vec3), shape (n,)."""

    @abc.abstractmethod
    def velocities(self):
        """Sphere centre velocities now, m/s: wp.array(dtype=wp.vec3), shape (n,)."""

    @abc.abstractmethod
    def angular_velocities(self):
        """Angular velocities now, rad/s: wp.array(dtype=wp.vec3), shape (n,)."""

    @abc.abstractmethod
    def set_external(self, forces, torques=None) -> None:
        """External force (N) and torque (N m) on each sphere, wp.array(dtype=wp.vec3) shape (n,).

        They act, in addition to contacts and gravity, in every following step until the
        next call; ``torques=None`` means zero torque.
        """

    @abc.abstractmethod
    def step(self, n: int = 1) -> None:
        """Advance ``n`` DEM steps of ``dt``."""

    def step_begin(self, n: int = 1) -> None:
        """Start advancing ``n`` steps; :meth:`step_end` waits for them.

        Engines in another process (LIGGGHTS) return at once, so the caller can do other work
        (the next SPH step) meanwhile; in-process engines simply step here.
        """
        self.step(n)

    def step_end(self) -> None:
        """Wait until the steps started by :meth:`step_begin` are done."""

    @abc.abstractmethod
    def frame_fields(self) -> dict[str, np.ndarray]:
        """Per-particle host arrays for output frames (at least position, velocity, radius, id, group)."""

    def save_state(self) -> dict[str, Any]:
        """Everything needed to continue bit-for-bit (checkpoint); numpy arrays and scalars."""
        raise NotImplementedError(f"the {self.name} engine cannot write checkpoints")

    def load_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`save_state` returned."""
        raise NotImplementedError(f"the {self.name} engine cannot resume from checkpoints")

    def close(self) -> None:
        """Release the engine (child processes, shared memory, device memory)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


#: engine name -> "module:Class", imported only when chosen
ENGINES = {
    "none": "sphdem.adapters.dem_engine:NullDem",
    "warp_dem": "sphdem.adapters.warp_dem.engine:WarpDem",
    "liggghts": "sphdem.adapters.liggghts.engine:LiggghtsDem",
}


#: engine name -> "module:Class" of the engine's own case-file section ``[dem.<name>]``, a frozen
#: dataclass of schema keys; an engine without options has no entry. The options modules hold no
#: engine code, so reading a case imports all of them (every section may appear in a case file).
#: The class's ``summary`` is its row in the ``[dem]`` table of docs/case-file.md.
ENGINE_OPTIONS = {
    "liggghts": "sphdem.adapters.liggghts.options:LiggghtsOptions",
    "warp_dem": "sphdem.adapters.warp_dem.options:WarpDemOptions",
}


def _imported(target: str):
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)


def engine_class(name: str) -> type[DemEngine]:
    """The class of the engine ``name`` (a key of ENGINES)."""
    return _imported(ENGINES[name])


def engine_names() -> tuple[str, ...]:
    """The engines a case may name in ``[dem].engine``."""
    return tuple(ENGINES)


def engine_option_classes() -> dict[str, type]:
    """Each engine's options section class, by engine name (ENGINE_OPTIONS imported)."""
    return {name: _imported(target) for name, target in ENGINE_OPTIONS.items()}


def make_engine(name: str, case, device: str, work_dir: Path) -> DemEngine:
    """Build the engine ``name`` for ``case`` (a :class:`sphdem.case.Case`) on ``device``."""
    return engine_class(name)(case, device, work_dir)


class NullDem(DemEngine):
    """No particles: every array is empty and stepping only advances time."""

    name = "none"

    def __init__(self, case=None, device: str = "cpu", work_dir: Path | None = None):
        import warp as wp

        self._wp = wp
        self._device = device
        self._dt = case.dem.dt if case is not None and case.dem is not None else 1.0
        self._time = 0.0
        self.ids = np.zeros(0, dtype=np.int64)
        self.group = np.zeros(0, dtype=np.int32)
        self.body = np.zeros(0, dtype=np.int32)
        self.group_names = []

    @property
    def n(self):
        return 0

    @property
    def dt(self):
        return self._dt

    @property
    def time(self):
        return self._time

    def _empty(self, dtype):
        return self._wp.zeros(0, dtype=dtype, device=self._device)

    def radii(self):
        return self._empty(float)

    def volumes(self):
        return self._empty(float)

    def positions(self):
        return self._empty(self._wp.vec3)

    def velocities(self):
        return self._empty(self._wp.vec3)

    def angular_velocities(self):
        return self._empty(self._wp.vec3)

    def set_external(self, forces, torques=None):
        if forces.shape[0] != 0:
            raise ValueError("the null DEM engine has no particles")

    def step(self, n=1):
        self._time += n * self._dt

    def frame_fields(self):
        return {"position": np.zeros((0, 3)), "velocity": np.zeros((0, 3)), "radius": np.zeros(0),
                "id": self.ids, "group": self.group}

    def save_state(self):
        return {"time": self._time}

    def load_state(self, state):
        self._time = float(state["time"])
