"""Warp kernels of the force pass: pair contacts, bonds, gravity and external forces
(``pair_forces``), then wall contacts added on top (``wall_forces``).

One thread per particle (sorted order) gathers everything acting on it, so the sum has a
fixed order and needs no atomics. Wall contacts of a particle live in ``WALL_SLOTS`` slots
of its row; a new contact takes the shear of the old slot with the same key and the closest
normal, so history survives re-sorting and a sphere rolling from one triangle to the next.
"""
from __future__ import annotations

import warp as wp

from .constants import FLAT_COS, WALL_SLOTS
from .geometry import EDGE, FACE, VERTEX, closest_point_triangle, has_edge
from .laws import bond_force, contact_force, lever_arm, pair_params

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
        mat_pair: wp.array2d(dtype=wp.float64), n_mat: int,
        n_planes: int, pl_point: wp.array(dtype=wp.vec3d), pl_normal: wp.array(dtype=wp.vec3d),
        pl_wall: wp.array(dtype=wp.int32), pl_material: wp.array(dtype=wp.int32),
        tri_a: wp.array(dtype=wp.vec3d), tri_b: wp.array(dtype=wp.vec3d), tri_c: wp.array(dtype=wp.vec3d),
        tri_key: wp.array(dtype=wp.int32), tri_wall: wp.array(dtype=wp.int32),
        tri_material: wp.array(dtype=wp.int32), tri_verts: wp.array(dtype=wp.vec3i),
        tri_edges: wp.array(dtype=wp.vec3i), tri_normal: wp.array(dtype=wp.vec3d),
        edge_verts: wp.array(dtype=wp.vec2i),
        edge_active: wp.array(dtype=wp.int32), vert_active: wp.array(dtype=wp.int32),
        cand_start: wp.array(dtype=wp.int32), cand_tri: wp.array(dtype=wp.int32),
        wall_offset: wp.array(dtype=wp.vec3d), wall_vel: wp.array(dtype=wp.vec3d),
        old_key: wp.array(dtype=wp.int32), old_normal: wp.array(dtype=wp.vec3d),
        old_shear: wp.array(dtype=wp.vec3d),
        new_key: wp.array(dtype=wp.int32), new_normal: wp.array(dtype=wp.vec3d),
        new_shear: wp.array(dtype=wp.vec3d), new_force: wp.array(dtype=wp.vec3d),
        sc_overlap: wp.array(dtype=wp.float64), sc_kind: wp.array(dtype=wp.int32),
        sc_feat: wp.array(dtype=wp.int32), sc_tri: wp.array(dtype=wp.int32),
        sc_wall: wp.array(dtype=wp.int32), sc_mat: wp.array(dtype=wp.int32),
        dt: wp.float64, update: int, cap_total: int,
        f: wp.array(dtype=wp.vec3d), t: wp.array(dtype=wp.vec3d), flags: wp.array(dtype=wp.int32)):
    """Wall contacts (planes and mesh triangles) of each particle, added to f and t."""
    s = wp.tid()
    zero = wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    xi = x[s]
    vi = v[s]
    wi = w[s]
    ri = radius[s]
    mi = dmass[s]
    mati = material[s]
    rw = row[s]
    fi = f[s]
    ti = t[s]
    inactive = int(0)

    # wall contacts: collect into the particle's slots ...
    base = rw * WALL_SLOTS
    nc = int(0)
    for p in range(n_planes):
        wall = pl_wall[p]
        nrm = pl_normal[p]
        dd = wp.dot(xi - (pl_point[p] + wall_offset[wall]), nrm)
        if dd <= ri and dd > -ri:  # touching counts (LIGGGHTS: deltan <= 0)
            if nc < WALL_SLOTS:
                new_key[base + nc] = p
                new_normal[base + nc] = nrm
                sc_overlap[base + nc] = ri - dd
                sc_kind[base + nc] = FACE
                sc_feat[base + nc] = -1
                sc_tri[base + nc] = -1
                sc_wall[base + nc] = wall
                sc_mat[base + nc] = pl_material[p]
                nc += 1
            else:
                flags[1] = 1  # more wall contacts than WALL_SLOTS
    for q in range(cand_start[s], cand_start[s + 1]):
        tr = cand_tri[q]
        wall = tri_wall[tr]
        off = wall_offset[wall]
        cp, kind, idx = closest_point_triangle(xi, tri_a[tr] + off, tri_b[tr] + off, tri_c[tr] + off)
        d = xi - cp
        dist2 = wp.dot(d, d)
        if dist2 > ri * ri:
            continue
        feat = int(-1)
        flat = int(0)
        if kind == EDGE:
            feat = tri_edges[tr][idx]
            flat = 1 - edge_active[feat]
        if kind == VERTEX:
            feat = tri_verts[tr][idx]
            flat = 1 - vert_active[feat]
        if nc >= WALL_SLOTS:
            flags[1] = 1  # more wall contacts than WALL_SLOTS
            continue
        dist = wp.sqrt(dist2)
        new_key[base + nc] = tri_key[tr]
        new_normal[base + nc] = d / dist
        sc_overlap[base + nc] = ri - dist
        sc_kind[base + nc] = kind
        sc_feat[base + nc] = feat
        sc_tri[base + nc] = tr
        sc_wall[base + nc] = wall
        sc_mat[base + nc] = tri_material[tr]
        inactive = inactive | (flat << nc)
        nc += 1

    # ... drop edge/vertex contacts that another contact already covers: an active edge (vertex)
    # by a face contact of a triangle holding it, an active edge contact holding the vertex, or a
    # duplicate; a flat (inactive) edge or vertex by any deeper contact on a coplanar triangle
    dropped = int(0)
    for a in range(nc):
        ka = sc_kind[base + a]
        if ka == FACE:
            continue
        fa = sc_feat[base + a]
        ta = sc_tri[base + a]
        flat_a = (inactive >> a) & 1
        for b in range(nc):
            tb2 = sc_tri[base + b]
            if b == a or tb2 < 0:
                continue
            kb = sc_kind[base + b]
            fb2 = sc_feat[base + b]
            covered = int(0)
            if flat_a != 0:
                if wp.abs(wp.dot(tri_normal[ta], tri_normal[tb2])) > f64(FLAT_COS):
                    ob = sc_overlap[base + b]
                    oa = sc_overlap[base + a]
                    if ob > oa or (ob == oa and (kb == FACE or b < a)):
                        covered = 1
            elif ((inactive >> b) & 1) != 0:
                covered = 0  # flat contacts never cover active features
            elif ka == EDGE:
                if kb == FACE:
                    covered = has_edge(tri_edges[tb2], fa)
                elif kb == EDGE and fb2 == fa and b < a:
                    covered = 1
            else:
                if kb == FACE:
                    tv = tri_verts[tb2]
                    if tv[0] == fa or tv[1] == fa or tv[2] == fa:
                        covered = 1
                elif kb == EDGE:
                    ev = edge_verts[fb2]
                    if ev[0] == fa or ev[1] == fa:
                        covered = 1
                elif fb2 == fa and b < a:
                    covered = 1
            if covered != 0:
                dropped = dropped | (1 << a)

    # ... and turn the remaining ones into forces, carrying shear from the matching old slot
    used = int(0)
    for a in range(nc):
        if (dropped >> a) & 1 != 0:
            new_key[base + a] = -1
            continue
        key = new_key[base + a]
        en = new_normal[base + a]
        best = int(-1)
        best_dot = f64(0.5)
        for q in range(WALL_SLOTS):
            if old_key[base + q] == key and ((used >> q) & 1) == 0:
                c = wp.dot(en, old_normal[base + q])
                if c > best_dot:
                    best = q
                    best_dot = c
        sh = zero
        if best >= 0:
            sh = old_shear[base + best]
            used = used | (1 << best)
        overlap = sc_overlap[base + a]
        kn, kt, mu, gn, gt = pair_params(mat_pair, mati * n_mat + sc_mat[base + a], mi, f64(0.0))
        fc, tc, sh = contact_force(en, overlap, vi - wall_vel[sc_wall[base + a]], wi, zero, lever_arm(ri, overlap),
                                   f64(0.0), kn, kt, gn, gt, mu, sh, dt, update, cap_total)
        new_shear[base + a] = sh
        new_force[base + a] = fc
        fi = fi + fc
        ti = ti + tc
    for a in range(nc, WALL_SLOTS):
        new_key[base + a] = -1
    f[s] = fi
    t[s] = ti
