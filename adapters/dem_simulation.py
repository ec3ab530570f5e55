"""DEM-only runs: the :class:`sphdem.runner.Simulation` protocol over any DEM engine.

``sphdem run`` of a case with ``[dem]`` and no ``[sph]`` lands here; ``[dem].engine`` picks
Warp DEM or LIGGGHTS. The engine steps in whole DEM steps, so the case's output intervals
and end time must be multiples of ``dem.dt`` (checked when the run starts). Frames hold a
``dem`` block (every sphere) and, when the case has stones, a ``stones`` block (centre of
mass and velocity of each stone); probes are bulk diagnostics any engine can provide.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sphdem.errors import CaseError, InputError, SimulationAborted

from .dem_engine import make_engine


def _check_multiple(key: str, value: float, dt: float) -> None:
    if value <= 0:
        return
    k = value / dt
    if abs(k - round(k)) > 1e-6 * max(1.0, k):
        raise CaseError(key, f"{value:g} s is not a whole number of DEM steps of dem.dt = {dt:g} s "
                        f"({k:.6g} steps); DEM-only runs land on output times exactly")


class DemSimulation:
    """A DEM-only simulation on the engine ``case.dem.engine``."""

    def __init__(self, case, device: str, out_dir: Path):
        spec = case.dem
        if spec is None or spec.engine == "none":
            raise CaseError("dem.engine", "a DEM-only run needs a DEM engine ('warp_dem' or 'liggghts')")
        dt = spec.dt
        end = case.run.end_time if case.run is not None else spec.end_time
        _check_multiple("run.end_time" if case.run is not None else "dem.end_time", end, dt)
        for name in ("frame_interval", "probe_interval", "checkpoint_interval"):
            _check_multiple(f"output.{name}", getattr(case.output, name), dt)
        self.case = case
        self.engine = make_engine(spec.engine, case, device, Path(out_dir) / "dem")
        self.dt = dt
        from .dem_build import build_particles, dem_box

        self.box = dem_box(spec, case.domain)

        parts = getattr(self.engine, "particles", None)
        if parts is None and not spec.liggghts.script:
            parts = build_particles(spec, spec.engine, base_dir=case.base_dir)
        if parts is not None and parts.n == self.engine.n:
            self.mass = parts.mass
            self.stone_rows = [s.rows for s in parts.stones]
        else:  # a user's own LIGGGHTS script made the particles: masses from the first material
            r = np.asarray(self.engine.frame_fields()["radius"], float)
            self.mass = spec.materials[0].density * 4.0 / 3.0 * np.pi * r**3 if spec.materials else r**3
            self.stone_rows = []

    # ---- protocol ------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.engine.time

    @property
    def steps(self) -> int:
        return int(round(self.engine.time / self.dt))

    def describe(self) -> str:
        describe = getattr(self.engine, "describe", None)
        text = describe() if describe else f"{self.engine.name}: {self.engine.n} spheres"
        return f"DEM-only run, engine {self.engine.name}, dt = {self.dt:g} s\n{text}"

    def advance(self, until: float) -> None:
        n = int(round((until - self.engine.time) / self.dt))
        if n > 0:
            self.engine.step(n)
        self._check()

    def frame_blocks(self) -> dict:
        ff = self.engine.frame_fields()
        blocks = {"dem": ff}
        if self.stone_rows:
            com, vel = self._stones(ff)
            blocks["stones"] = {"position": com, "velocity": vel,
                                "id": np.arange(len(self.stone_rows), dtype=np.int64)}
        return blocks

    def probe_columns(self) -> list[str]:
        cols = ["dem_kinetic_energy", "dem_rotational_energy", "dem_max_speed", "dem_com_x", "dem_com_y",
                "dem_com_z", "dem_top_z"]
        if hasattr(self.engine, "wall_forces"):
            cols += [f"wall_force_{label}_{c}" for label in self.engine.wall_forces() for c in "xyz"]
        return cols

    def probe_values(self) -> list[float]:
        ff = self.engine.frame_fields()
        x, v = ff["position"], ff["velocity"]
        w = ff.get("angular_velocity")
        m = self.mass
        r = ff["radius"]
        ke = 0.5 * float(np.sum(m * np.sum(v * v, axis=1))) if len(m) else 0.0
        ker = 0.5 * float(np.sum(0.4 * m * r * r * np.sum(w * w, axis=1))) if w is not None and len(m) else 0.0
        vmax = float(np.sqrt(np.max(np.sum(v * v, axis=1)))) if len(m) else 0.0
        com = (m[:, None] * x).sum(axis=0) / m.sum() if len(m) else np.zeros(3)
        top = float(np.max(x[:, 2] + r)) if len(m) else 0.0
        vals = [ke, ker, vmax, *com.tolist(), top]
        if hasattr(self.engine, "wall_forces"):
            for f in self.engine.wall_forces().values():
                vals += list(f)
        return vals

    def save_state(self) -> tuple[dict, dict]:
        st = self.engine.save_state()
        arrays, meta = {}, {"engine": self.engine.name}
        for k, val in st.items():
            a = np.asarray(val)
            if a.ndim == 0 and a.dtype.kind in "iufb":
                meta[k] = a.item()
            else:
                arrays[f"dem_{k}"] = a
        return arrays, meta

    def load_state(self, arrays: dict, meta: dict) -> None:
        if meta.get("engine") != self.engine.name:
            raise CaseError("dem.engine", f"the checkpoint was written by the {meta.get('engine')} engine, "
                            f"the case now uses {self.engine.name}")
        st = {k[len("dem_"):]: v for k, v in arrays.items() if k.startswith("dem_")}
        st.update({k: np.asarray(v) for k, v in meta.items() if k != "engine"})
        self.engine.load_state(st)

    def close(self) -> None:
        self.engine.close()

    # ---- helpers ---------------------------------------------------------------------------
    def _stones(self, ff) -> tuple[np.ndarray, np.ndarray]:
        x, v = ff["position"], ff["velocity"]
        com = np.zeros((len(self.stone_rows), 3))
        vel = np.zeros((len(self.stone_rows), 3))
        for i, rows in enumerate(self.stone_rows):
            m = self.mass[rows]
            com[i] = (m[:, None] * x[rows]).sum(axis=0) / m.sum()
            vel[i] = (m[:, None] * v[rows]).sum(axis=0) / m.sum()
        return com, vel

    def _check(self) -> None:
        """Stop the run when positions are not finite or leave the DEM domain (LIGGGHTS would
        delete such particles silently; a cross-check must not compare different particle sets)."""
        ff = self.engine.frame_fields()
        x = ff["position"]
        if not len(x):
            return
        bad = ~np.all(np.isfinite(x), axis=1)
        reason = "DEM positions became non-finite"
        if not bad.any() and self.box is not None:
            bad = np.any((x < self.box[0]) | (x > self.box[1]), axis=1)
            reason = "DEM particles left the DEM domain"
        if bad.any():
            idx = np.nonzero(bad)[0]
            raise SimulationAborted(reason, self.engine.time, self.steps,
                                    [{"id": int(ff["id"][i]), "position": x[i].tolist()} for i in idx])



# ---- trajectories: what a cross-check compares ------------------------------------------

#: value of the ``layout`` attribute of a trajectory file (docs/crosscheck.md)
TRAJECTORY_LAYOUT = "sphdem-dem-trajectory"


@dataclass
class Trajectory:
    """Sampled particle states of one DEM code on one case, rows in id order (SI units).

    The HDF5 layout (docs/crosscheck.md): root attributes ``layout``, ``version``, ``code``,
    ``case``; datasets ``time`` (T), ``id`` (N), ``radius`` (N), ``position`` and
    ``velocity`` (T, N, 3), optionally ``angular_velocity`` (T, N, 3), ``mass`` (N) and
    ``body`` (N, stone index or -1).
    """

    code: str
    case: str
    time: np.ndarray
    id: np.ndarray
    radius: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray | None = None
    mass: np.ndarray | None = None
    body: np.ndarray | None = None

    def save(self, path: Path) -> Path:
        import h5py

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(path, "w") as f:
            f.attrs.update({"layout": TRAJECTORY_LAYOUT, "version": 1, "code": self.code, "case": self.case,
                            "units": "SI"})
            for name in ("time", "id", "radius", "position", "velocity", "angular_velocity", "mass", "body"):
                value = getattr(self, name)
                if value is not None:
                    f.create_dataset(name, data=value)
        return path

    @classmethod
    def load(cls, path: Path, code: str | None = None) -> "Trajectory":
        """Read a trajectory file; any deviation from the layout is an InputError naming it."""
        import h5py

        path = Path(path)
        try:
            f = h5py.File(path, "r")
        except (OSError, FileNotFoundError) as e:
            raise InputError(f"{path}: cannot open as HDF5 ({e})") from None
        with f:
            data = {}
            for name in ("time", "id", "radius", "position", "velocity"):
                if name not in f:
                    raise InputError(f"{path}: dataset '/{name}' missing (see docs/crosscheck.md)")
                data[name] = np.asarray(f[name][()])
            for name in ("angular_velocity", "mass", "body"):
                data[name] = np.asarray(f[name][()]) if name in f else None
            attrs = dict(f.attrs)
        t, n = len(data["time"]), len(data["id"])
        shapes = {"radius": (n,), "position": (t, n, 3), "velocity": (t, n, 3), "angular_velocity": (t, n, 3),
                  "mass": (n,), "body": (n,)}
        for name, shape in shapes.items():
            if data[name] is not None and data[name].shape != shape:
                raise InputError(f"{path}: '/{name}' has shape {data[name].shape}, expected {shape} "
                                 f"(T = {t} samples of /time, N = {n} particles of /id)")
        if t and np.any(np.diff(data["time"]) <= 0):
            raise InputError(f"{path}: '/time' must increase")
        order = np.argsort(data["id"], kind="stable")
        for name in ("id", "radius", "mass", "body"):
            if data[name] is not None:
                data[name] = data[name][order]
        for name in ("position", "velocity", "angular_velocity"):
            if data[name] is not None:
                data[name] = data[name][:, order]
        label = code or str(attrs.get("code", path.stem))
        return cls(code=label, case=str(attrs.get("case", "")), **data)

    def at(self, t: float) -> int:
        """Index of the sample nearest to time t."""
        return int(np.argmin(np.abs(self.time - t)))


def with_engine(case, engine: str, representation: str | None = None):
    """The case with ``[dem].engine`` set (and every stone's representation, if given)."""
    import dataclasses

    spec = dataclasses.replace(case.dem, engine=engine)
    if representation:
        spec = dataclasses.replace(spec, bodies=[dataclasses.replace(b, representation=representation)
                                                 for b in spec.bodies])
    return dataclasses.replace(case, dem=spec)


def record_trajectory(case, engine: str, device: str, work_dir: Path, interval: float, label: str | None = None,
                      representation: str | None = None, progress=None) -> Trajectory:
    """Run ``case`` on ``engine`` to its end time, sampling every ``interval`` (a multiple of dt)."""
    from .dem_build import build_particles

    case = with_engine(case, engine, representation)
    spec = case.dem
    dt = spec.dt
    end = case.run.end_time if case.run is not None else spec.end_time
    _check_multiple("interval", interval, dt)
    every = max(1, int(round(interval / dt)))
    total = int(round(end / dt))
    parts = build_particles(spec, engine, base_dir=case.base_dir)
    eng = make_engine(engine, case, device, Path(work_dir))
    times, pos, vel, ang = [], [], [], []
    try:
        done = 0
        while True:
            ff = eng.frame_fields()
            times.append(eng.time)
            pos.append(ff["position"].copy())
            vel.append(ff["velocity"].copy())
            w = ff.get("angular_velocity")
            ang.append(w.copy() if w is not None else np.zeros_like(ff["velocity"]))
            if done >= total:
                break
            k = min(every, total - done)
            eng.step(k)
            done += k
            if progress:
                progress(done, total)
    finally:
        eng.close()
    return Trajectory(code=label or engine, case=case.case.name, time=np.asarray(times), id=parts.ids,
                      radius=parts.radius, position=np.asarray(pos), velocity=np.asarray(vel),
                      angular_velocity=np.asarray(ang), mass=parts.mass, body=parts.body)
