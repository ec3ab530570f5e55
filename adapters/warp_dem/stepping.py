"""The kernel sequence of Warp DEM time steps, recorded for fast replay.

A step is two phases around the (rare) neighbour rebuild:

* ``A``: half kick and drift of spheres, clump integration, clump members placed;
* ``B``: force pass (contacts, bonds, walls), clump reduction, second half kick.

Steps are queued in batches of up to ``MAX_BATCH``. After a batch, ``C`` checks
displacements: it finds how many further steps the lists stay valid for, counting each
particle's displacement since the last rebuild plus its drift dt |v| per step at its current
speed, and one more step's drift for acceleration, against ``REBUILD_FRACTION`` of the skin;
and how many lists rebuilt now would. The host reads the result once per batch, at the next
step, while the device runs that step's phase A; it rebuilds when not even one step is
covered, and ends the next batch where the lists stop being covered (one step while walls
move). Batches do not end
with a ``step(n)`` call, so the run is the same however its steps are split into calls;
within a batch the host never waits for the device. Each phase's launches are recorded
once per buffer layout (rebuilds and the alternating wall-contact slot sets change it) and
replayed; on CUDA each phase is also captured as a CUDA graph.
"""
from __future__ import annotations

import warp as wp

from sphdem.errors import raise_if_device_error

from . import kernels_integrate as ki
from . import kernels_neighbours as kn

#: lists expire once |x - x_build| plus the drift dt |v| of the steps still to take, plus one
#: step's, exceeds this fraction of the skin (half the skin is the exact bound; the rest and
#: the extra step cover acceleration)
REBUILD_FRACTION = 0.45

#: most steps queued between two reads of the flags
MAX_BATCH = 32


class _Copy:
    """A recorded array copy (a launch-like command that a phase can hold and a graph capture)."""

    def __init__(self, dst, src):
        self.dst, self.src = dst, src

    def launch(self) -> None:
        wp.copy(self.dst, self.src)


class Stepper:
    """Builds, records and replays the launches of phases A, B and C."""

    def __init__(self, eng, use_graphs: bool):
        self.eng = eng
        self.device = eng.device
        self.use_graphs = bool(use_graphs) and self.device.is_cuda
        self._cmds: dict[str, list] = {}
        self._graphs: dict[str, object] = {}
        self._seen: set[str] = set()
        self._uncapturable: set[str] = set()
        self.flag_host = wp.array([1, 0, 0, 1], dtype=wp.int32, device="cpu", pinned=self.device.is_cuda)
        self.event = wp.Event(device=self.device) if self.device.is_cuda else None

    def invalidate(self) -> None:
        """Forget recorded launches and graphs (buffers were swapped or reallocated)."""
        self._cmds.clear()
        self._graphs.clear()
        self._seen.clear()

    def run(self, phase: str) -> None:
        key = f"{phase}{self.eng.slot_parity}"
        try:
            graph = self._graphs.get(key)
            if graph is not None:
                wp.capture_launch(graph)
                return
            cmds = self._cmds.get(key)
            if cmds is None:
                cmds = self._cmds[key] = self._record(phase)
            if self.use_graphs and key in self._seen and key not in self._uncapturable:  # capture on the second use
                try:
                    with wp.ScopedCapture(device=self.device, force_module_load=False) as cap:
                        for c in cmds:
                            c.launch()
                    self._graphs[key] = cap.graph
                    wp.capture_launch(cap.graph)
                    return
                except Exception:  # noqa: BLE001 - capture is an optimisation; plain launches stay correct
                    self._uncapturable.add(key)
            self._seen.add(key)
            for c in cmds:
                c.launch()
        except RuntimeError as e:  # a graph launch that fails, or memory for a recording
            self.raise_if_device_error(e)
            raise

    def raise_if_device_error(self, e: BaseException) -> None:
        """EngineFailure naming Warp DEM, its device and its step for Warp's error of a failing device."""
        raise_if_device_error(e, f"Warp DEM on {self.device}", self.eng.steps, self.eng.time)

    def after_batch(self) -> None:
        """Queue the displacement check, the copy of the flags to the host (and an event to wait
        for) and their reset."""
        self.run("C")
        if self.event is not None:
            self.device.stream.record_event(self.event)

    def flags(self) -> tuple[int, bool, bool, int]:
        """(steps the lists stay valid for, wall-slot overflow, non-finite, steps valid if
        rebuilt) of the last completed batch."""
        f = self._read_flags()
        return int(f[0]), bool(f[1]), bool(f[2]), int(f[3])

    def flags_array(self):
        """The pending flags (for checkpoints)."""
        return self._read_flags().copy()

    def _read_flags(self):
        """The flags on the host once the batch that wrote them is done: the host's one wait on
        the device per batch, where a kernel that failed in the batch surfaces."""
        try:
            if self.event is not None:
                wp.synchronize_event(self.event)
            return self.flag_host.numpy()
        except RuntimeError as e:
            self.raise_if_device_error(e)
            raise

    def set_flags(self, values) -> None:
        self.flag_host.assign(values)

    # ---- what the phases launch -------------------------------------------------------
    def _record(self, phase: str) -> list:
        eng = self.eng
        d = self.device
        rec = lambda k, dim, args: wp.launch(k, dim, inputs=args, device=d, record_cmd=True)  # noqa: E731
        cmds = []
        n = eng.n
        p = eng.p
        c = eng.clumps_dev
        nc = eng.clumps.count
        if phase == "C":  # one graph: the check, the flags to the host, their reset
            ls = eng.lists
            cmds = [rec(kn.displacement_check, n, [p.x, p.v, ls.x_build, ls.check_limit_dev, MAX_BATCH, ls.flag])] \
                if n else []
            return cmds + [_Copy(self.flag_host, ls.flag), rec(kn.reset_flags, 1, [MAX_BATCH, ls.flag])]
        if phase == "A":
            if n:
                cmds.append(rec(ki.sphere_half_step, n, [p.x, p.v, p.w, p.f, p.t, p.mass, p.radius, p.clump,
                                                         eng.dt, 1]))
            if nc:
                cmds.append(rec(ki.clump_first_half, nc, [c["xcm"], c["vcm"], c["angmom"], c["omega"], c["quat"],
                                                          c["moments"], c["mass"], c["fcm"], c["tcm"], eng.dt]))
                cmds.append(rec(ki.clump_members, n, eng.member_args(set_x=True)))
            return cmds
        if n:
            cmds += [rec(kernel, n, args) for kernel, args in eng.force_launches(update=1)]
        if nc:
            cmds.append(rec(ki.clump_reduce, nc, [c["rows_start"], c["rows"], eng.inv, p.x, p.f, p.t, c["xcm"],
                                                  c["fcm"], c["tcm"]]))
        if n:
            cmds.append(rec(ki.sphere_half_step, n, [p.x, p.v, p.w, p.f, p.t, p.mass, p.radius, p.clump,
                                                     eng.dt, 0]))
        if nc:
            cmds.append(rec(ki.clump_second_half, nc, [c["vcm"], c["angmom"], c["omega"], c["quat"], c["moments"],
                                                       c["mass"], c["fcm"], c["tcm"], eng.dt]))
            cmds.append(rec(ki.clump_members, n, eng.member_args(set_x=False)))
        return cmds
