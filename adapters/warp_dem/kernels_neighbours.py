"""Warp kernels of the cell-sorted neighbour search (pairs and mesh-triangle candidates).

Particles are kept sorted by cell; a rebuild sorts them again, gathers every per-particle
array into the new order and rebuilds the pair lists in CSR form (one count pass, a scan, one
fill pass). Each list is a *full* list (i sees j and j sees i), so forces are gathered per
particle without atomics and the result does not depend on thread scheduling. Shear history
travels with each list entry, looked up by the partner's stable row (id - 1).
"""
from __future__ import annotations

import warp as wp

# forward only, cell loops not unrolled: the pair search's 27 unrolled copies of its cell walk, with
# their adjoints, took 64 s to compile on the CPU (20 s without the adjoints)
wp.set_module_options({"enable_backward": False, "max_unroll": 1})

f64 = wp.float64


@wp.func
def cell_of(x: wp.vec3d, origin: wp.vec3d, inv_h: wp.float64, dims: wp.vec3i) -> wp.vec3i:
    """Cell coordinates of x, clamped to the grid (a clamped cell stays a correct neighbour)."""
    c = wp.vec3i(0, 0, 0)
    for k in range(3):
        ck = int(wp.floor((x[k] - origin[k]) * inv_h))
        c[k] = wp.clamp(ck, 0, dims[k] - 1)
    return c


@wp.func
def cell_index(c: wp.vec3i, dims: wp.vec3i) -> int:
    return (c[2] * dims[1] + c[1]) * dims[0] + c[0]


@wp.kernel
def cell_keys(x: wp.array(dtype=wp.vec3d), origin: wp.vec3d, inv_h: wp.float64, dims: wp.vec3i,
              keys: wp.array(dtype=wp.int32), order: wp.array(dtype=wp.int32)):
    s = wp.tid()
    keys[s] = cell_index(cell_of(x[s], origin, inv_h, dims), dims)
    order[s] = s


@wp.kernel
def gather_particles(src: wp.array(dtype=wp.int32),
                     x0: wp.array(dtype=wp.vec3d), v0: wp.array(dtype=wp.vec3d), w0: wp.array(dtype=wp.vec3d),
                     f0: wp.array(dtype=wp.vec3d), t0: wp.array(dtype=wp.vec3d), r0: wp.array(dtype=wp.float64), m0: wp.array(dtype=wp.float64),
                     dm0: wp.array(dtype=wp.float64), mat0: wp.array(dtype=wp.int32),
                     clump0: wp.array(dtype=wp.int32), row0: wp.array(dtype=wp.int32),
                     x1: wp.array(dtype=wp.vec3d), v1: wp.array(dtype=wp.vec3d), w1: wp.array(dtype=wp.vec3d),
                     f1: wp.array(dtype=wp.vec3d), t1: wp.array(dtype=wp.vec3d), r1: wp.array(dtype=wp.float64), m1: wp.array(dtype=wp.float64),
                     dm1: wp.array(dtype=wp.float64), mat1: wp.array(dtype=wp.int32),
                     clump1: wp.array(dtype=wp.int32), row1: wp.array(dtype=wp.int32),
                     inv: wp.array(dtype=wp.int32)):
    s = wp.tid()
    o = src[s]
    x1[s] = x0[o]
    v1[s] = v0[o]
    w1[s] = w0[o]
    f1[s] = f0[o]
    t1[s] = t0[o]
    r1[s] = r0[o]
    m1[s] = m0[o]
    dm1[s] = dm0[o]
    mat1[s] = mat0[o]
    clump1[s] = clump0[o]
    row1[s] = row0[o]
    inv[row0[o]] = s


@wp.kernel
def cell_ranges(keys: wp.array(dtype=wp.int32), n: int, cell_start: wp.array(dtype=wp.int32),
                cell_end: wp.array(dtype=wp.int32)):
    s = wp.tid()
    k = keys[s]
    if s == 0:
        cell_start[k] = s
    elif keys[s - 1] != k:
        cell_start[k] = s
    if s == n - 1:
        cell_end[k] = s + 1
    elif keys[s + 1] != k:
        cell_end[k] = s + 1


@wp.func
def is_bonded(row_i: int, row_j: int, bond_start: wp.array(dtype=wp.int32),
              bond_partner: wp.array(dtype=wp.int32)) -> int:
    for b in range(bond_start[row_i], bond_start[row_i + 1]):
        if bond_partner[b] == row_j:
            return 1
    return 0


@wp.func
def previous_shear(o: int, rj: int, old_start: wp.array(dtype=wp.int32), old_row: wp.array(dtype=wp.int32),
                   old_shear: wp.array(dtype=wp.vec3d)) -> wp.vec3d:
    """Shear history (m) of the entry for partner row rj in the old list of particle o (old
    sorted index), zero if the pair was not listed."""
    h = wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    for q in range(old_start[o], old_start[o + 1]):
        if old_row[q] == rj:
            h = old_shear[q]
    return h


@wp.kernel
def pair_search(x: wp.array(dtype=wp.vec3d), radius: wp.array(dtype=wp.float64),
                clump: wp.array(dtype=wp.int32), row: wp.array(dtype=wp.int32),
                bond_start: wp.array(dtype=wp.int32), bond_partner: wp.array(dtype=wp.int32),
                cell_start: wp.array(dtype=wp.int32), cell_end: wp.array(dtype=wp.int32),
                origin: wp.vec3d, inv_h: wp.float64, dims: wp.vec3i, skin: wp.float64, fill: int,
                counts: wp.array(dtype=wp.int32), start: wp.array(dtype=wp.int32),
                nb_j: wp.array(dtype=wp.int32), nb_row: wp.array(dtype=wp.int32),
                nb_shear: wp.array(dtype=wp.vec3d), src: wp.array(dtype=wp.int32),
                old_start: wp.array(dtype=wp.int32), old_row: wp.array(dtype=wp.int32),
                old_shear: wp.array(dtype=wp.vec3d)):
    """Count (fill = 0) or write (fill = 1) the partners of each particle within r_i + r_j + skin.

    Partners of the same clump and bonded partners are left out (the bond acts instead). In
    the fill pass each entry takes the shear history it had before the rebuild, found in the
    particle's old list (``src`` = old sorted index) by the partner's row.
    """
    s = wp.tid()
    xi = x[s]
    ri = radius[s]
    ci = clump[s]
    rw = row[s]
    c = cell_of(xi, origin, inv_h, dims)
    base = int(0)
    if fill != 0:
        base = start[s]
    k = int(0)
    for dz in range(-1, 2):
        cz = c[2] + dz
        if cz < 0 or cz >= dims[2]:
            continue
        for dy in range(-1, 2):
            cy = c[1] + dy
            if cy < 0 or cy >= dims[1]:
                continue
            for dx in range(-1, 2):
                cx = c[0] + dx
                if cx < 0 or cx >= dims[0]:
                    continue
                cell = cell_index(wp.vec3i(cx, cy, cz), dims)
                for j in range(cell_start[cell], cell_end[cell]):
                    if j == s:
                        continue
                    if ci >= 0 and clump[j] == ci:
                        continue
                    d = x[j] - xi
                    cut = ri + radius[j] + skin
                    if wp.dot(d, d) >= cut * cut:
                        continue
                    rj = row[j]
                    if is_bonded(rw, rj, bond_start, bond_partner) != 0:
                        continue
                    if fill != 0:
                        e = base + k
                        nb_j[e] = j
                        nb_row[e] = rj
                        nb_shear[e] = previous_shear(src[s], rj, old_start, old_row, old_shear)
                    k += 1
    if fill == 0:
        counts[s] = k


@wp.kernel
def triangle_search(x: wp.array(dtype=wp.vec3d), radius: wp.array(dtype=wp.float64),
                    mesh_ids: wp.array(dtype=wp.uint64), mesh_wall: wp.array(dtype=wp.int32),
                    mesh_tri_base: wp.array(dtype=wp.int32), wall_offset: wp.array(dtype=wp.vec3d),
                    n_meshes: int, skin: wp.float64, fill: int, counts: wp.array(dtype=wp.int32),
                    start: wp.array(dtype=wp.int32), cand: wp.array(dtype=wp.int32)):
    """Count or write the triangles whose bounding box comes within r + skin of each particle.

    The BVH is queried in the mesh's reference position (the wall's displacement subtracted);
    written lists are sorted by triangle so the force sum has a fixed order on any device.
    """
    s = wp.tid()
    xi = x[s]
    pad = radius[s] + skin
    base = int(0)
    if fill != 0:
        base = start[s]
    k = int(0)
    for m in range(n_meshes):
        xr = xi - wall_offset[mesh_wall[m]]
        slack = f64(1.0e-6) * (wp.abs(xr[0]) + wp.abs(xr[1]) + wp.abs(xr[2]))  # float32 rounding
        lo = wp.vec3(float(xr[0] - pad - slack), float(xr[1] - pad - slack), float(xr[2] - pad - slack))
        hi = wp.vec3(float(xr[0] + pad + slack), float(xr[1] + pad + slack), float(xr[2] + pad + slack))
        query = wp.mesh_query_aabb(mesh_ids[m], lo, hi)
        face = int(0)
        while wp.mesh_query_next(query, face):
            if fill != 0:
                cand[base + k] = mesh_tri_base[m] + face
            k += 1
    if fill == 0:
        counts[s] = k
    else:
        for a in range(1, k):  # insertion sort: lists are short
            v = cand[base + a]
            b = a
            for q in range(a):
                if cand[base + a - 1 - q] > v:
                    cand[base + a - q] = cand[base + a - 1 - q]
                    b = a - 1 - q
                else:
                    break
            cand[base + b] = v


@wp.func
def steps_covered(room: wp.float64, step_drift: wp.float64, cap: int):
    """How many of the next steps (at most ``cap``) a particle that may still move ``room`` (m)
    before its lists expire can take, drifting ``step_drift`` (m) per step: those whose drift,
    plus one more step's as the margin for acceleration, stays within the room."""
    if room <= step_drift * wp.float64(cap + 1):
        if room <= step_drift:
            return 0
        return wp.min(cap, int(wp.floor(room / step_drift)) - 1)
    return cap


@wp.kernel
def displacement_check(x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d), x_build: wp.array(dtype=wp.vec3d),
                       limit: wp.array(dtype=wp.float64), cap: int, flag: wp.array(dtype=wp.int32)):
    """Lowers flag[0] to the number of steps the current lists stay valid for (at most cap),
    flag[3] to that of lists rebuilt now, given each particle's displacement since the last
    rebuild and its drift dt |v| at its current speed against the allowed limit[0] (m)
    (limit[1] = dt, s); flag[2] = 1 if a position is not finite (flag[1] is the force pass's
    wall-slot overflow)."""
    s = wp.tid()
    step_drift = limit[1] * wp.length(v[s])
    now = steps_covered(limit[0] - wp.length(x[s] - x_build[s]), step_drift, cap)
    if now < flag[0]:  # read first: most threads then skip the atomic
        wp.atomic_min(flag, 0, now)
    fresh = steps_covered(limit[0], step_drift, cap)
    if fresh < flag[3]:
        wp.atomic_min(flag, 3, fresh)
    if not wp.isfinite(x[s]):
        flag[2] = 1


@wp.kernel
def reset_flags(cap: int, flag: wp.array(dtype=wp.int32)):
    """Flags before the next checks: cap steps covered, no overflow, all finite."""
    flag[0] = cap
    flag[1] = 0
    flag[2] = 0
    flag[3] = cap
