"""Parent side of the LIGGGHTS ranks: start them, wait for them, explain how they died.

The ranks run ``python -m sphdem.adapters.liggghts.child`` (under ``mpirun`` for more
than one rank) in their own session, with stdout and stderr in ``work_dir/liggghts.log``.
Every wait polls the processes every 20 ms, so a rank that dies (a LIGGGHTS error exits
the process, a crash kills it) is noticed within a fraction of a second; the exception
then carries LIGGGHTS's own error line, where in the input it happened (or at which DEM
step and simulated time, and in which command, while running), and the log path.
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from sphdem.errors import EngineFailure, InputError

from . import shm

ERROR_RE = re.compile(r"^(ERROR( on proc \d+)?:.*)$", re.M)


def _running(pid: int) -> bool:
    """Whether ``pid`` exists and is not a zombie (a dead rank waiting for mpirun to reap it)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
    except OSError:
        return False
    return stat[stat.rfind(b")") + 2:][:1] not in (b"Z", b"X")


class LiggghtsError(EngineFailure):
    """LIGGGHTS stopped (an error while running, a crash, a failed self-test): exit code 4."""


#: what a rank does for each command, as a failure message says it
DOING = {shm.CMD_STAMP: "while listing its atoms (a lost-particle check)",
         shm.CMD_SAVE: "while writing a restart file for a checkpoint:",
         shm.CMD_QUIT: "while quitting", shm.CMD_ATTACH: "while mapping the data segment at start-up",
         shm.CMD_OMEGA: "while writing the angular velocities"}


def rank_command(control: str, deck: Path, ranks: int) -> list[str]:
    cmd = [sys.executable, "-m", "sphdem.adapters.liggghts.child", control, str(deck)]
    if ranks == 1:
        return cmd
    mpirun = shutil.which("mpirun")
    if mpirun is None:
        raise InputError("dem.liggghts.ranks: more than one rank needs mpirun (Debian package openmpi-bin)")
    return [mpirun, "-np", str(ranks), "--bind-to", "none", "--oversubscribe", "-x", "PYTHONPATH"] + cmd


class RankProcess:
    """The running ranks of one engine and the control segment they share with it."""

    def __init__(self, control: shm.Control, deck_path: Path, deck_items: list[str], ranks: int,
                 log_path: Path, script: str = "", clock=None):
        self.ctl = control
        self.ranks = ranks
        #: LIGGGHTS step counter -> (DEM step of the run, simulated time), for failure messages
        self.clock = clock or (lambda ntimestep: (ntimestep, None))
        #: the last command: (command, argument, LIGGGHTS step when posted, sequence number, message)
        self.posted = None
        self.log_path = log_path
        self.items = deck_items
        self.script = script
        env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                   OMPI_MCA_btl_vader_single_copy_mechanism="none", PYTHONUNBUFFERED="1",
                   OMPI_MCA_mpi_yield_when_idle="1",
                   # large temporaries from the heap, not fresh mmaps (page faults every exchange)
                   MALLOC_MMAP_THRESHOLD_="33554432", MALLOC_TRIM_THRESHOLD_="67108864")
        env.setdefault("PYTHONPATH", "")
        self._log = open(log_path, "wb")
        self.proc = subprocess.Popen(rank_command(control.name, deck_path, ranks), stdout=self._log,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                     start_new_session=True)

    # ---- waiting ---------------------------------------------------------------------------
    def check(self) -> None:
        """Raise if the ranks have died or one reported a failure."""
        if self.proc.poll() is not None:
            raise self.failure(f"exited with status {self.proc.returncode}" if self.proc.returncode >= 0
                               else f"was killed by signal {signal.Signals(-self.proc.returncode).name}")
        for r in range(self.ranks):
            slot = self.ctl.slots[r]
            if slot.state == shm.FAILED:
                self._reap(2.0)
                raise self.failure(f"rank {r} reported a failure")
            if self.ranks > 1 and slot.pid and not _running(int(slot.pid)):
                error = self.failure(f"rank {r} of {self.ranks} (pid {int(slot.pid)}) died")
                self.kill()  # mpirun alone would take about a second to notice
                raise error

    def wait_done(self, seq: int, timeout: float | None = None, spin: float = 0.0) -> None:
        """Wait until every rank has finished command ``seq``."""
        deadline = None if timeout is None else time.monotonic() + timeout

        def check():
            self.check()
            if deadline is not None and time.monotonic() > deadline:
                self.kill()
                raise self.failure(f"did not answer within {timeout:g} s")

        for r in range(self.ranks):
            slot = self.ctl.slots[r]
            shm.wait_for(lambda: slot.done_seq, self.ctl.done_addr(r), lambda v: v == seq, check, spin=spin)

    def wait_state(self, state: int, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        for r in range(self.ranks):
            slot = self.ctl.slots[r]
            while slot.state < state:
                self.check()
                if time.monotonic() > deadline:
                    self.kill()
                    raise self.failure(f"did not start within {timeout:g} s")
                shm.futex_wait(self.ctl.done_addr(r), slot.done_seq, 0.02)

    def post(self, cmd: int, arg: int = 0) -> int:
        h = self.ctl.header
        h.cmd, h.cmd_arg = cmd, arg
        self.posted = (cmd, arg, int(h.ntimestep), (h.cmd_seq + 1) & 0xFFFFFFFF,
                       self.ctl.message() if cmd == shm.CMD_SAVE else "")
        h.cmd_seq = (h.cmd_seq + 1) & 0xFFFFFFFF
        shm.futex_wake(self.ctl.cmd_seq_addr)
        return h.cmd_seq

    # ---- ending ----------------------------------------------------------------------------
    def _reap(self, timeout: float) -> bool:
        try:
            self.proc.wait(timeout)
            return True
        except subprocess.TimeoutExpired:
            return False

    def kill(self) -> None:
        """End the ranks now. Under mpirun, only the ranks are killed: mpirun then ends the job
        in order (a killed mpirun leaves Open MPI's own segments in /dev/shm), reaped by a
        background thread that kills it only if it has not gone within 10 s."""
        self.killed = True
        if self.proc.poll() is None:
            if self.ranks == 1:
                self._killpg()
                self._reap(5.0)
            else:
                for slot in self.ctl.slots[: self.ranks] if hasattr(self.ctl, "slots") else []:
                    if slot.pid and _running(int(slot.pid)):
                        try:
                            os.kill(int(slot.pid), signal.SIGKILL)
                        except ProcessLookupError:
                            pass
                threading.Thread(target=self._reap_or_kill, daemon=True).start()
        self._log.close()

    def _killpg(self) -> None:
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # the ranks' own session: mpirun and all ranks
        except ProcessLookupError:
            pass

    def _reap_or_kill(self) -> None:
        if not self._reap(10.0):
            self._killpg()
            self._reap(5.0)

    killed = False

    def quit(self, timeout: float = 5.0) -> None:
        if self.proc.poll() is None and not self.killed:
            try:
                self.post(shm.CMD_QUIT)
            except (AttributeError, ValueError):
                pass  # control segment already released
            if not self._reap(timeout):
                self.kill()
        if not self._log.closed:
            self._log.close()

    # ---- explaining ------------------------------------------------------------------------
    log_mark = 0  #: length of the log when the ranks began serving commands

    def mark_log(self) -> None:
        """Note where the log stands once the ranks serve commands (the start-up's lines end there)."""
        self.log_mark = len(self.log_text())

    def log_text(self) -> str:
        try:
            self._log.flush()
        except ValueError:
            pass
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def failure(self, how: str) -> Exception:
        """The exception for ranks that ``how`` (exited, were killed, ...), with LIGGGHTS's words."""
        time.sleep(0.05)  # let the last lines of a dying process reach the log
        h = self.ctl.header
        phase = int(h.phase)
        log = self.log_text()
        screen = self.ctl.screen_text() if phase >= 3 else ""
        # the buffer holds a rank's own error text only where a rank reported a failure (the
        # parent also passes the path of a restart file through it)
        failed = any(self.ctl.slots[r].state == shm.FAILED for r in range(self.ranks))
        message = self.ctl.message().strip() if failed else ""
        errors = ERROR_RE.findall(screen + "\n" + log)
        error = errors[0][0].strip() if errors else ""
        said = ([f"LIGGGHTS said: {error}"] if error else []) + ([message] if message else [])
        if not said:  # while serving, LIGGGHTS prints into the screen buffer: the log's new lines are others'
            tail = [t for t in log[self.log_mark if phase >= 3 else 0:].strip().splitlines() if t.strip()][-6:]
            said.append("last lines of the log:\n    " + "\n    ".join(tail) if tail else
                        "LIGGGHTS printed no error (the process was killed from outside, or crashed)")
        if not how.startswith("rank"):  # the process LIGGGHTS runs in (or mpirun, which runs the ranks)
            how = f"{'its process' if self.ranks == 1 else 'mpirun'} (pid {self.proc.pid}) {how}"
        if phase >= 3:
            return self._running_failure(how, said)
        where = {1: "in its start-up self-test", 2: "while reading its input"}.get(phase, "at start")
        if phase == 2:
            where += self._input_position(int(h.input_line), bool(h.input_file), log, error)
        if phase == 2 and error and not message:  # a bad command or a missing file in the input: the user can fix it
            return InputError("\n  ".join([f"LIGGGHTS stopped {where}"] + said + [f"log: {self.log_path}"]))
        return LiggghtsError("LIGGGHTS", "\n  ".join([f"{how} {where}"] + said), log=str(self.log_path))

    def _running_failure(self, how: str, said: list[str]) -> LiggghtsError:
        """While serving commands: at which step (exact for a LIGGGHTS error, else the last step the
        rank was seen at) and in which command."""
        h = self.ctl.header
        done = int(h.ntimestep)  # after the last finished command
        exact = int(h.error_step) >= 0
        at = int(h.error_step) if exact else max(done, int(h.live_step))
        step, t = self.clock(at)
        doing = self._doing()
        if not exact and at > done:
            doing += f"; step {step} is the last it was seen at (every 0.25 s)"
        elif not exact:
            doing += f"; it had completed step {self.clock(done)[0]}"
        return LiggghtsError("LIGGGHTS", "\n  ".join([f"{how} {doing}"] + said), step, t, log=str(self.log_path))

    def _doing(self) -> str:
        """What the ranks were doing: the command in flight, or waiting for one."""
        if self.posted is None:
            return "while waiting for its first command"
        cmd, arg, start, seq, path = self.posted
        if all(self.ctl.slots[r].done_seq == seq for r in range(self.ranks)):
            return "while waiting for a command"
        if cmd == shm.CMD_STEP:
            first, last = self.clock(start + 1)[0], self.clock(start + arg)[0]
            return f"while running DEM steps {first} to {last}"
        return " ".join([DOING.get(cmd, f"in command {cmd}")] + ([path] if path else []))

    def _input_position(self, line: int, in_script: bool, log: str, error: str) -> str:
        if not in_script:
            if 1 <= line <= len(self.items):
                return f" (generated input, command {line}: `{self.items[line - 1]}`)"
            return ""
        # LIGGGHTS echoes each script line before running it: follow the echoes through the
        # script; the last one matched before the ERROR is the command that failed
        before = log[: log.find(error)] if error and error in log else log
        try:
            script = [t.strip() for t in Path(self.script).read_text(errors="replace").splitlines()]
        except OSError:
            return f" ({self.script})"
        at = -1
        for t in before.splitlines():
            t = t.strip()
            if t and t in script[at + 1:]:
                at = script.index(t, at + 1)
        if at < 0:
            return f" ({self.script})"
        return f" ({self.script}:{at + 1}: `{script[at]}`)"
