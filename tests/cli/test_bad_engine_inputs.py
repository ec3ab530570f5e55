"""Cases the engines cannot run: too many particles for the memory, a packed group that cannot fit,
spheres outside the DEM box. Each ends in exit code 2 and one message line naming the key, no
traceback, on both DEM engines where it applies; the checks made before anything is built answer
within a second.

Each row of CASES is one case: (engine, case text, key in the message, reason fragment, refused
before the engine starts). The free host memory is pinned at 24 GB, the machine of issue 27, so
that the memory rows do not depend on the machine that runs them (one test uses the real one).
"""
from __future__ import annotations

import time

import pytest

from sphdem import cli, resources

SPH = """
[case]
name = "bad"
[domain]
min = [0.0, 0.0, -0.05]
max = [0.09, 0.09, 0.3]
periodic = ["x", "y"]
[sph]
dp = {dp}
integrator = "{integrator}"
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.09, 0.09, 0.2]
[[walls]]
type = "tank"
min = [0.0, 0.0, 0.0]
max = [0.09, 0.09, 0.3]
open = ["+z", "-x", "+x", "-y", "+y"]
[run]
end_time = 0.01
"""

DEM = """
[case]
name = "bad"
{domain}
[dem]
engine = "{engine}"
dt = 1e-5
end_time = 1e-4
{box}
[[dem.materials]]
name = "rock"
{body}
"""
BOX = "domain_min = [0.0, 0.0, 0.0]\ndomain_max = [1.0, 1.0, 1.0]"
DOMAIN = "[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]"  # no dem.domain_min/max: the box is [domain]


def sph(dp: float, integrator: str = "symplectic") -> str:
    return SPH.format(dp=dp, integrator=integrator)


def spheres(radius=0.05, lo=(0.0, 0.0, 0.0), hi=(1.0, 1.0, 0.5), extra="", in_domain=False):
    body = (f'[[dem.spheres]]\nmaterial = "rock"\nradius = {radius}\nmin = {list(lo)}\nmax = {list(hi)}\n{extra}')
    box, domain = ("", DOMAIN) if in_domain else (BOX, "")
    return lambda engine: DEM.format(engine=engine, domain=domain, box=box, body=body)


def stones(positions):
    body = ('[[dem.templates]]\nname = "pair"\nspheres = [[0.0, 0.0, 0.0, 0.05], [0.1, 0.0, 0.0, 0.05]]\n'
            f'[[dem.bodies]]\ntemplate = "pair"\nmaterial = "rock"\npositions = {positions}\n')
    return lambda engine: DEM.format(engine=engine, domain="", box=BOX, body=body)


PACKED = 'arrangement = "packed"\n'
BOTH = ("warp_dem", "liggghts")

# (engines, case text (a function of the engine), key, reason fragment, refused before any engine starts)
ROWS = [
    # item 1: particle counts beyond the memory
    (("sph",), lambda e: sph(1e-6), "sph.dp", "makes about 1.62e+15 SPH particles (1.62e+15 fluid", True),
    (("sph",), lambda e: sph(3e-4), "sph.dp", "about 60,300,000 SPH particles (60,030,000 fluid, 270,000 wall)", True),
    (("sph",), lambda e: sph(2e-4, "verlet"), "sph.dp", "which need about", True),
    (BOTH, spheres(radius=1e-5), "dem.spheres[0].radius", "makes about 6.25e+13 DEM spheres", True),
    (BOTH, spheres(radius=1e-4, extra="spacing = 2e-4\n"), "dem.spheres[0].spacing", "DEM spheres", True),
    (BOTH, spheres(radius=1e-5, extra=PACKED), "dem.spheres[0].radius", "at volume_fraction = 0.3 makes about", True),
    (BOTH, spheres(radius=2e-4, extra=PACKED + "count = 2000000000\n"), "dem.spheres[0].count",
     "count = 2000000000 makes about 2,000,000,000 DEM spheres", True),
    # item 2: packed groups beyond what random insertion can place
    (BOTH, spheres(extra=PACKED + "count = 170000\n"), "dem.spheres[0].count", "jams at a solid fraction of 0.383", True),
    (BOTH, spheres(extra=PACKED + "volume_fraction = 0.5\n"), "dem.spheres[0].volume_fraction",
     "fill 0.5 of the region", True),
    (BOTH, spheres(hi=(1.0, 1.0, 1.0), extra=PACKED + "count = 700\n"), "dem.spheres[0].count",
     "random insertion placed", False),
    # item 3: spheres outside the DEM box
    (BOTH, spheres(hi=(1.0, 1.0, 1.5)), "dem.spheres[0].max", "500 of 1500 sphere centres lie outside the DEM box: "
     "z from 0.05 to 1.45 m", True),
    (BOTH, spheres(lo=(-0.5, 0.0, 0.0)), "dem.spheres[0].min", "sphere centres lie outside the DEM box: x from -0.45",
     True),
    (BOTH, spheres(hi=(1.0, 1.0, 1.5), extra=PACKED + "count = 100\n"), "dem.spheres[0].max",
     "the region the packed spheres' centres are drawn from reaches outside the DEM box", True),
    (BOTH, stones("[[0.5, 0.5, 0.5], [0.95, 0.5, 0.5]]"), "dem.bodies[0].positions[1]",
     "the stone's member centres reach outside the DEM box: x from 0.95 to 1.05 m", True),
    (BOTH, spheres(hi=(1.0, 1.0, 1.5), in_domain=True), "dem.spheres[0].max", "outside the DEM box", True),
]
CASES = [pytest.param(engine, text, key, reason, early, id=f"{engine}-{i}")
         for i, (engines, text, key, reason, early) in enumerate(ROWS) for engine in engines]


@pytest.fixture(scope="module", autouse=True)
def commands_imported():
    """The CLI imports every sub-command's module once (about a second): the timings are the checks'."""
    cli.build_parser()


@pytest.fixture
def free_24_gb(monkeypatch):
    monkeypatch.setattr(resources, "host_free", lambda: (24e9, "host memory (MemAvailable)"))


def run(tmp_path, text: str, capfd):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    capfd.readouterr()
    t0 = time.monotonic()
    code = cli.main(["run", str(path), "--device", "cpu", "--out", str(tmp_path / "out")])
    wall = time.monotonic() - t0
    err = capfd.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("Warp ")]
    return code, lines, err, wall, path


@pytest.mark.parametrize("engine, text, key, reason, early", CASES)
def test_case_the_engines_cannot_run_ends_in_one_message(tmp_path, capfd, free_24_gb, engine, text, key, reason,
                                                         early):
    code, lines, err, wall, path = run(tmp_path, text(engine), capfd)
    assert code == 2 and "Traceback" not in err, err
    assert len(lines) == 1, err
    assert f"{key}: " in lines[0] and reason in lines[0], lines[0]
    if early:  # refused before anything is allocated or written
        assert wall < 1.0, wall
        assert not (tmp_path / "out").exists()


def test_the_corpus_covers_both_engines_and_every_kind():
    assert len(CASES) >= 20
    for engine in BOTH:
        assert sum(c.values[0] == engine for c in CASES) >= 10


@pytest.mark.parametrize("text", [sph(1e-6), spheres(radius=1e-5)("warp_dem"), spheres(radius=1e-5)("liggghts")])
def test_impossible_counts_are_refused_on_this_machine_too(tmp_path, capfd, text):
    code, lines, err, wall, _ = run(tmp_path, text, capfd)
    assert code == 2 and len(lines) == 1 and "is free and a run may plan on at most 75% of it" in lines[0], err
    assert wall < 1.0
