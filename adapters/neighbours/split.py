"""How many threads share one point's sum over the cell rows around it.

A sum over neighbours by one thread per point is latency-bound where a point's neighbours are
many and the points few (small spheres in a large support: the overflow case's ~700 spheres in
a 2.16 m support, against ~20,000 spheres and ~80,000 fluid particles): most of a GPU then
waits on the loads of a few long loops. Thread (i, t) of T threads per point sums rows t, t + T,
... into a part, and a second kernel adds point i's T parts in a fixed order (deterministic, no
atomics). Where a support holds a few tens of neighbours one thread per point is the fastest
(docs/performance.md, "thread splits"). On the CPU T = 1, where more threads only repeat the
per-point set-up, and the one-thread sum is kept term for term.
"""
from __future__ import annotations

import numpy as np

#: threads that keep a GPU busy: at most ceil(FILL_THREADS / points) threads per point
FILL_THREADS = 1 << 21
#: neighbours per support from which a point's sum is split
CROWDED = 128
#: threads that the spheres' sums over the fluid keep busy (about this many / spheres per sphere):
#: each sphere has tens of fluid neighbours, so only few spheres gain from sharing them
SPHERE_SUM_THREADS = 70_000


def split_for(points: int, most: int, device, neighbours: float) -> int:
    """Threads per point (at most ``most``) of a sum over ``neighbours`` neighbours on ``device``."""
    if not device.is_cuda or neighbours < CROWDED:
        return 1
    return max(1, min(most, -(-FILL_THREADS // max(1, points))))


def neighbours_per_support(x: np.ndarray, lo, cell, support: float) -> float:
    """Mean count of the points x (m, (n, 3)) within a support of one of them, from their mean
    count per occupied cell of edge ``cell`` (m) from ``lo``."""
    if len(x) == 0:
        return 0.0
    cell = np.asarray(cell, dtype=np.float64)
    keys = np.floor((x - np.asarray(lo, dtype=np.float64)) / cell).astype(np.int64)
    per_cell = len(x) / len(np.unique(keys, axis=0))
    return per_cell * (4.0 / 3.0 * np.pi * support ** 3) / float(np.prod(cell))


def threads_per_sphere(spheres: int, most: int, device) -> int:
    """Threads per sphere (at most ``most``) of its sums over the fluid around it on ``device``."""
    if not device.is_cuda:
        return 1
    return max(1, min(most, round(SPHERE_SUM_THREADS / max(1, spheres))))
