"""LIGGGHTS atom types of the generated deck: one per (material, mass) class of spheres while a
material has few distinct masses, classes of masses within MASS_CLASS_RATIO where it has a size
distribution (a dense bed), radius and density per atom in the data file; a short run of the dense
bed example on LIGGGHTS."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sphdem.adapters.dem_build import build_particles
from sphdem.adapters.liggghts.contact import dashpot_coefficient, restitution
from sphdem.adapters.liggghts.inputdeck import MASS_CLASS_RATIO, _types, build_deck
from sphdem.case import load, loads

ROOT = Path(__file__).resolve().parents[2]
DENSE_BED = ROOT / "docs" / "examples" / "dense_bed.toml"

TWO_SIZES = """
[case]
name = "two_sizes"
[dem]
engine = "liggghts"
dt = 1e-5
end_time = 1e-4
domain_min = [0, 0, 0]
domain_max = [1, 1, 1]
[[dem.materials]]
name = "rock"
[[dem.walls]]
type = "plane"
material = "rock"
point = [0, 0, 0]
normal = [0, 0, 1]
[[dem.spheres]]
material = "rock"
radius = 0.05
min = [0, 0, 0]
max = [1, 1, 0.3]
[[dem.spheres]]
material = "rock"
radius = 0.04
min = [0, 0, 0.4]
max = [1, 1, 0.6]
"""


def test_few_sizes_one_type_per_mass():
    case = loads(TWO_SIZES, "two_sizes.toml")
    p = build_particles(case.dem, "liggghts")
    types, row_type, wall_type, _ = _types(p, case.dem)
    assert len(types) == 3 and wall_type == {"rock": 3}
    for t in (1, 2):  # each sphere type's mass is exactly its spheres' mass
        assert np.all(p.mass[row_type == t] == types[t - 1].mass)
    assert types[0].label == f"rock sphere m={p.mass[0]:.6g} kg"


def test_size_distribution_gets_mass_classes(tmp_path):
    """dense_bed.toml (1134 spheres of 1134 masses): a dozen types; every sphere's mass within
    MASS_CLASS_RATIO^(1/2) of its type's, so that e = 0.25 comes out between 0.23 and 0.27 for every
    sphere on the wall and every pair; the data file holds each sphere's own diameter and density."""
    case = load(DENSE_BED)
    spec = case.dem
    p = build_particles(spec, "liggghts", base_dir=case.base_dir)
    types, row_type, wall_type, _ = _types(p, spec)
    print(f"\n{p.n} spheres of {len(np.unique(p.mass))} masses: {len(types)} atom types "
          f"({', '.join(t.label for t in types)})")
    assert len(np.unique(p.mass)) == p.n and len(types) <= 16
    m_type = np.array([types[t - 1].mass for t in row_type])
    assert np.all(np.abs(np.log(p.mass / m_type)) <= 0.5 * math.log(MASS_CLASS_RATIO) * (1 + 1e-12))
    k, e = spec.materials[0].stiffness_normal, spec.materials[0].restitution
    wall = restitutions(p.mass, k, m_type, e)
    i, j = np.random.default_rng(1).integers(0, p.n, (2, 5000))
    pair = restitutions(p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]), k,
                        m_type[i] * m_type[j] / (m_type[i] + m_type[j]), e)
    print(f"restitution on the wall {wall.min():.4f} to {wall.max():.4f}, of pairs {pair.min():.4f} to {pair.max():.4f}")
    assert 0.23 < wall.min() and wall.max() < 0.27 and 0.23 < pair.min() and pair.max() < 0.27
    build_deck(case, p, tmp_path)
    atoms = np.loadtxt([line for line in (tmp_path / "atoms.data").read_text().split("Atoms")[1]
                        .split("Velocities")[0].splitlines() if line.strip()])
    assert np.array_equal(atoms[:, 1], row_type) and np.array_equal(atoms[:, 2], 2 * p.radius)
    assert np.array_equal(atoms[:, 3], p.density)


def restitutions(m_eff: np.ndarray, k: float, m_dashpot: np.ndarray, e: float) -> np.ndarray:
    """Restitution of contacts of effective masses m_eff whose dashpot gives e to m_dashpot."""
    return np.array([restitution(float(m), k, dashpot_coefficient(float(md), k, e)) for m, md in zip(m_eff, m_dashpot)])


@pytest.mark.liggghts
def test_dense_bed_runs_on_liggghts(tmp_path):
    text = DENSE_BED.read_text().replace('engine = "warp_dem"', 'engine = "liggghts"')
    short = tmp_path / "dense_bed.toml"
    short.write_text(text.replace("end_time = 0.2", "end_time = 0.004"))
    out = subprocess.run([sys.executable, "-m", "sphdem", "run", str(short), "--device", "cpu", "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    print(out.stdout[-1500:])
    assert "dense packing:" in out.stdout
