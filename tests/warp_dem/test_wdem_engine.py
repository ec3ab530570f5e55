"""WarpDem behind the DemEngine interface: id order, external loads, checkpoints, determinism."""
from __future__ import annotations

import math

import numpy as np
import pytest
import warp as wp
from wdem_helpers import case, plane, sphere

from sphdem.adapters.dem_engine import make_engine
from sphdem.adapters.warp_dem.engine import WarpDem

MIXED = """
[[dem.spheres]]
material = "rock"
radius = 0.1
arrangement = "packed"
min = [-0.6, -0.6, 0.0]
max = [0.6, 0.6, 1.5]
count = 100
[[dem.walls]]
type = "box"
material = "rock"
min = [-0.6, -0.6, 0.0]
max = [0.6, 0.6, 3.0]
[[dem.templates]]
name = "pair"
spheres = [[0, 0, 0, 0.1], [0.2, 0, 0, 0.1]]
[[dem.bodies]]
template = "pair"
material = "rock"
representation = "bonded"
positions = [[-0.3, 0.0, 1.7]]
[[dem.bodies]]
template = "pair"
material = "rock"
representation = "clump"
positions = [[0.1, 0.1, 1.9]]
rotations = [[0, 0, 1, 0.7]]
[[dem.walls]]
type = "plane"
name = "piston"
material = "rock"
point = [0, 0, 2.8]
normal = [0, 0, -1]
velocity_history = [[0.0, 0.0, 0.0, -1.0], [0.2, 0.0, 0.0, -1.0], [0.21, 0.0, 0.0, 0.0]]
"""


def mixed(device):
    return WarpDem(case(MIXED, dt=1e-4, end=0.5), device)


def state(e):
    ff = e.frame_fields()
    return np.concatenate([ff["position"], ff["velocity"], ff["angular_velocity"]], axis=1)


def test_interface_arrays_are_float32_in_id_order(device):
    e = mixed(device)
    e.step(1000)  # moved and re-sorted
    assert e.lists.rebuilds > 1
    ff = e.frame_fields()
    n = e.n
    assert n == 104 and list(ff["id"]) == list(range(1, n + 1))
    for arr, key in ((e.positions(), "position"), (e.velocities(), "velocity"), (e.angular_velocities(),
                                                                                 "angular_velocity")):
        assert arr.dtype == wp.vec3 and arr.shape == (n,) and str(arr.device) == str(wp.get_device(device))
        assert np.allclose(arr.numpy(), ff[key], rtol=1e-6, atol=1e-6)
    assert e.radii().dtype == wp.float32 and np.allclose(e.radii().numpy(), ff["radius"])
    assert np.allclose(e.volumes().numpy(), 4 / 3 * math.pi * ff["radius"] ** 3, rtol=1e-6)
    assert e.time == pytest.approx(1000 * 1e-4)
    assert set(e.group_names) == {"spheres", "stones"} and e.body.max() == 1


def test_external_force_and_torque_act_until_changed(device):
    e = WarpDem(case(sphere((0, 0, 1.0)), gravity=(0, 0, 0)), device)
    m = 2650 * 4 / 3 * math.pi * 0.36**3
    inertia = 0.4 * m * 0.36**2
    e.set_external(wp.array([[10.0, 0.0, -5.0]], dtype=wp.vec3, device=device),
                   wp.array([[0.0, 2.0, 0.0]], dtype=wp.vec3, device=device))
    e.step(1000)
    e.set_external(wp.zeros(1, dtype=wp.vec3, device=device))
    e.step(500)  # no load: velocities stay
    t = 1000 * 2e-5
    assert e.velocities().numpy()[0] == pytest.approx([10 / m * t, 0, -5 / m * t], rel=1e-6)
    assert e.angular_velocities().numpy()[0] == pytest.approx([0, 2 / inertia * t, 0], rel=1e-6)


def test_checkpoint_continues_bit_for_bit(device):
    a = mixed(device)
    a.step(1200)
    saved = {k: np.array(v, copy=True) for k, v in a.save_state().items()}
    a.step(800)
    b = mixed(device)
    b.load_state(saved)
    assert b.time == pytest.approx(1200 * 1e-4)
    b.step(800)
    assert np.array_equal(state(a), state(b))
    assert a.lists.rebuilds == b.lists.rebuilds


def test_runs_are_deterministic_and_make_engine_picks_warp_dem(device, tmp_path):
    a = make_engine("warp_dem", case(MIXED, dt=1e-4), device, tmp_path)
    b = make_engine("warp_dem", case(MIXED, dt=1e-4), device, tmp_path)
    assert isinstance(a, WarpDem)
    a.step(700)
    b.step(700)
    assert np.array_equal(state(a), state(b))


def test_wall_forces_balance_the_weight_of_a_resting_sphere(device):
    r, m = 0.36, 2650 * 4 / 3 * math.pi * 0.36**3
    overlap = m * 9.81 / 4e6
    e = WarpDem(case(sphere((0, 0, r - overlap)) + plane()), device)
    e.step(2000)
    f = e.wall_forces()["floor"]
    assert f == pytest.approx([0, 0, -m * 9.81], rel=1e-6, abs=1e-6)
    assert e.positions().numpy()[0, 2] == pytest.approx(r - overlap, abs=1e-7)


def test_bad_time_step_is_reported_with_the_particles(device):
    from sphdem.errors import SimulationAborted

    # a bond oscillates at sqrt(2 k / m) = 124 rad/s: dt = 0.05 s makes Verlet blow up
    stone = """
[[dem.templates]]
name = "pair"
spheres = [[0, 0, 0, 0.36], [0.72, 0, 0, 0.36]]
[[dem.bodies]]
template = "pair"
material = "rock"
positions = [[0.0, 0.0, 1.0]]
velocity = [0.1, 0.0, 0.0]
"""
    e = WarpDem(case(stone.replace("[0.72, 0, 0, 0.36]", "[0.70, 0, 0, 0.36]"), dt=5e-2, gravity=(0, 0, 0)), device)
    with pytest.raises(SimulationAborted, match="non-finite") as err:
        e.step(2000)
    assert err.value.particles and "id" in err.value.particles[0]


def test_open_periodic_sides_are_reported():
    # Warp DEM does not wrap round the fluid's periodic axes: it says so unless plane walls
    # facing both ways close each of them (as in the buoyancy case)
    from pathlib import Path

    from sphdem.case import load
    from sphdem.validation.runs import variant

    base = load(Path(__file__).parents[2] / "validation" / "cases" / "coupled_buoyancy" / "case.toml")
    closed = WarpDem(base, "cpu")
    assert "no periodic boundaries" not in closed.describe()
    floor_only = variant(base, dem={"walls": [w for w in base.dem.walls if abs(w.normal[2]) == 1.0]})
    note = WarpDem(floor_only, "cpu").describe().splitlines()[-1]
    assert "no periodic boundaries" in note and "(x, y)" in note


FAST_PAIR = sphere((-1.0, 0.0, 1.0), radius=0.1, velocity=(20.0, 0.0, 0.0), group="a") + \
    sphere((1.0, 0.0, 1.0), radius=0.1, velocity=(-20.0, 0.0, 0.0), group="b")


def test_batched_steps_keep_the_lists_valid_however_the_steps_are_called(device):
    # two spheres close at 40 m/s, 4 mm per step against a 4 cm skin: a batch of up to 32 steps
    # would outrun its lists unless its length follows the look-ahead of the displacement check
    runs = [WarpDem(case(FAST_PAIR, dt=1e-4, gravity=(0, 0, 0)), device) for _ in range(3)]
    for _ in range(8):
        runs[0].step(100)
    for _ in range(800):
        runs[1].step(1)
    rng = np.random.default_rng(3)
    left = 800
    while left:  # calls of 1-40 steps, ending anywhere in a batch
        k = min(left, int(rng.integers(1, 41)))
        runs[2].step(k)
        left -= k
    a = runs[0]
    va = a.velocities().numpy()
    e = float(a.spec.materials[0].restitution)
    assert va[0, 0] == pytest.approx(-20.0 * e, rel=0.05)  # they met and rebounded (passing through: +20)
    for b in runs[1:]:  # the same run, bit for bit, with the same rebuilds
        assert np.array_equal(state(a), state(b))
        assert b.lists.rebuilds == a.lists.rebuilds
    assert a.lists.rebuilds > 5
