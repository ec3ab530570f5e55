"""Mesh files of DEM walls: the triangles read through meshio, and bad files ending `sphdem run` with exit 2."""
from __future__ import annotations

import re
import struct
import subprocess
import sys
from types import SimpleNamespace

import meshio
import numpy as np
import pytest

from sphdem.adapters.meshes import read_triangles, wall_triangles
from sphdem.errors import CaseError

# the box [-0.75, 1.5] x [0.25, 2] x [0, 3.25] as 12 facets; the coordinates are float32-exact,
# so the binary file holds the same numbers as the ASCII one
X, Y, Z = (-0.75, 1.5), (0.25, 2.0), (0.0, 3.25)
CORNERS = [(X[i], Y[j], Z[k]) for k in (0, 1) for j in (0, 1) for i in (0, 1)]  # corner c = i + 2 j + 4 k
FACETS = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
          (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]
BOX = np.array([[CORNERS[c] for c in f] for f in FACETS], dtype=np.float64)


def ascii_stl(tris, newline: str = "\n") -> str:
    lines = ["solid box"]
    for t in tris:
        lines += ["  facet normal 0 0 0", "    outer loop"]
        lines += [f"      vertex {float(v[0])!r} {float(v[1])!r} {float(v[2])!r}" for v in t]
        lines += ["    endloop", "  endfacet"]
    return newline.join(lines + ["endsolid box"]) + newline


def binary_stl(tris, header: bytes = b"") -> bytes:
    body = b"".join(struct.pack("<12fH", 0, 0, 0, *np.asarray(t, float).ravel(), 0) for t in tris)
    return header.ljust(80, b"\0") + struct.pack("<I", len(tris)) + body


def box_obj() -> str:
    return "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in CORNERS) + "".join(
        f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in FACETS)


def test_ascii_binary_stl_and_obj_of_a_box_give_its_facets_in_order(tmp_path):
    (tmp_path / "a.stl").write_text(ascii_stl(BOX))
    (tmp_path / "crlf.STL").write_text(ascii_stl(BOX, "\r\n"))
    (tmp_path / "b.stl").write_bytes(binary_stl(BOX))
    (tmp_path / "solid.stl").write_bytes(binary_stl(BOX, b"solid box"))  # binary, though it starts like ASCII
    (tmp_path / "box.obj").write_text(box_obj())
    for name in ("a.stl", "crlf.STL", "b.stl", "solid.stl", "box.obj"):
        tris = read_triangles(tmp_path / name, "k")
        assert tris.dtype == np.float64 and tris.shape == (12, 3, 3), name
        assert tris.tobytes() == BOX.tobytes(), name  # same facets, same corner order, same bits
    # meshio merged the 36 corners into the box's 8 points; the facets are unchanged by it
    with np.errstate(over="ignore"):
        assert len(meshio.stl.read(tmp_path / "a.stl").points) == 8
        assert len(meshio.stl.read(tmp_path / "b.stl").points) == 8


def test_blank_lines_in_an_ascii_stl_are_read_past(tmp_path):
    text = ascii_stl(BOX)
    (tmp_path / "blank.stl").write_text(text.replace("endfacet\n", "endfacet\n\n", 3) + "\n\n")
    assert read_triangles(tmp_path / "blank.stl", "dem.walls[0].file").tobytes() == BOX.tobytes()


def test_ascii_keeps_double_precision_and_binary_holds_float32(tmp_path):
    tri = np.array([[(0.1, 0.2, 0.3), (1.1, 0.2, 0.3), (0.1, 1.3, 0.3)]])
    (tmp_path / "a.stl").write_text(ascii_stl(tri))
    (tmp_path / "b.stl").write_bytes(binary_stl(tri))
    assert read_triangles(tmp_path / "a.stl", "k").tobytes() == tri.tobytes()
    assert read_triangles(tmp_path / "b.stl", "k").tobytes() == tri.astype(np.float32).astype(np.float64).tobytes()


def test_repeated_facets_and_corners_are_kept_as_the_file_holds_them(tmp_path):
    # a duplicate facet, a degenerate one, a facet with a repeated corner: the reader keeps them
    # all (Warp DEM's weld drops the zero-area ones; LIGGGHTS gets them all)
    tris = np.array([BOX[0], BOX[1], BOX[0], [CORNERS[0], CORNERS[1], (0.375, 0.25, 0.0)],
                     [CORNERS[2], CORNERS[2], CORNERS[7]]])
    (tmp_path / "a.stl").write_text(ascii_stl(tris))
    (tmp_path / "b.stl").write_bytes(binary_stl(tris))
    for name in ("a.stl", "b.stl"):
        assert read_triangles(tmp_path / name, "k").tobytes() == tris.tobytes()


def test_a_wall_is_scaled_then_offset_relative_to_the_case_folder(tmp_path):
    (tmp_path / "b.stl").write_bytes(binary_stl(BOX))
    wall = SimpleNamespace(file="b.stl", scale=0.8, offset=(0.1, -0.2, 0.3))
    want = BOX * 0.8 + np.array([0.1, -0.2, 0.3])
    assert wall_triangles(wall, tmp_path, "k").tobytes() == want.tobytes()
    absolute = SimpleNamespace(file=str(tmp_path / "b.stl"), scale=0.8, offset=(0.1, -0.2, 0.3))
    assert wall_triangles(absolute, tmp_path / "elsewhere", "k").tobytes() == want.tobytes()


BAD = {
    # file name: (contents, reason in the message)
    "missing.stl": (None, "STL file .*missing.stl not found"),
    "corrupt.stl": (b"solid box\n" + b"\x00\xff\n" * 40, "corrupt.stl is not a readable STL file"),
    "oneline.stl": (b"\x00\xff" * 60, "oneline.stl holds no triangles"),
    "truncated.stl": (binary_stl(BOX)[:-20], "truncated.stl holds no triangles"),
    "words.stl": (ascii_stl(BOX[:1]).replace("vertex -0.75", "vertex minus"), "words.stl is not a readable STL"),
    "empty.stl": (b"", "empty.stl holds no triangles"),
    "nofacets.stl": (b"solid box\nendsolid box\n", "nofacets.stl holds no triangles"),
    "zero.stl": (binary_stl([]), "zero.stl holds no triangles"),
    "nan.stl": (ascii_stl(BOX[:1]).replace("vertex -0.75", "vertex nan"), "non-finite vertex coordinates"),
    "quads.obj": ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "holds quad cells: only triangles"),
    "range.obj": ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", "refers to a point the file does not hold"),
    "box.step": ("ISO-10303-21;\n", "unknown mesh format '.step'"),
}


def write_bad(folder, name):
    contents = BAD[name][0]
    if isinstance(contents, str):
        (folder / name).write_text(contents)
    elif contents is not None:
        (folder / name).write_bytes(contents)
    return folder / name


@pytest.mark.parametrize("name", BAD)
def test_a_bad_mesh_file_is_a_case_error_naming_key_file_and_reason(tmp_path, name):
    path = write_bad(tmp_path, name)
    with pytest.raises(CaseError, match=BAD[name][1]) as err:
        read_triangles(path, "dem.walls[2].file")
    assert str(err.value).startswith("dem.walls[2].file: ") and str(path) in str(err.value)


CASE = """
[case]
name = "mesh"
[dem]
engine = "{engine}"
dt = 1e-5
end_time = 2e-5
domain_min = [-1.0, -1.0, -1.0]
domain_max = [2.0, 3.0, 4.0]
[[dem.materials]]
name = "rock"
[[dem.spheres]]
group = "s"
material = "rock"
radius = 0.05
min = [0.4, 0.4, 0.4]
max = [0.5, 0.5, 0.5]
[[dem.walls]]
type = "plane"
material = "rock"
point = [0.0, 0.0, -0.5]
normal = [0.0, 0.0, 1.0]
[[dem.walls]]
type = "stl"
name = "box"
material = "rock"
file = "{file}"
"""


def sphdem_run(tmp_path, engine: str, file: str, device: str = "cpu"):
    case = tmp_path / f"{engine}_{file}.toml"
    case.write_text(CASE.format(engine=engine, file=file))
    return subprocess.run([sys.executable, "-m", "sphdem", "run", str(case), "--device", device, "--out",
                           str(tmp_path / f"out_{engine}_{file}")], capture_output=True, text=True, timeout=300)


def check_runs(tmp_path, engine: str, device: str = "cpu") -> None:
    (tmp_path / "box.stl").write_bytes(binary_stl(BOX))
    good = sphdem_run(tmp_path, engine, "box.stl", device)
    assert good.returncode == 0, good.stderr  # the case is sound: only its mesh file fails below
    for name in ("missing.stl", "corrupt.stl", "empty.stl", "quads.obj"):
        path = write_bad(tmp_path, name)
        out = sphdem_run(tmp_path, engine, name, device)
        # Warp's own start-up notices (no CUDA driver) aside, one line: the message
        lines = [ln for ln in out.stderr.splitlines() if ln.strip() and not ln.startswith("Warp ")]
        assert out.returncode == 2 and "Traceback" not in out.stderr and len(lines) == 1, out.stderr
        assert lines[0].startswith("sphdem run: error: dem.walls[1].file: ") and str(path) in lines[0], lines[0]
        assert re.search(BAD[name][1], lines[0]), lines[0]


def test_bad_mesh_files_end_a_warp_dem_run_with_exit_2(tmp_path, device):
    check_runs(tmp_path, "warp_dem", device)


@pytest.mark.liggghts
def test_bad_mesh_files_end_a_liggghts_run_with_exit_2(tmp_path):
    check_runs(tmp_path, "liggghts")
