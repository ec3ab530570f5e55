"""A fluid-only simulation for the run loop (:class:`sphdem.runner.Simulation`)."""
from __future__ import annotations

import numpy as np

from sphdem.adapters.fluid_solver import ParticleKind

from .geometry import displaced_summary, pore_water_summary
from .probes import Probes
from .solver import SphSolver


class FluidSimulation:
    """SPH fluid with walls, pumps and probes; frames hold ``fluid`` and ``walls`` blocks."""

    def __init__(self, case, device: str):
        self.case = case
        self.solver = SphSolver(case, device)
        self.probes = Probes(self.solver, case.probes)

    @property
    def time(self) -> float:
        return self.solver.time

    @property
    def steps(self) -> int:
        return self.solver.steps

    def describe(self) -> str:
        s = self.solver
        notes = [note for note in (displaced_summary(self.case, s.displaced), pore_water_summary(s.pore_water)) if note]
        return (f"{self.case.case.name}: {s.n_fluid} fluid + {s.n - s.n_fluid} wall particles on {s.device}, "
                f"{self.case.sph.integrator} integrator\n  {s.params.summary()}" + "".join(f"\n  {n}" for n in notes))

    def advance(self, until: float) -> None:
        self.solver.advance(until)

    def frame_blocks(self) -> dict:
        h = self.solver.host_arrays()
        fluid = h["kind"] == ParticleKind.FLUID
        blocks = {"fluid": {"position": h["x"][fluid], "velocity": h["v"][fluid], "density": h["rho"][fluid],
                            "pressure": h["pressure"][fluid], "id": h["id"][fluid]}}
        if self.case.output.write_walls:
            w = h["kind"] == ParticleKind.WALL
            blocks["walls"] = {"position": h["x"][w], "velocity": h["v"][w], "density": h["rho"][w],
                               "pressure": h["pressure"][w], "id": h["id"][w],
                               "wall": self.solver.wall_of_id[h["id"][w]]}
        return blocks

    def probe_columns(self) -> list[str]:
        cols = self.probes.columns + ["kinetic_energy", "max_speed"]
        cols += [f"recycled_mass_{i}" for i in range(len(self.case.recycling))]
        return cols

    def probe_values(self) -> list[float]:
        """Probes, fluid kinetic energy (J), fastest fluid particle (m/s), mass moved by each pump (kg)."""
        vals = self.probes.values()
        s = self.solver
        v = s.state.v.numpy()[s.state.kind.numpy() == ParticleKind.FLUID]
        v2 = np.einsum("ij,ij->i", v, v)
        vals += [0.5 * s.params.mass * float(v2.sum()), float(np.sqrt(v2.max())) if len(v2) else 0.0]
        vals += list(s.recycled() * s.params.mass)
        return vals

    def save_state(self):
        return self.solver.save_state()

    def load_state(self, arrays, meta):
        self.solver.load_state(arrays, meta)

    def close(self) -> None:
        pass
