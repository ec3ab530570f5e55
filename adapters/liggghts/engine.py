"""``LiggghtsDem``: Debian's LIGGGHTS 3.8.0 as a DEM engine, stepped over shared memory.

The engine builds the LIGGGHTS input from the case's ``[dem]`` section (or takes the
user's own script), starts the ranks (:mod:`.process`; one process, or ``mpirun -np N``),
and exchanges id-ordered arrays with them through shared memory (:mod:`.shm`) once per
``step``: forces/torques in, positions/velocities/angular velocities out. The load set
by ``set_external`` acts in both half-kicks of every following step (:mod:`.loads`).
docs/liggghts.md describes the process, the protocol and the failure handling.
"""
from __future__ import annotations

import itertools
import os
import secrets
import warnings
import weakref
from pathlib import Path

import numpy as np

from sphdem.errors import CaseError, SimulationAborted, raise_if_device_error

from ..dem_build import build_particles
from ..dem_engine import DemEngine
from . import shm
from .inputdeck import build_deck, build_restart_deck, check_time_step, script_deck
from .process import LiggghtsError, RankProcess

_counter = itertools.count()


def _close_segment(segment) -> None:
    """Close and unlink a SharedMemory even while views into it live on (e.g. in a traceback)."""
    try:
        segment.close()
    except BufferError:  # the mapping goes when its last view does
        segment._buf = segment._mmap = None
        segment.close()
    try:
        segment.unlink()
    except FileNotFoundError:
        pass


def _release(proc, segments):
    """Finalizer: kill the ranks and drop the segments of an engine that was never closed."""
    if proc is not None:
        proc.kill()
    for s in segments:
        _close_segment(s)


def keep_earlier_log(path: Path) -> Path:
    """``path`` free for this start's log: a log an earlier start left there (the run a --resume
    continues, the failure it ended with) is kept as liggghts.1.log, liggghts.2.log, ... in order."""
    if path.exists():
        k = 1
        while path.with_name(f"{path.stem}.{k}{path.suffix}").exists():
            k += 1
        path.rename(path.with_name(f"{path.stem}.{k}{path.suffix}"))
    return path


class LiggghtsDem(DemEngine):
    """LIGGGHTS in child process(es); every array in id order (row i = id ``ids[i]``)."""

    name = "liggghts"
    runs_concurrently = True  # LIGGGHTS steps in its own processes while the caller works

    def __init__(self, case, device: str, work_dir):
        import warp as wp

        self._wp = wp
        self.case = case
        self.spec = case.dem
        self.device = device
        self.work_dir = Path(work_dir)
        self.work_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = keep_earlier_log(self.work_dir / "liggghts.log")
        self._proc = None
        self._ctl = self._data = None
        self._segments: list = []
        self._finalizer = None
        self._cache: dict = {}
        opts = self.spec.liggghts
        self.ranks = opts.ranks
        if opts.script:
            self.particles = None
            deck = script_deck(case)
        else:
            self.particles = build_particles(self.spec, "liggghts", domain=case.domain, base_dir=case.base_dir)
            if self.ranks > 1 and any(s.representation == "clump" for s in self.particles.stones):
                raise CaseError("dem.liggghts.ranks", "stones (multisphere clumps) run on one rank in this "
                                "adapter; set ranks = 1")
            deck = build_deck(case, self.particles, self.work_dir)
            check_time_step(self.spec.dt, deck.types, self.spec.materials)
        self._deck = deck
        self._time0 = 0.0
        self._launch(deck)
        dt_lig = float(self._ctl.header.dt)
        if abs(dt_lig - self.spec.dt) > 1e-12 * self.spec.dt:
            self.close()
            raise CaseError("dem.dt", f"{self.spec.dt:g} s, but the LIGGGHTS input runs with timestep "
                            f"{dt_lig:g} s; make them equal (time is counted in steps of dem.dt)")
        n = self._n = self._data["x"].shape[0]
        self.ids = np.arange(1, n + 1, dtype=np.int64)
        if self.particles is not None:
            self.group = self.particles.group.copy()
            self.group_names = list(self.particles.group_names)
            self.body = self.particles.body.copy()
        else:  # a user's script: one group per atom type
            types = self._data["type"]
            present = sorted(set(types.tolist()))
            self.group_names = [f"type{t}" for t in present]
            self.group = np.searchsorted(present, types).astype(np.int32)
            self.body = np.full(n, -1, dtype=np.int32)
        self.lost = np.zeros(n, dtype=bool)
        self._alive = n
        self._omega_current = True  # written at start-up
        self._omega_used = False
        self._flags = 0
        self._torque_nonzero = False

    # ---- process ---------------------------------------------------------------------------
    def _launch(self, deck) -> None:
        opts = self.spec.liggghts
        name = f"sphdem_lg{os.getpid()}_{next(_counter)}_{secrets.token_hex(3)}"
        ctl_shm, self._ctl = shm.create_control(name, self.ranks)
        self._segments = [ctl_shm]
        if not deck.script:
            self._step0 = deck.step0  # a failure message counts DEM steps from it
        try:
            deck_path = deck.write(self.work_dir)
            self._proc = RankProcess(self._ctl, deck_path, deck.items, self.ranks, self.log_path, deck.script,
                                     clock=self._clock)
            self._finalizer = weakref.finalize(self, _release, self._proc, list(self._segments))
            try:
                self._proc.wait_state(shm.ATTACHED, opts.timeout)
            finally:
                self._unlink(ctl_shm)  # every rank has it mapped (or failed): the name can go
            self._proc.wait_done(1, opts.timeout)
            cap = int(self._ctl.header.max_id)
            data_shm, self._data = shm.create_data(name + "_d", cap)
            self._segments.append(data_shm)
            self._finalizer.detach()
            self._finalizer = weakref.finalize(self, _release, self._proc, list(self._segments))
            self._ctl.header.data_name = (name + "_d").encode()
            try:
                self._proc.wait_done(self._proc.post(shm.CMD_ATTACH), opts.timeout)
            finally:
                self._unlink(data_shm)
            self._proc.mark_log()
        except BaseException:
            self.close()
            raise
        # step counter at t = time0: the generated input knows it (moving walls use it), a script's not
        self._step0 = int(self._ctl.header.ntimestep) if deck.script else deck.step0

    def _clock(self, ntimestep: int) -> tuple[int, float]:
        """(DEM step of the run, simulated time, s) at LIGGGHTS's step counter ``ntimestep``."""
        steps = ntimestep - getattr(self, "_step0", ntimestep)
        return steps, self._time0 + steps * self.spec.dt

    @staticmethod
    def _unlink(segment) -> None:
        try:
            segment.unlink()
        except FileNotFoundError:
            pass

    def _require_open(self) -> None:
        if self._pending is not None:
            self.step_end()  # the shared arrays are the ranks' until the posted steps are done
        if self._proc is None:
            raise LiggghtsError("LIGGGHTS", "the engine is closed (after an error, or close())")

    def _command(self, cmd: int, arg: int = 0) -> None:
        self._require_open()
        try:
            self._proc.wait_done(self._proc.post(cmd, arg))
        except BaseException:
            self.close()
            raise

    # ---- DemEngine -------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self._n

    @property
    def dt(self) -> float:
        return self.spec.dt

    @property
    def steps(self) -> int:
        if self._ctl is not None:
            self._last_step = int(self._ctl.header.ntimestep)
        return self._last_step - self._step0

    _last_step = 0

    @property
    def time(self) -> float:
        return self._time0 + self.steps * self.spec.dt

    def _device_array(self, name: str, vec: bool = True):
        """Device copy of a shared array, refreshed once per step (the same array object each time)."""
        self._require_open()
        wp = self._wp
        entry = self._cache.get(name)
        if entry is None:
            shape = self._data[name].shape
            dev = wp.zeros(shape[0], dtype=wp.vec3 if vec else float, device=self.device)
            pinned = wp.get_device(self.device).is_cuda
            host = dev if not pinned else wp.zeros(shape[0], dtype=dev.dtype, device="cpu", pinned=True)
            entry = self._cache[name] = [dev, host, host.numpy().reshape(shape), -1]
        dev, host, view, version = entry
        if version != self._version:
            np.copyto(view, self._data[name], casting="same_kind")  # float64 -> float32 in one pass
            if host is not dev:
                try:
                    wp.copy(dev, host)
                except RuntimeError as e:
                    self._device_failure(e)
                    raise
            entry[3] = self._version
        return dev

    def _device_failure(self, e: BaseException) -> None:
        """EngineFailure for Warp's error of a failing device met while passing data to or from it."""
        raise_if_device_error(e, f"Warp on {self.device} (the arrays LIGGGHTS exchanges with it)", self.steps,
                              self.time)

    _version = 0

    def radii(self):
        return self._device_array("radius", vec=False)

    def volumes(self):
        if "volume" not in self._cache:
            v = (4.0 / 3.0 * np.pi * self._data["radius"] ** 3).astype(np.float32)
            self._cache["volume"] = self._wp.array(v, dtype=float, device=self.device)
        return self._cache["volume"]

    def masses(self):
        """Mass of each sphere as LIGGGHTS has it (a clump member: its body's mass), kg."""
        return self._device_array("mass", vec=False)

    def positions(self):
        """Sphere centres, m (wp.vec3, id order): one device array per quantity, refreshed by
        this call after each step (an array held from before a step is not updated by it)."""
        return self._device_array("x")

    def velocities(self):
        return self._device_array("v")

    def angular_velocities(self):
        self._fresh_omega()
        self._omega_used = True  # the caller reads them: have every step write them
        return self._device_array("omega")

    def _fresh_omega(self) -> None:
        """STEP writes angular velocities only when asked; fetch them if the last one did not."""
        if not self._omega_current:
            self._command(shm.CMD_OMEGA)
            self._omega_current = True

    def _host(self, a, what: str, buf: np.ndarray) -> None:
        """Copy a Warp/numpy (n, 3) array into ``buf`` (float64), checking its length."""
        try:
            arr = a.numpy() if hasattr(a, "numpy") else np.asarray(a)
        except RuntimeError as e:  # a device array: the copy is where a kernel that failed on it surfaces
            self._device_failure(e)
            raise
        if arr.size != buf.size:
            raise ValueError(f"{what}: {arr.size // 3} rows for {self.n} particles")
        np.copyto(buf, arr.reshape(buf.shape), casting="same_kind")

    def set_external(self, forces, torques=None) -> None:
        self._require_open()
        d = self._data
        self._host(forces, "forces", d["force"])  # straight into shared memory (float32 -> float64)
        self._flags |= shm.FORCE_CHANGED
        if torques is not None:
            self._host(torques, "torques", d["torque"])
            self._torque_nonzero = bool(np.any(d["torque"]))
            self._flags |= shm.TORQUE_CHANGED
        elif self._torque_nonzero:
            d["torque"][:] = 0.0
            self._torque_nonzero = False
            self._flags |= shm.TORQUE_CHANGED

    def step(self, n: int = 1) -> None:
        self.step_begin(n)
        self.step_end()

    def step_begin(self, n: int = 1) -> None:
        """Post ``n`` steps and return at once; :meth:`step_end` waits for them.

        Until then the shared arrays belong to the ranks: every other call waits for the
        steps first (set_external, positions(), frame_fields(), ...).
        """
        self.step_end()
        self._require_open()
        if n <= 0:
            return
        h = self._ctl.header
        want = shm.WANT_OMEGA if self._omega_used else 0
        h.load_flags = self._flags | want | (shm.TORQUE_NONZERO if self._torque_nonzero else 0)
        self._flags = 0
        self._omega_used = False
        self._pending = (self._proc.post(shm.CMD_STEP, n), bool(want))

    def step_end(self) -> None:
        if self._pending is None:
            return
        (seq, want), self._pending = self._pending, None
        try:
            self._proc.wait_done(seq)
        except BaseException:
            self.close()
            raise
        self._omega_current = want
        self._version += 1
        if sum(self._ctl.slots[r].nlocal for r in range(self.ranks)) < self._alive:
            self._lost_atoms()

    _pending = None

    def _lost_atoms(self) -> None:
        """Name the particles LIGGGHTS dropped (they left the box through a fixed boundary)."""
        self._command(shm.CMD_STAMP)
        seq = self._ctl.header.cmd_seq
        gone = np.nonzero((self._data["stamp"] != seq) & ~self.lost)[0]
        x = self._data["x"]
        report = [{"id": int(self.ids[i]), "position": x[i].tolist()} for i in gone]
        if self.spec.liggghts.on_lost == "stop":
            raise SimulationAborted(f"{len(gone)} DEM particle(s) left the LIGGGHTS box "
                                    "(positions are the last ones before they left)", self.time, self.steps,
                                    report)
        self.lost[gone] = True
        self._alive = int(np.count_nonzero(~self.lost))
        self._data["v"][gone] = 0.0
        self._data["omega"][gone] = 0.0
        ids = ", ".join(str(p["id"]) for p in report[:20]) + (" ..." if len(report) > 20 else "")
        warnings.warn(f"LIGGGHTS: {len(gone)} particle(s) left the box at t = {self.time:.6g} s and are kept "
                      f"frozen, flagged lost: ids {ids}", RuntimeWarning, stacklevel=2)

    def frame_fields(self) -> dict[str, np.ndarray]:
        self._require_open()
        self._fresh_omega()
        d = self._data
        return {"position": d["x"].copy(), "velocity": d["v"].copy(), "angular_velocity": d["omega"].copy(),
                "radius": d["radius"].copy(), "id": self.ids, "group": self.group, "body": self.body,
                "type": d["type"].copy(), "lost": self.lost.astype(np.int8),
                "external_force": d["force"].copy(), "external_torque": d["torque"].copy()}

    def describe(self) -> str:
        """One paragraph for the run log: what LIGGGHTS runs and where its log is."""
        p = self.particles
        what = (f"{self.n} spheres" + (f" ({len(p.stones)} stones as multisphere clumps)" if p.stones else "")
                if p is not None else f"{self.n} atoms from {self.spec.liggghts.script}")
        types = ", ".join(f"{i + 1}: {t.label}" for i, t in enumerate(self._deck.types)) or "from the script"
        return (f"LIGGGHTS 3.8.0 on {self.ranks} rank(s): {what}; atom types {types}\n"
                f"  input {self.work_dir / 'in.liggghts'}, log {self.log_path}")

    # ---- checkpoints -----------------------------------------------------------------------
    def _can_restart(self) -> None:
        if self.particles is None:
            raise NotImplementedError("checkpoints of a user's own LIGGGHTS script are not supported: the "
                                      "adapter cannot know which of its commands to repeat after read_restart")
        if any(s.representation == "clump" for s in self.particles.stones):
            raise NotImplementedError("LIGGGHTS-PUBLIC 3.8.0 cannot write restart data of multisphere clumps")

    def save_state(self) -> dict:
        """LIGGGHTS's restart file (atoms, contact history, walls) plus the adapter's own state."""
        self._can_restart()
        path = self.work_dir / f"restart_{int(self._ctl.header.ntimestep)}.liggghts"
        self._ctl.write_message(str(path))
        self._command(shm.CMD_SAVE)
        data = np.fromfile(path, dtype=np.uint8)
        path.unlink()
        return {"restart": data, "time0": self._time0, "step0": self._step0,
                "ntimestep": int(self._ctl.header.ntimestep), "force": self._data["force"].copy(),
                "torque": self._data["torque"].copy(), "lost": self.lost.copy(),
                "torque_nonzero": int(self._torque_nonzero)}

    def load_state(self, state: dict) -> None:
        self._can_restart()
        self._shutdown()
        path = self.work_dir / "resume.liggghts"
        np.asarray(state["restart"], dtype=np.uint8).tofile(path)
        step0, time0 = int(state["step0"]), float(state["time0"])
        deck = build_restart_deck(self.case, self.particles, self.work_dir, path, step0, time0)
        self._step0, self._time0 = step0, time0
        self._launch(deck)
        self.lost = np.asarray(state["lost"], dtype=bool).copy()
        self._alive = int(np.count_nonzero(~self.lost))
        # the new ranks start without load: they apply the saved one before their first step
        self._data["force"][:] = state["force"]
        self._data["torque"][:] = state["torque"]
        self._torque_nonzero = bool(int(state["torque_nonzero"]))
        self._flags = shm.FORCE_CHANGED | shm.TORQUE_CHANGED
        self._omega_current = True
        self._version += 1

    # ---- ending ----------------------------------------------------------------------------
    def _shutdown(self) -> None:
        self._pending = None  # steps still in flight end with the ranks
        if self._proc is not None:
            self._proc.quit()
            self._proc = None
        self._cache.clear()
        for name in ("_data", "_ctl"):
            seg = getattr(self, name, None)
            if seg is not None:
                seg.release()
            setattr(self, name, None)
        for s in self._segments:
            _close_segment(s)
        self._segments = []
        if self._finalizer is not None:
            self._finalizer.detach()
            self._finalizer = None

    def close(self) -> None:
        self._shutdown()
