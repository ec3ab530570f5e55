"""The coupled step: one explicit sequence of the fluid solver's phases and the coupler's.

An exchange interval is N = ``[coupling].sph_steps_per_exchange`` SPH steps, then the exchange
with the DEM engine (docs/coupling.md, "Order of operations"). The spheres move only at
exchanges, so what depends on them alone (porosity, fluid averages, drag, its reaction) is
computed at the first step of an interval and held; the pressure share is summed over the
interval's passes and handed over after the last. On CUDA the N steps can be recorded once as a
CUDA graph and replayed; the exchange always runs outside it.
"""
from __future__ import annotations

import warp as wp

from sphdem.adapters.fluid_solver import FluidSolver

from .coupler import Coupler


class CoupledStep:
    """Steps ``fluid`` and ``coupler`` together; ``cuda_graph``: replay the steps of an interval
    from a CUDA graph (CUDA, symplectic integrator)."""

    def __init__(self, fluid: FluidSolver, coupler: Coupler, cuda_graph: bool = False):
        self.fluid, self.coupler = fluid, coupler
        self.per = coupler.steps_per_exchange
        self.graph_wanted = cuda_graph and fluid.device.is_cuda and fluid.passes == 2
        self.graph = None
        self.modules_loaded = False  #: an interval ran with plain launches (every module it needs loaded)

    def step(self, k: int) -> None:
        """SPH step ``k`` (0 .. N - 1) of an exchange interval."""
        fluid, c = self.fluid, self.coupler
        first, last = k == 0, k == self.per - 1
        c.pin_particles()  # pinned particles <- sphere positions and velocities
        fluid.sort_if_due()
        if first:  # the spheres moved at the exchange before: what depends on them alone, once
            c.porosity()  # eps at the fluid particles and the spheres
            c.fluid_at_spheres()  # fluid velocity and density at each sphere, its drag
            c.drag_reaction()  # -drag back onto the fluid particles
            c.open_exchange()
        for p in range(fluid.passes):
            fluid.interact(p, restart_pressure_sum=first)
            if last and p == fluid.passes - 1:
                c.pressure_share()  # the (1 - eps) share of the interval's pressure force
            c.pinned_force()  # rho V_dem f_ff of this pass, onto the pinned particles' spheres
            fluid.integrate(p)
        fluid.advance_clock()

    def steps(self) -> None:
        """The SPH steps of one exchange interval."""
        for k in range(self.per):
            self.step(k)

    def interval(self, step_dem: bool = True) -> None:
        """The SPH steps of one exchange interval, then the exchange (``step_dem`` False: the forces
        are summed, the DEM is not stepped, as in a relaxation).

        With a CUDA graph, the second interval records the steps and every later one replays them:
        the arrays they touch stay in place (sorts copy back into their buffers, the coupler reads
        its own copies of the DEM data), and nothing in them waits for the host.
        """
        if self.graph is None and self.graph_wanted and self.modules_loaded:
            with wp.ScopedCapture(device=self.fluid.device) as capture:
                self.steps()
            self.graph = capture.graph
        if self.graph is not None:
            wp.capture_launch(self.graph)
        else:  # plain launches (the first interval loads every module the graph will hold)
            self.steps()
            self.modules_loaded = True
        self.coupler.exchange(step_dem)
