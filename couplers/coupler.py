"""The coupled step: one explicit sequence between the SPH solver and any DEM engine.

Per SPH step (see docs/coupling.md):
  before_sort    pinned SPH particles take the positions and velocities of their spheres
  [SPH sort by cell]
  before_forces  (first step of an exchange) porosity at SPH particles and spheres ->
                 fluid averages at spheres -> drag -> drag reaction on the SPH particles
  after_pass(k)  (each SPH interaction pass) the pinned particles' fluid force, accumulated;
                 after the last pass the fluid's pressure accelerations, summed over the
                 exchange, and at its last step their (1 - eps) share handed to the spheres
  after_step     every sph_steps_per_exchange steps: forces to the DEM engine, DEM steps,
                 DEM data back -> DEM cell sort
The DEM engine steps while the next SPH step runs when ``overlap`` is on; the SPH side
then works with sphere positions one exchange old.
"""
from __future__ import annotations

import math

import numpy as np
import warp as wp

from sphdem.adapters.dem_engine import DemEngine
from sphdem.adapters.warp_sph.grid import CellList, make_grid
from sphdem.errors import CaseError

from . import kernels_at_spheres as ks
from . import kernels_coupling as kc
from .laws import coupling_kernel

MODEL_CODE = {"none": 0, "permeable": 1, "impermeable": 2}


def sphere_models(case, dem: DemEngine) -> np.ndarray:
    """Coupling model code (0 none, 1 permeable, 2 impermeable) of each DEM row."""
    names = [case.coupling.model_of(g) for g in dem.group_names]
    codes = np.array([MODEL_CODE[m] for m in names], dtype=np.int32)
    return codes[dem.group] if len(dem.group) else np.zeros(0, dtype=np.int32)


def mirror_planes(dem, periodic=(False, False, False)) -> list[tuple[float, float, float, float]]:
    """Fixed plane walls of the DEM (planes and box faces) as (n, d), n . x = d, n towards the spheres.

    The porosity near them counts the spheres' mirror images (see kernels_coupling.solid_with_images).
    Moving walls and STL meshes are not mirrored, nor are walls across a periodic axis of the
    fluid: there the kernel sums already wrap round to the spheres on the far side, and images
    would count the solid near the wall twice (measured in the overflow case: porosity clamped at
    porosity_min within 1.5 m of the DEM's side walls of a y-periodic slice, 0.60 in between).
    """
    across = [k for k in range(3) if periodic[k]]
    return [(*n, d) for n, d in dem.fixed_planes() if not any(abs(n[k]) > 1e-9 for k in across)]


class Coupler:
    """Couples ``sph`` (an SphSolver built with porous/pinned as the case needs) to ``dem``."""

    def __init__(self, case, sph, dem: DemEngine, models: np.ndarray):
        self.case, self.sph, self.dem = case, sph, dem
        c = case.coupling
        self.cfg = c
        d = sph.device
        self.device = d
        self.n_dem = dem.n
        self.ck = coupling_kernel(c.support)
        self.eps_min = c.porosity_min
        self.mass = sph.params.mass
        self.mu = case.physics.viscosity
        self.steps_per_exchange = c.sph_steps_per_exchange
        self.dem_steps = int(round(c.sph_steps_per_exchange * case.sph.dt / dem.dt))
        self.frozen = c.freeze_dem
        self.overlap = c.overlaps(dem.runs_concurrently)
        periodic = sph.periodic
        lo, hi = case.domain.min, case.domain.max
        for k, axis in enumerate("xyz"):
            if periodic[k] and hi[k] - lo[k] < 3.0 * c.support * (1 - 1e-9):
                raise CaseError("coupling.support", f"the periodic {axis} extent {hi[k] - lo[k]:g} m must be at least "
                                f"three coupling supports ({3 * c.support:g} m)")
        self.dgrid = make_grid(lo, hi, c.support, int(kc.DEM_REACH), periodic)
        self.dcells = CellList(self.dgrid, max(1, self.n_dem), d)
        self.near = wp.zeros(self.dcells.ncells, dtype=wp.int32, device=d)  #: 1 within DEM_REACH cells of a sphere
        edge = min(float(sph.grid.cell[k]) for k in range(3))
        self.reach = int(math.ceil((c.support + float(sph.grid.skin)) / edge - 1e-9))
        for k, axis in enumerate("xyz"):
            if periodic[k] and int(sph.grid.dims[k]) < 2 * self.reach + 1:
                raise CaseError("coupling.support", f"{c.support:g} m is too large for the periodic {axis} extent")

        n = max(1, self.n_dem)
        self.n_pinned = int(np.sum(models == MODEL_CODE["impermeable"]))
        self.model = wp.array(models.astype(np.int32), dtype=wp.int32, device=d)
        self.radius = dem.radii()
        self.volume = dem.volumes()
        self.dx4 = wp.zeros(n, dtype=wp.vec4, device=d)
        self.dvel = wp.zeros(n, dtype=wp.vec3, device=d)
        self.drad = wp.zeros(n, dtype=float, device=d)
        self.dvol = wp.zeros(n, dtype=float, device=d)
        self.dmodel = wp.zeros(n, dtype=wp.int32, device=d)
        self.eps_p = wp.ones(n, dtype=float, device=d)
        self.fd = wp.zeros(n, dtype=wp.vec3, device=d)  #: drag on each sorted sphere, N
        self.fp = wp.zeros(n, dtype=wp.vec3, device=d)  #: pressure share, N
        self.norm = wp.zeros(n, dtype=float, device=d)
        self.vf = wp.zeros(n, dtype=wp.vec3, device=d)
        self.rhof = wp.zeros(n, dtype=float, device=d)
        self.fpin = wp.zeros(n, dtype=wp.vec3, device=d)  #: pinned particles' force, id order, N
        self.force = wp.zeros(n, dtype=wp.vec3, device=d)  #: total fluid force, id order, N
        self.solid = wp.zeros(sph.n if sph.porous else 1, dtype=float, device=d)  #: kernel-averaged solid
        self.smooth = c.porosity_smoothing == "shepard"
        self.eps_raw = wp.ones(sph.n if self.smooth else 1, dtype=float, device=d)  #: before smoothing
        self.drag_kernel = ks.fluid_at_dem_kernel(c.drag if c.drag != "none" else "none")
        # partial sums of the sphere-side gathers (kernels_at_spheres): a thread per cell row on a GPU
        self.threads_per_sphere = (2 * self.reach + 1) ** 2 if d.is_cuda else 1
        self.part4 = wp.zeros((n, self.threads_per_sphere), dtype=wp.vec4, device=d)
        self.part_rho = wp.zeros((n, self.threads_per_sphere), dtype=float, device=d)
        self.part3 = wp.zeros((n, self.threads_per_sphere), dtype=wp.vec3, device=d)
        rows = mirror_planes(case.dem, periodic)
        self.n_planes = len(rows)
        self.planes = wp.array(np.array(rows or [(0.0, 0.0, 1.0, 0.0)], dtype=np.float32), dtype=wp.vec4, device=d)
        self.dem_x = wp.zeros(n, dtype=wp.vec3, device=d)  #: sphere positions, id order, m
        self.dem_v = wp.zeros(n, dtype=wp.vec3, device=d)  #: sphere velocities, id order, m/s
        self._step_in_exchange = 0
        self.recording = False  #: steps are being recorded (a CUDA graph): the exchange is left to the caller
        self._pending = False
        self.relaxing = False  #: True while the fluid relaxes before t = 0: the DEM is not stepped
        self.exchanges = 0
        self._fetch()
        self.pass_weight = 1.0 / (sph.passes * self.steps_per_exchange)

    # ---- data from the DEM engine --------------------------------------------------------------

    def _fetch(self) -> None:
        """DEM positions and velocities (id order) and the coupler's cell-sorted copies."""
        if self.n_dem == 0:
            return
        # copied into the coupler's own arrays, which a recorded CUDA graph can keep reading
        wp.copy(self.dem_x, self.dem.positions(), count=self.n_dem)
        wp.copy(self.dem_v, self.dem.velocities(), count=self.n_dem)
        self.dcells.build(self.dem_x, self.n_dem)
        wp.launch(kc.gather_dem, dim=self.n_dem,
                  inputs=[self.dem_x, self.dem_v, self.radius, self.volume, self.model, self.dcells.perm],
                  outputs=[self.dx4, self.dvel, self.drad, self.dvol, self.dmodel], device=self.device)
        # one thread per sphere marks the cells around it: a kernel over all cells reading their
        # 125 neighbours cost 0.33 ms at 2 M cells on the H100, more than the sums it saves
        self.near.zero_()
        wp.launch(kc.mark_near, dim=self.n_dem, inputs=[self.dx4, self.dgrid], outputs=[self.near],
                  device=self.device)

    def initialise_density(self) -> None:
        """Turn the initial intrinsic densities into the superficial eps rho the fluid carries."""
        s = self.sph
        self.sph.sort()
        self._porosity()
        eps = s.state["eps"].numpy()
        for name in ("rho", "rho_prev"):  # Verlet keeps the previous step's density too
            if name in s.state:
                s.state[name].assign((s.state[name].numpy() * eps).astype(np.float32))

    # ---- hooks called by the SPH solver ----------------------------------------------------------

    def before_sort(self) -> None:
        if self.n_pinned == 0:
            return
        s = self.sph.state
        wp.launch(kc.set_pinned, dim=self.sph.n, inputs=[s["kind"], s["body"], self.dem_x, self.dem_v],
                  outputs=[s["x"], s["v"]], device=self.device)

    def _porosity(self) -> None:
        """eps (and 1/eps) at the SPH particles."""
        s = self.sph.state
        wp.launch(kc.sph_porosity, dim=self.sph.n,
                  inputs=[s["x"], s["kind"], self.dx4, self.dcells.offsets, self.dgrid, self.near, self.ck,
                          self.eps_min, self.planes, self.n_planes],
                  outputs=[self.solid, self.eps_raw if self.smooth else s["eps"]], device=self.device)
        if self.smooth:
            sph = self.sph
            wp.launch(kc.smooth_porosity, dim=sph.n,
                      inputs=[s["x"], s["rho"], s["kind"], self.eps_raw, sph.cells.offsets, sph.grid, sph.reach,
                              sph.kconst],
                      outputs=[s["eps"]], device=self.device)
        wp.launch(kc.reciprocal, dim=self.sph.n, inputs=[s["eps"]], outputs=[s["inv_eps"]], device=self.device)

    def before_forces(self) -> None:
        # once per exchange: the spheres move only at exchanges, and a fluid particle moves |v| dt
        # per step against a coupling support of metres, so its porosity and solid fraction are
        # carried with it (re-sorted with its state) between exchanges (docs/coupling.md)
        self.sph.restart_pressure_sum = self._step_in_exchange == 0
        if self.n_dem == 0 or self._step_in_exchange != 0:
            return
        sph = self.sph
        s = sph.state
        if sph.porous:
            self._porosity()
        wp.launch(kc.dem_porosity, dim=self.n_dem,
                  inputs=[self.dx4, self.dcells.offsets, self.dgrid, self.ck, self.eps_min, self.planes,
                          self.n_planes],
                  outputs=[self.eps_p], device=self.device)
        wp.launch(ks.fluid_rows, dim=(self.n_dem, self.threads_per_sphere),
                  inputs=[self.dx4, self.dmodel, s["x"], s["v"], s["rho"], s["eps"], s["kind"], sph.cells.offsets,
                          sph.grid, self.reach, self.ck, self.mass],
                  outputs=[self.part4, self.part_rho], device=self.device)
        wp.launch(self.drag_kernel, dim=self.n_dem,
                  inputs=[self.part4, self.part_rho, self.dvel, self.drad, self.dvol, self.dmodel, self.eps_p,
                          self.mu],
                  outputs=[self.fd, self.norm, self.vf, self.rhof], device=self.device)
        wp.launch(kc.drag_reaction, dim=sph.n,
                  inputs=[s["x"], s["rho"], s["kind"], self.dx4, self.dcells.offsets, self.dgrid, self.near,
                          self.ck, self.fd, self.norm, self.mass],
                  outputs=[s["ext"]], device=self.device)
        self.fp.zero_()
        self.fpin.zero_()

    def after_pass(self, k: int) -> None:
        if self.n_dem == 0:
            return
        sph = self.sph
        s = sph.state
        if sph.porous and k == sph.passes - 1:
            self._pressure_share()
        if self.n_pinned:
            wp.launch(kc.pinned_force, dim=sph.n,
                      inputs=[s["kind"], s["body"], sph.acc, sph.xr, self.volume, self.pass_weight],
                      outputs=[self.fpin], device=self.device)

    def _pressure_share(self) -> None:
        """The (1 - eps) share of the fluid's pressure force, handed to the spheres.

        It is linear in each pass's pressure acceleration, and the rest of it (a particle's
        porosity, and its position to |v| dt per step) is fixed within an exchange: one gather of
        the accelerations summed over the exchange, after the last pass of its last step. Its
        weights V_p W / S_a take the solid fraction S_a at the positions of that step, so the
        spheres receive exactly what the fluid kept back (momentum to round-off).
        """
        sph = self.sph
        s = sph.state
        if self._step_in_exchange < self.steps_per_exchange - 1:
            return
        if self.steps_per_exchange > 1:
            wp.launch(kc.sph_solid, dim=sph.n,
                      inputs=[s["x"], s["kind"], self.dx4, self.dcells.offsets, self.dgrid, self.near, self.ck,
                              self.planes, self.n_planes],
                      outputs=[self.solid], device=self.device)
        wp.launch(ks.pressure_rows, dim=(self.n_dem, self.threads_per_sphere),
                  inputs=[self.dx4, self.dmodel, s["x"], s["kind"], s["eps"], self.solid, s["acc_pressure_sum"],
                          sph.cells.offsets, sph.grid, self.reach, self.ck, self.mass, self.planes, self.n_planes],
                  outputs=[self.part3], device=self.device)
        wp.launch(ks.pressure_share, dim=self.n_dem, inputs=[self.part3, self.pass_weight], outputs=[self.fp],
                  device=self.device)

    def after_step(self) -> None:
        self._step_in_exchange += 1
        if self._step_in_exchange < self.steps_per_exchange:
            return
        self._step_in_exchange = 0
        if not self.recording:
            self.exchange()

    def exchange(self) -> None:
        """Forces to the DEM engine, its steps, its data back (at the end of an exchange interval)."""
        self.exchanges += 1
        if self.n_dem == 0:
            return
        wp.launch(kc.total_force, dim=self.n_dem, inputs=[self.dcells.perm, self.fd, self.fp, self.fpin],
                  outputs=[self.force], device=self.device)
        if self.frozen or self.relaxing:
            return
        if self._pending:  # overlap: the DEM steps started after the previous exchange
            self.dem.step_end()
            self._fetch()
        self.dem.set_external(self.force)
        self.dem.step_begin(self.dem_steps)
        if self.overlap:
            self._pending = True
        else:
            self.dem.step_end()
            self._fetch()

    def restart_interval(self) -> None:
        """The next SPH step opens an exchange interval (after a relaxation of any length)."""
        self._step_in_exchange = 0

    def finish(self) -> None:
        """Wait for DEM steps still running (before output, checkpoints or the end)."""
        if self._pending:
            self.dem.step_end()
            self._fetch()
            self._pending = False

    # ---- diagnostics -----------------------------------------------------------------------------

    def sphere_fields(self) -> dict[str, np.ndarray]:
        """Per-sphere coupling quantities in id order (host): forces (N), porosity, fluid velocity."""
        if self.n_dem == 0:
            return {}
        perm = self.dcells.perm.numpy()[: self.n_dem]

        def id_order(a):
            h = a.numpy()[: self.n_dem]
            out = np.zeros_like(h)
            out[perm] = h
            return out

        fd, fp = id_order(self.fd), id_order(self.fp)
        return {"fluid_force": self.force.numpy()[: self.n_dem].copy(), "drag": fd, "pressure_force": fp,
                "pinned_force": self.fpin.numpy()[: self.n_dem].copy(), "porosity": id_order(self.eps_p),
                "fluid_velocity": id_order(self.vf), "fluid_density": id_order(self.rhof)}
