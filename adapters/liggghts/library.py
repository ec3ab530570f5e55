"""ctypes binding to Debian's ``libliggghts.so.3`` (LIGGGHTS 3.8.0), used inside a rank.

Besides the C library interface (``lammps_open_no_mpi``, ``lammps_command``,
``lammps_extract_*``) the engine needs three C++ internals, each located by an exported
symbol and checked before use, never trusted blindly:

- the ``LAMMPS`` object's members, by their declaration order in ``lammps.h``
  (``modify`` at byte 80, ``screen`` at 128, ``logfile`` at 136); every class pointer
  found this way must point at an object whose ``lmp`` member points back at the handle;
- ``Modify::find_fix_id`` (returns the ``Fix*`` of a fix ID);
- ``FixExternal::set_callback`` (installs the per-step force callback); the fix found
  must carry FixExternal's vtable.

The force path is then proved end to end by the start-up self-test
(:mod:`sphdem.adapters.liggghts.selftest`).
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
import traceback

import numpy as np

P = ctypes.c_void_p
DPP = ctypes.POINTER(ctypes.POINTER(ctypes.c_double))
#: void cb(void *ptr, bigint step, int nlocal, int *ids, double **x, double **fext)
CALLBACK = ctypes.CFUNCTYPE(None, P, ctypes.c_int64, ctypes.c_int, ctypes.POINTER(ctypes.c_int), DPP, DPP)

# byte offsets of members of class LAMMPS (lammps.h, 3.8.0): pointers in declaration order
LMP_MEMBERS = ("memory", "error", "universe", "input", "atom", "update", "neighbor", "comm", "domain",
               "force", "modify", "group", "output", "timer")
OFF_SCREEN = 8 * (len(LMP_MEMBERS) + 2)  # after `MPI_Comm world` (pointer-sized in Open MPI) and `FILE *infile`
OFF_LOGFILE = OFF_SCREEN + 8

_SYM_FIND_FIX = "_ZN9LAMMPS_NS6Modify11find_fix_idEPKc"
_SYM_SET_CALLBACK = "_ZN9LAMMPS_NS11FixExternal12set_callbackEPFvPvliPiPPdS4_ES1_"
_SYM_VTABLE_FIX_EXTERNAL = "_ZTVN9LAMMPS_NS11FixExternalE"


class LibraryError(RuntimeError):
    """The library does not look like the LIGGGHTS build this adapter was written for."""


def _load():
    name = ctypes.util.find_library("liggghts") or "libliggghts.so.3"
    try:
        lib = ctypes.CDLL("libliggghts.so.3", mode=ctypes.RTLD_GLOBAL)
    except OSError:
        lib = ctypes.CDLL(name, mode=ctypes.RTLD_GLOBAL)  # Open MPI's plug-ins need RTLD_GLOBAL
    lib.lammps_open_no_mpi.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_char_p), ctypes.POINTER(P)]
    lib.lammps_close.argtypes = [P]
    lib.lammps_file.argtypes = [P, ctypes.c_char_p]
    lib.lammps_command.argtypes = [P, ctypes.c_char_p]
    lib.lammps_command.restype = P
    lib.lammps_extract_global.argtypes = [P, ctypes.c_char_p]
    lib.lammps_extract_global.restype = P
    lib.lammps_extract_atom.argtypes = [P, ctypes.c_char_p]
    lib.lammps_extract_atom.restype = P
    lib.lammps_extract_fix.argtypes = [P, ctypes.c_char_p, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int]
    lib.lammps_extract_fix.restype = P
    getattr(lib, _SYM_FIND_FIX).argtypes = [P, ctypes.c_char_p]
    getattr(lib, _SYM_FIND_FIX).restype = P
    getattr(lib, _SYM_SET_CALLBACK).argtypes = [P, CALLBACK, P]
    return lib


class Liggghts:
    """One LIGGGHTS instance in this process."""

    def __init__(self, args: list[str]):
        self.lib = _load()
        argv = [b"liggghts"] + [a.encode() for a in args]
        arr = (ctypes.c_char_p * len(argv))(*argv)
        self.handle = P()
        self.lib.lammps_open_no_mpi(len(argv), arr, ctypes.byref(self.handle))
        if not self.handle.value:
            raise LibraryError("lammps_open_no_mpi returned no instance")
        self._words = (ctypes.c_void_p * (OFF_LOGFILE // 8 + 1)).from_address(self.handle.value)
        for i, member in enumerate(LMP_MEMBERS):
            obj = self._words[i]
            if not obj or ctypes.c_void_p.from_address(obj + 8).value != self.handle.value:
                raise LibraryError(f"LAMMPS::{member} is not where lammps.h of 3.8.0 puts it")
        self._callbacks = []  # keep ctypes callback objects alive
        self._views: dict = {}

    # ---- commands -------------------------------------------------------------------------
    def command(self, line: str) -> None:
        self.lib.lammps_command(self.handle, line.encode())

    def file(self, path: str) -> None:
        self.lib.lammps_file(self.handle, path.encode())

    def close(self) -> None:
        if self.handle.value:
            self.lib.lammps_close(self.handle)
            self.handle = P()

    # ---- data access ----------------------------------------------------------------------
    def global_int(self, name: str, bigint: bool = True) -> int:
        ptr = self.lib.lammps_extract_global(self.handle, name.encode())
        return (ctypes.c_int64 if bigint else ctypes.c_int).from_address(ptr).value

    def global_double(self, name: str) -> float:
        return ctypes.c_double.from_address(self.lib.lammps_extract_global(self.handle, name.encode())).value

    def nlocal(self) -> int:
        return self.global_int("nlocal", bigint=False)

    def view(self, address: int, n: int, cols: int, ctype=ctypes.c_double) -> np.ndarray:
        """numpy view of ``n`` x ``cols`` values at ``address`` (cols = 0: a vector), cached.

        LIGGGHTS reallocates its per-atom arrays when they grow; a view is reused only for
        the same address and length, so a moved or resized array gets a new one.
        """
        key = (address, n, cols, ctype)
        v = self._views.get(key)
        if v is None:
            if len(self._views) > 64:
                self._views.clear()
            shape = (n, cols) if cols else (n,)
            v = np.ctypeslib.as_array(ctypes.cast(address, ctypes.POINTER(ctype)), shape=shape) if n else \
                np.zeros(shape, dtype=ctype)
            self._views[key] = v
        return v

    def atom_vec3(self, name: str, n: int) -> np.ndarray:
        """(n, 3) view of a per-atom double** array (x, v, f, omega, torque): one contiguous block."""
        rows = self.lib.lammps_extract_atom(self.handle, name.encode())
        return self.view(ctypes.c_void_p.from_address(rows).value if n else 0, n, 3)

    def atom_scalar(self, name: str, n: int, ctype=ctypes.c_double) -> np.ndarray:
        return self.view(self.lib.lammps_extract_atom(self.handle, name.encode()) if n else 0, n, 0, ctype)

    def fix_peratom_array(self, fix_id: str, n: int, cols: int) -> np.ndarray:
        """(n, cols) view of a fix's per-atom array (e.g. a property/atom vector)."""
        rows = self.lib.lammps_extract_fix(self.handle, fix_id.encode(), 1, 2, 0, 0)
        return self.view(ctypes.c_void_p.from_address(rows).value if n else 0, n, cols)

    def step_counter(self) -> ctypes.c_int64:
        """LIGGGHTS's step counter (``update->ntimestep``) itself, not a copy: reading its ``value``
        gives the step now, also from another thread during a run (an aligned 64-bit word)."""
        return ctypes.c_int64.from_address(self.lib.lammps_extract_global(self.handle, b"ntimestep"))

    # ---- internals ------------------------------------------------------------------------
    def member(self, name: str) -> int:
        return self._words[LMP_MEMBERS.index(name)]

    def find_fix(self, fix_id: str) -> int:
        return getattr(self.lib, _SYM_FIND_FIX)(self.member("modify"), fix_id.encode()) or 0

    def vtable(self, symbol: str) -> int:
        """Address the vptr of an object of that class holds (vtable symbol + 16 on the Itanium ABI)."""
        return ctypes.addressof(ctypes.c_char.in_dll(self.lib, symbol)) + 16

    def set_external_callback(self, fix_id: str, fn) -> int:
        """Install ``fn(step, nlocal, ids, x, fext)`` as the pf/callback of a ``fix external``.

        Returns the address of the C function pointer installed (to recognise it in the fix)."""
        fix = self.find_fix(fix_id)
        if not fix:
            raise LibraryError(f"fix {fix_id} not found")
        if ctypes.c_void_p.from_address(fix).value != self.vtable(_SYM_VTABLE_FIX_EXTERNAL):
            raise LibraryError(f"fix {fix_id} is not a FixExternal of this build")

        def trampoline(ptr, step, nlocal, ids, x, fext):
            try:
                fn(step, nlocal, ids, x, fext)
            except BaseException:  # ctypes would print it and carry on: a wrong load must not go unseen
                traceback.print_exc(file=sys.stdout)
                sys.stdout.flush()
                os._exit(5)

        cb = CALLBACK(trampoline)
        self._callbacks.append(cb)
        getattr(self.lib, _SYM_SET_CALLBACK)(fix, cb, None)
        return ctypes.cast(cb, ctypes.c_void_p).value

    # ---- screen redirection -----------------------------------------------------------------
    @property
    def screen(self) -> int:
        return self._words[OFF_SCREEN // 8] or 0

    @screen.setter
    def screen(self, fileptr: int) -> None:
        self._words[OFF_SCREEN // 8] = fileptr or None


class MemoryScreen:
    """A C ``FILE*`` writing straight (unbuffered) into a fixed buffer, e.g. in shared memory.

    LIGGGHTS prints a few lines per ``run`` (thermo, loop time); during the exchange loop
    they go here instead of into the log file, so the hot path touches no file. An error
    message printed during a run lands in the buffer too, where the parent reads it.
    """

    def __init__(self, address: int, size: int):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.fmemopen.restype = P
        libc.fmemopen.argtypes = [P, ctypes.c_size_t, ctypes.c_char_p]
        libc.setvbuf.argtypes = [P, P, ctypes.c_int, ctypes.c_size_t]
        libc.fseek.argtypes = [P, ctypes.c_long, ctypes.c_int]
        libc.fflush.argtypes = [P]
        self._libc = libc
        self.address, self.size = address, size
        ctypes.memset(address, 0, size)
        self.file = libc.fmemopen(address, size, b"w")
        if not self.file:
            raise OSError(ctypes.get_errno(), "fmemopen failed")
        libc.setvbuf(self.file, None, 2, 0)  # _IONBF: every write lands in the buffer at once

    def rewind(self) -> None:
        """Start the buffer over (keeps only the current command's output)."""
        self._libc.fseek(self.file, 0, 0)
        ctypes.memset(self.address, 0, 256)

    def text(self) -> str:
        return ctypes.string_at(self.address, self.size).split(b"\0", 1)[0].decode("utf-8", "replace")


#: void fn(int status, void *arg), for glibc's on_exit
EXIT_HANDLER = ctypes.CFUNCTYPE(None, ctypes.c_int, P)


def on_c_exit(fn):
    """Call ``fn(status)`` when the process ends by C ``exit()``, the way LIGGGHTS's ``Error::all``
    ends it (after MPI_Finalize). Returns the callback object, which must stay alive; from then on
    the process must end in other ways only by ``os._exit`` (a call into Python after the
    interpreter has finalised would crash)."""
    cb = EXIT_HANDLER(lambda status, arg: fn(status))
    libc = ctypes.CDLL(None)
    libc.on_exit.argtypes = [EXIT_HANDLER, P]
    if libc.on_exit(cb, None) != 0:
        raise OSError("on_exit failed")
    return cb


def line_buffer_stdout() -> None:
    """Make C stdout line-buffered so that LIGGGHTS's messages reach the log before a crash."""
    libc = ctypes.CDLL(None)
    libc.setvbuf.argtypes = [P, P, ctypes.c_int, ctypes.c_size_t]
    stdout = ctypes.c_void_p.in_dll(libc, "stdout")
    libc.setvbuf(stdout, None, 1, 0)  # _IOLBF


def c_stdout() -> int:
    return ctypes.c_void_p.in_dll(ctypes.CDLL(None), "stdout").value
