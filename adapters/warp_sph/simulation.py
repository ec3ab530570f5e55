"""A fluid-only simulation for the run loop (:class:`sphdem.runner.Simulation`)."""
from __future__ import annotations

import numpy as np

from sphdem.adapters.fluid_solver import ParticleKind

from .geometry import displaced_summary, pore_water_summary
from .probes import Probes
from .solver import FACES, SphSolver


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
        return cols + self.removed_columns()

    def probe_values(self) -> list[float]:
        """Probes, fluid kinetic energy (J), fastest fluid particle (m/s), mass moved by each pump (kg);
        the sums are taken on the device, only they come to the host."""
        vals = self.probes.values()
        s = self.solver
        v2_sum, v2_max = self.probes.fluid_speeds()
        vals += [0.5 * s.params.mass * v2_sum, float(np.sqrt(v2_max))]
        vals += list(s.recycled() * s.params.mass)
        return vals + self.removed_values()

    def removed(self) -> dict[str, int] | None:
        """Fluid particles removed so far, in all and through each face that is not periodic
        (``[domain].on_exit = "remove"``); None where a particle leaving stops the run."""
        if self.case.domain.on_exit != "remove":
            return None
        counts = self.solver.removed()
        faces = {f: int(n) for f, n in zip(FACES, counts) if f[1] not in self.case.domain.periodic}
        return {"total": int(counts.sum()), **faces}

    def removed_columns(self) -> list[str]:
        """probes.csv columns of :meth:`removed`: removed, removed_-x, ... (particles)."""
        counts = self.removed()
        return [] if counts is None else ["removed" if k == "total" else f"removed_{k}" for k in counts]

    def removed_values(self) -> list[float]:
        counts = self.removed()
        return [] if counts is None else [float(n) for n in counts.values()]

    def save_state(self):
        return self.solver.save_state()

    def load_state(self, arrays, meta):
        self.solver.load_state(arrays, meta)

    def close(self) -> None:
        pass
