"""Stones as LIGGGHTS multisphere clumps: mass properties, templates, insertion plan.

LIGGGHTS has no bonded spheres, so a stone is a rigid clump (``fix multisphere``).
Its mass and inertia are those of its member spheres summed (overlaps counted twice,
exactly as the Warp DEM's bonded stone has them), passed to LIGGGHTS explicitly
(``mass ... use_density inertia_tensor ...``) instead of LIGGGHTS's Monte-Carlo volume
of the union. LIGGGHTS can only create clumps by random insertion, so the adapter
inserts every stone once anywhere in the box, then the rank moves each body onto the
position and orientation ``build_particles`` gave it (:mod:`.multisphere`), before any
force is computed on it.
"""
from __future__ import annotations

import math

import numpy as np


def member_masses(radius: np.ndarray, density: float) -> np.ndarray:
    return density * 4.0 / 3.0 * math.pi * radius**3


def mass_properties(pos: np.ndarray, radius: np.ndarray, density: float):
    """(mass kg, centre of mass m, inertia tensor about it kg m^2) of rigidly joined spheres."""
    m = member_masses(radius, density)
    total = float(m.sum())
    com = (m[:, None] * pos).sum(axis=0) / total
    d = pos - com
    inertia = np.zeros((3, 3))
    for mi, di, ri in zip(m, d, radius):
        inertia += mi * (np.dot(di, di) * np.eye(3) - np.outer(di, di)) + 0.4 * mi * ri * ri * np.eye(3)
    return total, com, inertia


def primes_above(start: int, count: int) -> list[int]:
    """``count`` primes > ``start`` (LIGGGHTS wants prime seeds above 10000)."""
    out, n = [], start + 1
    while len(out) < count:
        if n % 2 and all(n % k for k in range(3, int(n**0.5) + 1, 2)):
            out.append(n)
        n += 1
    return out


def clump_classes(particles, spec):
    """Stones grouped by (template, material): the unit LIGGGHTS inserts with one template.

    Returns a list of dicts: template name, material index, member radii, template sphere
    offsets from the centre of mass, mass, inertia (template frame), and per stone its
    index, rows, centre of mass, member positions, rotation matrix and velocity.
    """
    from sphdem.adapters.dem_build import rotation_matrix

    templates = {t.name: t for t in spec.templates}
    classes: dict[tuple, dict] = {}
    stone_no = 0
    for b in spec.bodies:
        t = templates[b.template]
        mat = next(i for i, m in enumerate(spec.materials) if m.name == b.material)
        local = np.array([row[:3] for row in t.spheres], dtype=float)
        radii = np.array([row[3] for row in t.spheres], dtype=float)
        density = spec.materials[mat].density
        mass, com, inertia = mass_properties(local, radii, density)
        cls = classes.setdefault((b.template, mat), {
            "template": b.template, "material": mat, "density": density, "radii": radii,
            "offsets": local - com, "mass": mass, "inertia": inertia, "stones": []})
        for j, origin in enumerate(b.positions):
            rot = rotation_matrix(b.rotations[j][:3], b.rotations[j][3]) if b.rotations else np.eye(3)
            stone = particles.stones[stone_no]
            cls["stones"].append({"index": stone_no, "rows": stone.rows.tolist(),
                                  "com": (rot @ com + np.asarray(origin)).tolist(),
                                  "x": particles.position[stone.rows].tolist(),
                                  "rotation": rot.tolist(), "velocity": list(b.velocity)})
            stone_no += 1
    return list(classes.values())


def largest_extent(classes) -> float:
    """The largest distance from a clump's centre of mass to its surface over all classes, m."""
    return max(float(np.max(np.linalg.norm(c["offsets"], axis=1) + c["radii"])) for c in classes)


def template_commands(classes, atom_type_of_class: list[int], region: str, n_loose: int) -> list[str]:
    """Commands that insert every stone once (random place, template orientation, at rest).

    ``fix insert/pack`` fills a region up to a count that includes the spheres and
    bodies already there, so each insertion asks for everything inserted so far.
    """
    seeds = primes_above(15485863, 3 * len(classes))
    cmds = ["fix sphdem_ms all multisphere"]
    target = n_loose
    for c, cls in enumerate(classes):
        sph = " ".join(f"{o[0]:.17g} {o[1]:.17g} {o[2]:.17g} {r:.17g}" for o, r in zip(cls["offsets"], cls["radii"]))
        inertia = cls["inertia"]
        moi = " ".join(f"{inertia[i][j]:.17g}" for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))
        cmds.append(f"fix sphdem_pt{c} all particletemplate/multisphere {seeds[3 * c]} atom_type "
                    f"{atom_type_of_class[c]} density constant {cls['density']:.17g} nspheres {len(cls['radii'])} "
                    f"ntry 100000 spheres {sph} type {c + 1} mass {cls['mass']:.17g} use_density inertia_tensor {moi}")
        cmds.append(f"fix sphdem_pd{c} all particledistribution/discrete {seeds[3 * c + 1]} 1 sphdem_pt{c} 1.0")
    for c, cls in enumerate(classes):
        target += len(cls["stones"])
        cmds.append(f"fix sphdem_ins{c} all insert/pack seed {seeds[3 * c + 2]} distributiontemplate sphdem_pd{c} "
                    f"insert_every once overlapcheck no orientation template all_in yes vel constant 0 0 0 "
                    f"particles_in_region {target} region {region}")
    return cmds
