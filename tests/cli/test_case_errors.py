"""Malformed case files: one clear message naming the key and the reason, exit code 2, no traceback."""
import subprocess
import sys

import pytest

GOOD = """
[case]
name = "t"
[domain]
min = [0.0, 0.0, 0.0]
max = [1.0, 0.5, 1.0]
[sph]
dp = 0.05
[[fluid]]
min = [0.1, 0.1, 0.1]
max = [0.4, 0.4, 0.5]
[[walls]]
type = "tank"
min = [0.2, 0.2, 0.2]
max = [0.8, 0.3, 0.8]
[run]
end_time = 0.1
"""

CASES = [
    # (edit, key in the message, reason fragment)
    (("dp = 0.05", "dp = 0.0"), "sph.dp", "must be > 0"),
    (("dp = 0.05", "dp = -1"), "sph.dp", "must be > 0"),
    (("dp = 0.05", "dp = 0.05\nsupport_factor = 0.5"), "sph.support_factor", "must lie in (1.0, 6.0]"),
    (("dp = 0.05", "dp = 0.05\nspacing = 2"), "sph.spacing", "unknown key"),
    (("end_time = 0.1", "end_time = \"soon\""), "run.end_time", "expected a number"),
    (("max = [0.4, 0.4, 0.5]", "max = [0.4, 0.4, 1.5]"), "fluid[0].max", "outside the domain"),
    (("max = [0.4, 0.4, 0.5]", "max = [0.4, 0.4]"), "fluid[0].max", "three numbers"),
    (("type = \"tank\"", "type = \"box\""), "walls[0].type", "unknown choice 'box'"),
    (("dp = 0.05", "dp = 0.05\ndensity_diffusion = \"strong\""), "sph.density_diffusion", "unknown choice"),
    (("dp = 0.05", "dp = 0.05\ndt = 0.01"), "sph.dt", "exceeds the stability limit"),
    (("[run]\nend_time = 0.1", ""), "run", "section required"),
    (("min = [0.0, 0.0, 0.0]\nmax = [1.0, 0.5, 1.0]", "min = [0.0, 0.0, 0.0]\nmax = [1.0, 0.5, 1.0]\nperiodic = [\"w\"]"),
     "domain.periodic[0]", "unknown choice 'w'"),
    (("max = [1.0, 0.5, 1.0]", "max = [1.0, 0.52, 1.0]\nperiodic = [\"y\"]"), "domain.periodic",
     "must be a whole number of dp"),
]


DEM_ONLY = """
[case]
name = "d"
[dem]
dt = 1e-4
end_time = 0.01
[[dem.materials]]
name = "rock"
"""

DEM_CASES = [
    # (text added to [dem], key in the message, reason fragment)
    ('engine = "lammps"', "dem.engine", "unknown choice 'lammps'; choose one of 'none', 'warp_dem', 'liggghts'"),
    ('engine = 3', "dem.engine", "unknown choice 3"),
    ("[dem.warp_dem]\nskin = -1", "dem.warp_dem.skin", "must lie in [0.0, 2.0]"),
    ('[dem.warp_dem]\ntangential_limit = "both"', "dem.warp_dem.tangential_limit", "unknown choice 'both'"),
    ("[dem.liggghts]\nranks = 0", "dem.liggghts.ranks", "must be > 0"),
    ("[dem.liggghts]\nrank = 2", "dem.liggghts.rank", "unknown key (known keys here: ranks, script,"),
    ("[dem.lammps]\nranks = 2", "dem.lammps", "unknown key (known keys here: engine, dt,"),
    ("liggghts = 2", "dem.liggghts", "expected a table"),
]


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sphdem", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120)


@pytest.mark.parametrize("edit, key, reason", CASES)
def test_bad_case_file_names_key_and_reason(tmp_path, edit, key, reason):
    text = GOOD.replace(*edit)
    assert text != GOOD
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = run_cli("run", str(path), "--device", "cpu", "--out", str(tmp_path / "o"))
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, out.stderr
    assert f"{path}: {key}:" in lines[0] and reason in lines[0], lines[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("extra, key, reason", DEM_CASES)
def test_bad_engine_or_engine_option_names_key_and_reason(tmp_path, extra, key, reason):
    path = tmp_path / "bad.toml"
    path.write_text(DEM_ONLY.replace("end_time = 0.01\n", f"end_time = 0.01\n{extra}\n"))
    out = run_cli("run", str(path), "--device", "cpu", "--out", str(tmp_path / "o"))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, out.stderr
    assert f"{path}: {key}:" in lines[0] and reason in lines[0], lines[0]
    assert not (tmp_path / "o").exists()


def test_invalid_toml_and_missing_file(tmp_path):
    path = tmp_path / "syntax.toml"
    path.write_text("[sph\ndp = 1")
    out = run_cli("run", str(path))
    assert out.returncode == 2 and "not valid TOML" in out.stderr and "Traceback" not in out.stderr
    out = run_cli("run", str(tmp_path / "nope.toml"))
    assert out.returncode == 2 and "case file not found" in out.stderr


def test_existing_output_is_not_overwritten(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    out_dir = tmp_path / "o"
    out_dir.mkdir()
    (out_dir / "keep.txt").write_text("earlier results")
    out = run_cli("run", str(path), "--device", "cpu", "--out", str(out_dir))
    assert out.returncode == 2 and "--out" in out.stderr and "already holds output" in out.stderr
    assert (out_dir / "keep.txt").read_text() == "earlier results"


def test_unknown_cli_option():
    out = run_cli("run", "x.toml", "--devise", "cpu")
    assert out.returncode == 2 and "unrecognized arguments" in out.stderr and "Traceback" not in out.stderr
