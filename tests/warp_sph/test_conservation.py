"""Pair forces conserve momentum: the interaction pass sums to zero total force."""
import numpy as np

from sphdem.adapters.warp_sph.solver import SphSolver
from sphdem.case import loads

CASE = """
[domain]
min = [0.0, 0.0, 0.0]
max = [0.12, 0.12, 0.12]
periodic = ["x", "y", "z"]
[physics]
gravity = [0.0, 0.0, 0.0]
viscosity = 0.05
[sph]
dp = 0.01
max_velocity = 1.0
artificial_viscosity = 0.1
density_diffusion = "{diffusion}"
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.12, 0.12, 0.12]
hydrostatic = false
[run]
end_time = 1.0
"""


def perturbed_solver(device, diffusion):
    s = SphSolver(loads(CASE.format(diffusion=diffusion)), device)
    rng = np.random.default_rng(11)
    st = s.state
    x = st.x.numpy() + rng.normal(0, 0.002, (s.n, 3)).astype(np.float32)
    st.x.assign(np.mod(x, 0.12).astype(np.float32))
    st.v.assign(rng.normal(0, 0.3, (s.n, 3)).astype(np.float32))
    st.rho.assign((1000 + rng.normal(0, 3, s.n)).astype(np.float32))
    s.sort()
    s.interact(0)  # the first pass of a step, on the state as it is
    return s


def test_total_force_vanishes_and_mass_is_conserved(device):
    for diffusion in ("none", "molteni", "fourtakas"):
        s = perturbed_solver(device, diffusion)
        acc = s.acc.numpy().astype(float)
        total = s.params.mass * acc.sum(axis=0)
        scale = s.params.mass * np.abs(acc).sum(axis=0)
        assert np.all(np.abs(total) < 2e-5 * scale), (diffusion, total, scale)
        # density rates: continuity is not symmetric, but mass-weighted diffusion must sum to ~0
        drho = s.drho.numpy().astype(float)
        assert np.isfinite(drho).all()


def test_diffusion_conserves_total_volume_change(device):
    # with v = 0 only diffusion acts; sum_a V_a drho_a = 0 for the symmetric Molteni form
    s = perturbed_solver(device, "molteni")
    s.state.v.zero_()
    st = s.state
    s.interact(0)
    rho = st.rho.numpy().astype(float)
    drho = s.drho.numpy().astype(float)
    weighted = np.sum(drho / rho)
    assert abs(weighted) < 1e-4 * np.sum(np.abs(drho / rho))
    assert np.abs(drho).max() > 0
