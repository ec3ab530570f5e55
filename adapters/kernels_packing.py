"""Warp kernels of the dense random packing (``arrangement = "dense"``, adapters/packing.py).

The packing relaxes a soft-sphere energy by FIRE: each overlapping pair, and each sphere that
crosses a face of the region, is pushed apart by a unit-stiffness spring on the overlap
(unit mass, so a push is an acceleration). Pairs come from a full Verlet list in CSR form
(each pair seen from both spheres, partners in ascending order); each sphere gathers its own
pushes (no atomics), so the result does not depend on thread order. A region under a surface
mesh (``below``) adds the mesh as one more wall (:func:`surface_pushes`) and casts the rays of
its height field (:func:`top_heights`).
"""
from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False, "max_unroll": 1})

f64 = wp.float64


@wp.func
def pair_push(d: wp.vec3d, reach: f64, i: int, j: int) -> wp.vec3d:
    """Push on sphere i from j (m of overlap along the centre line), d = x_i - x_j, reach = the
    (grown) sum of the radii: the overlap reach - |d| along d / |d|; coincident centres part along x,
    the lower index to -x."""
    dist = wp.length(d)
    if dist >= reach:
        return wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    if dist <= reach * f64(1.0e-12):
        side = f64(1.0)
        if i < j:
            side = f64(-1.0)
        return wp.vec3d(side * reach, f64(0.0), f64(0.0))
    return d * ((reach - dist) / dist)


@wp.func
def face_push(x: f64, reach: f64, lo: f64, hi: f64) -> f64:
    """Push (m) on a sphere of (grown) radius ``reach`` at coordinate x from the region's faces lo and hi."""
    return wp.max(reach - (x - lo), f64(0.0)) - wp.max(reach - (hi - x), f64(0.0))


@wp.func
def face_overlap(x: f64, r: f64, lo: f64, hi: f64) -> f64:
    """Largest overlap of a sphere of radius r with the faces lo and hi, as a fraction of r."""
    return wp.max(r - (x - lo), r - (hi - x)) / r


@wp.kernel
def overlap_pushes(start: wp.array(dtype=wp.int32), partner: wp.array(dtype=wp.int32), x: wp.array(dtype=wp.vec3d),
                   r: wp.array(dtype=f64), grow: f64, lo: wp.vec3d, hi: wp.vec3d,
                   v: wp.array(dtype=wp.vec3d), f: wp.array(dtype=wp.vec3d),
                   worst: wp.array(dtype=f64), power: wp.array(dtype=wp.vec3d)):
    """f = the pushes on each sphere at radii grown by ``grow``; worst = its largest overlap at the
    true radii (pair overlap over the smaller radius, face overlap over its own); power = (f.v, f.f, v.v)."""
    i = wp.tid()
    xi = x[i]
    ri = r[i]
    fi = wp.vec3d(f64(0.0), f64(0.0), f64(0.0))
    w = f64(-1.0)
    for k in range(start[i], start[i + 1]):
        j = partner[k]
        d = xi - x[j]
        fi += pair_push(d, grow * (ri + r[j]), i, j)
        w = wp.max(w, (ri + r[j] - wp.length(d)) / wp.min(ri, r[j]))
    for k in range(3):
        fi[k] = fi[k] + face_push(xi[k], grow * ri, lo[k], hi[k])
        w = wp.max(w, face_overlap(xi[k], ri, lo[k], hi[k]))
    f[i] = fi
    worst[i] = w
    vi = v[i]
    power[i] = wp.vec3d(wp.dot(fi, vi), wp.dot(fi, fi), wp.dot(vi, vi))


@wp.kernel
def fire_move(x: wp.array(dtype=wp.vec3d), x_listed: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d),
              f: wp.array(dtype=wp.vec3d), keep: f64, mix: f64, dt: f64, moved: wp.array(dtype=f64)):
    """One FIRE step: v = keep v + mix f (keep = 0 stops every sphere), then v += dt f, x += dt v;
    moved = the distance from where the Verlet list was built."""
    i = wp.tid()
    vi = v[i] * keep + f[i] * mix + f[i] * dt
    v[i] = vi
    xi = x[i] + vi * dt
    x[i] = xi
    moved[i] = wp.length(xi - x_listed[i])


# ---- a region under a surface mesh (``below``, adapters/packing_surface.py) ------------------------
# The mesh is float32 and holds coordinates relative to the region's lower corner (small numbers, so
# float32 keeps about 1e-7 of the region's size); the spheres' centres are shifted by the same corner.


@wp.func
def below_surface(mesh: wp.uint64, p: wp.vec3f) -> bool:
    """Whether the upward vertical ray from p meets the mesh (p lies in the region under it)."""
    return wp.mesh_query_ray_anyhit(mesh, p, wp.vec3f(0.0, 0.0, 1.0), 1.0e30)


@wp.func
def surface_offset(mesh: wp.uint64, p: wp.vec3f) -> wp.vec4d:
    """(unit direction into the region, signed distance) of point p from the mesh (m): the distance to the
    closest point of the mesh, positive under the surface, negative above it; the direction points from
    the closest point to p under the surface and from p to it above (straight down where p is on it)."""
    q = wp.mesh_query_point_no_sign(mesh, p, 1.0e30)
    down = wp.vec4d(f64(0.0), f64(0.0), f64(-1.0), f64(0.0))
    if not q.result:
        return down
    d = wp.vec3d(p - wp.mesh_eval_position(mesh, q.face, q.u, q.v))
    dist = wp.length(d)
    if dist <= f64(0.0):
        return down
    side = f64(-1.0)
    if below_surface(mesh, p):
        side = f64(1.0)
    n = d * (side / dist)
    return wp.vec4d(n[0], n[1], n[2], side * dist)


@wp.kernel
def surface_pushes(mesh: wp.uint64, corner: wp.vec3d, x: wp.array(dtype=wp.vec3d), r: wp.array(dtype=f64),
                   grow: f64, v: wp.array(dtype=wp.vec3d), f: wp.array(dtype=wp.vec3d),
                   worst: wp.array(dtype=f64), power: wp.array(dtype=wp.vec3d)):
    """Adds to f the push of the surface (a wall the spheres lie under, unit stiffness on the overlap at
    radii grown by ``grow``), to worst the surface overlap at the true radius over that radius, and
    computes power = (f.v, f.f, v.v) again."""
    i = wp.tid()
    o = surface_offset(mesh, wp.vec3f(x[i] - corner))
    n = wp.vec3d(o[0], o[1], o[2])
    fi = f[i] + n * wp.max(grow * r[i] - o[3], f64(0.0))
    f[i] = fi
    worst[i] = wp.max(worst[i], (r[i] - o[3]) / r[i])
    vi = v[i]
    power[i] = wp.vec3d(wp.dot(fi, vi), wp.dot(fi, fi), wp.dot(vi, vi))


@wp.kernel
def top_heights(mesh: wp.uint64, x0: f64, y0: f64, dx: f64, dy: f64, ny: int, z_start: f64,
                heights: wp.array(dtype=f64)):
    """Height (m, relative to the corner) of the mesh's highest point over the centre of each xy grid cell
    (row i * ny + j: x0 + (i + 1/2) dx, y0 + (j + 1/2) dy), from a ray cast down from z_start; -1e30
    where the vertical line meets no triangle."""
    t = wp.tid()
    i = t // ny
    j = t - i * ny
    x = x0 + (f64(i) + f64(0.5)) * dx
    y = y0 + (f64(j) + f64(0.5)) * dy
    start = wp.vec3f(wp.float32(x), wp.float32(y), wp.float32(z_start))
    q = wp.mesh_query_ray(mesh, start, wp.vec3f(0.0, 0.0, -1.0), 1.0e30)
    h = f64(-1.0e30)
    if q.result:
        h = z_start - f64(q.t)
    heights[t] = h
