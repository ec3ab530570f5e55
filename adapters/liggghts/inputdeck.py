"""The LIGGGHTS input a case's ``[dem]`` section stands for, and the plan the ranks follow.

``build_deck`` returns a :class:`Deck`: the ordered input items a rank executes (LIGGGHTS
commands, plus ``@hook`` items where the rank itself acts: install the force callback,
place the clumps, run the user's script), the data file with the loose spheres at exactly
the positions of ``build_particles``, the meshes of the walls, and what the parent needs
to read the shared arrays (atom types, groups, clumps). The deck is also written to
``work_dir/in.liggghts`` for reading; the ranks take it from ``deck.json``.

Model choices (docs/liggghts.md explains them): ``pair_style gran model hooke/stiffness
tangential history`` with ``absolute_damping on``; damping per atom-type pair from the
effective mass of that contact kind (:mod:`.contact`); ``newton off``, ``communicate
single vel yes`` (granular pair styles need ghost velocities); fixed box boundaries,
periodic where ``[domain].periodic`` says so.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sphdem.errors import CaseError, InputError

from . import clumps as clump_mod
from .contact import TypeInfo, property_commands
from .walls import wall_commands

MODEL = "model hooke/stiffness tangential history"
COUPLING_FIXES = [
    # per-atom external torque: migrates with its atom, survives sorting (loads.py)
    "fix sphdem_torque all property/atom sphdemtorque vector no no no 0 0 0",
    # adds the external force in post_force of every step; the rank installs its callback at @callback
    "fix sphdem_ext all external pf/callback 1 1",
    "@callback",
    "thermo_style custom step atoms",
    "thermo_modify lost ignore norm no",
    "thermo 0",
]
INSERTION_DT = 1.0e-30  # the one step that creates the clumps moves nothing measurably


@dataclass
class Deck:
    items: list[str]
    dt: float
    step0: int = 0
    time0: float = 0.0
    capacity: int = 0  # rows (0 = known only after the input ran: user script)
    types: list[TypeInfo] = field(default_factory=list)
    row_type: np.ndarray | None = None  # LIGGGHTS atom type of each row
    clumps: list | None = None  # per clump class: stones, rows, pose (see clumps.clump_classes)
    script: str = ""  # the user's script (path) in script mode

    def to_json(self) -> dict:
        return {"items": self.items, "dt": self.dt, "step0": self.step0, "time0": self.time0,
                "capacity": self.capacity, "clumps": self.clumps, "script": self.script}

    def write(self, work_dir: Path) -> Path:
        text = "\n".join(f"# rank action: {i[1:]}" if i.startswith("@") else i for i in self.items)
        (work_dir / "in.liggghts").write_text(text + "\n")
        path = work_dir / "deck.json"
        path.write_text(json.dumps(self.to_json(), default=lambda a: np.asarray(a).tolist()))
        return path


def dem_box(case):
    """The LIGGGHTS box: [dem].domain_min/max, else [domain]; periodic axes only for [domain], and
    only where no DEM walls (planes, closed box faces) close them."""
    spec = case.dem
    if spec.domain_min is not None or spec.domain_max is not None:
        if spec.domain_min is None or spec.domain_max is None:
            missing = "domain_min" if spec.domain_min is None else "domain_max"
            raise CaseError(f"dem.{missing}", "give both dem.domain_min and dem.domain_max")
        lo, hi, periodic = np.array(spec.domain_min), np.array(spec.domain_max), []
    elif case.domain is not None:
        lo, hi = np.array(case.domain.min), np.array(case.domain.max)
        # an axis closed by DEM walls on both faces is not periodic for the spheres (as on Warp DEM)
        periodic = [a for a in case.domain.periodic if not spec.closed_by_walls(a, lo, hi)]
    else:
        raise CaseError("dem.domain_min", "LIGGGHTS needs a box: set dem.domain_min and dem.domain_max "
                        "(or a [domain] section)")
    for k, c in enumerate("xyz"):
        if not hi[k] > lo[k]:
            raise CaseError("dem.domain_max", f"{c} = {hi[k]} must exceed dem.domain_min {c} = {lo[k]}")
    return lo, hi, periodic


def gravity_of(case) -> np.ndarray:
    g = case.dem.gravity if case.dem.gravity is not None else case.physics.gravity
    return np.asarray(g, dtype=float)


def processors(ranks: int, lo, hi, positions=None) -> str:
    """Slabs across the axis along which the particles spread most (else the box's longest).

    LIGGGHTS's default 3D grid left a flat bed badly unbalanced (FACTS.md); a tall box
    split along its height would leave every rank but one without particles.
    """
    if ranks == 1:
        return ""
    extent = np.asarray(hi) - np.asarray(lo)
    if positions is not None and len(positions) > 1:
        extent = positions.max(axis=0) - positions.min(axis=0)
    grid = ["1", "1", "1"]
    grid[int(np.argmax(extent))] = str(ranks)
    return "processors " + " ".join(grid)


#: a material's loose spheres of at most this many distinct masses get one atom type per mass ...
MASS_TYPES_EXACT = 8
#: ... more (a size distribution) get one per class of masses within this ratio of the class's
#: lightest, its dashpots set for the geometric mean of its lightest and heaviest mass: the damping
#: ratio c / (2 sqrt(m_eff k)) of any contact is then within a factor MASS_CLASS_RATIO^(1/4) of the
#: one asked (e = 0.25 comes out between 0.23 and 0.27)
MASS_CLASS_RATIO = 1.2


def mass_classes(particles, mass: np.ndarray, clump_rows: np.ndarray) -> dict[int, tuple]:
    """Row -> (class key, mass for the dashpots, label's mass) for the loose rows of every material with
    more than MASS_TYPES_EXACT distinct masses; the classes run up from each material's lightest mass."""
    out: dict[int, tuple] = {}
    for mat in np.unique(particles.material):
        rows = np.nonzero((particles.material == mat) & ~clump_rows)[0]
        masses = np.unique(mass[rows])
        if len(masses) <= MASS_TYPES_EXACT:
            continue
        first = np.searchsorted(masses, mass[rows])  # index of each row's mass among the distinct ones
        start, c = 0, 0
        while start < len(masses):
            end = int(np.searchsorted(masses, masses[start] * MASS_CLASS_RATIO, side="right"))
            lo, hi = float(masses[start]), float(masses[end - 1])
            for i in rows[(first >= start) & (first < end)]:
                out[int(i)] = (("class", c), math.sqrt(lo * hi), f"{lo:.4g}-{hi:.4g}")
            start, c = end, c + 1
    return out


def _types(particles, spec):
    """Atom types: one per (material, mass, loose/clump) class of rows, the masses of a material's loose
    spheres in classes where it has more than MASS_TYPES_EXACT (:func:`mass_classes`), then one per
    wall material. Radius and density are per atom (the data file), whatever the type."""
    mass = particles.mass.copy()
    clump_rows = np.zeros(particles.n, dtype=bool)
    for s in particles.stones:
        if s.representation == "clump":
            mass[s.rows] = mass[s.rows].sum()  # LIGGGHTS gives every member the body's mass
            clump_rows[s.rows] = True
    classes = mass_classes(particles, mass, clump_rows)
    types: list[TypeInfo] = []
    index: dict[tuple, int] = {}
    row_type = np.zeros(particles.n, dtype=np.int32)
    for i in range(particles.n):
        m_key, m_type, m_label = classes.get(i, (float(f"{mass[i]:.12e}"), float(mass[i]), f"{mass[i]:.6g}"))
        k = (int(particles.material[i]), m_key, bool(clump_rows[i]))
        if k not in index:
            index[k] = len(types) + 1
            label = f"{spec.materials[k[0]].name} {'clump' if k[2] else 'sphere'} m={m_label} kg"
            types.append(TypeInfo(k[0], m_type, False, label))
        row_type[i] = index[k]
    wall_type: dict[str, int] = {}
    for w in spec.walls:
        if w.material not in wall_type:
            mi = next(j for j, m in enumerate(spec.materials) if m.name == w.material)
            types.append(TypeInfo(mi, 0.0, True, f"{w.material} wall"))
            wall_type[w.material] = len(types)
    if not types:
        types.append(TypeInfo(0, 1.0, False, "unused"))  # LIGGGHTS needs at least one type
    return types, row_type, wall_type, clump_rows


def _write_data(path: Path, particles, rows, row_type, ntypes: int, lo, hi) -> None:
    lines = ["LIGGGHTS data file written by sphdem", "", f"{len(rows)} atoms", f"{ntypes} atom types", ""]
    for k, c in enumerate("xyz"):
        lines.append(f"{lo[k]:.17g} {hi[k]:.17g} {c}lo {c}hi")
    if len(rows):
        lines += ["", "Atoms", ""]
        x, r, rho = particles.position, particles.radius, particles.density
        lines += [f"{i + 1} {row_type[i]} {2 * r[i]:.17g} {rho[i]:.17g} {x[i, 0]:.17g} {x[i, 1]:.17g} {x[i, 2]:.17g}"
                  for i in rows]
        lines += ["", "Velocities", ""]
        v, w = particles.velocity, particles.angular_velocity
        lines += [f"{i + 1} {v[i, 0]:.17g} {v[i, 1]:.17g} {v[i, 2]:.17g} {w[i, 0]:.17g} {w[i, 1]:.17g} {w[i, 2]:.17g}"
                  for i in rows]
    path.write_text("\n".join(lines) + "\n")


def _header(ranks: int, lo, hi, periodic, positions=None) -> list[str]:
    bc = " ".join("p" if c in periodic else "f" for c in "xyz")
    cmds = ["units si", "atom_style granular", "atom_modify map array", f"boundary {bc}", "newton off",
            "communicate single vel yes"]
    p = processors(ranks, lo, hi, positions)
    return cmds + ([p] if p else [])


def _physics(spec, types, lo, hi, periodic, particles, wall_type, base_dir, work_dir, gravity, step0, time0):
    dmax = 2.0 * float(particles.radius.max()) if particles.n else 0.1 * float(np.min(hi - lo))
    cmds = [f"neighbor {spec.liggghts.skin * dmax:.17g} bin", "neigh_modify delay 0"]
    cmds += property_commands(types, spec.materials)
    cmds += [f"pair_style gran {MODEL} absolute_damping on", "pair_coeff * *", f"timestep {spec.dt:.17g}"]
    cmds += wall_commands(spec, wall_type, lo, hi, base_dir, work_dir, MODEL, step0, time0, periodic)
    g = float(np.linalg.norm(gravity))
    if g > 0.0:
        d = gravity / g
        cmds.append(f"fix sphdem_gravity all gravity {g:.17g} vector {d[0]:.17g} {d[1]:.17g} {d[2]:.17g}")
    return cmds


def build_deck(case, particles, work_dir: Path) -> Deck:
    """The input for ``case`` with the explicit initial ``particles`` (generated mode)."""
    spec = case.dem
    opts = spec.liggghts
    lo, hi, periodic = dem_box(case)
    types, row_type, wall_type, clump_rows = _types(particles, spec)  # (build_particles refused any outside lo, hi)
    loose = np.nonzero(~clump_rows)[0]
    if len(loose) and not np.array_equal(loose, np.arange(len(loose))):
        raise InputError("dem: the loose spheres must come before the stones (build_particles order)")
    _write_data(work_dir / "atoms.data", particles, loose, row_type, len(types), lo, hi)

    step0 = 1 if clump_rows.any() else 0  # the clumps are made in one (negligibly short) step
    items = _header(opts.ranks, lo, hi, periodic, particles.position)
    if len(loose):
        items.append(f"read_data {work_dir / 'atoms.data'}")
    else:  # an empty data file would make an atom style without ids
        items += [f"region sphdem_box block {lo[0]:.17g} {hi[0]:.17g} {lo[1]:.17g} {hi[1]:.17g} "
                  f"{lo[2]:.17g} {hi[2]:.17g} units box", f"create_box {len(types)} sphdem_box"]
    items += _physics(spec, types, lo, hi, periodic, particles, wall_type, case.base_dir, work_dir, gravity_of(case),
                      step0, 0.0)
    loose_types = sorted({int(row_type[i]) for i in loose})
    if loose_types:
        items += [f"group sphdem_loose type {' '.join(map(str, loose_types))}",
                  "fix sphdem_nve sphdem_loose nve/sphere"]
    items += COUPLING_FIXES
    classes = None
    if clump_rows.any():
        classes = clump_mod.clump_classes(particles, spec)
        ctype = [int(row_type[c["stones"][0]["rows"][0]]) for c in classes]
        # bodies are inserted whole (all_in) at random inside the box less their largest extent: a
        # member outside a fixed boundary is lost with its body, and fix insert/pack counts only
        # what lies in its region (measured: 6465 of 6488 clumps of the full overflow case without)
        m = clump_mod.largest_extent(classes) * (1.0 + 1e-6)
        if np.any(hi - lo <= 2 * m):
            raise CaseError("dem.domain_max", f"the DEM box must be wider than two clump extents ({2 * m:g} m)")
        items += [f"region sphdem_everywhere block {lo[0] + m:.17g} {hi[0] - m:.17g} {lo[1] + m:.17g} "
                  f"{hi[1] - m:.17g} {lo[2] + m:.17g} {hi[2] - m:.17g} units box"]
        items += clump_mod.template_commands(classes, ctype, "sphdem_everywhere", len(loose))
        items += [f"timestep {INSERTION_DT:g}", "run 1"]
        items += [f"unfix sphdem_ins{c}" for c in range(len(classes))]
        items += [f"timestep {spec.dt:.17g}", "@clumps"]
    items.append("run 0")
    return Deck(items=items, dt=spec.dt, step0=step0, capacity=particles.n, types=types, row_type=row_type,
                clumps=classes)


def build_restart_deck(case, particles, work_dir: Path, restart: Path, step0: int, time0: float) -> Deck:
    """The input that continues from a restart file written by :meth:`LiggghtsDem.save_state`."""
    spec = case.dem
    lo, hi, periodic = dem_box(case)
    types, row_type, wall_type, clump_rows = _types(particles, spec)
    if clump_rows.any():
        raise InputError("dem: LIGGGHTS-PUBLIC cannot restart multisphere clumps "
                         "('Multisphere restart is not available in your version')")
    items = _header(spec.liggghts.ranks, lo, hi, periodic, particles.position) + [f"read_restart {restart}"]
    items += _physics(spec, types, lo, hi, periodic, particles, wall_type, case.base_dir, work_dir, gravity_of(case),
                      step0, time0)
    loose_types = sorted({int(t) for t in row_type})
    if loose_types:
        items += [f"group sphdem_loose type {' '.join(map(str, loose_types))}",
                  "fix sphdem_nve sphdem_loose nve/sphere"]
    items += COUPLING_FIXES + ["run 0"]
    return Deck(items=items, dt=spec.dt, step0=step0, time0=time0, capacity=particles.n, types=types,
                row_type=row_type)


def script_deck(case) -> Deck:
    """A user's own script (``[dem.liggghts].script``) plus the adapter's coupling fixes."""
    spec = case.dem
    path = Path(spec.liggghts.script)
    if not path.is_absolute():
        path = case.base_dir / path
    if not path.is_file():
        raise CaseError("dem.liggghts.script", f"LIGGGHTS script {path} not found")
    items = [f"@script {path}"] + COUPLING_FIXES + ["run 0"]
    return Deck(items=items, dt=spec.dt, capacity=0, script=str(path))


def check_time_step(dt: float, types: list[TypeInfo], materials) -> None:
    """A linear contact needs dt well below its period; refuse dt > t_c / 10 for any pair."""
    from .contact import contact_time, dashpot_coefficient

    worst = math.inf
    parts = [t for t in types if not t.wall and t.mass > 0]
    for a in parts:
        for b in parts + [t for t in types if t.wall]:
            m_eff = a.mass if b.wall else a.mass * b.mass / (a.mass + b.mass)
            ma, mb = materials[a.material], materials[b.material]
            k = 0.5 * (ma.stiffness_normal + mb.stiffness_normal)
            e = 0.5 * (ma.restitution + mb.restitution)
            worst = min(worst, contact_time(m_eff, k, dashpot_coefficient(m_eff, k, e)))
    if dt > worst / 10.0:
        raise CaseError("dem.dt", f"{dt:g} s is above a tenth of the shortest contact time {worst:.4g} s "
                        "(linear spring-dashpot; LIGGGHTS would resolve contacts with fewer than 10 steps)")
