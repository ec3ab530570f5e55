"""The one small interface through which the coupler talks to the SPH fluid solver.

It stands beside :mod:`sphdem.adapters.dem_engine` (the DEM side): the coupler reads and writes
the fluid's state between the phases of a step, and calls those phases itself, in one explicit
sequence (:mod:`sphdem.couplers.step`). The solver knows nothing of coupling: what a coupled run
asks of the fluid (porosity-weighted fluid, particles pinned on DEM spheres, their mass and
pressure form) it is handed as plain :class:`FluidOptions` when it is built.

Every array is a device array of the solver, one row per particle, in the solver's **sorted
order**: :meth:`FluidSolver.sort_if_due` permutes all arrays of :attr:`FluidSolver.state` together
(and may swap their buffers), so hold the arrays of ``state`` only between sorts. Row i is the
particle with id ``state.id[i]``. SI units throughout.
"""
from __future__ import annotations

import abc
import enum
from dataclasses import dataclass
from typing import Literal

import numpy as np
import warp as wp

from sphdem.adapters.neighbours.cells import Grid
from sphdem.adapters.neighbours.wendland import KernelConstants


class ParticleKind(enum.IntEnum):
    """What moves an SPH particle (``FluidState.kind``)."""

    FLUID = 0  #: its forces
    WALL = 1  #: its wall's prescribed motion
    PINNED = 2  #: the DEM sphere it sits on (impermeable coupling); it feels the fluid's forces
    #: nothing: out of the run (it left the domain with ``[domain].on_exit = "remove"``, or its wall's
    #: ``remove_at`` came); its row stays, in no cell of the neighbour search, skipped by every kernel
    REMOVED = 3


#: the kinds as Warp constants, for kernels
FLUID = wp.constant(int(ParticleKind.FLUID))
WALL = wp.constant(int(ParticleKind.WALL))
PINNED = wp.constant(int(ParticleKind.PINNED))
REMOVED = wp.constant(int(ParticleKind.REMOVED))


@dataclass(frozen=True)
class PinnedParticles:
    """SPH particles that follow DEM spheres (the impermeable model) and how they interact."""

    positions: np.ndarray  #: the spheres' centres, m, float (n, 3)
    rows: np.ndarray  #: the DEM row each follows, int (n,)
    #: "volume": mass rho0 times the bed volume each stands for; "fluid": the fluid's rho0 dp^3
    mass: Literal["volume", "fluid"] = "volume"
    #: "all": every neighbour pushes them; "fluid": fluid neighbours only
    force_from: Literal["all", "fluid"] = "all"
    pressure: Literal["relative", "symmetric", "gradient"] = "relative"  #: their pressure term


@dataclass(frozen=True)
class FluidOptions:
    """What a coupled run asks of the fluid solver (a fluid-only run takes the defaults)."""

    porous: bool = False  #: porosity-weighted (volume-averaged) fluid carrying eps rho
    porous_pressure: Literal["volume", "density"] = "volume"  #: its pressure term and continuity
    pinned: PinnedParticles | None = None  #: particles pinned on DEM spheres, if any


class FluidState:
    """The arrays of the fluid's state, sorted together (shape (n,) each, sorted order)."""

    x: wp.array  #: positions, m, vec3
    v: wp.array  #: velocities, m/s, vec3
    rho: wp.array  #: density carried, kg/m^3: eps rho in porous fluid, rho elsewhere
    kind: wp.array  #: :class:`ParticleKind`, int32
    id: wp.array  #: particle id, int32
    body: wp.array  #: a wall particle's moving body (-1: fixed), a pinned particle's DEM row; int32
    eps: wp.array  #: porosity (1 where no solid), float32
    ext: wp.array  #: coupling acceleration of a fluid particle, m/s^2, vec3
    mass: wp.array | None = None  #: own mass of each particle (pinned beds), kg; else the fluid's mass
    inv_eps: wp.array | None = None  #: 1 / eps (porous fluid), float32
    acc_pressure_sum: wp.array | None = None  #: pressure accelerations summed since a restart (porous), m/s^2
    v_prev: wp.array | None = None  #: the previous step's velocities (Verlet), m/s
    rho_prev: wp.array | None = None  #: the previous step's densities (Verlet), kg/m^3

    NAMES = ("x", "v", "rho", "kind", "id", "body", "eps", "ext", "mass", "inv_eps", "acc_pressure_sum", "v_prev",
             "rho_prev")

    def __init__(self, **arrays: wp.array):
        for name in self.NAMES:
            setattr(self, name, arrays.pop(name, None))
        if arrays:
            raise TypeError(f"unknown state arrays: {', '.join(arrays)}")

    def fields(self) -> dict[str, wp.array]:
        """The arrays present, by name (in a fixed order)."""
        return {n: getattr(self, n) for n in self.NAMES if getattr(self, n) is not None}


@dataclass
class Neighbours:
    """The cell list of the last sort, for sums over fluid particles around a point."""

    grid: Grid  #: the cell grid (cells of edge >= (support + skin) / reach)
    offsets: wp.array  #: first sorted row of each cell, int32 (cells + 1,)
    reach: int  #: cells per support
    kernel: KernelConstants  #: the Wendland kernel of the SPH support
    #: with a neighbour list ([sph].neighbour_search = "list"): entry q of particle i at q n + i,
    #: sorted indices of its neighbours within support + 2 skin in the cell walk's order (int32),
    #: and their count per particle (int32 (n,)); None where the solver walks cells
    listed: wp.array | None = None
    count: wp.array | None = None


class FluidSolver(abc.ABC):
    """An SPH fluid as the coupler sees it: its state, its neighbour search, the phases of a step.

    A plain step is ``sort_if_due(); for p in range(passes): interact(p); integrate(p);
    advance_clock()`` (:meth:`step`); a coupled step calls the same phases with the coupling's
    own between them.
    """

    n: int  #: particles
    device: wp.context.Device
    passes: int  #: interaction passes per step (2 symplectic, 1 Verlet)
    particle_mass: float  #: the fluid particles' mass, kg
    periodic: tuple[bool, bool, bool]  #: axes along which the domain wraps
    state: FluidState
    neighbours: Neighbours
    acc: wp.array  #: accelerations of the last interaction pass, m/s^2, vec3 (pressure and viscous, plus
    #: gravity and the coupling acceleration for fluid particles)
    pass_state: wp.array  #: (x, +-rho) of the last pass's particles, vec4 (rho > 0 for fluid), m and kg/m^3

    @abc.abstractmethod
    def sort_if_due(self) -> None:
        """Re-sort the state by cell (every step, or when a particle may have left the skin)."""

    @abc.abstractmethod
    def interact(self, p: int, restart_pressure_sum: bool = True) -> None:
        """Interaction pass ``p``: the rates of the state at the pass's time level; porous fluid adds
        each particle's pressure acceleration to ``state.acc_pressure_sum``, which pass 0 first
        clears when ``restart_pressure_sum``."""

    @abc.abstractmethod
    def integrate(self, p: int) -> None:
        """The integrator's update after pass ``p`` (after pass 0 the time step is chosen)."""

    @abc.abstractmethod
    def advance_clock(self) -> None:
        """Time and step count on by the step just taken."""

    @abc.abstractmethod
    def end_steps_at(self, until: float) -> None:
        """Shorten the step that would pass ``until`` (s) to land on it (inf: never shorten)."""

    @abc.abstractmethod
    def make_density_superficial(self) -> None:
        """rho <- eps rho for every density carried (porous fluid, once ``state.eps`` is set)."""

    def step(self) -> None:
        """One plain step (no coupling)."""
        self.sort_if_due()
        for p in range(self.passes):
            self.interact(p)
            self.integrate(p)
        self.advance_clock()
