"""Contact parameters for LIGGGHTS's ``hooke/stiffness`` model, one set per atom-type pair.

LIGGGHTS's linear model with ``absolute_damping on`` takes the dashpot coefficient c
(N s/m) per pair of atom types, not per contact. The restitution a linear spring-dashpot
gives depends on the effective mass of the contact (m_eff = m1 m2 / (m1 + m2) between two
spheres, m_eff = m between a sphere and a wall), so c must be derived per contact kind:

    c = -2 ln(e) sqrt(m_eff k) / sqrt(pi^2 + ln(e)^2)              (dem_formulas.md)

Hence every (material, mass) class of particle gets its own atom type (a size distribution's
masses in classes, inputdeck.mass_classes), and every wall
material its own type, so that each type pair has one m_eff and e holds for pairs and
walls alike. Pair values mix the two materials by their mean (as in ``DemMaterial``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


def dashpot_coefficient(m_eff: float, k: float, e: float) -> float:
    """Dashpot c (N s/m) that gives restitution ``e`` to a linear spring ``k`` (N/m) on mass ``m_eff`` (kg)."""
    if e >= 1.0:
        return 0.0
    ln_e = math.log(e)
    return -2.0 * ln_e * math.sqrt(m_eff * k) / math.sqrt(math.pi**2 + ln_e**2)


def contact_time(m_eff: float, k: float, c: float) -> float:
    """Duration (s) of a linear spring-dashpot contact: pi / sqrt(k/m_eff - gamma^2), gamma = c/(2 m_eff)."""
    gamma = c / (2.0 * m_eff)
    return math.pi / math.sqrt(k / m_eff - gamma**2)


def restitution(m_eff: float, k: float, c: float) -> float:
    """Restitution exp(-gamma t_c) of a linear spring-dashpot contact."""
    return math.exp(-c / (2.0 * m_eff) * contact_time(m_eff, k, c))


@dataclass(frozen=True)
class TypeInfo:
    """One LIGGGHTS atom type: a particle class (material, mass) or a wall material."""

    material: int  # index into Dem.materials
    mass: float  # kg; the body mass for clump members; 0 for a wall type
    wall: bool
    label: str


def pair_tables(types: list[TypeInfo], materials) -> dict[str, list[list[float]]]:
    """``kn, kt, gamman_abs, gammat_abs, coefficientFriction`` for every type pair (NT x NT)."""
    nt = len(types)
    out = {k: [[0.0] * nt for _ in range(nt)] for k in ("kn", "kt", "gamman_abs", "gammat_abs",
                                                         "coefficientFriction")}
    for i, a in enumerate(types):
        for j, b in enumerate(types):
            ma, mb = materials[a.material], materials[b.material]
            kn = 0.5 * (ma.stiffness_normal + mb.stiffness_normal)
            kt = 0.5 * (ma.k_t + mb.k_t)
            e = 0.5 * (ma.restitution + mb.restitution)
            et = 0.5 * (ma.e_t + mb.e_t)
            mu = 0.5 * (ma.friction + mb.friction)
            if a.wall and b.wall:
                m_eff = 1.0  # walls never touch each other; any positive value will do
            elif a.wall or b.wall:
                m_eff = b.mass if a.wall else a.mass  # sphere on a wall: the sphere's own mass
            else:
                m_eff = a.mass * b.mass / (a.mass + b.mass)
            out["kn"][i][j] = kn
            out["kt"][i][j] = kt
            out["gamman_abs"][i][j] = dashpot_coefficient(m_eff, kn, e)
            out["gammat_abs"][i][j] = dashpot_coefficient(m_eff, kt, et)
            out["coefficientFriction"][i][j] = mu
    return out


def property_commands(types: list[TypeInfo], materials) -> list[str]:
    """The ``fix property/global`` commands of the contact model."""
    nt = len(types)
    cmds = []
    for name, table in pair_tables(types, materials).items():
        values = " ".join(f"{v:.17g}" for row in table for v in row)
        cmds.append(f"fix sphdem_{name} all property/global {name} peratomtypepair {nt} {values}")
    return cmds
