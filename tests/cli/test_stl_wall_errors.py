"""An SPH [[walls]] entry of type stl: a sound mesh runs, a bad one (of any format meshio reads for
it: STL, OBJ, PLY, OFF, VTK, VTU) ends `sphdem run` with exit 2 and one message naming walls[1].file,
the file and the reason."""
from __future__ import annotations

import re
import subprocess
import sys

import meshio
import numpy as np

# the box [0.1, 0.3] x [0.1, 0.3] x [0, 0.1] (an obstacle standing in the water), outward normals
LO, HI = np.array([0.1, 0.1, 0.0]), np.array([0.3, 0.3, 0.1])
CORNERS = [LO + np.array((i, j, k)) * (HI - LO) for k in (0, 1) for j in (0, 1) for i in (0, 1)]
FACETS = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
          (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]

CASE = """
[domain]
min = [-0.1, -0.1, -0.1]
max = [0.5, 0.5, 0.4]
[sph]
dp = 0.025
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.4, 0.2]
[[walls]]
type = "tank"
min = [0.0, 0.0, 0.0]
max = [0.4, 0.4, 0.3]
[[walls]]
type = "stl"
file = "{file}"
[run]
end_time = 1e-4
"""


def ascii_stl(facets) -> str:
    lines = ["solid box"]
    for f in facets:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {' '.join(repr(float(c)) for c in CORNERS[i])}" for i in f] + ["endloop", "endfacet"]
    return "\n".join(lines + ["endsolid box"]) + "\n"


BAD = {
    # file: (contents, reason in the message)
    "missing.stl": (None, "STL file .*missing.stl not found"),
    "corrupt.stl": ("solid box\nfacet normal 0 0 0\nouter loop\nvertex a b c\n",
                    "corrupt.stl is not a readable STL file"),
    "open.stl": (ascii_stl(FACETS[:-1]), "open.stl is not a closed surface: 3 edge"),
    "flipped.stl": (ascii_stl(FACETS[:-1] + [FACETS[-1][::-1]]),
                    "flipped.stl: the faces are not consistently oriented"),
}


def meshio_box(path, **options) -> bytes:
    """The box written by meshio (format from the suffix), as bytes."""
    points = np.array(CORNERS)
    meshio.write(str(path), meshio.Mesh(points, [("triangle", np.array(FACETS))]), **options)
    return path.read_bytes()


def corrupt_files(tmp_path) -> dict[str, tuple[bytes, str]]:
    """file name -> (contents, reason in the message): files of the other formats cut short or spoilt."""
    ply = meshio_box(tmp_path / "good.ply", binary=False)
    off = meshio_box(tmp_path / "good.off")
    vtk = meshio_box(tmp_path / "good.vtk", binary=False)
    vtu = meshio_box(tmp_path / "good.vtu", binary=False)
    return {
        # a header cut short (meshio's PLY and OFF readers would look for its next line forever)
        "header.ply": (ply[:ply.index(b"end_header")], "header.ply is not a readable PLY file"),
        "header.off": (b"OFF\n# a comment\n", "header.off is not a readable OFF file"),
        "short.off": (off[:len(off) // 2], "short.off is not a readable OFF file"),
        "quads.ply": (ply.replace(b"3 0 2 3\n3 0 3 1\n", b"4 0 2 3 1\n").replace(b"face 12", b"face 11"),
                      "quads.ply holds quad cells"),
        "short.vtk": (vtk[:len(vtk) * 3 // 4], "short.vtk is not a readable VTK file"),
        "words.vtu": (vtu.replace(b"<Points>", b"<Points><", 1), "words.vtu is not a readable VTU file"),
    }


def sphdem_run(tmp_path, file: str):
    case = tmp_path / f"case_{file}.toml"
    case.write_text(CASE.format(file=file))
    return subprocess.run([sys.executable, "-m", "sphdem", "run", str(case), "--device", "cpu", "--out",
                           str(tmp_path / f"out_{file}")], capture_output=True, text=True, timeout=300)


def test_a_sound_mesh_runs_and_bad_ones_end_the_run_with_exit_2(tmp_path):
    (tmp_path / "box.stl").write_text(ascii_stl(FACETS))
    good = sphdem_run(tmp_path, "box.stl")
    assert good.returncode == 0, good.stderr  # the case is sound: only its mesh file fails below
    for name, (contents, reason) in (BAD | corrupt_files(tmp_path)).items():
        if isinstance(contents, str):
            (tmp_path / name).write_text(contents)
        elif contents is not None:
            (tmp_path / name).write_bytes(contents)
        out = sphdem_run(tmp_path, name)
        # Warp's own start-up notices (no CUDA driver) aside, one line: the message
        lines = [ln for ln in out.stderr.splitlines() if ln.strip() and not ln.startswith("Warp ")]
        assert out.returncode == 2 and "Traceback" not in out.stderr and len(lines) == 1, out.stderr
        assert lines[0].startswith("sphdem run: error: walls[1].file: ") and str(tmp_path / name) in lines[0], lines[0]
        assert re.search(reason, lines[0]), lines[0]
