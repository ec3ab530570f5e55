"""Probes of the fluid: pressure at a point, water height at a gauge, surge-front position."""
from __future__ import annotations

import numpy as np
import warp as wp

from . import kernels_probes as kp
from .wall_probes import WallPressureProbes


class Probes:
    """Evaluates the case's [[probes]] on a solver's current (sorted) state."""

    def __init__(self, solver, probes):
        self.solver = solver
        self.probes = list(probes)
        s = solver
        g = np.asarray(s.params.gravity, dtype=float)
        self.up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.array([0.0, 0.0, 1.0])
        # water-height gauges sample the vertical above their foot every dp/4 up to the domain top
        self._samples = []
        pts = []
        for pr in self.probes:
            if pr.type == "pressure":
                self._samples.append((len(pts), 1))
                pts.append(pr.point)
            elif pr.type == "water_height":
                top = max(float(np.dot(np.asarray(c), self.up)) for c in (s.case.domain.min, s.case.domain.max))
                length = top - float(np.dot(pr.point, self.up))
                m = max(2, int(length / (0.25 * s.params.dp)) + 1)
                heights = np.linspace(0.0, length, m)
                self._samples.append((len(pts), m))
                pts += [tuple(np.asarray(pr.point) + hh * self.up) for hh in heights]
            else:
                self._samples.append((-1, 0))
        d = s.device
        self.points = wp.array(np.array(pts or [(0.0, 0.0, 0.0)], dtype=np.float32), dtype=wp.vec3, device=d)
        self.n_points = len(pts)
        self.fraction = wp.zeros(max(1, len(pts)), dtype=float, device=d)
        self.pressure = wp.zeros(max(1, len(pts)), dtype=float, device=d)
        fronts = [pr for pr in self.probes if pr.type == "front"]
        self._front_rows = [i for i, pr in enumerate(self.probes) if pr.type == "front"]
        self.f_axis = wp.array(np.array(["xyz".index(pr.axis) for pr in fronts] or [0], dtype=np.int32), device=d)
        self.f_ref = wp.array(np.array([pr.point for pr in fronts] or [(0, 0, 0)], dtype=np.float32),
                              dtype=wp.vec3, device=d)
        self.f_band = wp.array(np.array([pr.band for pr in fronts] or [0.0], dtype=np.float32), device=d)
        self.f_out = wp.zeros((max(1, len(fronts)), 1), dtype=float, device=d)
        self.walls = WallPressureProbes(s, [pr for pr in self.probes if pr.type == "wall_pressure"])

    @property
    def columns(self) -> list[str]:
        return [pr.name for pr in self.probes]

    def values(self) -> list[float]:
        """Current probe values: Pa, m, m (front includes the particle half-width dp/2)."""
        s = self.solver
        st = s.state
        # The cell list is the one sorted at the start of the last step: particles have moved by
        # one step since, a negligible change of the set within the support. Not re-sorting keeps
        # the run's particle order, and so its round-off, independent of the probe schedule.
        # With a sort skin the cells may be older but the search reaches h + skin; only a particle
        # moved by a pump or a periodic wrap in the last step is missed, until the next sort.
        s.pack()
        if self.n_points:
            wp.launch(kp.interpolate_at_points, dim=self.n_points,
                      inputs=[self.points, s.xr, st.kind, st.eps, s.cells.offsets, s.grid, s.kconst, s.const,
                              s.reach],
                      outputs=[self.fraction, self.pressure], device=s.device)
        frac, pres = self.fraction.numpy(), self.pressure.numpy()
        fronts = None
        if self._front_rows:
            self.f_out.fill_(-1.0e30)
            wp.launch(kp.front_extent, dim=(s.n, len(self._front_rows)),
                      inputs=[st.x, st.kind, self.f_axis, self.f_ref, self.f_band, wp.vec3(*self.up)],
                      outputs=[self.f_out], device=s.device)
            fronts = self.f_out.numpy()[:, 0]
        out = []
        fi = 0
        walls = iter(self.walls.values())
        for pr, (start, m) in zip(self.probes, self._samples):
            if pr.type == "pressure":
                out.append(float(pres[start]))
            elif pr.type == "water_height":
                wet = np.nonzero(frac[start:start + m] >= 0.5)[0]
                step = np.linalg.norm(self.points.numpy()[start + 1] - self.points.numpy()[start]) if m > 1 else 0.0
                out.append(float(wet[-1] * step) if len(wet) else 0.0)
            elif pr.type == "wall_pressure":
                out.append(next(walls))
            else:
                val = float(fronts[fi])
                out.append(val + 0.5 * s.params.dp if val > -1e29 else float("nan"))
                fi += 1
        return out
