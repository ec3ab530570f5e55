"""A corpus of malformed inputs: each ends `sphdem` with its exit code (2 for bad input), one message
naming the key or file, no traceback, and nothing that was in --out before lost or changed.

One row per input, one line each: ``row(id, case text, (old, new) edits..., out=..., args=...,
code=..., says=...)``. ``says`` must appear in the message; ``{case}``, ``{out}`` and ``{dir}``
in it and in ``args`` stand for the case file, the output folder and the folder holding both.
``out`` prepares the output folder before the command: a finished run of a base case
(``"fluid"``, ``"warp_dem"``, ``"liggghts"``), optionally changed (``"fluid/garbage"``, see
PREPARE), or one of the folder states in PREPARE. The kinds covered: TOML syntax and
encodings, case-file keys (unknown, wrong type, impossible values, relations between keys)
on the fluid and on both DEM engines, files a case names (STL meshes, LIGGGHTS scripts),
unreadable or foreign checkpoints, a resume with a changed case, unusable --out folders, the
folder a refused run leaves, and the command line. The engines' own limits (memory, packing,
placement, failures while running, instability reports) are ENGINE_ROWS.

The commands run in-process (``sphdem.cli.main``); a traceback is an exception out of main.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from sphdem.case import loads
from sphdem.cli import main
from sphdem.runner import run_case
from test_case_errors import DEM_ONLY, GOOD as FLUID
from test_mesh_files import BAD as BAD_MESHES, CASE as MESH_CASE, binary_stl, BOX

ONE_SPHERE = """
[case]
name = "d"
[dem]
engine = "{engine}"
dt = 1e-4
end_time = 0.002
domain_min = [0.0, 0.0, 0.0]
domain_max = [1.0, 1.0, 1.0]
[[dem.materials]]
name = "rock"
[[dem.spheres]]
group = "s"
material = "rock"
radius = 0.05
min = [0.4, 0.4, 0.4]
max = [0.5, 0.5, 0.5]
[output]
frame_interval = 0.001
"""
WDEM, LIG = ONE_SPHERE.format(engine="warp_dem"), ONE_SPHERE.format(engine="liggghts")
BASES = {"fluid": FLUID.replace("end_time = 0.1", "end_time = 0.02"), "warp_dem": WDEM, "liggghts": LIG}
SCRIPT = 'script = "user.in"'
#: what the LIGGGHTS engine writes afresh each time it starts (its deck and log), resumes included:
#: a resume that gets as far as starting it replaces them
ENGINE_FILES = ("dem/deck.json", "dem/in.liggghts", "dem/liggghts.log")
USER_IN = ("units si\natom_style granular\nboundary f f f\nregion box block 0 1 0 1 0 1 units box\n"
           "create_box 1 box\nfix oops all no_such_style 1 2\n")


def mesh(engine: str, file: str) -> str:
    return MESH_CASE.format(engine=engine, file=file)


def bad_mesh(name: str) -> dict:
    return {name: BAD_MESHES[name][0]} if BAD_MESHES[name][0] is not None else {}


def row(id: str, text, *edits, out=None, args=(), cmd=("run", "{case}"), files=None, code=2, says="", marks=(),
        rewrites=()):
    for old, new in edits:
        assert old in text, (id, old)
        text = text.replace(old, new, 1)
    liggghts = "liggghts" in id or (isinstance(out, str) and out.startswith("liggghts"))
    marks = (*marks, pytest.mark.liggghts) if liggghts else marks
    return pytest.param(text, out, list(args), list(cmd), files or {}, code, says, rewrites, id=id, marks=marks)


def fluid_key(id, *edits, says):
    return row(id, FLUID, *edits, says=f"{{case}}: {says}")


def dem_key(id, engine, *edits, says):
    return row(f"{id}-{engine}", ONE_SPHERE.format(engine=engine), *edits, says=says)


ROWS = [
    # ---- TOML syntax and encodings ---------------------------------------------------------------
    row("toml-unclosed-table", FLUID, ("[sph]", "[sph"), says="{case}: not valid TOML"),
    row("toml-duplicate-key", FLUID, ("dp = 0.05", "dp = 0.05\ndp = 0.06"), says="{case}: not valid TOML"),
    row("toml-unterminated-string", FLUID, ('name = "t"', 'name = "t'), says="{case}: not valid TOML"),
    row("toml-bare-word", FLUID, ("dp = 0.05", "dp = fine"), says="{case}: not valid TOML"),
    row("toml-duplicate-table", FLUID, ("[run]", "[sph]\n[run]"), says="{case}: not valid TOML"),
    row("empty-file", "", says="{case}: sph: the case has neither [sph]"),
    row("utf16", FLUID.encode("utf-16"), says="{case}: not UTF-8 text (byte 0 is 0xff)"),
    row("latin1", FLUID.replace('name = "t"', 'name = "t\xe9"').encode("latin-1"), says="{case}: not UTF-8 text"),
    row("binary-garbage", bytes(range(256)) * 4, says="{case}: not UTF-8 text"),
    row("bom-then-bad-key", "\ufeff" + FLUID, ("dp = 0.05", "dp = -1.0"), says="{case}: sph.dp: must be > 0"),
    row("bom-then-bad-toml", "\ufeff" + FLUID, ("[run]", "[run"), says="{case}: not valid TOML"),
    row("case-is-a-folder", FLUID, args=["--out", "{out}"], cmd=("run", "{dir}"), says="{dir}: cannot read case file"),
    row("case-missing", FLUID, cmd=("run", "{dir}/nope.toml"), says="{dir}/nope.toml: case file not found"),
    # ---- fluid case keys -------------------------------------------------------------------------
    fluid_key("dp-zero", ("dp = 0.05", "dp = 0.0"), says="sph.dp: must be > 0"),
    fluid_key("dp-string", ("dp = 0.05", 'dp = "0.05"'), says="sph.dp: expected a number"),
    fluid_key("dp-bool", ("dp = 0.05", "dp = true"), says="sph.dp: expected a number"),
    fluid_key("dp-nan", ("dp = 0.05", "dp = nan"), says="sph.dp: must be finite"),
    fluid_key("dp-missing", ("dp = 0.05", "cfl = 0.2"), says="sph.dp: required key missing"),
    fluid_key("support-factor", ("dp = 0.05", "dp = 0.05\nsupport_factor = 0.5"), says="sph.support_factor: must lie in"),
    fluid_key("sph-unknown-key", ("dp = 0.05", "dp = 0.05\nspacing = 2"), says="sph.spacing: unknown key"),
    fluid_key("integrator-choice", ("dp = 0.05", 'dp = 0.05\nintegrator = "euler"'), says="sph.integrator: unknown choice 'euler'"),
    fluid_key("diffusion-choice", ("dp = 0.05", 'dp = 0.05\ndensity_diffusion = "strong"'), says="sph.density_diffusion: unknown choice"),
    fluid_key("dt-above-limit", ("dp = 0.05", "dp = 0.05\ndt = 0.01"), says="sph.dt: fixed dt = 0.01 s exceeds the stability limit"),
    fluid_key("sync-every-zero", ("dp = 0.05", "dp = 0.05\nsync_every = 0"), says="sph.sync_every: must be > 0"),
    fluid_key("density-bounds-type", ("dp = 0.05", 'dp = 0.05\ndensity_bounds = "wide"'), says="sph.density_bounds: expected list"),
    fluid_key("end-time-string", ("end_time = 0.1", 'end_time = "soon"'), says="run.end_time: expected a number"),
    fluid_key("end-time-negative", ("end_time = 0.1", "end_time = -1.0"), says="run.end_time: must be > 0"),
    fluid_key("end-time-inf", ("end_time = 0.1", "end_time = inf"), says="run.end_time: must be finite"),
    fluid_key("run-missing", ("[run]\nend_time = 0.1", ""), says="run: section required"),
    fluid_key("fluid-outside", ("max = [0.4, 0.4, 0.5]", "max = [0.4, 0.4, 1.5]"), says="fluid[0].max: z from"),
    fluid_key("fluid-two-numbers", ("max = [0.4, 0.4, 0.5]", "max = [0.4, 0.4]"), says="fluid[0].max: expected [x, y, z]"),
    fluid_key("fluid-not-array", ("[[fluid]]\nmin = [0.1, 0.1, 0.1]\nmax = [0.4, 0.4, 0.5]", ""), ("[case]", "fluid = 3\n[case]"),
              says="fluid: expected array of [[FluidBox]] tables"),
    fluid_key("fluid-max-missing", ("max = [0.4, 0.4, 0.5]", ""), says="fluid[0].max: required key missing"),
    fluid_key("no-fluid", ("[[fluid]]\nmin = [0.1, 0.1, 0.1]\nmax = [0.4, 0.4, 0.5]", ""), says="fluid: [sph] is present but no [[fluid]]"),
    fluid_key("wall-type", ('type = "tank"', 'type = "box"'), says="walls[0].type: unknown choice 'box'"),
    fluid_key("wall-open-choice", ('type = "tank"', 'type = "tank"\nopen = ["up"]'), says="walls[0].open[0]: unknown choice 'up'"),
    fluid_key("tank-outside", ("max = [0.8, 0.3, 0.8]", "max = [0.9, 0.3, 0.8]"), says="walls[0].max: x from"),
    fluid_key("periodic-choice", ("max = [1.0, 0.5, 1.0]", 'max = [1.0, 0.5, 1.0]\nperiodic = ["w"]'), says="domain.periodic[0]: unknown choice 'w'"),
    fluid_key("periodic-not-whole", ("max = [1.0, 0.5, 1.0]", 'max = [1.0, 0.52, 1.0]\nperiodic = ["y"]'), says="domain.periodic: "),
    fluid_key("domain-missing", ("[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 0.5, 1.0]", ""), says="domain: section required"),
    fluid_key("gravity-two", ("[run]", "[physics]\ngravity = [0.0, -9.81]\n[run]"), says="physics.gravity: expected [x, y, z]"),
    fluid_key("unknown-section", ("[run]", "[solver]\nfast = true\n[run]"), says="solver: unknown key"),
    fluid_key("case-name-number", ('name = "t"', "name = 3"), says="case.name: expected a string"),
    fluid_key("frame-interval-negative", ("[run]", "[output]\nframe_interval = -0.1\n[run]"), says="output.frame_interval: must be >= 0"),
    fluid_key("probe-outside", ("[run]", '[[probes]]\nname = "p"\ntype = "pressure"\npoint = [2.0, 0.2, 0.2]\n[run]'), says="probes[0].point"),
    fluid_key("probe-type", ("[run]", '[[probes]]\nname = "p"\ntype = "speed"\npoint = [0.2, 0.2, 0.2]\n[run]'), says="probes[0].type: unknown choice 'speed'"),
    fluid_key("probe-name-twice", ("[run]", '[[probes]]\nname = "p"\ntype = "pressure"\npoint = [0.2, 0.2, 0.2]\n'
                                   '[[probes]]\nname = "p"\ntype = "front"\npoint = [0.2, 0.2, 0.2]\n[run]'), says="probes[1].name: probe name 'p' used twice"),
    # ---- DEM case keys, on both engines -----------------------------------------------------------
    *[dem_key(id, e, *edits, says=says) for e in ("warp_dem", "liggghts") for id, edits, says in (
        ("engine-choice", [(f'engine = "{e}"', 'engine = "lammps"')], "dem.engine: unknown choice 'lammps'"),
        ("dt-zero", [("dt = 1e-4", "dt = 0.0")], "dem.dt: must be > 0"),
        ("end-time-zero", [("end_time = 0.002", "end_time = 0.0")], "dem.end_time: a DEM-only case needs"),
        ("end-time-not-whole", [("end_time = 0.002", "end_time = 0.00215")], "dem.end_time: 0.00215 s is not a whole number"),
        ("frame-interval-not-whole", [("frame_interval = 0.001", "frame_interval = 0.00033")], "output.frame_interval: 0.00033 s is not"),
        ("radius-zero", [("radius = 0.05", "radius = 0.0")], "dem.spheres[0].radius: must be > 0"),
        ("material-unknown", [('material = "rock"', 'material = "granite"')], "dem.spheres[0].material"),
        ("friction-negative", [('name = "rock"', 'name = "rock"\nfriction = -0.5')], "dem.materials[0].friction"),
        ("sphere-key-unknown", [("radius = 0.05", "radius = 0.05\ndiameter = 0.1")], "dem.spheres[0].diameter: unknown key"),
    )],
    *[row(f"dem-{id}", DEM_ONLY.replace("end_time = 0.01\n", f"end_time = 0.01\n{extra}\n"), says=f"{{case}}: {says}")
      for id, extra, says in (
        ("engine-number", "engine = 3", "dem.engine: unknown choice 3"),
        ("wdem-skin", "[dem.warp_dem]\nskin = -1", "dem.warp_dem.skin: must lie in [0.0, 2.0]"),
        ("wdem-tangential-limit", '[dem.warp_dem]\ntangential_limit = "both"', "dem.warp_dem.tangential_limit: unknown choice"),
        ("liggghts-ranks", "[dem.liggghts]\nranks = 0", "dem.liggghts.ranks: must be > 0"),
        ("liggghts-rank-typo", "[dem.liggghts]\nrank = 2", "dem.liggghts.rank: unknown key"),
        ("other-engine-section", "[dem.lammps]\nranks = 2", "dem.lammps: unknown key"),
        ("liggghts-not-table", "liggghts = 2", "dem.liggghts: expected a table"),
    )],
    # ---- files the case names: meshes, LIGGGHTS scripts -------------------------------------------
    *[row(f"stl-{name.split('.')[0]}-{e}", mesh(e, name), files=bad_mesh(name), says=f"dem.walls[1].file: ")
      for e in ("warp_dem", "liggghts") for name in ("missing.stl", "corrupt.stl", "empty.stl", "quads.obj", "box.step")],
    row("liggghts-script-missing", LIG, ("[output]", f"[dem.liggghts]\n{SCRIPT}\n[output]"), says="dem.liggghts.script: "),
    row("liggghts-script-bad-command", LIG, ("[output]", f"[dem.liggghts]\n{SCRIPT}\n[output]"), files={"user.in": USER_IN},
        says="user.in:6: `fix oops all no_such_style 1 2`"),
    # ---- checkpoints that cannot be resumed from ---------------------------------------------------
    *[row(f"checkpoint-{m}-{e}", BASES[e], out=f"{e}/{m}", args=["--out", "{out}", "--resume"], says=says[0],
          rewrites=says[1] if len(says) > 1 and e == "liggghts" else ())
      for e in ("fluid", "warp_dem", "liggghts") for m, *says in (
        ("garbage", "{out}/checkpoint.npz cannot be read (not an .npz archive"),
        ("truncated", "{out}/checkpoint.npz cannot be read (not an .npz archive"),
        ("empty", "{out}/checkpoint.npz cannot be read"),
        ("folder", "{out}/checkpoint.npz cannot be read"),
        ("npy", "{out}/checkpoint.npz cannot be read"),
        ("no-meta", "{out}/checkpoint.npz cannot be read (ValueError: it holds no __meta__"),
        ("meta-not-json", "{out}/checkpoint.npz cannot be read (JSONDecodeError"),
        ("bad-crc", "{out}/checkpoint.npz cannot be read"),
        ("no-arrays", "{out}/checkpoint.npz does not hold the state", ENGINE_FILES),
        ("deleted", "--resume: {out} holds no checkpoint to resume from"),
    )],
    # ---- a resume with a changed case ------------------------------------------------------------
    row("resume-dp", BASES["fluid"], ("dp = 0.05", "dp = 0.04"), out="fluid", args=["--out", "{out}", "--resume"],
        says="sph.dp: 0.05 there, 0.04 here"),
    row("resume-fluid-box", BASES["fluid"], ("max = [0.4, 0.4, 0.5]", "max = [0.4, 0.4, 0.45]"), out="fluid",
        args=["--out", "{out}", "--resume"], says="fluid[0].max: [0.4, 0.4, 0.5] there, [0.4, 0.4, 0.45] here"),
    row("resume-write-walls", BASES["fluid"], ("[run]", "[output]\nwrite_walls = false\n[run]"), out="fluid",
        args=["--out", "{out}", "--resume"], says="output.write_walls: true there, false here"),
    row("resume-end-before", BASES["fluid"], ("end_time = 0.02", "end_time = 0.01"), out="fluid",
        args=["--out", "{out}", "--resume"], says="{case}: run.end_time: 0.01 s lies before"),
    *[row(f"resume-{id}-{e}", BASES[e], edit, out=e, args=["--out", "{out}", "--resume"], says=says)
      for e in ("warp_dem", "liggghts") for id, edit, says in (
        ("radius", ("radius = 0.05", "radius = 0.04"), "dem.spheres[0].radius: 0.05 there, 0.04 here"),
        ("stiffness", ('name = "rock"', 'name = "rock"\nstiffness_normal = 1e6'), "dem.materials[0].stiffness_normal"),
        ("engine", (f'engine = "{e}"', 'engine = "{}"'.format("liggghts" if e == "warp_dem" else "warp_dem")), "dem.engine: "),
        ("end-before", ("end_time = 0.002", "end_time = 0.001"), "{case}: dem.end_time: 0.001 s lies before"),
    )],
    # ---- output folders --------------------------------------------------------------------------
    row("out-is-a-file", FLUID, out="file", says="--out: {out} is a file, not a folder"),
    row("out-under-a-file", FLUID, out="file", args=["--out", "{out}/sub"], says="--out: {out}/sub: {out} is a file"),
    row("out-under-proc-file", FLUID, args=["--out", "/proc/version/sub"], says="--out: /proc/version/sub: /proc/version is a file"),
    row("out-not-permitted", FLUID, args=["--out", "/sys/sphdem-out"], says="--out: /sys/sphdem-out: cannot write there"),
    row("out-read-only", FLUID, out="read-only", says="--out: {out}: cannot write there (Permission denied)"),
    row("out-holds-files", FLUID, out="foreign", says="--out: {out} already holds output that is not a run of sphdem (keep.txt)"),
    row("out-holds-a-run", BASES["fluid"], out="fluid", says="--out: {out} already holds a run (2 frame(s) up to t = 0.02 s"),
    row("out-holds-a-dem-run", WDEM, out="warp_dem", says="--out: {out} already holds a run (3 frame(s) up to t = 0.002 s"),
    row("resume-no-folder", FLUID, args=["--out", "{out}", "--resume"], says="--resume: {out} does not exist"),
    row("resume-empty-folder", FLUID, out="empty", args=["--out", "{out}", "--resume"], says="--resume: {out} holds no checkpoint"),
    # ---- the folder a run refused at start-up leaves: the next run is judged on its own input -----
    row("refused-again-warp_dem", mesh("warp_dem", "missing.stl"), out="refused", says="dem.walls[1].file: STL file"),
    row("refused-again-liggghts", LIG, ("[output]", f"[dem.liggghts]\n{SCRIPT}\n[output]"), files={"user.in": USER_IN},
        out="refused", says="user.in:6: `fix oops"),
    # ---- the command line ------------------------------------------------------------------------
    row("device-choice", FLUID, args=["--out", "{out}", "--device", "gpu"], says="argument --device: 'gpu': not a device"),
    row("device-cuda-absent", FLUID, args=["--out", "{out}", "--device", "cuda"], says="argument --device: 'cuda': no CUDA device",
        marks=[pytest.mark.skipif("__import__('warp').is_cuda_available()", reason="this machine has a CUDA device")]),
    row("device-index-absent", FLUID, args=["--out", "{out}", "--device", "cuda:64"], says="argument --device: 'cuda:64': "),
    row("option-typo", FLUID, args=["--out", "{out}", "--devise", "cpu"], says="unrecognized arguments: --devise cpu"),
    row("resume-and-force", FLUID, args=["--out", "{out}", "--resume", "--force"], says="argument --force: not allowed with argument --resume"),
    row("no-case", FLUID, cmd=("run",), args=["--out", "{out}"], says="the following arguments are required: case"),
    row("unknown-command", FLUID, cmd=("simulate", "{case}"), args=[], says="argument COMMAND: invalid choice: 'simulate'"),
    row("validate-unknown-case", FLUID, cmd=("validate",), args=["--case", "nope", "--out", "{out}"],
        says="--case: no validation case named 'nope'"),
]

#: the engines' own limits, each found before the engine allocates or runs for long: a particle
#: count the memory cannot hold, a packed group its region cannot hold, spheres outside the
#: domain, an engine failing while running (exit 4), an instability report; rows as in ROWS
ENGINE_ROWS: list = []


# ---- preparing the output folder ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def finished_runs(tmp_path_factory):
    """A finished run of each base case (lazily: only those the selected rows use), in a cache folder."""
    root = tmp_path_factory.mktemp("runs")
    made = {}

    def get(name: str) -> Path:
        if name not in made:
            case = root / f"{name}.toml"
            case.write_text(BASES[name])
            run_case(loads(BASES[name], str(case)), "cpu", root / name, quiet=True)
            made[name] = root / name
        return made[name]
    return get


def _rewrite(out: Path, meta_bytes: bytes | None, keep_arrays: bool) -> None:
    with np.load(out / "checkpoint.npz") as z:
        members = {k: z[k] for k in z.files}
    if not keep_arrays:
        members = {k: v for k, v in members.items() if k == "__meta__"}
    if meta_bytes is None:
        members.pop("__meta__")
    else:
        members["__meta__"] = np.frombuffer(meta_bytes, dtype=np.uint8)
    (out / "checkpoint.npz").unlink()
    np.savez(out / "checkpoint.npz", **members)


def _flip_a_byte(out: Path) -> None:
    path = out / "checkpoint.npz"
    with zipfile.ZipFile(path) as z:
        info = max(z.infolist(), key=lambda i: i.file_size)
    data = bytearray(path.read_bytes())
    at = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.compress_size // 2
    data[at] ^= 0xFF
    path.write_bytes(bytes(data))


def _meta(out: Path) -> dict:
    with np.load(out / "checkpoint.npz") as z:
        return json.loads(bytes(z["__meta__"]).decode())


CHANGE = {
    "garbage": lambda o: (o / "checkpoint.npz").write_bytes(b"not a checkpoint\n" * 10),
    "truncated": lambda o: (o / "checkpoint.npz").write_bytes((o / "checkpoint.npz").read_bytes()[:2000]),
    "empty": lambda o: (o / "checkpoint.npz").write_bytes(b""),
    "folder": lambda o: ((o / "checkpoint.npz").unlink(), (o / "checkpoint.npz").mkdir()),
    "npy": lambda o: (np.save(o / "checkpoint.npy", np.arange(5)), os.replace(o / "checkpoint.npy", o / "checkpoint.npz")),
    "no-meta": lambda o: _rewrite(o, None, True),
    "meta-not-json": lambda o: _rewrite(o, b"{not json", True),
    "bad-crc": _flip_a_byte,
    "no-arrays": lambda o: _rewrite(o, json.dumps(_meta(o)).encode(), False),
    "deleted": lambda o: (o / "checkpoint.npz").unlink(),
}


def prepare(out_spec, out: Path, finished_runs, case: Path) -> bool:
    """Put the output folder in the state ``out_spec`` names (see the module's docstring); False where
    what it holds is a refused run's leftovers, which the next run may replace."""
    if out_spec is None:
        return True
    base, _, change = out_spec.partition("/")
    if base in BASES:
        shutil.copytree(finished_runs(base), out)
        if change:
            CHANGE[change](out)
    elif base == "file":
        out.write_text("a file where the output folder would go\n")
    elif base == "empty":
        out.mkdir()
    elif base == "foreign":
        out.mkdir()
        (out / "keep.txt").write_text("earlier results")
    elif base == "read-only":
        if os.geteuid() == 0:
            pytest.skip("runs as root, for whom a folder's permissions do not stop writes "
                        "(out-not-permitted covers a folder nobody may write to)")
        out.mkdir()
        out.chmod(0o555)
    elif base == "refused":
        first = _invoke(["run", str(case), "--device", "cpu", "--out", str(out)])
        assert first[0] == 2 and (out / "case.toml").is_file(), first  # the first refusal leaves its folder
        return False
    else:
        raise ValueError(out_spec)
    return True


# ---- running and checking ---------------------------------------------------------------------------

WARP_NOTICE = re.compile(r"^Warp ")
PROGRESS = re.compile(r"^(\r?\[[#-]*\] )?t = \S+ / \S+ s \(")


def _invoke(argv: list[str]) -> tuple[int, str]:
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = main(argv)
        except SystemExit as e:  # argparse
            rc = e.code
    return rc, err.getvalue()


def snapshot(folder: Path) -> dict:
    """Every file and folder under ``folder``: a file by its bytes' digest and mode, a folder by its mode."""
    if not folder.exists() and not folder.is_symlink():
        return {}
    if folder.is_file():
        return {".": hashlib.sha256(folder.read_bytes()).hexdigest()}
    out = {}
    for p in sorted(folder.rglob("*")):
        key = str(p.relative_to(folder))
        out[key] = ("dir", p.stat().st_mode) if p.is_dir() else (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mode)
    return out


def message_lines(stderr: str) -> list[str]:
    lines = [ln for ln in stderr.replace("\r", "\n").splitlines() if ln.strip()]
    return [ln for ln in lines if not WARP_NOTICE.match(ln) and not PROGRESS.match(ln)]


def check_row(tmp_path, finished_runs, text, out_spec, args, cmd, files, code, says, rewrites=()):
    case, out = tmp_path / "case.toml", tmp_path / "out"
    if isinstance(text, bytes):
        case.write_bytes(text)
    else:
        case.write_text(text, encoding="utf-8")
    for name, contents in files.items():
        (tmp_path / name).write_bytes(contents if isinstance(contents, bytes) else contents.encode())
    fill = {"case": str(case), "out": str(out), "dir": str(tmp_path)}
    before = snapshot(out) if prepare(out_spec, out, finished_runs, case) else {}
    argv = [a.format(**fill) for a in cmd] + [a.format(**fill) for a in args or ["--out", "{out}"]]
    if cmd[0] == "run" and "--device" not in argv:
        argv += ["--device", "cpu"]
    rc, err = _invoke(argv)
    lines = message_lines(err)
    assert "Traceback" not in err, err
    assert rc == code, err
    # one message: its line, then any details indented under it (an engine's own error text, its log)
    assert lines and lines[0].startswith("sphdem") and all(ln.startswith("  ") for ln in lines[1:]), err
    assert says.format(**fill) in lines[0], lines[0]
    after = snapshot(out)
    changed = [k for k, v in before.items() if after.get(k) != v and k not in rewrites]
    assert not changed, f"changed or lost in --out: {changed}"


@pytest.mark.parametrize("text, out_spec, args, cmd, files, code, says, rewrites", ROWS + ENGINE_ROWS)
def test_a_bad_input_ends_with_one_message_and_keeps_the_output(tmp_path, monkeypatch, finished_runs, text, out_spec,
                                                                args, cmd, files, code, says, rewrites):
    monkeypatch.chdir(tmp_path)
    check_row(tmp_path, finished_runs, text, out_spec, args, cmd, files, code, says, rewrites)


def test_the_corpus_holds_every_kind_on_both_engines():
    ids = [p.id for p in ROWS]
    assert len(ids) == len(set(ids)) and len(ids) >= 80
    for kind in ("toml-", "utf", "bom-", "dp-", "stl-", "liggghts-script", "checkpoint-", "resume-", "out-", "refused-"):
        assert any(i.startswith(kind) for i in ids), kind
    for engine in ("warp_dem", "liggghts"):
        for kind in ("stl-", "checkpoint-", "resume-radius", "dt-zero"):
            assert any(i.startswith(kind) and i.endswith(engine) for i in ids), (kind, engine)
