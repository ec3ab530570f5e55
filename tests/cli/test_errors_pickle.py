"""Errors keep their fields when pickled (a worker process raises them, the caller re-raises)."""
import pickle

from sphdem.errors import CaseError, SimulationAborted


def test_case_error_survives_a_worker_process():
    e = pickle.loads(pickle.dumps(CaseError("dem.dt", "above the stability limit 3e-5 s", "case.toml")))
    assert isinstance(e, CaseError) and e.exit_code == 2
    assert (e.key, e.reason, e.source) == ("dem.dt", "above the stability limit 3e-5 s", "case.toml")
    assert str(e) == "case.toml: dem.dt: above the stability limit 3e-5 s"


def test_simulation_aborted_survives_a_worker_process():
    where = [{"id": 7, "position": (0.1, 0.2, 0.3), "speed": 12.5}]
    e = pickle.loads(pickle.dumps(SimulationAborted("non-finite position", 0.25, 1250, where)))
    assert isinstance(e, SimulationAborted) and e.exit_code == 3
    assert (e.time, e.step, e.particles) == (0.25, 1250, where)
    assert "particle id 7 at (0.1, 0.2, 0.3) m, speed = 12.5" in str(e)
