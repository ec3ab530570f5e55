"""Warp DEM: the in-house GPU DEM engine behind the :class:`DemEngine` interface.

Spheres with translation and rotation, the LIGGGHTS hooke/stiffness + tangential-history
contact law (see laws.py), walls (planes, boxes, STL meshes, optionally moving), the seed's
bonded stones and rigid clumps. Time integration is velocity Verlet as LIGGGHTS nve/sphere
and multisphere; the very first force pass, like LIGGGHTS's set-up, does not advance shear.
Internally particles are sorted by cell and every kernel gathers per particle, so a run is
deterministic on a device; the interface speaks id order (row = id - 1).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import warp as wp

from sphdem.errors import CaseError, SimulationAborted

from ..dem_build import build_particles, dem_box
from ..dem_engine import DemEngine
from . import kernels_forces as kf
from . import kernels_integrate as ki
from .arrays import (CLUMP_STATE, SLOT_FIELDS, ParticleArrays, bond_arrays, clump_arrays, contact_law,
                     material_pairs, wall_arrays, wall_slots, wall_structs)
from .constants import WALL_SLOTS
from .laws import restitution_damping_factor
from .neighbours import Grid, PairLists, cell_size, skin_length
from .stepping import MAX_BATCH, Stepper
from .stones import build_bonds, build_clumps, damping_masses
from .walls import build_walls


class WarpDem(DemEngine):
    """Warp DEM on ``device`` ("cpu" or "cuda[:n]") for the ``[dem]`` section of ``case``."""

    name = "warp_dem"

    def __init__(self, case, device: str = "cpu", work_dir: Path | None = None):
        spec = case.dem
        if spec is None:
            raise CaseError("dem", "the Warp DEM engine needs a [dem] section")
        wp.init()
        self.device = wp.get_device(device)
        self.spec = spec
        self._build_model(case)
        self._step = 0
        #: step after which the last displacement check was queued (its flags are read at the
        #: step after it) and the step after which the next one is due: the schedule depends
        #: only on the run, not on how the steps are split into step(n) calls
        self._check_step, self._check_due = 0, 0
        self._allocate()
        self.wall_offset_host = self.walls.offsets(0.0)
        self.wall_vel_host = self.walls.velocities(0.0)
        self._push_walls()

        skin = skin_length(self.particles.radius, spec.warp_dem.skin)
        lo, hi = self._grid_box(case)
        self.lists = PairLists(self, Grid(lo, hi, cell_size(self.particles.radius, skin)), skin)
        self.stepper = Stepper(self, spec.warp_dem.cuda_graphs)
        self._set_check_limit()
        self._place_members(set_x=True)
        self.lists.rebuild()
        self._setup_forces()  # LIGGGHTS set-up pass: forces for the first half kick, shear untouched

    def _build_model(self, case) -> None:
        """The host-side model: particles, walls, bonds and clumps of the case's [dem] section."""
        spec = self.spec
        self.particles = parts = build_particles(spec, "warp_dem", domain=case.domain, base_dir=case.base_dir)
        self._n = parts.n
        self._dt = float(spec.dt)
        self.ids = parts.ids
        self.group = parts.group
        self.group_names = parts.group_names
        self.body = parts.body
        g = spec.gravity if spec.gravity is not None else case.physics.gravity
        self.gravity = np.asarray(g, dtype=float)
        self.walls = build_walls(spec, case.base_dir)
        #: the fluid's box, whose periodic axes Warp DEM does not wrap (spheres there need DEM walls)
        self.fluid_domain = getattr(case, "domain", None)
        self.bonds = build_bonds(spec, parts)
        self.clumps = build_clumps(parts)

    def _allocate(self) -> None:
        """Device arrays of the model: particles (two sorted sets), loads, materials, walls,
        bonds, clumps, wall-contact slots and the float32 outputs."""
        parts, n, d, spec = self.particles, self._n, self.device, self.spec
        dmass = damping_masses(parts, self.clumps, spec.warp_dem.bonded_damping_mass)
        self.p = ParticleArrays.zeros(n, d)
        self.q = ParticleArrays.zeros(n, d)
        if n:
            for name, data in (("x", parts.position), ("v", parts.velocity), ("w", parts.angular_velocity),
                               ("radius", parts.radius), ("mass", parts.mass), ("dmass", dmass),
                               ("material", parts.material), ("clump", self.clumps.clump_of_row),
                               ("row", np.arange(n, dtype=np.int32))):
                getattr(self.p, name).assign(np.asarray(data))
        self.inv = wp.array(np.arange(n, dtype=np.int32), dtype=wp.int32, device=d) if n else \
            wp.zeros(0, dtype=wp.int32, device=d)
        self.ext_f = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.ext_t = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.mat_pair = wp.array(material_pairs(spec.materials), dtype=wp.float64, device=d)
        self.n_mat = len(spec.materials)
        self.cap_total = int(spec.warp_dem.tangential_limit == "total")
        self.walls_dev = wall_arrays(self.walls, d)
        self.wall_planes, self.wall_meshes, self.wall_motion = wall_structs(self.walls_dev)
        self.bonds_dev = bond_arrays(self.bonds, d)
        self.clumps_dev = clump_arrays(self.clumps, d)
        self.slot_sets, self.wall_contacts = wall_slots(n, d)
        self.slot_parity = 0  # the set the next force pass reads; it writes the other
        self._out = {k: wp.zeros(n, dtype=wp.vec3, device=d) for k in ("x", "v", "w")}
        self._radii = wp.array(parts.radius.astype(np.float32), dtype=wp.float32, device=d) if n else \
            wp.zeros(0, dtype=wp.float32, device=d)
        vol = (4.0 / 3.0 * np.pi * parts.radius**3).astype(np.float32)
        self._volumes = wp.array(vol, dtype=wp.float32, device=d) if n else wp.zeros(0, dtype=wp.float32, device=d)

    # ---- DemEngine interface ---------------------------------------------------------------
    @property
    def n(self) -> int:
        return self._n

    @property
    def dt(self) -> float:
        return self._dt

    @property
    def time(self) -> float:
        return self._step * self._dt

    @property
    def steps(self) -> int:
        return self._step

    def radii(self):
        return self._radii

    def volumes(self):
        return self._volumes

    def positions(self):
        return self._to_rows(self.p.x, "x")

    def velocities(self):
        return self._to_rows(self.p.v, "v")

    def angular_velocities(self):
        return self._to_rows(self.p.w, "w")

    def set_external(self, forces, torques=None) -> None:
        self._set_rows(self.ext_f, forces)
        if torques is None:
            self.ext_t.zero_()
        else:
            self._set_rows(self.ext_t, torques)

    def step(self, n: int = 1) -> None:
        for _ in range(int(n)):
            self.stepper.run("A")
            self._step += 1
            if self.walls.moving:
                self._update_walls(self.time)
                self._set_check_limit()
            if self._step == self._check_step + 1:  # the last check's flags, read while phase A runs
                self._read_flags()
            self.stepper.run("B")
            self.slot_parity ^= 1
            if self._step >= self._check_due:
                self.stepper.after_batch()
                self._check_step = self._step

    def frame_fields(self) -> dict[str, np.ndarray]:
        inv = self.inv.numpy()
        return {"position": self.p.x.numpy()[inv], "velocity": self.p.v.numpy()[inv],
                "angular_velocity": self.p.w.numpy()[inv], "force": self.p.f.numpy()[inv],
                "radius": self.particles.radius.copy(), "id": self.ids, "group": self.group, "body": self.body}

    def save_state(self) -> dict:
        st = {"step": np.array(self._step), "n": np.array(self._n)}
        st.update(self.p.numpy())
        for k in ("inv", "ext_f", "ext_t"):
            st[k] = getattr(self, k).numpy()
        st["bond_shear"] = self.bonds_dev["shear"].numpy()
        for k in SLOT_FIELDS:
            st[f"slot_{k}"] = getattr(self.slot_sets[self.slot_parity], k).numpy()
        st["slot_force"] = self.wall_contacts.force.numpy()
        st["flags"] = self.stepper.flags_array()
        st["check"] = np.array([self._check_step, self._check_due])
        for k in CLUMP_STATE:
            st[f"clump_{k}"] = self.clumps_dev[k].numpy()
        st.update({f"lists_{k}": v for k, v in self.lists.state().items()})
        return st

    def load_state(self, state: dict) -> None:
        if int(state["n"]) != self._n:
            raise CaseError("dem", f"the checkpoint holds {int(state['n'])} particles, the case {self._n}")
        self._step = int(state["step"])
        self.p.assign(state)
        for k in ("inv", "ext_f", "ext_t"):
            getattr(self, k).assign(state[k])
        self.bonds_dev["shear"].assign(state["bond_shear"])
        for k in SLOT_FIELDS:
            getattr(self.slot_sets[self.slot_parity], k).assign(state[f"slot_{k}"])
        self.wall_contacts.force.assign(state["slot_force"])
        self.stepper.set_flags(state["flags"])
        # checkpoints from before the schedule was saved were written with a check just queued
        self._check_step, self._check_due = (int(c) for c in state.get("check", (self._step, self._step)))
        for k in CLUMP_STATE:
            self.clumps_dev[k].assign(state[f"clump_{k}"])
        self.lists.restore({k[len("lists_"):]: v for k, v in state.items() if k.startswith("lists_")})
        self.stepper.invalidate()
        self._update_walls(self.time)
        self._set_check_limit()

    # ---- Warp DEM extras ---------------------------------------------------------------
    def wall_forces(self) -> dict[str, np.ndarray]:
        """Total force (N) the particles exert on each wall primitive (box faces separately)."""
        keys = self.slot_sets[self.slot_parity].key.numpy()
        force = self.wall_contacts.force.numpy()
        labels = self.walls.key_labels()
        out = {label: np.zeros(3) for label in labels}
        ok = keys >= 0
        for k in np.unique(keys[ok]):
            out[labels[k]] = -force[keys == k].sum(axis=0)
        return out

    def describe(self) -> str:
        parts = self.particles
        bonded = sum(s.representation == "bonded" for s in parts.stones)
        lines = [f"Warp DEM on {self.device}: {self._n} spheres, {bonded} bonded stones ({self.bonds.count} bonds), "
                 f"{self.clumps.count} clumps, {self.walls.n_planes} planes, {len(self.walls.meshes)} meshes"]
        if self._n:
            m = parts.mass.min()
            worst = max(self.spec.materials, key=lambda mt: mt.stiffness_normal)
            k = worst.stiffness_normal
            zeta = restitution_damping_factor(worst.restitution)
            tc = np.pi / np.sqrt(k / m) / np.sqrt(1 - zeta**2)
            lines.append(f"  dt = {self._dt:.3g} s = contact time / {tc / self._dt:.0f} (sphere-wall, smallest "
                         f"sphere, stiffest material); grid {self.lists.grid.dims.tolist()} cells of "
                         f"{self.lists.grid.h:.3g} m, skin {self.lists.skin:.3g} m")
        dom = self.fluid_domain
        open_axes = [a for a in dom.periodic if not self.spec.closed_by_walls(a, dom.min, dom.max)] if dom else []
        if open_axes and self._n:
            lines.append(f"  note: Warp DEM has no periodic boundaries; the fluid's periodic axes "
                         f"({', '.join(open_axes)}) are open sides for the spheres, no DEM walls close "
                         f"them (LIGGGHTS is periodic there)")
        return "\n".join(lines)

    # ---- stepping ------------------------------------------------------------------------
    def _read_flags(self) -> None:
        """Act on the last check (abort, rebuild) and schedule the next one: after as many steps
        as the lists cover from the check on, at most MAX_BATCH (1 while walls move)."""
        covered, overflow, bad, covered_fresh = self.stepper.flags()
        if overflow:
            raise SimulationAborted(f"a particle touched more than {WALL_SLOTS} wall features at once",
                                    self.time, self._step, [])
        if bad:
            self._abort_nonfinite()
        if covered < 1:
            self.lists.rebuild()
            self.stepper.invalidate()
            covered = covered_fresh
        batch = 1 if self.walls.moving else max(1, min(MAX_BATCH, covered))
        self._check_due = self._check_step + batch

    def _setup_forces(self) -> None:
        if self._n == 0:
            return
        for kernel, args in self.force_launches(update=0):
            wp.launch(kernel, self._n, inputs=args, device=self.device)
        self.slot_parity ^= 1
        if self.clumps.count:
            c = self.clumps_dev
            p = self.p
            wp.launch(ki.clump_reduce, self.clumps.count,
                      inputs=[c["rows_start"], c["rows"], self.inv, p.x, p.f, p.t, c["xcm"], c["fcm"],
                              c["tcm"]], device=self.device)

    def force_launches(self, update: int) -> list[tuple]:
        """(kernel, arguments) of the force pass for the current buffers and slot parity."""
        p = self.p
        b = self.bonds_dev
        ls = self.lists
        out = [(kf.pair_forces, [
            p.x, p.v, p.w, p.radius, p.mass, p.dmass, p.material, p.row, self.inv, self.ext_f, self.ext_t,
            wp.vec3d(*self.gravity), self.mat_pair, self.n_mat, ls.start, ls.nb_j, ls.nb_shear,
            b["start"], b["partner"], b["rest"], b["kn"], b["kt"], b["gn"], b["gt"], b["mu"], b["cohesion"], b["shear"],
            self._dt, update, self.cap_total, p.f, p.t])]
        if not self.walls.names:
            return out
        law = contact_law(self.mat_pair, self.n_mat, self._dt, update, self.cap_total)
        out.append((kf.wall_forces, [
            p.x, p.v, p.w, p.radius, p.dmass, p.material, p.row, self.wall_planes, self.wall_meshes, self.wall_motion,
            ls.cand_start, ls.cand_tri, self.slot_sets[self.slot_parity], self.slot_sets[1 - self.slot_parity],
            self.wall_contacts, law, p.f, p.t, ls.flag]))
        return out

    def member_args(self, set_x: bool) -> list:
        c = self.clumps_dev
        p = self.p
        return [p.clump, p.row, c["displace"], c["xcm"], c["vcm"], c["omega"], c["quat"], int(set_x), p.x, p.v, p.w]

    def _place_members(self, set_x: bool) -> None:
        if not self.clumps.count:
            return
        wp.launch(ki.clump_members, self._n, inputs=self.member_args(set_x), device=self.device)

    def _update_walls(self, t: float) -> None:
        self.wall_offset_host = self.walls.offsets(t)
        self.wall_vel_host = self.walls.velocities(t)
        self._push_walls()

    def _set_check_limit(self) -> None:
        # only meshes have candidate lists that a moving wall can outrun; planes are tested whole
        meshes = self.walls.mesh_wall
        speed = float(np.max(np.linalg.norm(self.wall_vel_host[meshes], axis=1))) if meshes else 0.0
        self.lists.set_check_limit(self.lists.wall_shift(), speed, self._dt)

    def _push_walls(self) -> None:
        if len(self.walls.names):
            self.walls_dev["wall_offset"].assign(self.wall_offset_host)
            self.walls_dev["wall_vel"].assign(self.wall_vel_host)

    def _abort_nonfinite(self):
        x = self.p.x.numpy()
        bad = np.nonzero(~np.all(np.isfinite(x), axis=1))[0]
        rows = self.p.row.numpy()[bad]
        raise SimulationAborted("DEM positions became non-finite (time step too large for the stiffness?)",
                                self.time, self._step,
                                [{"id": int(self.ids[r]), "position": x[s].tolist()} for s, r in zip(bad, rows)])

    # ---- helpers ---------------------------------------------------------------------------
    def _to_rows(self, src, key: str):
        if self._n:
            wp.launch(ki.vec_to_rows_f32, self._n, inputs=[src, self.p.row, self._out[key]], device=self.device)
        return self._out[key]

    def _set_rows(self, dst, values) -> None:
        if isinstance(values, wp.array):
            if values.shape[0] != self._n:
                raise ValueError(f"expected {self._n} rows, got {values.shape[0]}")
            if values.device != self.device:
                values = values.to(self.device)
            if values.dtype == wp.vec3d:
                wp.copy(dst, values)
            else:
                wp.launch(ki.rows_to_vec_f64, self._n, inputs=[values, dst], device=self.device)
        else:
            a = np.asarray(values, dtype=float).reshape(self._n, 3)
            dst.assign(a)

    def _grid_box(self, case) -> tuple[np.ndarray, np.ndarray]:
        box = dem_box(self.spec, case.domain)
        if box is not None:
            return box
        pts = [self.particles.position] if self._n else []
        pts += [m.vertices for m in self.walls.meshes]
        allp = np.concatenate(pts) if pts else np.zeros((1, 3))
        r = float(self.particles.radius.max()) if self._n else 1.0
        return allp.min(axis=0) - 4 * r, allp.max(axis=0) + 4 * r
