"""Triangle surface meshes read from files through meshio: STL (ASCII or binary), OBJ, PLY (ASCII
or binary), OFF, legacy VTK and VTU (XML VTK).

The triangles come back as one float64 array (n, 3, 3) in the file's facet order, each
facet's corners in the file's order. meshio's STL reader merges coincident corners into
shared points (exact float equality); indexing those points by the cells gives back every
corner bit for bit, except that a negative zero may come back as a positive zero (which
adding a wall's offset makes positive anyway).

Every way a file can be unusable (missing, unreadable, not of its format, cut short, no facets,
non-triangle cells, non-finite coordinates) is one CaseError naming the case-file key. meshio's
readers check little of what they read: a corrupt file surfaces as whichever exception its reader
meets first (:data:`READ_FAILURES`), and meshio's PLY and OFF readers skip blank lines without end,
so they read from a file whose ``readline`` raises EOFError at its end (a header cut short, a
face list short of its count).
"""
from __future__ import annotations

import contextlib
import io
import os
import struct
import tempfile
import zlib
from pathlib import Path

import meshio
import numpy as np

from sphdem.errors import CaseError


class _EndingReadline:
    """A file whose ``readline`` raises EOFError at the end instead of returning an empty line."""

    def readline(self, size=-1):
        line = super().readline(size)
        if not line:
            raise EOFError("the file ends early")
        return line


class _EndingBinaryFile(_EndingReadline, io.BufferedReader):
    """A binary file that ends with EOFError (see :class:`_EndingReadline`)."""


class _EndingTextFile(_EndingReadline, io.TextIOWrapper):
    """A text file that ends with EOFError (see :class:`_EndingReadline`)."""


def _read_ply(path: str) -> meshio.Mesh:
    with _EndingBinaryFile(io.FileIO(path, "rb")) as f:
        return meshio.ply.read(f)


def _read_off(path: str) -> meshio.Mesh:
    with _EndingTextFile(io.BufferedReader(io.FileIO(path, "rb")), encoding="utf-8") as f:
        return meshio.off.read(f)


#: file suffix (lower case) -> (format named in messages, meshio reader); the reader is called
#: directly because meshio.read prints a failed read and exits the process
READERS = {".stl": ("STL", meshio.stl.read), ".obj": ("OBJ", meshio.obj.read), ".ply": ("PLY", _read_ply),
           ".off": ("OFF", _read_off), ".vtk": ("VTK", meshio.vtk.read), ".vtu": ("VTU", meshio.vtu.read)}
#: what meshio's readers raise on a corrupt file (a UnicodeDecodeError, binascii.Error or XML
#: ParseError among them, as subclasses); meshio's CorruptionError (VTU) is not exported
READ_FAILURES = (meshio.ReadError, meshio._exceptions.CorruptionError, ValueError, AssertionError, IndexError,
                 KeyError, AttributeError, EOFError, TypeError, MemoryError, SyntaxError, struct.error, zlib.error)


def read_triangles(path: Path, key: str) -> np.ndarray:
    """Triangles (n, 3, 3) of a surface mesh file, in the file's units; CaseError naming ``key`` if unusable."""
    path = Path(path)
    if path.suffix.lower() not in READERS:
        known = ", ".join(READERS)
        raise CaseError(key, f"{path}: unknown mesh format {path.suffix!r} (the file name must end in {known})")
    fmt, read = READERS[path.suffix.lower()]
    said = io.StringIO()  # meshio's warnings (rich, on stderr): part of the message if the file is rejected
    try:
        with np.errstate(over="ignore"), contextlib.redirect_stderr(said):  # the STL size test overflows on text
            mesh = _read_stl_without_blank_lines(path) if fmt == "STL" else read(str(path))
        return _triangles(mesh, path, key, fmt)
    except FileNotFoundError:
        raise CaseError(key, f"{fmt} file {path} not found") from None
    except OSError as e:
        raise CaseError(key, f"cannot read {fmt} file {path} ({e.strerror or e})") from None
    except READ_FAILURES as e:
        detail = f" ({e})" if str(e) else ""
        raise CaseError(key, f"{path} is not a readable {fmt} file{detail}{_noted(said)}") from None
    except CaseError as e:
        if not _noted(said):
            raise
        raise CaseError(key, f"{e.reason}{_noted(said)}") from None


def _noted(said: io.StringIO) -> str:
    """meshio's warnings while reading, as one clause of a message ("" if none)."""
    text = " ".join(said.getvalue().split())
    return f"; meshio: {text}" if text else ""


def _read_stl_without_blank_lines(path: Path) -> meshio.Mesh:
    """meshio's STL reader on ``path``, or on a copy without its blank lines where it is an ASCII STL
    that has some (common after ``endsolid``; meshio's ASCII reader fails on them)."""
    data = path.read_bytes()
    binary = len(data) >= 84 and 84 + 50 * int(np.frombuffer(data[80:84], dtype="<u4")[0]) == len(data)
    lines = data.splitlines(keepends=True)
    kept = [line for line in lines if line.strip()]
    if binary or len(kept) == len(lines):
        return meshio.stl.read(str(path))
    fd, copy = tempfile.mkstemp(suffix=".stl")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(b"".join(kept))
        return meshio.stl.read(copy)
    finally:
        os.unlink(copy)


def _triangles(mesh: meshio.Mesh, path: Path, key: str, fmt: str) -> np.ndarray:
    """The corners of every triangle cell of ``mesh``, block after block, checked."""
    others = sorted({block.type for block in mesh.cells if block.type != "triangle"})
    if others:
        raise CaseError(key, f"{path} holds {', '.join(others)} cells: only triangles are read "
                        "(triangulate the mesh)")
    cells = [block.data for block in mesh.cells]
    if sum(len(c) for c in cells) == 0:
        raise CaseError(key, f"{path} holds no triangles (an empty mesh, or not an {fmt} file)")
    corners = np.concatenate(cells)
    points = np.asarray(mesh.points)
    if points.ndim != 2 or points.shape[1] != 3:
        raise CaseError(key, f"{path}: the points must have three coordinates each")
    if corners.min() < 0 or corners.max() >= len(points):
        raise CaseError(key, f"{path}: a facet refers to a point the file does not hold")
    triangles = points[corners].astype(np.float64)
    if not np.all(np.isfinite(triangles)):
        raise CaseError(key, f"{path} has non-finite vertex coordinates")
    return triangles


def wall_triangles(wall, base_dir: Path, key: str) -> np.ndarray:
    """Triangles (n, 3, 3) of an ``stl`` wall in m: the file's coordinates times ``scale``, plus ``offset``.

    ``wall.file`` is relative to ``base_dir`` (the case file's folder) unless absolute.
    """
    return read_triangles(Path(base_dir) / wall.file, key) * wall.scale + np.asarray(wall.offset, dtype=float)
