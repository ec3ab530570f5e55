"""Time of the dense random packing (``arrangement = "dense"``) for about 50 000 spheres on the CPU.

Packs a cube holding about ``count`` spheres at porosity 0.45 and 0.40 (one size) and 0.38
(uniform by mass within +-50 % of D50), and prints for each the packing's report, its
iterations, and the wall and CPU time (CPU time is the fair figure on a shared machine; the
packing runs on one core).

    .venv/bin/python tools/dense_packing_bench.py [count]
"""
import sys
import time

from sphdem.adapters.dem_case import DemSpheres
from sphdem.adapters.packing import dense_packing, expected_count

RUNS = [(0.45, {}), (0.40, {}), (0.38, {"size_distribution": "uniform", "size_spread": 0.5})]


def cube(count: int, porosity: float, sizes: dict) -> DemSpheres:
    """A dense group of D50 = 1 m in a cube whose side makes about ``count`` spheres."""
    def group(side):
        return DemSpheres(material="m", radius=0.5, arrangement="dense", min=(0, 0, 0), max=(side, side, side),
                          porosity=porosity, **sizes)
    side = 10.0 * (count / expected_count(group(10.0))) ** (1.0 / 3.0)
    return group(side)


def main(count: int) -> None:
    dense_packing(DemSpheres(material="m", radius=0.5, arrangement="dense", min=(0, 0, 0), max=(8, 8, 8),
                             porosity=0.5), "warm-up")  # the kernels' compile (or cache load) is not timed
    for porosity, sizes in RUNS:
        s = cube(count, porosity, sizes)
        wall, cpu = time.perf_counter(), time.process_time()
        res, rep = dense_packing(s, "bench")
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        print(f"porosity {porosity} {sizes or 'one size'}, cube of {s.max[0]:.2f} D50: {rep['text']}; "
              f"{res.iterations} iterations, "
              f"{wall:.1f} s wall, {cpu:.1f} s CPU", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 50_000)
