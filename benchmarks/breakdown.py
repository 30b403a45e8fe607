"""Where an MJX walk's time goes: physics, CPG and fall logic, empty slots, host syncs.

    python benchmarks/breakdown.py --n 300 --workload uniform

Times one `Evaluator(backend="mjx")` call, then splits it with three measurements made in the
same process: the bare `mjx.step` rate at the pool's size (physics), the chunk program run back
to back without the host in between (physics + CPG/fall logic + scoring), and the call's wall
time (all of it, host syncs and refills included). Slot-steps that walk nobody (a fallen or
finished robot waiting for the chunk's end, or an empty slot once the queue is drained) are
physics spent on no walk. The old bucketed evaluator's slot-steps are counted from the same
walks' fall steps (buckets 8/32/128/512, chunks of 50) for comparison.
"""

from __future__ import annotations

import argparse
import time

from mjxcpg.devices import use_cpu_cores

use_cpu_cores()

import jax  # noqa: E402
import numpy as np  # noqa: E402

from mjxcpg.backends.base import bucket_size  # noqa: E402
from mjxcpg.bench import survivors  # noqa: E402
from mjxcpg.evaluator import Evaluator  # noqa: E402
from mjxcpg.space import SearchSpace  # noqa: E402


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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--workload", choices=("uniform", "survivors"), default="uniform")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    space = SearchSpace.default()
    rng = np.random.default_rng(0)
    if args.workload == "uniform":
        x = space.sample(rng, args.n)
    else:
        pool = survivors(Evaluator(space=space, backend="native"), space)
        x = pool[rng.integers(0, len(pool), args.n)]
    ev = Evaluator(space=space, backend="mjx")
    impl = ev.impl
    ev(x)  # compile
    walls = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = ev(x)
        walls.append(time.perf_counter() - t0)
    wall = float(np.median(walls))
    st = impl.stats
    slots = impl.runs_at(len(x))
    chunks, k, n_sub = st["chunks"], impl.chunk, impl.n_sub
    ceiling = impl.ceiling(slots, args.repeats)  # physics steps/s at the pool's size
    # the chunk program alone, back to back: every slot walking (fresh), no host work between
    run = impl.program(slots)
    p = impl.place(jax.tree.map(lambda a: np.asarray(a)[:1].repeat(slots, 0), ev._params(x)))
    s0, fresh, h = impl.blank(slots), impl.place(np.ones(slots, bool)), impl._horizon
    jax.block_until_ready(run(p, s0, fresh, h))

    def chained(m=10):
        s = s0
        for _ in range(m):
            s, r = run(p, s, fresh, h)
        jax.block_until_ready(r)

    t0 = time.perf_counter()
    chained()
    t_prog = (time.perf_counter() - t0) / 10
    slot_steps = st["slot_steps"]
    walked = st["walked"]
    t_walk = walked * n_sub / ceiling
    t_idle = (slot_steps - walked) * n_sub / ceiling
    # chunks run in the smaller tail pool are counted at the main pool's cost per slot-step
    t_prog_all = t_prog * slot_steps / (slots * k)
    t_logic = t_prog_all - slot_steps * n_sub / ceiling
    t_host = wall - t_prog_all
    old = old_slot_steps(res.steps, ev.cfg.horizon)
    print(f"{args.workload} n={args.n}: wall {wall:.2f} s, {chunks} chunks of {k} steps x {slots}")
    print(f"  bare mjx.step at {slots}: {ceiling / 1e3:.1f}k steps/s")
    for name, t in [
        ("physics of walked steps", t_walk),
        ("physics of idle slot-steps", t_idle),
        ("CPG, fall logic, scoring", t_logic),
        ("host syncs and refills", t_host),
    ]:
        print(f"  {name:28s} {t:7.2f} s  {t / wall:5.0%}")
    print(f"  rollout / bare step: {t_walk / wall:.2f}")
    print(
        f"  slot-steps: {slot_steps} here ({walked / slot_steps:.0%} walked); the bucketed "
        f"evaluator stepped {old} ({walked / old:.0%} walked)"
    )


if __name__ == "__main__":
    main()
