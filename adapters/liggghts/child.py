"""A LIGGGHTS rank: ``python -m sphdem.adapters.liggghts.child CONTROL_SEGMENT DECK_JSON``.

Started by :class:`~.process.RankProcess` (directly for one rank, under ``mpirun``
for several). It holds the library handle, so a LIGGGHTS error that ends the process
(``exit(1)``, ``MPI_Abort``, a crash) ends only this process; the parent sees it within
its next wait and reads the error from the log and the screen buffer.

Life of a rank (``Header.phase``): 1 self-test (:mod:`.selftest`) -> 2 input (the deck:
commands and ``@hooks``) -> 3 serving commands until QUIT. A thread watches the parent
(pid and start time, and its own parent pid under mpirun) every 0.25 s, also during long
runs, and ends the process at once if the parent is gone.
"""
from __future__ import annotations

import ctypes
import json
import os
import sys
import threading
import time
import traceback

import numpy as np

from . import selftest, shm
from .library import Liggghts, MemoryScreen, line_buffer_stdout, on_c_exit
from .loads import LoadApplier, RowMap

PARENT_GONE = 4


class Watchdog:
    """Ends this process when the engine process (or, under mpirun, mpirun) has gone.

    Checked by a thread every 0.25 s: ctypes releases the GIL during library calls, so the
    check also runs while LIGGGHTS is inside a long ``run``. Once LIGGGHTS serves commands,
    rank 0's thread also copies LIGGGHTS's step counter into ``Header.live_step``: the step a
    rank killed mid-run had reached, to within 0.25 s.
    """

    def __init__(self, pid: int, start: int):
        self.pid, self.start, self.ppid = pid, start, os.getppid()
        self.step_to = None  # (LIGGGHTS step counter, header) once rank 0 serves commands

    def __call__(self) -> None:
        if os.getppid() != self.ppid or not shm.alive(self.pid, self.start):
            os._exit(PARENT_GONE)

    def run_in_thread(self) -> None:
        def watch():
            while True:
                self()
                if self.step_to is not None:
                    counter, header = self.step_to
                    header.live_step = counter.value
                time.sleep(0.25)

        threading.Thread(target=watch, name="sphdem-watchdog", daemon=True).start()


class Rank:
    def __init__(self, ctl: shm.Control, rank: int, deck: dict):
        self.ctl, self.rank, self.deck = ctl, rank, deck
        self.h = ctl.header
        self.slot = ctl.slots[rank]
        self.watchdog = Watchdog(self.h.parent_pid, self.h.parent_start)
        self.lmp = None
        self.data = None
        self.screen = None
        self.clumps = None
        self.applier = None
        self.need_setup = False
        self.counter = None  # LIGGGHTS's step counter, once its input has run
        cap = deck["capacity"]
        self.row_of_id = np.full(cap + 1, -1, dtype=np.int64)
        self.row_of_id[1:] = np.arange(cap)
        self.rowmap = RowMap(self.row_of_id)

    # ---- start-up ---------------------------------------------------------------------------
    def start(self) -> None:
        h = self.h
        args = ["-log", "none"]
        if self.rank == 0:
            h.phase = 1
        selftest.spheres(args)
        if self.deck.get("clumps"):
            selftest.clump(args)
        if self.rank == 0:
            h.phase = 2
        self.lmp = Liggghts(args + ["-echo", "screen"])
        for i, item in enumerate(self.deck["items"]):
            if self.rank == 0:
                h.input_line, h.input_file = i + 1, 0
            if item.startswith("@"):
                self.hook(item)
            else:
                self.lmp.command(item)
        self.lmp.command("echo none")
        lmp = self.lmp
        natoms = lmp.global_int("natoms")
        n = lmp.nlocal()
        ids = lmp.atom_scalar("id", n, ctypes.c_int)
        if self.deck["capacity"] == 0:  # a user's script: rows are ids 1..natoms
            if n and (ids.min() < 1 or ids.max() > natoms):
                raise RuntimeError(f"atom ids must be 1..{natoms} (found {ids.min()}..{ids.max()}); "
                                   "the adapter keeps rows in id order")
            self.row_of_id = np.concatenate([[-1], np.arange(natoms)]).astype(np.int64)
            self.rowmap = RowMap(self.row_of_id)
            self.applier.rowmap = self.rowmap
        self.slot.nlocal = n
        self.arm_error_step()
        if self.rank == 0:
            h.natoms, h.max_id, h.ntimestep = natoms, len(self.row_of_id) - 1, lmp.global_int("ntimestep")
            h.dt = lmp.global_double("dt")
            self.screen = MemoryScreen(self.ctl.screen_addr, shm.SCREEN_BYTES)
            lmp.screen = self.screen.file  # from now on LIGGGHTS prints into shared memory, not the log
            h.live_step = h.ntimestep
            self.watchdog.step_to = (self.counter, h)
            h.phase = 3

    def arm_error_step(self) -> None:
        """Have the step at which LIGGGHTS ends this process with an error (``exit(1)`` from
        Error::all, e.g. a variable dividing by zero in step 200 of a run) reach the parent."""
        self.counter = self.lmp.step_counter()
        self._on_exit = on_c_exit(lambda status: self.record_error_step())

    def record_error_step(self) -> None:
        if self.counter is not None:
            self.h.error_step = self.counter.value

    def hook(self, item: str) -> None:
        name, _, arg = item[1:].partition(" ")
        if name == "callback":
            self.applier = LoadApplier(self.lmp, self.rowmap)
        elif name == "clumps":
            from .multisphere import Clumps

            n_members = sum(len(s["rows"]) for c in self.deck["clumps"] for s in c["stones"])
            n_loose = self.deck["capacity"] - n_members
            self.row_of_id[n_loose + 1:] = -1  # ids of clump atoms: set by place()
            self.clumps = Clumps(self.lmp, self.deck["clumps"], self.row_of_id)
            self.clumps.place(n_loose)
            self.applier.clumps = self.clumps
        elif name == "script":
            if self.rank == 0:
                self.h.input_file = 1
            self.lmp.file(arg)
        else:
            raise RuntimeError(f"unknown deck hook {item!r}")

    # ---- commands ---------------------------------------------------------------------------
    def serve(self) -> None:
        h, slot = self.h, self.slot
        done_addr = self.ctl.done_addr(self.rank)
        last = 1
        slot.done_seq = last
        slot.state = shm.READY
        shm.futex_wake(done_addr)
        while True:
            shm.wait_for(lambda: h.cmd_seq, self.ctl.cmd_seq_addr, lambda v: v != last, self.watchdog, poll=0.25)
            seq, cmd = h.cmd_seq, h.cmd
            t0 = time.perf_counter()
            if cmd == shm.CMD_QUIT:
                return
            if self.screen is not None:
                self.screen.rewind()
            if cmd == shm.CMD_STEP:
                self.step(int(h.cmd_arg), int(h.load_flags))
            elif cmd == shm.CMD_ATTACH:
                self.attach()
            elif cmd == shm.CMD_OMEGA:
                self.write_omega()
            elif cmd == shm.CMD_STAMP:
                n = self.lmp.nlocal()
                self.data["stamp"][self.rowmap.update(self.lmp.atom_scalar("id", n, ctypes.c_int))] = seq
            elif cmd == shm.CMD_SAVE:
                self.lmp.command(f"write_restart {self.ctl.message()}")
                self.need_setup = True  # write_restart re-exchanges atoms: neighbour lists are stale
            else:
                raise RuntimeError(f"unknown command {cmd}")
            slot.exchange_seconds = time.perf_counter() - t0
            slot.done_seq = seq
            shm.futex_wake(done_addr)
            last = seq

    def attach(self) -> None:
        name = self.h.data_name.decode()
        cap = len(self.row_of_id) - 1
        self.data = shm.attach_data(name, cap)
        lmp, d = self.lmp, self.data
        n = lmp.nlocal()
        rows = self.rowmap.update(lmp.atom_scalar("id", n, ctypes.c_int))
        d["radius"][rows] = lmp.atom_scalar("radius", n)
        d["mass"][rows] = lmp.atom_scalar("rmass", n)
        d["type"][rows] = lmp.atom_scalar("type", n, ctypes.c_int)
        self.write_state()

    def step(self, nsteps: int, flags: int) -> None:
        d = self.data
        if flags & (shm.FORCE_CHANGED | shm.TORQUE_CHANGED):
            self.applier.apply(d["force"] if flags & shm.FORCE_CHANGED else None,
                               d["torque"] if flags & shm.TORQUE_CHANGED else None,
                               bool(flags & shm.TORQUE_NONZERO), d["x"])
        t0 = time.perf_counter()
        if self.need_setup:
            self.lmp.command(f"run {nsteps} post no")
            self.need_setup = False
        else:
            self.lmp.command(f"run {nsteps} pre no post no")
        self.slot.run_seconds = time.perf_counter() - t0
        self.write_state(omega=bool(flags & shm.WANT_OMEGA))

    def write_state(self, omega: bool = True) -> None:
        lmp, d, rm = self.lmp, self.data, self.rowmap
        n = lmp.nlocal()
        rm.update(lmp.atom_scalar("id", n, ctypes.c_int))
        rm.scatter(d["x"], lmp.atom_vec3("x", n))
        rm.scatter(d["v"], lmp.atom_vec3("v", n))
        if omega:
            rm.scatter(d["omega"], lmp.atom_vec3("omega", n))
        self.slot.nlocal = n
        if self.rank == 0:
            self.h.ntimestep = lmp.global_int("ntimestep")

    def write_omega(self) -> None:
        lmp, rm = self.lmp, self.rowmap
        n = lmp.nlocal()
        rm.update(lmp.atom_scalar("id", n, ctypes.c_int))
        rm.scatter(self.data["omega"], lmp.atom_vec3("omega", n))


def _finalize_mpi() -> None:
    try:
        ctypes.CDLL(None).MPI_Finalize()
    except (AttributeError, OSError):
        pass


def main(argv: list[str]) -> None:
    control_name, deck_path = argv
    rank = int(os.environ.get("OMPI_COMM_WORLD_RANK", os.environ.get("PMI_RANK", "0")))
    line_buffer_stdout()  # LIGGGHTS's own messages reach the log even if it crashes
    ctl = shm.attach_control(control_name)
    slot = ctl.slots[rank]
    slot.pid = os.getpid()
    slot.state = shm.ATTACHED
    shm.futex_wake(ctl.done_addr(rank))
    with open(deck_path) as f:
        deck = json.load(f)
    r = Rank(ctl, rank, deck)
    r.watchdog.run_in_thread()
    try:
        r.start()
        r.serve()
    except Exception as e:  # our own failure (self-test, hook): tell the parent, then leave
        text = f"rank {rank}: {e}" if isinstance(e, selftest.SelfTestFailed) else \
            f"rank {rank}: {type(e).__name__}: {e}\n{traceback.format_exc()}"
        ctl.write_message(text)
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
        r.record_error_step()
        slot.state = shm.FAILED
        shm.futex_wake(ctl.done_addr(rank))
        os._exit(3)
    if r.lmp is not None:
        r.lmp.screen = None  # the shared-memory screen is about to go away
        r.lmp.close()
    slot.state = shm.EXITED
    slot.done_seq = ctl.header.cmd_seq
    shm.futex_wake(ctl.done_addr(rank))
    _finalize_mpi()
    sys.stdout.flush()
    os._exit(0)  # not exit(): the handler of arm_error_step must not run after Python has finalised


if __name__ == "__main__":
    main(sys.argv[1:])
