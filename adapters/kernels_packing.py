"""Warp kernels of the dense random packing (``arrangement = "dense"``, adapters/packing.py).

The packing relaxes a soft-sphere energy by FIRE: each overlapping pair, and each sphere that
crosses a face of the region, is pushed apart by a unit-stiffness spring on the overlap
(unit mass, so a push is an acceleration). Pairs come from a full Verlet list in CSR form
(each pair seen from both spheres, partners in ascending order); each sphere gathers its own
pushes (no atomics), so the result does not depend on thread order.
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
