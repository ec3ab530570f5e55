"""Warp kernels of the SPH state's sort: gathers into the new order, the sort-skin bookkeeping."""
from typing import Any

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def gather(src: wp.array(dtype=Any), perm: wp.array(dtype=wp.int32), dst: wp.array(dtype=Any)):
    i = wp.tid()
    dst[i] = src[perm[i]]


@wp.kernel
def assign(src: wp.array(dtype=Any), dst: wp.array(dtype=Any)):
    i = wp.tid()
    dst[i] = src[i]


@wp.kernel
def sort_due(x: wp.array(dtype=wp.vec3), x_sorted: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3),
             dt: wp.array(dtype=wp.float64), skin: float, since: wp.array(dtype=wp.int32), every: int,
             due: wp.array(dtype=wp.int32)):
    # due[0] = 1 once a particle may leave the skin before the step ends (moved + |v| dt), or
    # after ``every`` steps; only ever set here, reset by the re-sort
    i = wp.tid()
    if i == 0 and since[0] >= every:
        due[0] = 1
    if wp.length(x[i] - x_sorted[i]) + wp.length(v[i]) * float(dt[0]) >= skin:
        due[0] = 1


@wp.kernel
def sorted_now(since: wp.array(dtype=wp.int32), due: wp.array(dtype=wp.int32)):
    since[0] = 0
    due[0] = 0


@wp.kernel
def count_step(since: wp.array(dtype=wp.int32)):
    since[0] = since[0] + 1


