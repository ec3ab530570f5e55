"""A coupled SPH-DEM simulation for the run loop (:class:`sphdem.runner.Simulation`)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import warp as wp

from sphdem.adapters.dem_build import build_particles
from sphdem.adapters.dem_engine import make_engine
from sphdem.adapters.fluid_solver import ParticleKind
from sphdem.adapters.warp_sph import kernels_probes
from sphdem.adapters.warp_sph.probes import Probes
from sphdem.adapters.warp_sph.simulation import FluidSimulation
from sphdem.adapters.warp_sph.solver import SphSolver

from .case import CouplingModel
from .coupler import Coupler, fluid_options, sphere_models
from .step import CoupledStep


class CoupledSimulation(FluidSimulation):
    """SPH fluid and a DEM engine (by name in [dem].engine) joined by the coupler."""

    def __init__(self, case, device: str, out_dir: Path):
        self.case = case
        self.dem = make_engine(case.dem.engine, case, device, Path(out_dir) / "dem")
        try:
            models = sphere_models(case, self.dem)
            self.solver = SphSolver(case, device, options=fluid_options(case.coupling, models, self.dem))
            self.coupler = Coupler(case, self.solver, self.dem, models)
            if self.solver.options.porous:
                self.coupler.initialise_density()
            self.stepper = CoupledStep(self.solver, self.coupler, cuda_graph=case.coupling.cuda_graph)
            self.probes = Probes(self.solver, case.probes)
            self.dt = case.sph.dt
            # each sphere's own mass (kg), rows as in every engine (both start from build_particles)
            self.sphere_mass = build_particles(case.dem, case.dem.engine, base_dir=case.base_dir).mass
            self._sphere_mass_d = wp.array(np.asarray(self.sphere_mass, dtype=np.float64), device=self.solver.device)
            self._sphere_sums = wp.zeros(4, dtype=wp.float64, device=self.solver.device)
        except BaseException:
            self.dem.close()
            raise

    def describe(self) -> str:
        c = self.coupler
        models = {m.name.lower(): int(np.sum(c.model.numpy() == m))
                  for m in (CouplingModel.PERMEABLE, CouplingModel.IMPERMEABLE)}
        return (super().describe() + f"\n  DEM: {self.dem.n} spheres on {self.dem.name} (dt {self.dem.dt:g} s, "
                f"{c.dem_steps} DEM steps per exchange every {c.steps_per_exchange} SPH step(s)); "
                f"{models['permeable']} permeable, {models['impermeable']} impermeable; coupling support "
                f"{self.case.coupling.support:g} m, drag {self.case.coupling.drag}, overlap "
                f"{'on' if c.overlap else 'off'}" + self._pinned_summary())

    def _pinned_summary(self) -> str:
        s = self.solver
        if self.coupler.n_pinned == 0:
            return ""
        if s.state.mass is None:
            return "\n  pinned particles: the fluid's mass rho0 dp^3 ([coupling].pinned_mass = \"fluid\")"
        pinned = s.state.kind.numpy() == ParticleKind.PINNED
        v = s.state.mass.numpy()[pinned] / (s.params.rho0 * s.params.dp**3)
        return (f"\n  pinned particles: the bed volume each stands for, median {np.median(v):.3f} dp^3 "
                f"(5-95 % {np.percentile(v, 5):.3f}-{np.percentile(v, 95):.3f})")

    def prepare(self) -> None:
        """Fresh runs only (not resumed): relax the fluid around the fixed spheres before t = 0
        (spheres not stepped, fluid velocities damped, every wall held where it is at t = 0, so a
        gate holds its reservoir), its clock running from -settle_time; then restart it at 0."""
        duration = self.case.coupling.settle_time
        if duration <= 0:
            return
        s, per = self.solver, self.stepper.per
        s.hold_walls(-duration)
        s.end_steps_at(math.inf)
        steps = int(round(duration / self.dt))
        # damping with a time scale of a tenth of the relaxation: v *= 1 - dt / tau each step
        factor = 1.0 - min(1.0, 10.0 * self.dt / duration)
        for j in range(steps):
            self.stepper.step(j % per)
            if j % per == per - 1:
                self.coupler.exchange(step_dem=False)
            s.damp(factor)
            if (j + 1) % s.sync_every == 0:
                s.sync()
        s.sync()
        s.restart_clock()

    def advance(self, until: float) -> None:
        """Whole exchange intervals of fixed dt up to ``until`` (the case check made them whole)."""
        s, per = self.solver, self.stepper.per
        s.end_steps_at(math.inf)  # fixed dt: never shortened, the DEM stays in step
        n = int(round((until - s.time) / self.dt))
        since_sync = 0
        for _ in range(n // per):
            self.stepper.interval()
            since_sync += per
            if since_sync >= s.sync_every:
                s.sync()
                since_sync = 0
        s.sync()
        self.coupler.finish()

    def frame_blocks(self) -> dict:
        blocks = super().frame_blocks()
        h = self.solver.host_arrays()
        pinned = h["kind"] == ParticleKind.PINNED
        if np.any(pinned):
            blocks["pinned"] = {"position": h["x"][pinned], "velocity": h["v"][pinned], "pressure": h["pressure"][pinned],
                                "dem_row": h["body"][pinned]}
        dem = dict(self.dem.frame_fields())
        dem.update(self.coupler.sphere_fields())
        blocks["dem"] = dem
        return blocks

    def probe_columns(self) -> list[str]:
        return super().probe_columns() + ["dem_kinetic_energy", "fluid_force_x", "fluid_force_y", "fluid_force_z"]

    def probe_values(self) -> list[float]:
        """The fluid's columns, then the DEM kinetic energy (J) and the total fluid force on the spheres
        (N), summed on the device."""
        vals = super().probe_values()
        out = self._sphere_sums
        out.zero_()
        wp.launch(kernels_probes.sphere_sums, dim=self.dem.n,
                  inputs=[self.dem.velocities(), self._sphere_mass_d, self.coupler.force], outputs=[out],
                  device=self.solver.device)
        return vals + [float(c) for c in out.numpy()]

    def save_state(self):
        self.coupler.finish()
        arrays, meta = self.solver.save_state()
        dem_state = self.dem.save_state()
        for k, v in dem_state.items():
            arrays[f"dem_{k}"] = np.asarray(v)
        meta["dem_keys"] = list(dem_state)
        meta["exchanges"] = self.coupler.exchanges
        return arrays, meta

    def load_state(self, arrays, meta):
        self.solver.load_state(arrays, meta)
        self.dem.load_state({k: arrays[f"dem_{k}"] for k in meta["dem_keys"]})
        self.coupler.resume(int(meta["exchanges"]))

    def close(self) -> None:
        self.dem.close()
