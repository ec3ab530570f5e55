"""The overflow geometry builder: valid case files, stones where intended, pump boxes, both models."""
import difflib

import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphdem.adapters.dem_build import build_particles
from sphdem.case import load
from sphdem.validation.cases.overflow import COARSE_DIR
from sphdem.validation.cases.overflow.geometry import build, counts, load_stones, write_cases
from sphdem.validation.cases.overflow.layout import COARSE, Overflow

COARSE_FILES = {m: COARSE_DIR / f"overflow_coarse_{m}.toml" for m in ("permeable", "impermeable")}
#: a narrow flume with side walls and a short mound, settled briefly: exercises the whole builder in seconds
TINY = Overflow(name="tiny", lateral="walls", width=2.16, upstream_length=1.0, seaside_berm=0.5, caisson_width=3.0,
                harbour_berm=5.0, armour_crest=2.0, basin_length=1.0, settle_times=(0.8, 0.5, 0.2), end_time=0.6,
                frame_interval=0.2, probe_interval=0.02)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    return out, build(TINY, out, "cpu", log=lambda *a: None)


def stone_masses(case):
    p = build_particles(case.dem, case.dem.engine)
    names = p.group_names
    return {n: np.array([p.mass[s.rows].sum() for s in p.stones if names[s.group] == n]) for n in names}


def test_builder_writes_valid_cases_that_differ_only_in_the_model(tiny):
    out, paths = tiny
    cases = {m: load(p) for m, p in paths.items()}
    for m, c in cases.items():
        assert [g.model for g in c.coupling.groups] == [m, m]
        assert {g.group for g in c.coupling.groups} == {"mound", "armour"}
        assert c.dem.engine == "warp_dem"
    a, b = (paths[m].read_text().splitlines() for m in ("permeable", "impermeable"))
    changed = [ln for ln in difflib.unified_diff(a, b, lineterm="", n=0) if ln[:1] in "+-" and ln[:3] not in ("+++", "---")]
    kinds = {ln[1:].split("=")[0].strip() if "=" in ln else "comment" for ln in changed}
    assert kinds <= {"groups", "name", "description", "comment", "neighbour_search"}, changed
    assert len([ln for ln in changed if "groups" in ln]) == 2
    lines = counts(paths).splitlines()
    n_dem = build_particles(cases["permeable"].dem, "warp_dem").n
    assert "0 pinned" in lines[0] and f"{n_dem} pinned" in lines[1]


def test_tiny_stones_have_the_intended_masses(tiny):
    _, paths = tiny
    m = stone_masses(load(paths["permeable"]))
    assert len(m["mound"]) > 100 and len(m["armour"]) >= 3
    assert np.all((m["mound"] >= 200) & (m["mound"] <= 300))
    assert np.all(np.abs(m["armour"] - 1000) <= 50)


def test_rewriting_from_stones_gives_the_same_files_and_the_engine_line(tiny, tmp_path):
    out, paths = tiny
    again = write_cases(TINY, load_stones(out / "stones.npz"), tmp_path)
    for m in paths:
        assert again[m].read_text() == paths[m].read_text()
    lg = write_cases(TINY, load_stones(out / "stones.npz"), tmp_path / "lg", engine="liggghts")
    case = load(lg["permeable"])
    assert case.dem.engine == "liggghts"
    assert {s.representation for s in build_particles(case.dem, "liggghts").stones} == {"clump"}


@pytest.mark.parametrize("model", ["permeable", "impermeable"])
def test_committed_coarse_cases_load_and_have_the_seeds_stones(model):
    case = load(COARSE_FILES[model])
    m = stone_masses(case)
    assert len(m["mound"]) > 1000 and len(m["armour"]) > 40
    assert np.all((m["mound"] >= 200) & (m["mound"] <= 300))
    assert np.all(np.abs(m["armour"] - 1000) <= 50)
    assert case.sph.dp == 0.72 and case.dem.dt == 2.0e-4
    mat = case.dem.materials[0]
    assert (mat.stiffness_normal, mat.restitution, mat.friction) == (4.0e6, 0.25, 0.58)  # seed, Table 1
    assert case.physics.viscosity == 1.0e-3


def test_committed_coarse_stones_rest_without_large_overlaps_inside_the_profile():
    g = COARSE
    case = load(COARSE_FILES["permeable"])
    p = build_particles(case.dem, "warp_dem")
    pairs = cKDTree(p.position).query_pairs(2 * p.radius.max(), output_type="ndarray")
    other = p.body[pairs[:, 0]] != p.body[pairs[:, 1]]
    i, j = pairs[other, 0], pairs[other, 1]
    overlap = p.radius[i] + p.radius[j] - np.linalg.norm(p.position[i] - p.position[j], axis=1)
    # resting contacts under 2-3.5 m of rock on the seed's soft spring (k_n = 4e6 N/m: 2.5 mm per
    # armour stone's weight): median ~0.5 mm, force chains a few times that; nothing like an impact
    touching = overlap[overlap > 0]
    assert np.median(touching) < 1.0e-3 and np.percentile(touching, 99) < 5.0e-3, np.percentile(touching, [50, 99])
    assert overlap.max() < 0.02, overlap.max()  # 20 mm = 10 % of the smallest sphere's radius
    assert np.all(p.position[:, 2] - p.radius > -0.02)  # on the floor, not through it
    c0, c1 = g.x_caisson
    lo, hi = np.array([c0, -1e9, g.mound_height]), np.array([c1, 1e9, g.crown])
    to_caisson = np.linalg.norm(np.maximum(np.maximum(lo - p.position, p.position - hi), 0.0), axis=1)
    assert np.all(to_caisson > p.radius - 0.02)  # no stone inside the caisson: it rests on the mound
    assert np.all(p.position[:, 2] + p.radius < g.armour_surface(p.position[:, 0]) + 2 * p.radius.max())
    assert np.all((p.position[:, 1] - p.radius > -0.02) & (p.position[:, 1] + p.radius < g.width + 0.02))  # side walls


def test_pump_boxes_are_where_intended():
    g = COARSE
    case = load(COARSE_FILES["permeable"])
    (pump,) = case.recycling
    weir = next(w for w in case.walls if w.name == "downstream_wall")
    # intake: just behind the downstream wall, across the whole slice, from below its crest up
    assert pump.outflow_min[0] == pytest.approx(weir.max[0])
    assert pump.outflow_min[2] < weir.max[2] == g.downstream_level < pump.outflow_max[2]
    assert (pump.outflow_min[1], pump.outflow_max[1]) == (0.0, g.width)
    # release: in the air above the reservoir's upstream end, no smaller than the intake
    assert pump.inflow_min[2] > g.upstream_level
    assert pump.inflow_max[0] < g.x_toe_sea
    for k in range(3):
        assert pump.inflow_max[k] - pump.inflow_min[k] >= pump.outflow_max[k] - pump.outflow_min[k] - 1e-9
        assert case.domain.min[k] <= pump.inflow_min[k] and pump.outflow_max[k] <= case.domain.max[k]
    for b in case.fluid:  # no water starts inside either box
        for lo, hi in ((pump.inflow_min, pump.inflow_max), (pump.outflow_min, pump.outflow_max)):
            assert any(b.max[k] <= lo[k] + 1e-9 or b.min[k] >= hi[k] - 1e-9 for k in range(3))
    up = next(w for w in case.walls if w.name == "upstream_wall")
    assert up.v[2] > pump.inflow_max[2]  # the end wall stands above the released water


def test_committed_coarse_files_are_what_the_builder_writes(tmp_path):
    # the shipped case files are the builder's output for layout.COARSE and the shipped stones
    paths = write_cases(COARSE, load_stones(COARSE_DIR / "stones.npz"), tmp_path)
    for m, p in paths.items():
        assert p.read_text() == COARSE_FILES[m].read_text(), f"{COARSE_FILES[m].name} is stale: rebuild it"
    assert (tmp_path / "caisson.stl").read_text() == (COARSE_DIR / "caisson.stl").read_text()
