"""The native backend's open-loop CPG blocks against one jitted CPG call per control step.

    python benchmarks/native_blocks.py [--sizes 30 50 300] [--repeats 3]

With the hip feedback off (k = 0, the default) the CPG is open loop, and the native backend
computes its targets `OPEN_LOOP_BLOCK` control steps per jitted call (`block` > 0) instead of
one call and one device-to-host copy per control step (`block` = 0). Both run in one process on
the same batches, interleaved, medians of `--repeats` calls; the walks must agree bit for bit.
Workloads: uniform sets from the default space (most fall within a second; the comparison's
random search and first GA generations) and near-walkers (the gaits of
`tests/data/walkers.json` with 1 % noise; BO's late batches look like these).
"""

from __future__ import annotations

import argparse
import statistics
import time

from mjxcpg.runtime.devices import use_cpu_cores

use_cpu_cores()

import numpy as np  # noqa: E402
from workloads import near_walkers  # noqa: E402  (benchmarks/workloads.py)

from mjxcpg.backends.native import OPEN_LOOP_BLOCK  # noqa: E402
from mjxcpg.evaluator import Evaluator  # noqa: E402
from mjxcpg.runtime import cache  # noqa: E402
from mjxcpg.walk.space import SearchSpace  # noqa: E402

FIELDS = ("reward", "fell", "diverged", "steps", "dx", "dy")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[30, 50, 300])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cache.configure()
    space = SearchSpace.default()
    rng = np.random.default_rng(0)
    ev = Evaluator(space=space, backend="native")
    for block in (0, OPEN_LOOP_BLOCK):  # compile both CPG programs before timing
        ev.impl.block = block
        ev.impl.prepare(args.sizes)
    print(f"{'workload':12s} {'n':>5s} {'per step s':>11s} {'blocks s':>9s} {'speed-up':>9s}")
    for n in args.sizes:
        near = near_walkers(space, rng, n)
        workloads = {"uniform": space.sample(rng, n), "near-walkers": near}
        for name, x in workloads.items():
            times: dict[int, list[float]] = {OPEN_LOOP_BLOCK: [], 0: []}
            results = {}
            for _ in range(args.repeats):
                for block in times:  # interleaved, so the machine's load hits both alike
                    ev.impl.block = block
                    t0 = time.perf_counter()
                    results[block] = ev(x)
                    times[block].append(time.perf_counter() - t0)
            a, b = results[OPEN_LOOP_BLOCK], results[0]
            same = all(np.array_equal(getattr(a, f), getattr(b, f)) for f in FIELDS)
            if not same:
                raise SystemExit(f"{name} n={n}: the blocks changed the walks")
            per_step, blocks = (statistics.median(times[k]) for k in (0, OPEN_LOOP_BLOCK))
            print(
                f"{name:12s} {n:5d} {per_step:11.2f} {blocks:9.2f} {per_step / blocks:8.2f}x"
                f"  (mean walk {a.steps.mean():.0f} control steps, identical walks)"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
