"""Stones on the host: bonds of bonded stones, mass properties of rigid clumps.

A bonded stone joins every pair of its member spheres whose surfaces are at most the
template's ``bond_gap`` apart (touching, within 0.1 %, or overlapping when 0) by a bond whose rest length is
the initial centre distance. A clump is one rigid body: mass and inertia are the sums over
its member spheres (overlaps counted twice, as a sum of spheres is what both engines are
given), its body frame is the principal frame of inertia.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: members closer than (1 + this) times the sum of their radii count as touching (template
#: coordinates are often written with a few digits only)
TOUCH_TOLERANCE = 1.0e-3


@dataclass
class Bonds:
    """Bonds of every row in CSR form by row (each bond appears once for each of its ends)."""

    start: np.ndarray  # (n + 1,) int32
    partner: np.ndarray  # (nb,) int32 partner row
    rest: np.ndarray  # (nb,) m
    kn: np.ndarray  # (nb,) N/m
    kt: np.ndarray  # (nb,) N/m
    gn: np.ndarray  # (nb,) N s/m
    gt: np.ndarray  # (nb,) N s/m
    mu: np.ndarray  # (nb,) Coulomb limit factor
    cohesion: np.ndarray  # (nb,) N, tangential force held at any normal force (1e12: glued)

    @property
    def count(self) -> int:
        """Number of bonds (each counted once)."""
        return len(self.partner) // 2


def build_bonds(spec, particles) -> Bonds:
    """Bonds of all stones represented as 'bonded'."""
    templates = {t.name: t for t in spec.templates}
    n = particles.n
    ends: list[list[tuple]] = [[] for _ in range(n)]
    mass = particles.mass
    for stone in particles.stones:
        if stone.representation != "bonded":
            continue
        t = templates[stone.template]
        rows = stone.rows
        mat = spec.materials[particles.material[rows[0]]]
        kn = t.bond_stiffness_normal or mat.stiffness_normal
        kt = t.bond_stiffness_tangential or mat.k_t
        mu = t.bond_friction or mat.friction
        cohesion = t.bond_cohesion
        gap = t.bond_gap
        zeta = t.bond_damping_ratio
        for a_i, a in enumerate(rows):
            for b in rows[a_i + 1:]:
                d = float(np.linalg.norm(particles.position[a] - particles.position[b]))
                touching = (particles.radius[a] + particles.radius[b]) * (1.0 + TOUCH_TOLERANCE)
                if d > touching + gap:
                    continue
                m_eff = mass[a] * mass[b] / (mass[a] + mass[b])
                gn = 2.0 * zeta * math.sqrt(m_eff * kn)
                gt = 2.0 * zeta * math.sqrt(m_eff * kt)
                ends[a].append((b, d, kn, kt, gn, gt, mu, cohesion))
                ends[b].append((a, d, kn, kt, gn, gt, mu, cohesion))
    counts = np.array([len(e) for e in ends], dtype=np.int64)
    start = np.zeros(n + 1, dtype=np.int32)
    start[1:] = np.cumsum(counts)
    flat = [b for e in ends for b in e]
    cols = list(zip(*flat)) if flat else [[] for _ in range(8)]
    return Bonds(start=start, partner=np.asarray(cols[0], dtype=np.int32), rest=np.asarray(cols[1], dtype=float),
                 kn=np.asarray(cols[2], dtype=float), kt=np.asarray(cols[3], dtype=float),
                 gn=np.asarray(cols[4], dtype=float), gt=np.asarray(cols[5], dtype=float),
                 mu=np.asarray(cols[6], dtype=float), cohesion=np.asarray(cols[7], dtype=float))


@dataclass
class Clumps:
    """Rigid clumps: per body state and per row body-frame displacement."""

    rows_start: np.ndarray  # (nc + 1,) int32
    rows: np.ndarray  # member rows
    clump_of_row: np.ndarray  # (n,) int32, -1 for rows not in a clump
    mass: np.ndarray  # (nc,) kg
    moments: np.ndarray  # (nc, 3) principal moments, kg m^2
    xcm: np.ndarray  # (nc, 3) m
    vcm: np.ndarray  # (nc, 3) m/s
    angmom: np.ndarray  # (nc, 3) kg m^2/s
    quat: np.ndarray  # (nc, 4) (w, x, y, z)
    displace: np.ndarray  # (n, 3) body-frame offset of each member row, m

    @property
    def count(self) -> int:
        return len(self.mass)


def build_clumps(particles) -> Clumps:
    """Mass properties and initial state of every stone represented as 'clump'."""
    n = particles.n
    clump_of_row = np.full(n, -1, dtype=np.int32)
    displace = np.zeros((n, 3))
    starts, rows, masses, moments, xcms, vcms, angmoms, quats = [0], [], [], [], [], [], [], []
    m = particles.mass
    for stone in particles.stones:
        if stone.representation != "clump":
            continue
        r = stone.rows
        mi = m[r]
        x = particles.position[r]
        v = particles.velocity[r]
        M = float(mi.sum())
        xcm = (mi[:, None] * x).sum(axis=0) / M
        vcm = (mi[:, None] * v).sum(axis=0) / M
        d = x - xcm
        inertia = np.zeros((3, 3))
        for k in range(len(r)):
            inertia += 0.4 * mi[k] * particles.radius[r[k]] ** 2 * np.eye(3)
            inertia += mi[k] * (d[k] @ d[k] * np.eye(3) - np.outer(d[k], d[k]))
        ang = (mi[:, None] * np.cross(d, v - vcm)).sum(axis=0)
        ang += ((0.4 * mi * particles.radius[r] ** 2)[:, None] * particles.angular_velocity[r]).sum(axis=0)
        evals, evecs = np.linalg.eigh(inertia)
        if np.linalg.det(evecs) < 0:
            evecs[:, 2] = -evecs[:, 2]
        clump_of_row[r] = len(masses)
        displace[r] = d @ evecs  # body-frame coordinates: R^T d
        starts.append(starts[-1] + len(r))
        rows.extend(r.tolist())
        masses.append(M)
        moments.append(evals)
        xcms.append(xcm)
        vcms.append(vcm)
        angmoms.append(ang)
        quats.append(matrix_to_quat(evecs))
    nc = len(masses)
    return Clumps(rows_start=np.asarray(starts, dtype=np.int32), rows=np.asarray(rows, dtype=np.int32),
                  clump_of_row=clump_of_row, mass=np.asarray(masses, dtype=float),
                  moments=np.asarray(moments, dtype=float).reshape(nc, 3),
                  xcm=np.asarray(xcms, dtype=float).reshape(nc, 3), vcm=np.asarray(vcms, dtype=float).reshape(nc, 3),
                  angmom=np.asarray(angmoms, dtype=float).reshape(nc, 3),
                  quat=np.asarray(quats, dtype=float).reshape(nc, 4), displace=displace)


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a proper rotation matrix (columns = body axes)."""
    tr = np.trace(r)
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q = np.asarray(q)
    return q / np.linalg.norm(q)


def damping_masses(particles, clumps: Clumps, bonded: str) -> np.ndarray:
    """Mass each row brings to m_eff when a contact dashpot is derived from e, kg.

    A clump member brings its clump's mass (as LIGGGHTS multisphere does); a bonded member
    its stone's mass when ``bonded == "stone"``, else its own; a loose sphere its own.
    """
    dm = particles.mass.copy() if particles.n else np.zeros(0)
    rows = clumps.clump_of_row >= 0
    dm[rows] = clumps.mass[clumps.clump_of_row[rows]]
    if bonded == "stone":
        for stone in particles.stones:
            if stone.representation == "bonded":
                dm[stone.rows] = particles.mass[stone.rows].sum()
    return dm
