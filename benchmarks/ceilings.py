"""Does a walking robot cost MJX more per step than a standing one? (a script, not a test)

    python benchmarks/ceilings.py [--slots 128] [--steps 200] [--repeats 3]

In one process, a bare sharded `lax.scan` of `mjx.step` (controls held) from three starts, timed
interleaved, medians of `--repeats`:

- the stand pose (the ceiling `mjxcpg bench` first measured);
- the states MJX's own walks reach after 150 control steps (near-walkers: the gaits of
  `tests/data/walkers.json` with 0.5 % noise, one per slot);
- the same sets' states after 150 control steps walked by MuJoCo C (`bench.walking_states`,
  the walking ceiling `mjxcpg bench` prints).

It also prints the chunk program's rate from the walking states, every slot walking: what the
rollout machinery keeps of the bare step.
"""

from __future__ import annotations

import argparse
import time

from mjxcpg.runtime.devices import use_cpu_cores

use_cpu_cores()

import jax  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import mjx  # noqa: E402
from workloads import near_walkers  # noqa: E402  (benchmarks/workloads.py)

from mjxcpg.evaluator import Evaluator  # noqa: E402
from mjxcpg.runtime import cache  # noqa: E402
from mjxcpg.study.bench import WALKING_AFTER, walking_states  # noqa: E402
from mjxcpg.walk.space import SearchSpace  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--slots", type=int, default=128)
    ap.add_argument("--steps", type=int, default=200, help="physics steps per timed call")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cache.configure()
    space = SearchSpace.default()
    n = args.slots
    x = near_walkers(space, np.random.default_rng(0), n, noise=0.005)
    ev = Evaluator(space=space, backend="mjx", buckets=(n,))
    impl = ev.impl
    run, h = impl.program(n), impl.horizon
    p = impl.place(ev.cpg_params(x))
    fresh, going = impl.place(np.ones(n, bool)), impl.place(np.zeros(n, bool))
    s, r = run(p, impl.blank(n), fresh, h)
    for _ in range(WALKING_AFTER // impl.chunk - 1):
        s, r = run(p, s, going, h)
    jax.block_until_ready(r)
    alive = int((~np.asarray(r.fell)).sum())
    mx = impl.mjx_model

    def scan(d):
        return jax.lax.scan(lambda d, _: (mjx.step(mx, d), None), d, None, args.steps)[0]

    bare = jax.jit(jax.vmap(scan))
    starts = {
        "stand pose": impl.place(impl.blank(n).data),
        "walked by MJX": s.data,
        "walked by MuJoCo C": impl.place(
            impl.states_from(walking_states(Evaluator(space=space, backend="native"), x, n), n)
        ),
    }
    for d in starts.values():
        jax.block_until_ready(bare(d))  # compile, and the first run
    rates = {k: [] for k in starts}
    for _ in range(args.repeats):
        for k, d in starts.items():
            t0 = time.perf_counter()
            jax.block_until_ready(bare(d))
            rates[k].append(n * args.steps / (time.perf_counter() - t0))
    state = [s]

    def chunk():
        state[0], res = run(p, state[0], going, h)
        return res

    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(chunk())
        times.append(time.perf_counter() - t0)
    chunk_rate = n * impl.chunk * impl.n_sub / float(np.median(times))
    print(f"{n} slots, {alive} still walking after {WALKING_AFTER} control steps")
    for k, v in rates.items():
        print(f"  bare mjx.step from {k:20s} {np.median(v) / 1e3:6.1f}k physics steps/s")
    walked = np.median(rates["walked by MJX"])
    print(
        f"  chunk program, every slot walking  {chunk_rate / 1e3:6.1f}k physics steps/s "
        f"({chunk_rate / walked:.0%} of the bare step from the states MJX walked to)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
