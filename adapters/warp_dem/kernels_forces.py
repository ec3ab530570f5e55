"""Warp kernels of the force pass: pair contacts, bonds, gravity and external forces
(``pair_forces``), then wall contacts added on top (``wall_forces``).

One thread per particle (sorted order) gathers everything acting on it, so the sum has a
fixed order and needs no atomics. Wall contacts of a particle live in ``WALL_SLOTS`` slots
of its row; wall_contacts.py holds the steps that find them, drop duplicates and turn them
into forces with their shear history.
"""
from __future__ import annotations

import warp as wp

from .constants import WALL_SLOTS
from .laws import bond_force, contact_force, lever_arm, pair_params
from .wall_contacts import (ContactLaw, WallContacts, WallMeshes, WallMotion, WallPlanes, WallSlots,
                            add_wall_forces, covered_contacts, find_mesh_contacts, find_plane_contacts)

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.kernel
def pair_forces(
        x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d), w: wp.array(dtype=wp.vec3d),
        radius: wp.array(dtype=wp.float64), mass: wp.array(dtype=wp.float64),
        dmass: wp.array(dtype=wp.float64), material: wp.array(dtype=wp.int32), row: wp.array(dtype=wp.int32),
        inv: wp.array(dtype=wp.int32), ext_f: wp.array(dtype=wp.vec3d), ext_t: wp.array(dtype=wp.vec3d),
        gravity: wp.vec3d, mat_pair: wp.array2d(dtype=wp.float64), n_mat: int,
        nb_start: wp.array(dtype=wp.int32), nb_j: wp.array(dtype=wp.int32), nb_shear: wp.array(dtype=wp.vec3d),
        bond_start: wp.array(dtype=wp.int32), bond_partner: wp.array(dtype=wp.int32),
        bond_rest: wp.array(dtype=wp.float64), bond_kn: wp.array(dtype=wp.float64),
        bond_kt: wp.array(dtype=wp.float64), bond_gn: wp.array(dtype=wp.float64),
        bond_gt: wp.array(dtype=wp.float64), bond_mu: wp.array(dtype=wp.float64),
        bond_cohesion: wp.array(dtype=wp.float64),
        bond_shear: wp.array(dtype=wp.vec3d), dt: wp.float64, update: int, cap_total: int,
        f: wp.array(dtype=wp.vec3d), t: wp.array(dtype=wp.vec3d)):
    """Gravity, external load, sphere-sphere contacts and bonds of each particle (f, t overwritten)."""
    s = wp.tid()
    zero = wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    xi = x[s]
    vi = v[s]
    wi = w[s]
    ri = radius[s]
    mi = dmass[s]
    mati = material[s]
    rw = row[s]
    fi = mass[s] * gravity + ext_f[rw]
    ti = ext_t[rw]
    for e in range(nb_start[s], nb_start[s + 1]):
        j = nb_j[e]
        d = xi - x[j]
        rj = radius[j]
        rsum = ri + rj
        dist2 = wp.dot(d, d)
        if dist2 < rsum * rsum:
            dist = wp.sqrt(dist2)
            en = d / dist
            overlap = rsum - dist
            kn, kt, mu, gn, gt = pair_params(mat_pair, mati * n_mat + material[j], mi, dmass[j])
            fc, tc, sh = contact_force(en, overlap, vi - v[j], wi, w[j], lever_arm(ri, overlap),
                                       lever_arm(rj, overlap), kn, kt, gn, gt, mu, nb_shear[e], dt, update,
                                       cap_total)
            nb_shear[e] = sh
            fi = fi + fc
            ti = ti + tc
        else:
            nb_shear[e] = zero
    for b in range(bond_start[rw], bond_start[rw + 1]):
        j = inv[bond_partner[b]]
        d = xi - x[j]
        rj = radius[j]
        dist = wp.length(d)
        en = d / dist
        gap_overlap = ri + rj - dist
        fb, tb, sh = bond_force(en, dist, bond_rest[b], vi - v[j], wi, w[j], lever_arm(ri, gap_overlap),
                                lever_arm(rj, gap_overlap), bond_kn[b], bond_kt[b], bond_gn[b], bond_gt[b],
                                bond_mu[b], bond_cohesion[b], bond_shear[b], dt, update, cap_total)
        bond_shear[b] = sh
        fi = fi + fb
        ti = ti + tb
    f[s] = fi
    t[s] = ti


@wp.kernel
def wall_forces(
        x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d), w: wp.array(dtype=wp.vec3d),
        radius: wp.array(dtype=wp.float64), dmass: wp.array(dtype=wp.float64),
        material: wp.array(dtype=wp.int32), row: wp.array(dtype=wp.int32),
        planes: WallPlanes, meshes: WallMeshes, motion: WallMotion,
        cand_start: wp.array(dtype=wp.int32), cand_tri: wp.array(dtype=wp.int32),
        old_slots: WallSlots, new_slots: WallSlots, found: WallContacts, law: ContactLaw,
        f: wp.array(dtype=wp.vec3d), t: wp.array(dtype=wp.vec3d), flags: wp.array(dtype=wp.int32)):
    """Wall contacts (planes and mesh triangles) of each particle, added to f and t: found, then
    de-duplicated, then turned into forces with their shear history (wall_contacts.py)."""
    s = wp.tid()
    xi = x[s]
    ri = radius[s]
    base = row[s] * WALL_SLOTS
    nc = find_plane_contacts(xi, ri, planes, motion, base, new_slots, found, flags)
    nc, inactive = find_mesh_contacts(xi, ri, meshes, motion, cand_tri, cand_start[s], cand_start[s + 1], base, nc,
                                      new_slots, found, flags)
    dropped = covered_contacts(meshes, found, base, nc, inactive)
    fi, ti = add_wall_forces(law, motion, old_slots, new_slots, found, base, nc, dropped, v[s], w[s], ri, dmass[s],
                             material[s], f[s], t[s])
    f[s] = fi
    t[s] = ti
