"""Where an MJX walk's time goes: physics, pool width, idle slots, and the rollout machinery.

    python benchmarks/breakdown.py --n 300 --workload uniform

Times one warm `Evaluator(backend="mjx")` call, then splits its wall time with measurements made
in the same process, for every pool the call ran in (the batch starts in one pool and its last
walks are carried down into narrower ones, `mjxcpg/backends/mjx.py`): the bare `mjx.step` rate
from walking states (`bench.walking_states`) at each pool's width and at the batch's own width
n, and the call's wall time. The rows add up to the wall time:

- physics of walked steps, at the bare rate of batch n: what the ceiling allows;
- pool width: the same walked steps at the narrower pools' bare rates instead;
- idle slot-steps: physics spent on slots that walk nobody (a walk that ended inside its
  chunk, a frozen or empty slot once the queue is drained), at the pool's bare rate;
- the rest: CPG, fall logic, scoring, host syncs and refills (what the rollout machinery adds).

Separately, each pool's chunk program is run back to back from walking states, every slot
walking, against the bare step at its width: the machinery's cost with the host out of the way.
The bucketed evaluator's slot-steps (buckets 8/32/128/512, chunks of 50, before the pools) are
counted from the same walks' lengths for comparison.
"""

from __future__ import annotations

import argparse
import json
import time

from mjxcpg.runtime.devices import use_cpu_cores

use_cpu_cores()

import jax  # noqa: E402
import numpy as np  # noqa: E402
from workloads import walkers  # noqa: E402  (benchmarks/workloads.py)

from mjxcpg.backends.base import bucket_size  # noqa: E402
from mjxcpg.evaluator import Evaluator  # noqa: E402
from mjxcpg.runtime import cache  # noqa: E402
from mjxcpg.study.bench import survivors, walking_states  # noqa: E402
from mjxcpg.walk.space import SearchSpace  # noqa: E402


def old_slot_steps(steps: np.ndarray, horizon: int, buckets=(8, 32, 128, 512), chunk=50) -> int:
    """Control slot-steps the bucketed evaluator (before the slot pool) stepped for these walks."""
    total = 0
    for start in range(0, len(steps), buckets[-1]):
        s = steps[start : start + buckets[-1]]
        done = 0
        live = len(s)
        while live and done < horizon:
            n = min(chunk, horizon - done)
            total += bucket_size(live, buckets) * n
            done += n
            live = int((s > done).sum()) if done < horizon else 0
    return total


def chunk_time(impl, ev, x, slots: int, repeats: int) -> float:
    """Seconds per chunk of the `slots` program run back to back, every slot walking."""
    run = impl.program(slots)
    p = impl.place(ev.cpg_params(x[np.arange(slots) % len(x)]))
    s0, h = impl.blank(slots), impl.horizon
    fresh, going = impl.place(np.ones(slots, bool)), impl.place(np.zeros(slots, bool))
    s, r = run(p, s0, fresh, h)
    for _ in range(14):  # on to 150 control steps: past the blend, into the gait
        s, r = run(p, s, going, h)
    jax.block_until_ready(r)
    times = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        for _ in range(5):
            s, r = run(p, s, going, h)
        jax.block_until_ready(r)
        times.append((time.perf_counter() - t0) / 5)
    return float(np.median(times))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--workload", choices=("uniform", "survivors"), default="uniform")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", help="also write the rows as JSON here")
    args = ap.parse_args()
    cache.configure()
    space = SearchSpace.default()
    rng = np.random.default_rng(0)
    if args.workload == "uniform":
        x = space.sample(rng, args.n)
    else:
        pool = survivors(Evaluator(space=space, backend="native"), space, need=4000)
        x = pool[rng.integers(0, len(pool), args.n)]
    ev = Evaluator(space=space, backend="mjx")
    impl = ev.impl
    impl.prepare([args.n])
    walls = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = ev(x)
        walls.append(time.perf_counter() - t0)
    wall = float(np.median(walls))
    st = impl.stats
    k, n_sub = impl.chunk, impl.n_sub
    seeds = x if args.workload == "survivors" else walkers()
    states = walking_states(Evaluator(space=space, backend="native"), seeds)
    widths = sorted({args.n, *st["pools"]})
    ceiling = {b: impl.ceiling(b, args.repeats, states=states) for b in widths}
    walked = st["walked"]
    ideal = walked * n_sub / ceiling[args.n]
    width = idle = 0.0
    machinery = {}
    for b, ps in st["pools"].items():
        width += ps["walked"] * n_sub * (1 / ceiling[b] - 1 / ceiling[args.n])
        idle += (ps["chunks"] * b * k - ps["walked"]) * n_sub / ceiling[b]
        t_chunk = chunk_time(impl, ev, seeds, b, args.repeats)
        machinery[b] = (b * k * n_sub / ceiling[b]) / t_chunk  # bare physics / chunk program
    rest = wall - ideal - width - idle
    old = old_slot_steps(res.steps, ev.cfg.horizon)
    pools = ", ".join(f"{b}: {ps['chunks']}" for b, ps in sorted(st["pools"].items()))
    print(f"{args.workload} n={args.n}: wall {wall:.2f} s; chunks of {k} steps per pool {pools}")
    print(
        "  bare mjx.step from walking states: "
        + ", ".join(f"{b}: {c / 1e3:.1f}k" for b, c in ceiling.items())
    )
    rows = [
        ("physics of walked steps at batch n", ideal),
        ("pool width (narrower than n)", width),
        ("physics of idle slot-steps", idle),
        ("CPG, fall logic, scoring, host", rest),
    ]
    for name, t in rows:
        print(f"  {name:36s} {t:7.2f} s  {t / wall:5.0%}")
    print(f"  rollout / bare step at batch n: {ideal / wall:.2f}")
    print(
        "  chunk program back to back, every slot walking, vs its bare step: "
        + ", ".join(f"{b} slots {m:.0%}" for b, m in sorted(machinery.items()))
    )
    print(
        f"  slot-steps: {st['slot_steps']} here ({walked / st['slot_steps']:.0%} walked); the "
        f"bucketed evaluator stepped {old} ({walked / old:.0%} walked)"
    )
    if args.out:
        out = {
            "workload": args.workload,
            "n": args.n,
            "wall_s": wall,
            "pools": st["pools"],
            "walking_ceiling_steps_per_s": ceiling,
            "rows": dict(rows),
            "rollout_over_bare": ideal / wall,
            "chunk_program_over_bare": machinery,
            "slot_steps": st["slot_steps"],
            "walked": walked,
            "bucketed_slot_steps": old,
        }
        with open(args.out, "w") as f:
            json.dump(out, f, indent=2, default=str)


if __name__ == "__main__":
    main()
