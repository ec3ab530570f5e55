"""The dam-break case's comparison with Martin & Moyce: clock setting, front error, resolutions."""
import numpy as np
import pytest

from sphdem.case import load
from sphdem.validation.cases import dambreak as db


def test_passing_time_interpolates_between_samples():
    T = np.array([0.0, 1.0, 2.0])
    Z = np.array([1.0, 1.2, 2.0])
    assert db.passing_time(T, Z, 1.6) == pytest.approx(1.5)
    assert np.isnan(db.passing_time(T, Z, 2.5))


def test_the_data_against_itself_has_no_shift_and_no_error():
    T, Z = db.reference()
    shift, t_align = db.clock_shift(T, Z)
    assert shift == pytest.approx(0.0, abs=1e-12) and t_align == pytest.approx(1.19)
    assert db.front_error(T, Z, shift, t_align)[0] == pytest.approx(0.0, abs=1e-12)


def test_a_front_running_ahead_is_set_back_by_its_lead():
    T, Z = db.reference()
    shift, t_align = db.clock_shift(T - 0.2, Z)  # the same front, 0.2 earlier
    assert shift == pytest.approx(0.2)
    assert db.front_error(T - 0.2, Z, shift, t_align)[0] == pytest.approx(0.0, abs=1e-12)
    assert db.front_error(T, 1.03 * Z)[0] == pytest.approx(0.03)


@pytest.mark.parametrize("n", [6, 12, 24, 48])
def test_every_resolution_has_ten_particles_across_the_periodic_slice(n):
    base = load(db.HERE / "case.toml")
    case = db.at_resolution(base, n)
    lo, hi = case.domain.min[1], case.domain.max[1]
    assert case.sph.dp == pytest.approx(db.A / n)
    assert (hi - lo) / case.sph.dp == pytest.approx(10.0) and hi - lo >= 3 * case.sph.support
    assert case.fluid[0].max[1] == case.walls[0].max[1] == hi
    assert case.fluid[0].max[0] == base.fluid[0].max[0] and case.fluid[0].max[2] == base.fluid[0].max[2]
    assert lo < case.probes[0].point[1] < hi


def test_the_case_file_is_the_a_over_12_run():
    base = load(db.HERE / "case.toml")
    assert db.at_resolution(base, 12) == base


def test_solution_change_is_the_mean_relative_gap_between_two_fronts():
    T = np.linspace(0.0, 3.0, 301)
    Z = 1.0 + T
    assert db.solution_change((T, Z), (T, Z)) == pytest.approx(0.0)
    assert db.solution_change((T, 0.98 * Z), (T, Z)) == pytest.approx(0.02)
