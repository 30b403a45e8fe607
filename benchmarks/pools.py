"""Which MJX walk-slot pools a batch should run in (a script, not a test).

    python benchmarks/pools.py [--n 300] [--pools 32 128 320 128+32 32+8 32+16]

Each `--pools` entry is one MJX evaluator's pool sizes (`+` separated: a batch starts in one and
carries its last walks down into the narrower ones, `mjxcpg/backends/mjx.py`). All run in one
process on the same two workloads: uniform sets from the default space, and near-walkers (the
gaits of `tests/data/walkers.json` with 1 % noise; a third of them fall). Programs are compiled
first (`prepare`), then one call per evaluator and workload is timed.
"""

from __future__ import annotations

import argparse
import time

from mjxcpg.runtime.devices import use_cpu_cores

use_cpu_cores()

import numpy as np  # noqa: E402
from workloads import near_walkers  # noqa: E402  (benchmarks/workloads.py)

from mjxcpg.evaluator import Evaluator  # noqa: E402
from mjxcpg.runtime import cache  # noqa: E402
from mjxcpg.walk.space import SearchSpace  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--pools", nargs="+", default=["32", "128", "320", "128+32", "32+8", "32+16"])
    args = ap.parse_args()
    cache.configure()
    space = SearchSpace.default()
    rng = np.random.default_rng(0)
    near = near_walkers(space, rng, args.n)
    workloads = {"uniform": space.sample(rng, args.n), "near-walkers": near}
    evs = {}
    for spec in args.pools:
        pools = tuple(sorted(int(b) for b in spec.split("+")))
        evs[spec] = Evaluator(space=space, backend="mjx", buckets=pools)
        t0 = time.perf_counter()
        evs[spec].impl.prepare([args.n])
        print(f"pools {spec:8s} compiled in {time.perf_counter() - t0:5.1f} s", flush=True)
    for name, x in workloads.items():
        for spec, ev in evs.items():
            t0 = time.perf_counter()
            res = ev(x)
            wall = time.perf_counter() - t0
            st = ev.impl.stats
            print(
                f"{name:12s} n={args.n} pools {spec:8s} {wall:6.1f} s  "
                f"{res.steps.sum() * ev.n_sub / wall / 1e3:5.1f}k walked steps/s  "
                f"slot-steps walked {st['walked'] / st['slot_steps']:.0%}  "
                f"fell {res.fell.mean():.0%}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
