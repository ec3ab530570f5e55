"""Wall contacts of one sphere as Warp functions: the three steps of the force pass's wall part.

1. find: each plane and candidate mesh triangle the sphere touches goes into one of the
   ``WALL_SLOTS`` slots of its row (key, normal, overlap and the feature touched);
2. de-duplicate: an edge or vertex contact that another contact already covers is dropped, so
   a sphere on an edge or vertex shared by several triangles feels it once;
3. force: each kept contact takes the shear of the old slot with the same key and the closest
   normal, so history survives re-sorting and a sphere rolling from one triangle to the next,
   and gives the contact law's force and torque.

The wall geometry, the two slot sets and the per-slot records of a pass are Warp structs of
device arrays (float64, metres); ``kernels_forces.wall_forces`` composes the steps. See
docs/dem-model.md (Walls; History through re-sorting).
"""
from __future__ import annotations

import warp as wp

from .constants import FLAT_COS, WALL_SLOTS
from .geometry import EDGE, FACE, VERTEX, closest_point_triangle, has_edge, plane_distance
from .laws import contact_force, lever_arm, pair_params

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.struct
class WallPlanes:
    """Plane walls: a point (m) and the unit normal towards the spheres, wall index and material."""

    count: int
    point: wp.array(dtype=wp.vec3d)
    normal: wp.array(dtype=wp.vec3d)
    wall: wp.array(dtype=wp.int32)
    material: wp.array(dtype=wp.int32)


@wp.struct
class WallMeshes:
    """Triangles of all mesh walls in their reference position: corners a, b, c (m), slot key,
    wall, material, vertex and edge indices and unit normal; the vertices of each edge, and
    which edges and vertices are active (a boundary or a crease; flat ones are covered by the
    triangles around them)."""

    a: wp.array(dtype=wp.vec3d)
    b: wp.array(dtype=wp.vec3d)
    c: wp.array(dtype=wp.vec3d)
    key: wp.array(dtype=wp.int32)
    wall: wp.array(dtype=wp.int32)
    material: wp.array(dtype=wp.int32)
    verts: wp.array(dtype=wp.vec3i)
    edges: wp.array(dtype=wp.vec3i)
    normal: wp.array(dtype=wp.vec3d)
    edge_verts: wp.array(dtype=wp.vec2i)
    edge_active: wp.array(dtype=wp.int32)
    vert_active: wp.array(dtype=wp.int32)


@wp.struct
class WallMotion:
    """Displacement of each wall from its reference position (m) and its velocity (m/s)."""

    offset: wp.array(dtype=wp.vec3d)
    velocity: wp.array(dtype=wp.vec3d)


@wp.struct
class WallSlots:
    """One set of wall-contact slots, ``WALL_SLOTS`` per row: the contact's key (-1: empty; a
    plane index, or n_planes + mesh index), its unit normal towards the sphere and its shear
    displacement (m). A pass reads one set and writes the other."""

    key: wp.array(dtype=wp.int32)
    normal: wp.array(dtype=wp.vec3d)
    shear: wp.array(dtype=wp.vec3d)


@wp.struct
class WallContacts:
    """Per slot, what the contact found in this pass touches: overlap (m), feature kind (FACE,
    EDGE, VERTEX) and index (-1 for a face), triangle (-1 for a plane), wall and material; and
    the force it exerts on the sphere (N)."""

    overlap: wp.array(dtype=wp.float64)
    kind: wp.array(dtype=wp.int32)
    feat: wp.array(dtype=wp.int32)
    tri: wp.array(dtype=wp.int32)
    wall: wp.array(dtype=wp.int32)
    material: wp.array(dtype=wp.int32)
    force: wp.array(dtype=wp.vec3d)


@wp.struct
class ContactLaw:
    """Material-pair table (rows [k_n, k_t, mu, zeta_n, zeta_t], see arrays.material_pairs), the
    number of materials, the time step (s), whether the pass advances shear, and the
    tangential cap (laws.tangential_force)."""

    mat_pair: wp.array2d(dtype=wp.float64)
    n_mat: int
    dt: wp.float64
    update: int
    cap_total: int


# ---- 1. find ------------------------------------------------------------------------------

@wp.func
def record_contact(new_slots: WallSlots, found: WallContacts, slot: int, key: int, normal: wp.vec3d,
                   overlap: wp.float64, kind: int, feat: int, tri: int, wall: int, material: int):
    """Write a found contact into ``slot``: key, unit normal, overlap (m) and what it touches."""
    new_slots.key[slot] = key
    new_slots.normal[slot] = normal
    found.overlap[slot] = overlap
    found.kind[slot] = kind
    found.feat[slot] = feat
    found.tri[slot] = tri
    found.wall[slot] = wall
    found.material[slot] = material


@wp.func
def find_plane_contacts(xi: wp.vec3d, ri: wp.float64, planes: WallPlanes, motion: WallMotion, base: int,
                        new_slots: WallSlots, found: WallContacts, flags: wp.array(dtype=wp.int32)) -> int:
    """Record the planes that the sphere (centre xi, radius ri, m) touches from slot ``base`` on;
    returns how many. flags[1] = 1 if they do not fit into the slots."""
    nc = int(0)
    for p in range(planes.count):
        wall = planes.wall[p]
        nrm = planes.normal[p]
        dd = plane_distance(xi, planes.point[p] + motion.offset[wall], nrm)
        if dd <= ri and dd > -ri:  # touching counts (LIGGGHTS: deltan <= 0)
            if nc < WALL_SLOTS:
                record_contact(new_slots, found, base + nc, p, nrm, ri - dd, FACE, -1, -1, wall, planes.material[p])
                nc += 1
            else:
                flags[1] = 1  # more wall contacts than WALL_SLOTS
    return nc


@wp.func
def touched_feature(meshes: WallMeshes, tr: int, kind: int, idx: int):
    """(feature, flat) of the point closest_point_triangle found on triangle tr: the edge or vertex
    index (-1 on the face) and 1 if that edge or vertex is inactive, else 0."""
    feat = int(-1)
    flat = int(0)
    if kind == EDGE:
        feat = meshes.edges[tr][idx]
        flat = 1 - meshes.edge_active[feat]
    if kind == VERTEX:
        feat = meshes.verts[tr][idx]
        flat = 1 - meshes.vert_active[feat]
    return feat, flat


@wp.func
def find_mesh_contacts(xi: wp.vec3d, ri: wp.float64, meshes: WallMeshes, motion: WallMotion,
                       cand_tri: wp.array(dtype=wp.int32), first: int, last: int, base: int, nc: int,
                       new_slots: WallSlots, found: WallContacts, flags: wp.array(dtype=wp.int32)):
    """Record the candidate triangles cand_tri[first:last] that the sphere touches, after the nc
    contacts already in its slots; returns (contacts in all, bit mask of the slots whose contact
    lies on a flat edge or vertex). flags[1] = 1 if they do not fit into the slots."""
    inactive = int(0)
    for q in range(first, last):
        tr = cand_tri[q]
        wall = meshes.wall[tr]
        off = motion.offset[wall]
        cp, kind, idx = closest_point_triangle(xi, meshes.a[tr] + off, meshes.b[tr] + off, meshes.c[tr] + off)
        d = xi - cp
        dist2 = wp.dot(d, d)
        if dist2 > ri * ri:
            continue
        feat, flat = touched_feature(meshes, tr, kind, idx)
        if nc >= WALL_SLOTS:
            flags[1] = 1  # more wall contacts than WALL_SLOTS
            continue
        dist = wp.sqrt(dist2)
        record_contact(new_slots, found, base + nc, meshes.key[tr], d / dist, ri - dist, kind, feat, tr, wall,
                       meshes.material[tr])
        inactive = inactive | (flat << nc)
        nc += 1
    return nc, inactive


# ---- 2. de-duplicate ------------------------------------------------------------------------

@wp.func
def flat_feature_covered(meshes: WallMeshes, found: WallContacts, base: int, a: int, ta: int, b: int, kb: int,
                         tb: int) -> int:
    """1 if contact b covers the flat edge or vertex of contact a: b lies on a triangle coplanar
    with a's and is deeper (as deep: b is a face contact, or the earlier one)."""
    if wp.abs(wp.dot(meshes.normal[ta], meshes.normal[tb])) > f64(FLAT_COS):
        ob = found.overlap[base + b]
        oa = found.overlap[base + a]
        if ob > oa or (ob == oa and (kb == FACE or b < a)):
            return 1
    return 0


@wp.func
def edge_covered(meshes: WallMeshes, fa: int, kb: int, fb: int, tb: int, b_earlier: bool) -> int:
    """1 if contact b (kind kb, feature fb, triangle tb) covers active edge fa: a face contact of
    a triangle holding the edge, or an earlier contact on the same edge."""
    if kb == FACE:
        return has_edge(meshes.edges[tb], fa)
    if kb == EDGE and fb == fa and b_earlier:
        return 1
    return 0


@wp.func
def vertex_covered(meshes: WallMeshes, fa: int, kb: int, fb: int, tb: int, b_earlier: bool) -> int:
    """1 if contact b covers active vertex fa: a face contact of a triangle holding the vertex, an
    edge contact on an edge ending there, or an earlier contact on the same vertex."""
    if kb == FACE:
        tv = meshes.verts[tb]
        if tv[0] == fa or tv[1] == fa or tv[2] == fa:
            return 1
        return 0
    if kb == EDGE:
        ev = meshes.edge_verts[fb]
        if ev[0] == fa or ev[1] == fa:
            return 1
        return 0
    if fb == fa and b_earlier:
        return 1
    return 0


@wp.func
def covers(meshes: WallMeshes, found: WallContacts, base: int, inactive: int, a: int, ka: int, fa: int, ta: int,
           b: int, tb: int) -> int:
    """1 if mesh contact b (on triangle tb) covers edge or vertex contact a (kind ka, feature fa,
    triangle ta); ``inactive`` marks the slots on flat features."""
    kb = found.kind[base + b]
    fb = found.feat[base + b]
    if ((inactive >> a) & 1) != 0:
        return flat_feature_covered(meshes, found, base, a, ta, b, kb, tb)
    if ((inactive >> b) & 1) != 0:
        return 0  # flat contacts never cover active features
    if ka == EDGE:
        return edge_covered(meshes, fa, kb, fb, tb, b < a)
    return vertex_covered(meshes, fa, kb, fb, tb, b < a)


@wp.func
def covered_contacts(meshes: WallMeshes, found: WallContacts, base: int, nc: int, inactive: int) -> int:
    """Bit mask of the edge and vertex contacts among the nc found that another mesh contact
    covers (and that are therefore dropped)."""
    dropped = int(0)
    for a in range(nc):
        ka = found.kind[base + a]
        if ka == FACE:
            continue
        fa = found.feat[base + a]
        ta = found.tri[base + a]
        for b in range(nc):
            tb = found.tri[base + b]
            if b == a or tb < 0:
                continue
            if covers(meshes, found, base, inactive, a, ka, fa, ta, b, tb) != 0:
                dropped = dropped | (1 << a)
    return dropped


# ---- 3. force -------------------------------------------------------------------------------

@wp.func
def carried_shear(old_slots: WallSlots, base: int, key: int, en: wp.vec3d, used: int):
    """Shear (m) that a contact with ``key`` and unit normal en takes over: that of the old slot,
    not yet taken (bit mask ``used``), with the same key and the closest normal (cosine > 0.5),
    else zero; returns (shear, used with that slot added)."""
    best = int(-1)
    best_dot = f64(0.5)
    for q in range(WALL_SLOTS):
        if old_slots.key[base + q] == key and ((used >> q) & 1) == 0:
            c = wp.dot(en, old_slots.normal[base + q])
            if c > best_dot:
                best = q
                best_dot = c
    sh = wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    if best >= 0:
        sh = old_slots.shear[base + best]
        used = used | (1 << best)
    return sh, used


@wp.func
def wall_contact_force(law: ContactLaw, motion: WallMotion, found: WallContacts, slot: int, en: wp.vec3d,
                       shear: wp.vec3d, vi: wp.vec3d, wi: wp.vec3d, ri: wp.float64, mi: wp.float64, mati: int):
    """Force (N) and torque (N m) on a sphere (velocity vi, m/s, angular velocity wi, rad/s,
    radius ri, m, damping mass mi, kg, material mati) of the wall contact in ``slot`` with unit
    normal en and shear carried over (m); returns (F, T, shear)."""
    zero = wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    overlap = found.overlap[slot]
    kn, kt, mu, gn, gt = pair_params(law.mat_pair, mati * law.n_mat + found.material[slot], mi, f64(0.0))
    fc, tc, sh = contact_force(en, overlap, vi - motion.velocity[found.wall[slot]], wi, zero, lever_arm(ri, overlap),
                               f64(0.0), kn, kt, gn, gt, mu, shear, law.dt, law.update, law.cap_total)
    return fc, tc, sh


@wp.func
def add_wall_forces(law: ContactLaw, motion: WallMotion, old_slots: WallSlots, new_slots: WallSlots,
                    found: WallContacts, base: int, nc: int, dropped: int, vi: wp.vec3d, wi: wp.vec3d,
                    ri: wp.float64, mi: wp.float64, mati: int, fi: wp.vec3d, ti: wp.vec3d):
    """Add the force (N) and torque (N m) of each kept contact to fi, ti and store its shear and
    force; dropped slots and those past nc are emptied (key -1). Returns (fi, ti)."""
    used = int(0)
    for a in range(nc):
        slot = base + a
        if (dropped >> a) & 1 != 0:
            new_slots.key[slot] = -1
            continue
        en = new_slots.normal[slot]
        sh, used = carried_shear(old_slots, base, new_slots.key[slot], en, used)
        fc, tc, sh = wall_contact_force(law, motion, found, slot, en, sh, vi, wi, ri, mi, mati)
        new_slots.shear[slot] = sh
        found.force[slot] = fc
        fi = fi + fc
        ti = ti + tc
    for a in range(nc, WALL_SLOTS):
        new_slots.key[base + a] = -1
    return fi, ti
