"""The weakly-compressible SPH solver on one Warp device.

Per step (symplectic): sort by cell -> interaction at t -> time step -> predictor to
t + dt/2 -> interaction at t + dt/2 -> corrector to t + dt. Verlet does one interaction per
step. State arrays are kept in cell-sorted order (re-sorted every step for locality, or with
``[sph].sort_skin`` only when a particle may have moved a skin since the last sort);
``ids`` maps rows to particle ids. Time and time step stay on the device, so chunks of
steps run without host synchronisation.
"""
from __future__ import annotations

import math

import numpy as np
import warp as wp

from sphdem.errors import SimulationAborted

from . import kernels_grid as kg
from . import kernels_integrate as ki
from .constants import FLUID, PINNED, kernel_constants, make_constants
from .geometry import build, pinned_volumes, with_pinned
from .grid import CellList, make_grid
from .kernels_forces import interaction_kernel
from .parameters import derive

REASONS = {1: "not a number", 2: "left the domain", 3: "density out of bounds"}


class SphSolver:
    """SPH fluid of a case on ``device``; ``reach`` = cells per support (1 or 2).

    ``particles`` (from :func:`geometry.build`) skips building the initial particles again.
    ``porous``: porosity-weighted (volume-averaged) fluid for permeable coupling.
    ``pinned``: (positions (n, 3), DEM rows (n,)) of SPH particles that follow DEM spheres.
    A coupler attaches itself as ``coupling`` and is called at fixed points of each step
    (``before_sort``, ``before_forces``, ``after_pass(k)``, ``after_step``).
    """

    def __init__(self, case, device: str = "cpu", reach: int = 2, particles=None, porous: bool = False,
                 pinned=None):
        self.case = case
        self.device = wp.get_device(device)
        self.params = p = derive(case)
        sph = case.sph
        self.integrator = sph.integrator
        self.sync_every = sph.sync_every
        parts = particles if particles is not None else build(case, p)
        if pinned is not None:
            parts = with_pinned(parts, pinned[0], pinned[1], p)
        self.n = parts.n
        self.n_fluid = int(np.sum(parts.kind == FLUID))
        self.motion_rows = parts.motion
        self.wall_of_id = parts.wall
        self.pore_water = parts.pore_water  #: (box, particles kept, particles asked, bed) per bed box
        self.periodic = tuple(a in case.domain.periodic for a in "xyz")
        d = self.device
        mass = self._pinned_mass(parts, p, case) if pinned is not None else None

        def arr(a, dtype):
            return wp.array(np.ascontiguousarray(a), dtype=dtype, device=d)

        # state, sorted together every step
        self.state = {
            "x": arr(parts.x.astype(np.float32), wp.vec3), "v": arr(parts.v.astype(np.float32), wp.vec3),
            "rho": arr(parts.rho.astype(np.float32), float), "kind": arr(parts.kind, wp.int32),
            "id": arr(np.arange(self.n, dtype=np.int32), wp.int32), "body": arr(parts.body, wp.int32),
            # porosity (1 without permeable coupling) and coupling acceleration, m/s^2
            "eps": arr(np.ones(self.n, dtype=np.float32), float), "ext": arr(np.zeros((self.n, 3), np.float32), wp.vec3),
        }
        if mass is not None:
            self.state["mass"] = arr(mass.astype(np.float32), float)  #: per particle, kg (pinned beds)
        if self.integrator == "verlet":
            self.state["v_prev"] = wp.clone(self.state["v"])
            self.state["rho_prev"] = wp.clone(self.state["rho"])
        n = self.n
        self.xh = wp.zeros(n, dtype=wp.vec3, device=d)
        self.vh = wp.zeros(n, dtype=wp.vec3, device=d)
        self.rhoh = wp.zeros(n, dtype=float, device=d)
        self.acc = wp.zeros(n, dtype=wp.vec3, device=d)
        self.drho = wp.zeros(n, dtype=float, device=d)
        if porous:
            # the unscaled pressure accelerations of the interaction passes, summed since the last
            # restart (the coupler's exchange), m/s^2: carried and re-sorted with the state
            self.state["acc_pressure_sum"] = wp.zeros(n, dtype=wp.vec3, device=d)
            #: 1 / eps, set with eps by the coupler (the porous pass multiplies by it per pair)
            self.state["inv_eps"] = wp.ones(n, dtype=float, device=d)
        #: the next pass restarts acc_pressure_sum (the coupler clears this within an exchange)
        self.restart_pressure_sum = True
        self._spare = {k: wp.empty_like(a) for k, a in self.state.items()}
        self.xr = wp.zeros(n, dtype=wp.vec4, device=d)
        self.vp = wp.zeros(n, dtype=wp.vec4, device=d)

        self.reach = reach
        # re-sort by cell only when a particle may have left its skin (0: every step)
        self.skin = sph.sort_skin * sph.dp
        self.grid = make_grid(case.domain.min, case.domain.max, p.support, reach, self.periodic, self.skin)
        self.x_sorted = wp.zeros(n if self.skin > 0 else 1, dtype=wp.vec3, device=d)  #: positions at the last sort
        self.since_sort = wp.zeros(1, dtype=wp.int32, device=d)  #: steps since the last sort
        self.sort_due = wp.zeros(1, dtype=wp.int32, device=d)
        #: sort into the same buffers (for steps recorded in a CUDA graph, whose arrays must stay put)
        self.sort_in_place = False
        self.cells = CellList(self.grid, n, d)
        self.kconst = kernel_constants(p.support)
        self.const = make_constants(p, sph, case.domain)
        self.periodic_i = wp.vec3i(*[int(b) for b in self.periodic])
        self.porous = porous
        form = case.coupling.porous_pressure if case.coupling is not None else "volume"
        fluid_only = pinned is not None and case.coupling.pinned_force_from == "fluid"
        gradient = pinned is not None and case.coupling.pinned_pressure == "gradient"
        relative = pinned is not None and case.coupling.pinned_pressure == "relative"
        self.kernel = interaction_kernel(any(self.periodic), reach, sph.density_diffusion,
                                         sph.artificial_viscosity > 0, p.nu > 0, porous, form, mass is not None,
                                         fluid_only, gradient, relative)
        self._no_mass = wp.zeros(1, dtype=float, device=d)  # the kernel's mass argument when it reads none
        self.coupling = None
        self.motion = self._motion(parts.motion)
        self.pumps = self._pumps(case.recycling)
        self.faults = ki.Faults()
        self.faults.count = wp.zeros(1, dtype=wp.int32, device=d)
        self.faults.id = wp.zeros(ki.MAX_BAD, dtype=wp.int32, device=d)
        self.faults.reason = wp.zeros(ki.MAX_BAD, dtype=wp.int32, device=d)
        self.faults.position = wp.zeros(ki.MAX_BAD, dtype=wp.vec3, device=d)
        self.faults.density = wp.zeros(ki.MAX_BAD, dtype=float, device=d)
        self.faults.time = wp.zeros(ki.MAX_BAD, dtype=wp.float64, device=d)
        self.stats = wp.zeros(2, dtype=float, device=d)
        self.time_d = wp.zeros(1, dtype=wp.float64, device=d)
        self.dt_d = wp.array([p.dt_limit], dtype=wp.float64, device=d)
        self.until_d = wp.zeros(1, dtype=wp.float64, device=d)
        self.steps_d = wp.zeros(1, dtype=wp.int64, device=d)
        self.dt_range = wp.array([1.0e30, 0.0], dtype=wp.float64, device=d)
        self.verlet_count = 0
        self._time = 0.0
        self._steps = 0
        self.sort()  # a valid cell list from the start (probes at t = 0)

    # ---- set-up helpers ----------------------------------------------------------------------

    def _pinned_mass(self, parts, p, case) -> np.ndarray | None:
        """Per-particle mass (kg) when the pinned particles carry their own ([coupling].pinned_mass)."""
        if case.coupling is not None and case.coupling.pinned_mass == "fluid":
            return None
        dom = case.domain
        size = [dom.max[k] - dom.min[k] if self.periodic[k] else np.inf for k in range(3)]
        box = (dom.min, size) if any(self.periodic) else None
        pinned = np.nonzero(parts.kind == PINNED)[0]
        mass = np.full(parts.n, p.mass)
        mass[pinned] = p.rho0 * pinned_volumes(parts.x, pinned, p.support, p.dp, box)
        return mass

    def _motion(self, rows) -> ki.Motion:
        m = ki.Motion()
        table, start, count = [], [], []
        for hist in rows:
            start.append(len(table))
            count.append(len(hist))
            table += [tuple(r) for r in hist]
        d = self.device
        m.table = wp.array(np.array(table or [(0.0, 0.0, 0.0, 0.0)], dtype=np.float32), dtype=wp.vec4, device=d)
        m.start = wp.array(np.array(start or [0], dtype=np.int32), dtype=wp.int32, device=d)
        m.count = wp.array(np.array(count or [0], dtype=np.int32), dtype=wp.int32, device=d)
        return m

    def _pumps(self, zones) -> ki.Recyclers:
        r = ki.Recyclers()
        d = self.device
        r.n = len(zones)

        def vec(name):
            data = [getattr(z, name) for z in zones] or [(0.0, 0.0, 0.0)]
            return wp.array(np.array(data, dtype=np.float32), dtype=wp.vec3, device=d)

        r.out_lo, r.out_hi, r.in_lo, r.velocity = vec("outflow_min"), vec("outflow_max"), vec("inflow_min"), vec("velocity")
        r.moved = wp.zeros(max(1, len(zones)), dtype=wp.int32, device=d)
        return r

    # ---- one step ------------------------------------------------------------------------------

    def sort(self, in_place: bool = False) -> None:
        """Re-sort all state arrays by cell (stable radix sort: deterministic).

        ``in_place`` copies the sorted arrays back into the same buffers instead of swapping
        them, so a step recorded in a CUDA graph (where the sort is conditional) keeps its arrays.
        """
        d = self.device
        self.cells.build(self.state["x"], self.n)
        for k in self.state:
            wp.launch(kg.gather, dim=self.n, inputs=[self.state[k], self.cells.perm], outputs=[self._spare[k]],
                      device=d)
            if in_place:
                wp.launch(kg.assign, dim=self.n, inputs=[self._spare[k]], outputs=[self.state[k]], device=d)
            else:
                self.state[k], self._spare[k] = self._spare[k], self.state[k]
        if self.skin > 0:
            self._sorted_now()

    def _sorted_now(self) -> None:
        wp.launch(kg.assign, dim=self.n, inputs=[self.state["x"]], outputs=[self.x_sorted], device=self.device)
        wp.launch(kg.sorted_now, dim=1, inputs=[self.since_sort, self.sort_due], device=self.device)

    def sort_if_due(self) -> None:
        """Every step without a skin; with one, when a particle may leave it or the interval is up."""
        if self.skin <= 0:
            self.sort(in_place=self.sort_in_place)
            return
        s = self.state
        wp.launch(kg.sort_due, dim=self.n,
                  inputs=[s["x"], self.x_sorted, s["v"], self.dt_d, self.skin, self.since_sort,
                          self.case.sph.sort_interval_max],
                  outputs=[self.sort_due], device=self.device)
        wp.capture_if(self.sort_due, on_true=self.sort, in_place=True)
        wp.launch(kg.count_step, dim=1, inputs=[self.since_sort], device=self.device)

    def interact(self, want_stats: bool, pass_index: int = 0) -> None:
        """Accelerations and density rates of the packed state in xr, vp (pass 0 or 1 of a step)."""
        s = self.state
        restart = int(pass_index == 0 and self.restart_pressure_sum)
        out = s.get("acc_pressure_sum", self.acc)  # the plain pass writes no pressure sum
        wp.launch(self.kernel, dim=self.n,
                  inputs=[self.xr, self.vp, s["kind"], self.cells.offsets, self.grid, self.kconst, self.const,
                          s["ext"], s["eps"], s.get("inv_eps", s["eps"]), self.stats, int(want_stats), restart],
                  outputs=[self.acc, self.drho, out, s.get("mass", self._no_mass)], device=self.device)

    def step(self) -> None:
        """One time step (dt chosen on the device, clamped to land on ``until``)."""
        cpl = self.coupling
        if cpl is not None:
            cpl.before_sort()
        self.sort_if_due()
        s = self.state
        d = self.device
        if cpl is not None:
            cpl.before_forces()
        self.pack()
        self.interact(want_stats=True)
        if cpl is not None:
            cpl.after_pass(0)
        wp.launch(ki.compute_dt, dim=1, inputs=[self.stats, self.const, self.time_d, self.until_d],
                  outputs=[self.dt_d, self.dt_range], device=d)
        if self.integrator == "symplectic":
            wp.launch(ki.symplectic_predict, dim=self.n,
                      inputs=[s["x"], s["v"], s["rho"], self.acc, self.drho, s["kind"], s["body"], self.motion,
                              self.time_d, self.dt_d, s["eps"], self.const],
                      outputs=[self.xh, self.vh, self.rhoh, self.xr, self.vp], device=d)
            self.interact(want_stats=False, pass_index=1)
            if cpl is not None:
                cpl.after_pass(1)
            wp.launch(ki.symplectic_correct, dim=self.n,
                      inputs=[s["x"], s["v"], s["rho"], self.xh, self.vh, self.rhoh, self.acc, self.drho,
                              s["kind"], s["body"], self.motion, self.time_d, self.dt_d, self.const,
                              self.periodic_i, self.pumps, s["id"], s["eps"], self.faults], device=d)
        else:
            self.verlet_count += 1
            euler = int(self.verlet_count % self.case.sph.verlet_correction_every == 0)
            wp.launch(ki.verlet_update, dim=self.n,
                      inputs=[s["x"], s["v"], s["rho"], s["v_prev"], s["rho_prev"], self.acc, self.drho,
                              s["kind"], s["body"], self.motion, self.time_d, self.dt_d, euler, self.const,
                              self.periodic_i, self.pumps, s["id"], s["eps"], self.faults], device=d)
        wp.launch(ki.advance_time, dim=1, inputs=[self.time_d, self.dt_d, self.steps_d], device=d)
        if cpl is not None:
            cpl.after_step()

    def pack(self) -> None:
        """EOS of the current state into the packed arrays of the interaction pass."""
        s = self.state
        wp.launch(ki.pack_state, dim=self.n, inputs=[s["x"], s["v"], s["rho"], s["eps"], s["kind"], self.const],
                  outputs=[self.xr, self.vp], device=self.device)

    @property
    def passes(self) -> int:
        """Interaction passes per step."""
        return 2 if self.integrator == "symplectic" else 1

    # ---- host side -----------------------------------------------------------------------------

    @property
    def time(self) -> float:
        return self._time

    @property
    def steps(self) -> int:
        return self._steps

    def sync(self) -> None:
        """Read time and step count from the device; raise SimulationAborted on faults."""
        self._time = float(self.time_d.numpy()[0])
        self._steps = int(self.steps_d.numpy()[0])
        if int(self.faults.count.numpy()[0]) > 0:
            raise self._aborted()

    def advance(self, until: float) -> None:
        """Step until the simulated time equals ``until`` (the last step is shortened)."""
        self.until_d.fill_(until)
        tol = 1e-12 * max(abs(until), 1.0)
        while self._time < until - tol:
            dt_last = float(self.dt_d.numpy()[0]) or self.params.dt_limit
            chunk = min(self.sync_every, max(1, int(math.ceil((until - self._time) / dt_last))))
            for _ in range(chunk):
                self.step()
            self.sync()

    def _aborted(self) -> SimulationAborted:
        f = self.faults
        count = min(int(f.count.numpy()[0]), ki.MAX_BAD)
        ids, why = f.id.numpy()[:count], f.reason.numpy()[:count]
        pos, rho, when = f.position.numpy()[:count], f.density.numpy()[:count], f.time.numpy()[:count]
        particles = [{"id": int(i), "position": tuple(float(c) for c in x), "density": float(r), "time": float(t)}
                     for i, x, r, t in zip(ids, pos, rho, when)]
        reasons = sorted({REASONS[int(w)] for w in why})
        t0 = float(when.min()) if count else self._time
        return SimulationAborted(", ".join(reasons) + f" ({int(f.count.numpy()[0])} particle reports)",
                                 t0, self._steps, particles)

    def damp(self, factor: float) -> None:
        """Multiply fluid velocities by ``factor`` (relaxation before a run)."""
        s = self.state
        wp.launch(ki.damp_velocity, dim=self.n, inputs=[s["v"], s["kind"], factor], device=self.device)

    def restart_clock(self) -> None:
        """Time and step count back to zero, fluid at rest (the end of a relaxation)."""
        self.damp(0.0)
        if self.integrator == "verlet":
            self.state["v_prev"].assign(self.state["v"])
        self.time_d.zero_()
        self.steps_d.zero_()
        self.dt_range.assign(np.array([1.0e30, 0.0]))
        self.pumps.moved.zero_()
        self.verlet_count = 0
        self._time, self._steps = 0.0, 0

    def host_arrays(self) -> dict[str, np.ndarray]:
        """All state in id order (numpy), plus pressure."""
        order = np.argsort(self.state["id"].numpy())
        out = {k: a.numpy()[order] for k, a in self.state.items()}
        p = self.params
        out["pressure"] = p.B * ((out["rho"] / out["eps"] / p.rho0) ** p.gamma - 1.0)
        return out

    def recycled(self) -> np.ndarray:
        """Particles moved by each pump so far."""
        return self.pumps.moved.numpy()[: self.pumps.n].copy()

    def save_state(self) -> tuple[dict, dict]:
        """Arrays (in the current sorted order) and scalars to continue bit-for-bit."""
        arrays = {f"sph_{k}": a.numpy() for k, a in self.state.items()}
        arrays["sph_dt"] = self.dt_d.numpy()
        arrays["sph_dt_range"] = self.dt_range.numpy()
        arrays["sph_recycled"] = self.pumps.moved.numpy()
        if self.skin > 0:  # the cells were built from these positions, in this order
            arrays["sph_x_sorted"] = self.x_sorted.numpy()
            arrays["sph_since_sort"] = self.since_sort.numpy()
        meta = {"time": self._time, "steps": self._steps, "verlet_count": self.verlet_count}
        return arrays, meta

    def load_state(self, arrays: dict, meta: dict) -> None:
        for k, a in self.state.items():
            a.assign(arrays[f"sph_{k}"])
        self.dt_d.assign(arrays["sph_dt"])
        self.dt_range.assign(arrays["sph_dt_range"])
        self.pumps.moved.assign(arrays["sph_recycled"])
        if self.skin > 0:
            # the saved order is sorted by the cells of x_sorted: rebuilding from it gives the same
            # offsets and the identity order (stable sort), so the run continues bit for bit
            self.x_sorted.assign(arrays["sph_x_sorted"])
            self.since_sort.assign(arrays["sph_since_sort"])
            self.sort_due.zero_()
            self.cells.build(self.x_sorted, self.n)
        self._time, self._steps = float(meta["time"]), int(meta["steps"])
        self.verlet_count = int(meta["verlet_count"])
        self.time_d.fill_(self._time)
        self.steps_d.fill_(self._steps)
