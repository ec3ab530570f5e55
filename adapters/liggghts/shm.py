"""The shared memory through which the engine and the LIGGGHTS ranks exchange data.

Two POSIX shared-memory segments per engine, both created by the parent:

- the *control* segment, created before the ranks start (its size depends only on the
  rank count): ``Header`` (commands, counters, status), one ``RankSlot`` per rank
  (progress counter, state, atom count, timings), LIGGGHTS's screen text of the
  current command (``SCREEN_BYTES``) and a message buffer (``MESSAGE_BYTES``: a rank's
  error text, or a path for SAVE);
- the *data* segment, created once the ranks know how many atoms the input made
  (``Header.max_id``), named in ``Header.data_name``: ``capacity`` rows per array, row
  i = the particle with id ``ids[i]`` (id order, always)::

      x, v, omega     float64 (cap, 3)  written by the ranks after every command (omega: when asked)
      force, torque   float64 (cap, 3)  external load, written by the parent
      radius, mass    float64 (cap,)    written by the ranks at start-up
      type            int32   (cap,)    LIGGGHTS atom type, written at start-up
      stamp           int64   (cap,)    command number that last wrote the row (lost atoms)

The parent unlinks each name as soon as every rank has mapped it; from then on the
memory lives only as long as some process maps it, so no crash of any side can leave a
segment behind in ``/dev/shm``. Native byte order (x86-64), every block 64-byte aligned.

Synchronisation: the parent writes the inputs, then the command, then increments
``cmd_seq`` and wakes the ranks (Linux futex on that word). Each rank runs the command,
writes its rows, stores ``cmd_seq`` into its slot's ``done_seq`` and wakes the parent.
x86-64 keeps stores in program order, and every wait passes through the futex system
call, so a reader that sees the new counter also sees the data written before it.
Waits time out every few tens of milliseconds to check that the other side is alive.
"""
from __future__ import annotations

import ctypes
import mmap
import os
import time

import numpy as np

MAGIC = 0x4C47_4D45_4448_5053  # "SPHDEMGL" little-endian
VERSION = 2
MAX_RANKS = 256
SCREEN_BYTES = 1 << 20  # one command's screen output, with room for warnings printed every step
MESSAGE_BYTES = 1 << 14
ALIGN = 64

# commands (Header.cmd)
CMD_STEP = 1  # arg = number of DEM steps
CMD_STAMP = 2  # write the stamp of every local row (finds lost atoms)
CMD_SAVE = 3  # write a restart file; the path is in the message buffer
CMD_QUIT = 4  # close LIGGGHTS and exit
CMD_ATTACH = 5  # map the data segment named in the header and fill it
CMD_OMEGA = 6  # write the angular velocities (not written by STEP unless asked for)

# rank states (RankSlot.state)
STARTING, ATTACHED, READY, FAILED, EXITED = 0, 1, 2, 3, 4

# Header.load_flags bits
FORCE_CHANGED = 1  # the parent wrote new forces since the last command
TORQUE_CHANGED = 2  # ... new torques
TORQUE_NONZERO = 4  # some torque is non-zero (the per-step torque callback is needed)
WANT_OMEGA = 8  # STEP writes the angular velocities too (the parent reads them every step)


class RankSlot(ctypes.Structure):
    _fields_ = [
        ("done_seq", ctypes.c_uint32),  # futex word: last command finished
        ("state", ctypes.c_int32),
        ("nlocal", ctypes.c_int64),  # atoms this rank owns after the last command
        ("pid", ctypes.c_int64),
        ("run_seconds", ctypes.c_double),  # wall time of LIGGGHTS's own `run` in the last command
        ("exchange_seconds", ctypes.c_double),  # wall time of this rank's whole command
        ("pad", ctypes.c_int64 * 3),
    ]


class Header(ctypes.Structure):
    _fields_ = [
        ("magic", ctypes.c_uint64),
        ("version", ctypes.c_uint32),
        ("nranks", ctypes.c_int32),
        ("total_bytes", ctypes.c_int64),
        ("parent_pid", ctypes.c_int64),
        ("parent_start", ctypes.c_int64),  # parent's start time (clock ticks since boot): pid-reuse guard
        ("cmd_seq", ctypes.c_uint32),  # futex word: number of the command posted last
        ("cmd", ctypes.c_int32),
        ("cmd_arg", ctypes.c_int64),
        ("load_flags", ctypes.c_int32),
        ("phase", ctypes.c_int32),  # rank 0: 0 start-up, 1 self-test, 2 input, 3 serving
        ("ntimestep", ctypes.c_int64),  # LIGGGHTS step counter (rank 0)
        ("natoms", ctypes.c_int64),  # LIGGGHTS global atom count (rank 0)
        ("dt", ctypes.c_double),
        ("input_line", ctypes.c_int32),  # 1-based line of the input being executed (rank 0)
        ("input_file", ctypes.c_int32),  # 0 = generated input, 1 = the user's script
        ("capacity", ctypes.c_int64),  # rows of the data segment
        ("max_id", ctypes.c_int64),  # largest atom id after start-up (rank 0)
        ("message_len", ctypes.c_int64),
        ("data_name", ctypes.c_char * 64),  # name of the data segment, set by the parent
        ("live_step", ctypes.c_int64),  # LIGGGHTS step counter as rank 0's watchdog last read it, also mid-run
        ("error_step", ctypes.c_int64),  # step counter of a rank that ends with an error (-1: none)
        ("pad", ctypes.c_int64 * 6),
    ]


def _up(n: int) -> int:
    return (n + ALIGN - 1) // ALIGN * ALIGN


class DataLayout:
    """Byte offsets of the per-particle arrays of a data segment with ``capacity`` rows."""

    FIELDS = (("x", np.float64, 3), ("v", np.float64, 3), ("omega", np.float64, 3),
              ("force", np.float64, 3), ("torque", np.float64, 3),
              ("radius", np.float64, 0), ("mass", np.float64, 0),
              ("type", np.int32, 0), ("stamp", np.int64, 0))

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.arrays: dict[str, tuple[int, np.dtype, tuple]] = {}
        off = 0
        for name, dtype, cols in self.FIELDS:
            shape = (capacity, cols) if cols else (capacity,)
            self.arrays[name] = (off, np.dtype(dtype), shape)
            off = _up(off + int(np.prod(shape)) * np.dtype(dtype).itemsize)
        self.total = max(off, ALIGN)


def control_size(nranks: int) -> tuple[int, int, int, int]:
    """(slots, screen, message, total) byte offsets of a control segment for ``nranks`` ranks."""
    slots = _up(ctypes.sizeof(Header))
    screen = _up(slots + ctypes.sizeof(RankSlot) * nranks)
    message = _up(screen + SCREEN_BYTES)
    return slots, screen, message, _up(message + MESSAGE_BYTES)


class Control:
    """A mapped control segment: header, rank slots and the two text buffers."""

    def __init__(self, buf, owner=None):
        self._owner = owner  # SharedMemory (parent) or mmap (rank): keeps the mapping alive
        self.header = Header.from_buffer(buf)
        self.nranks = self.header.nranks
        slots, screen, message, _ = control_size(self.nranks)
        self.slots = (RankSlot * self.nranks).from_buffer(buf, slots)
        self._screen = (ctypes.c_char * SCREEN_BYTES).from_buffer(buf, screen)
        self._message = (ctypes.c_char * MESSAGE_BYTES).from_buffer(buf, message)
        self.cmd_seq_addr = ctypes.addressof(self.header) + Header.cmd_seq.offset
        self.screen_addr = ctypes.addressof(self._screen)

    def done_addr(self, rank: int) -> int:
        return ctypes.addressof(self.slots[rank]) + RankSlot.done_seq.offset

    def screen_text(self) -> str:
        raw = bytes(self._screen)
        end = raw.find(b"\0")
        return raw[: end if end >= 0 else len(raw)].decode("utf-8", "replace")

    def write_message(self, text: str) -> None:
        data = text.encode("utf-8")[: MESSAGE_BYTES - 1]
        ctypes.memmove(self._message, data, len(data))
        self._message[len(data)] = b"\0"
        self.header.message_len = len(data)

    def message(self) -> str:
        n = int(self.header.message_len)
        return bytes(self._message[:n]).decode("utf-8", "replace")

    def release(self) -> None:
        """Drop every view into the buffer (required before the mapping can be closed)."""
        for name in ("header", "slots", "_screen", "_message"):
            self.__dict__.pop(name, None)


class Data:
    """A mapped data segment: numpy views of the per-particle arrays."""

    def __init__(self, buf, capacity: int, owner=None):
        self._owner = owner
        self.layout = DataLayout(capacity)
        self.arrays = {name: np.ndarray(shape, dtype, buffer=buf, offset=off)
                       for name, (off, dtype, shape) in self.layout.arrays.items()}

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def release(self) -> None:
        self.arrays = {}


def create_control(name: str, nranks: int):
    """Parent side: create and initialise a control segment; returns (SharedMemory, Control)."""
    from multiprocessing import shared_memory

    total = control_size(nranks)[3]
    shm = shared_memory.SharedMemory(create=True, size=total, name=name)
    h = Header.from_buffer(shm.buf)
    h.magic, h.version, h.nranks, h.total_bytes = MAGIC, VERSION, nranks, total
    h.parent_pid, h.parent_start = os.getpid(), process_start(os.getpid())
    h.cmd_seq = 1  # command 1 is the start-up itself: a rank reports done_seq = 1 when set up
    h.error_step = -1
    del h
    ctl = Control(shm.buf, shm)
    ctl.name = name
    return shm, ctl


def create_data(name: str, capacity: int):
    """Parent side: create a data segment of ``capacity`` rows; returns (SharedMemory, Data)."""
    from multiprocessing import shared_memory

    layout = DataLayout(capacity)
    shm = shared_memory.SharedMemory(create=True, size=layout.total, name=name)
    return shm, Data(shm.buf, capacity, shm)


def _map(name: str):
    fd = os.open(f"/dev/shm/{name}", os.O_RDWR)
    try:
        return mmap.mmap(fd, os.fstat(fd).st_size)
    finally:
        os.close(fd)


def attach_control(name: str) -> Control:
    """Rank side: map a control segment by name (no resource tracker involved)."""
    mm = _map(name)
    h = Header.from_buffer_copy(mm[: ctypes.sizeof(Header)])
    if h.magic != MAGIC or h.version != VERSION or h.total_bytes != len(mm):
        mm.close()
        raise RuntimeError(f"shared-memory segment {name} is not an sphdem control segment")
    ctl = Control(mm, mm)
    ctl.name = name
    return ctl


def attach_data(name: str, capacity: int) -> Data:
    """Rank side: map a data segment by name."""
    mm = _map(name)
    if len(mm) != DataLayout(capacity).total:
        mm.close()
        raise RuntimeError(f"shared-memory segment {name} does not hold {capacity} rows")
    return Data(mm, capacity, mm)


def process_start(pid: int) -> int:
    """Start time of process ``pid`` in clock ticks since boot (field 22 of /proc/pid/stat); -1 if gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
    except OSError:
        return -1
    return int(stat[stat.rfind(b")") + 2:].split()[19])


def alive(pid: int, start: int) -> bool:
    """Whether the process ``pid`` that started at ``start`` still runs (not a reused pid)."""
    return process_start(pid) == start


# ---- futex ---------------------------------------------------------------------------------

_libc = ctypes.CDLL(None, use_errno=True)
_syscall = _libc.syscall
_syscall.restype = ctypes.c_long
_SYS_futex = 202  # x86-64
_FUTEX_WAIT, _FUTEX_WAKE = 0, 1


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


def futex_wait(addr: int, expected: int, timeout: float) -> None:
    """Sleep while the 32-bit word at ``addr`` equals ``expected`` (at most ``timeout`` s)."""
    ts = _Timespec(int(timeout), int((timeout % 1.0) * 1e9))
    _syscall(ctypes.c_long(_SYS_futex), ctypes.c_void_p(addr), ctypes.c_int(_FUTEX_WAIT),
             ctypes.c_uint32(expected), ctypes.byref(ts), None, ctypes.c_int(0))


def futex_wake(addr: int) -> None:
    """Wake every process sleeping on the word at ``addr``."""
    _syscall(ctypes.c_long(_SYS_futex), ctypes.c_void_p(addr), ctypes.c_int(_FUTEX_WAKE),
             ctypes.c_int(0x7FFFFFFF), None, None, ctypes.c_int(0))


def wait_for(read, addr: int, ready, check, poll: float = 0.02, spin: float = 0.0) -> int:
    """Wait until ``ready(read())``; returns that value. ``check()`` runs at least every ``poll`` s.

    ``read`` reads the 32-bit futex word at ``addr``. ``spin`` seconds of busy polling come
    first: a reply that arrives within them costs no sleep/wake-up latency.
    """
    if spin > 0.0:
        end = time.perf_counter() + spin
        while time.perf_counter() < end:
            v = read()
            if ready(v):
                return v
    while True:
        v = read()
        if ready(v):
            return v
        futex_wait(addr, v, poll)
        v = read()
        if ready(v):
            return v
        check()
