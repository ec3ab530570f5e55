"""``sphdem bench TARGET``: every option refuses a bad value while the command line is parsed:
one message naming the option and the value, exit code 2, no traceback, nothing run.

BAD holds one row or more per option of each bench: ``(target, args, option, says)``; ``says``
must appear in the message. Most rows are parsed in-process (``build_parser().parse_args``);
SUBPROCESS rows run ``python -m sphdem`` to see the exit code and stderr a user sees.
"""
from __future__ import annotations

import subprocess
import sys
import pytest

from sphdem.benches.overflow import DEFAULT as OVERFLOW_CASE
from sphdem.cli import build_parser

BAD = [
    ("sph", ["--device", "gpu"], "--device", "'gpu'"),
    ("sph", ["--sizes", "10k"], "--sizes", "'10k': not 1M, 4M or a dp in m > 0"),
    ("sph", ["--sizes", "1M,0"], "--sizes", "'0' in '1M,0'"),
    ("sph", ["--sizes", "-0.005"], "--sizes", "'-0.005'"),
    ("sph", ["--sizes", ","], "--sizes", "an empty list"),
    ("sph", ["--steps", "0"], "--steps", "'0': not a positive integer"),
    ("sph", ["--steps", "ten"], "--steps", "'ten': not a positive integer"),
    ("sph", ["--reach", "4"], "--reach", "'4': not one of 1, 2, 3"),
    ("sph", ["--reach", "2,x"], "--reach", "'x' in '2,x': not an integer"),
    ("sph", ["--integrator", "euler"], "--integrator", "'euler': not one of symplectic, verlet"),
    ("sph", ["--graph", "yes"], "--graph", "'yes': not one of off, on"),
    ("sph", ["--sort-skin", "2"], "--sort-skin", "'2': not a number in [0, 1]"),
    ("sph", ["--sort-skin", "0,-0.1"], "--sort-skin", "'-0.1' in '0,-0.1'"),
    ("sph", ["--sort-skin", "abc"], "--sort-skin", "'abc'"),
    ("sph", ["--neighbours", "verlet"], "--neighbours", "'verlet': not one of cells, list"),
    ("coupled", ["--device", "gpu"], "--device", "'gpu'"),
    ("coupled", ["--dp", "0"], "--dp", "'0': not a positive number"),
    ("coupled", ["--dp", "inf"], "--dp", "'inf': not a positive number"),
    ("coupled", ["--spheres", "1.5"], "--spheres", "'1.5': not a positive integer"),
    ("coupled", ["--spheres", "0"], "--spheres", "'0'"),
    ("coupled", ["--engine", "none"], "--engine", "'none': not one of warp_dem, liggghts"),
    ("coupled", ["--exchange", "0"], "--exchange", "'0': not a positive integer"),
    ("coupled", ["--exchange", "1,two"], "--exchange", "'two' in '1,two'"),
    ("coupled", ["--graph", "on,maybe"], "--graph", "'maybe' in 'on,maybe': not one of off, on"),
    ("coupled", ["--porous-pressure", "vol"], "--porous-pressure", "'vol': not one of volume, density"),
    ("coupled", ["--steps", "-1"], "--steps", "'-1'"),
    ("overflow", ["--case", "no/such/case.toml"], "--case", "'no/such/case.toml': no such file"),
    ("overflow", ["--device", "cuda:x"], "--device", "'cuda:x'"),
    ("overflow", ["--engine", "warp_dem,lig"], "--engine", "'lig' in 'warp_dem,lig'"),
    ("overflow", ["--steps", "0"], "--steps", "'0'"),
    ("overflow", ["--exchange", "1,0"], "--exchange", "'0' in '1,0': not a positive integer"),
    ("overflow", ["--graph", "true"], "--graph", "'true'"),
    ("dem", ["--device", "gpu"], "--device", "'gpu'"),
    ("dem", ["--sizes", "10k"], "--sizes", "'10k': not a positive integer"),
    ("dem", ["--sizes", "100,-1"], "--sizes", "'-1' in '100,-1'"),
    ("dem", ["--steps", "0"], "--steps", "'0': not a positive integer"),
    ("dem", ["--bed", "grid"], "--bed", "'grid'"),
    ("dem", ["--settle", "-1"], "--settle", "'-1': not a number >= 0"),
    ("dem", ["--liggghts-size", "-5"], "--liggghts-size", "'-5': not an integer >= 0"),
    ("dem", ["--liggghts-ranks", "1,0"], "--liggghts-ranks", "'0' in '1,0'"),
    ("dem", ["--liggghts-steps", "x"], "--liggghts-steps", "'x'"),
    ("dem", ["--liggghts-rate", "nan"], "--liggghts-rate", "'nan': not a positive number"),
    ("dem", ["--liggghts-rate", "0"], "--liggghts-rate", "'0'"),
    ("liggghts", ["--sizes", "300", "0"], "--sizes", "'0': not a positive integer"),
    ("liggghts", ["--steps", "1", "x"], "--steps", "'x'"),
    ("liggghts", ["--exchanges", "0"], "--exchanges", "'0'"),
    ("liggghts", ["--bed", "-2"], "--bed", "'-2'"),
    ("liggghts", ["--ranks", "1.5"], "--ranks", "'1.5'"),
    ("liggghts", ["--device", "gpu"], "--device", "'gpu'"),
]


def _id(row) -> str:
    return f"{row[0]} {' '.join(row[1])}"


SUBPROCESS = [row for row in BAD if _id(row) in ("sph --sizes 10k", "coupled --exchange 1,two", "overflow --case "
                                                  "no/such/case.toml", "dem --liggghts-rate nan", "liggghts --bed -2")]


def message_lines(err: str) -> list[str]:
    """stderr without Warp's own notices."""
    return [line for line in err.splitlines() if line.strip() and not line.startswith("Warp ")]


def check_message(lines: list[str], target: str, option: str, says: str) -> None:
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"sphdem bench {target}: error: argument {option}: "), lines[0]
    assert says in lines[0], lines[0]


@pytest.mark.parametrize("target, args, option, says", BAD, ids=map(_id, BAD))
def test_bad_option_refused_while_parsing(target, args, option, says, capsys):
    with pytest.raises(SystemExit) as e:
        build_parser().parse_args(["bench", target, *args])
    assert e.value.code == 2
    check_message(message_lines(capsys.readouterr().err), target, option, says)


@pytest.mark.parametrize("target, args, option, says", SUBPROCESS, ids=map(_id, SUBPROCESS))
def test_bad_option_exit_code_and_stderr(target, args, option, says):
    p = subprocess.run([sys.executable, "-m", "sphdem", "bench", target, *args], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and p.stdout == ""
    check_message(message_lines(p.stderr), target, option, says)


def bench_parsers() -> dict:
    """The parser of each bench target, by name."""
    parser = build_parser()
    (commands,) = [a for a in parser._actions if a.dest == "command"]
    (targets,) = [a for a in commands.choices["bench"]._actions if a.dest == "target"]
    return targets.choices


def test_every_bench_option_has_a_bad_row():
    """The table covers each option a bench has (a new option needs its row)."""
    covered = {(target, option) for target, _, option, _ in BAD}
    for target, parser in bench_parsers().items():
        for action in parser._actions:
            option = max(action.option_strings, key=len, default=None)
            if option not in (None, "--help"):
                assert (target, option) in covered, f"no row of BAD for sphdem bench {target} {option}"


def parsed(*argv: str):
    return build_parser().parse_args(["bench", *argv])


def test_defaults_are_parsed_to_lists():
    sph = parsed("sph")
    assert (sph.sizes, sph.reach, sph.integrator) == ([("1M", 0.0058), ("4M", 0.0034)], [2, 3], ["symplectic"])
    assert (sph.graph, sph.sort_skin, sph.neighbours, sph.steps) == (["off", "on"], [0.0, 0.1], ["cells", "list"], 50)
    coupled = parsed("coupled")
    assert (coupled.engine, coupled.exchange, coupled.graph, coupled.porous_pressure) == (
        ["warp_dem"], [1], ["off"], ["volume"])
    overflow = parsed("overflow")
    assert (overflow.case, overflow.exchange, overflow.engine) == (str(OVERFLOW_CASE), None, ["warp_dem"])
    dem = parsed("dem")
    assert (dem.sizes, dem.steps, dem.liggghts_ranks, dem.settle) == ([100_000, 1_000_000], None, [1, 2], None)


def test_good_lists_are_parsed():
    sph = parsed("sph", "--sizes", "4M, 0.005", "--reach", "1,3", "--integrator", "verlet,symplectic",
                 "--sort-skin", "0,1", "--graph", "on")
    assert sph.sizes == [("4M", 0.0034), ("0.005", 0.005)] and sph.reach == [1, 3]
    assert sph.integrator == ["verlet", "symplectic"] and sph.sort_skin == [0.0, 1.0] and sph.graph == ["on"]
    coupled = parsed("coupled", "--engine", "warp_dem,liggghts", "--exchange", "1,4,", "--porous-pressure",
                     "density,volume", "--dp", "0.01", "--spheres", "10")
    assert (coupled.engine, coupled.exchange, coupled.porous_pressure) == (
        ["warp_dem", "liggghts"], [1, 4], ["density", "volume"])
    assert parsed("dem", "--sizes", "", "--liggghts-size", "0", "--settle", "0").sizes == []
    lig = parsed("liggghts", "--sizes", "300", "--steps", "1", "3", "--ranks", "1")
    assert (lig.sizes, lig.steps, lig.ranks, lig.device) == ([300], [1, 3], [1], "cpu")


def test_gpu_check_command_lines_parse():
    """tools/gpu_check.py's bench command lines (device left out: this machine may have no CUDA)."""
    sph = parsed("sph", "--sizes", "4M", "--steps", "50", "--reach", "3", "--sort-skin", "0.1", "--graph", "on",
                 "--neighbours", "cells,list")
    assert (sph.sizes, sph.reach, sph.sort_skin, sph.graph) == ([("4M", 0.0034)], [3], [0.1], ["on"])
    dem = parsed("dem", "--liggghts-size", "0", "--liggghts-rate", "6.78e6")
    assert (dem.liggghts_size, dem.liggghts_rate) == (0, 6.78e6)
    coupled = parsed("coupled", "--steps", "40", "--exchange", "1", "--graph", "on", "--porous-pressure", "volume")
    assert (coupled.steps, coupled.exchange, coupled.graph) == (40, [1], ["on"])
    overflow = parsed("overflow", "--case", str(OVERFLOW_CASE), "--steps", "100", "--exchange", "1", "--graph", "on")
    assert (overflow.exchange, overflow.graph) == ([1], ["on"])


def test_tiny_sph_bench_runs_on_cpu():
    """The parsed lists drive the bench: one row per size label given."""
    p = subprocess.run([sys.executable, "-m", "sphdem", "bench", "sph", "--device", "cpu", "--sizes", "0.05",
                        "--steps", "1", "--reach", "2", "--graph", "off,on", "--sort-skin", "0",
                        "--neighbours", "cells"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    rows = [line.split() for line in p.stdout.splitlines() if line.split()[:1] == ["0.05"]]
    assert len(rows) == 1 and rows[0][3:8] == ["symplectic", "2", "0", "cells", "off"], p.stdout
