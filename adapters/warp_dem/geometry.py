"""Wall geometry as Warp functions (float64, metres).

Closest point of a triangle to a sphere centre, and which feature of the triangle it lies on
(the face, one of its edges, or one of its vertices): mesh contacts are de-duplicated by
feature, so a sphere rolling over a flat mesh feels one contact, not one per triangle.
"""
from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})

f64 = wp.float64

#: feature kinds returned by closest_point_triangle
FACE = wp.constant(0)
EDGE = wp.constant(1)
VERTEX = wp.constant(2)


@wp.func
def plane_distance(x: wp.vec3d, point: wp.vec3d, normal: wp.vec3d) -> wp.float64:
    """Signed distance of x from the plane through ``point`` with unit ``normal``, m."""
    return wp.dot(x - point, normal)


@wp.func
def closest_point_triangle(p: wp.vec3d, a: wp.vec3d, b: wp.vec3d, c: wp.vec3d):
    """Closest point of triangle abc to p; returns (point, kind, index).

    kind is FACE (index 0), EDGE (index 0 = ab, 1 = bc, 2 = ca) or VERTEX (0 = a, 1 = b,
    2 = c). Voronoi-region method of Ericson, Real-Time Collision Detection (2005) 5.1.5.
    """
    zero = f64(0.0)
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = wp.dot(ab, ap)
    d2 = wp.dot(ac, ap)
    if d1 <= zero and d2 <= zero:
        return a, VERTEX, 0
    bp = p - b
    d3 = wp.dot(ab, bp)
    d4 = wp.dot(ac, bp)
    if d3 >= zero and d4 <= d3:
        return b, VERTEX, 1
    vc = d1 * d4 - d3 * d2
    if vc <= zero and d1 >= zero and d3 <= zero:
        t = d1 / (d1 - d3)
        return a + t * ab, EDGE, 0
    cp = p - c
    d5 = wp.dot(ab, cp)
    d6 = wp.dot(ac, cp)
    if d6 >= zero and d5 <= d6:
        return c, VERTEX, 2
    vb = d5 * d2 - d1 * d6
    if vb <= zero and d2 >= zero and d6 <= zero:
        t = d2 / (d2 - d6)
        return a + t * ac, EDGE, 2
    va = d3 * d6 - d5 * d4
    if va <= zero and (d4 - d3) >= zero and (d5 - d6) >= zero:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return b + t * (c - b), EDGE, 1
    denom = f64(1.0) / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return a + ab * v + ac * w, FACE, 0


@wp.func
def has_edge(edges: wp.vec3i, e: int) -> int:
    """1 if edge index e is one of a triangle's three edges, else 0."""
    if edges[0] == e or edges[1] == e or edges[2] == e:
        return 1
    return 0
