"""How many threads share one point's sum over the cell rows around it.

A sum over neighbours by one thread per point is latency-bound where the points are few (a small
case's fluid, a few thousand spheres) or their neighbours many (small spheres in a large
support): most of a GPU then waits on the loads of a few long loops. Thread (i, t) of T threads
per point sums rows t, t + T, ... into a part, and a second kernel adds point i's T parts in a
fixed order (deterministic, no atomics). On the CPU T = 1, where more threads only repeat the
per-point set-up, and the one-thread sum is kept term for term.
"""
from __future__ import annotations

#: threads that keep a GPU busy: at most ceil(FILL_THREADS / points) threads per point
FILL_THREADS = 1 << 21


def split_for(points: int, rows: int, device) -> int:
    """Threads per point of a sum over ``rows`` cell rows on ``device``."""
    if not device.is_cuda:
        return 1
    return max(1, min(rows, -(-FILL_THREADS // max(1, points))))
