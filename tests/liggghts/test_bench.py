"""``sphdem bench liggghts`` runs end to end (small sizes; the figures themselves are not tested)."""
from __future__ import annotations

import argparse

import pytest

from sphdem.benches import liggghts as bench

pytestmark = pytest.mark.liggghts


def test_bench_prints_both_tables(capsys):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    args = parser.parse_args(["--sizes", "300", "--steps", "1", "3", "--exchanges", "5", "--bed", "300",
                              "--ranks", "1"])
    assert bench.main(args) == 0
    out = capsys.readouterr().out
    assert "LIGGGHTS exchange round trip" in out and "settling bed" in out
    rows = [line.split() for line in out.splitlines() if line.strip() and line.split()[0].isdigit()]
    assert [r[1] for r in rows[:2]] == ["1", "3"] and len(rows) == 3
