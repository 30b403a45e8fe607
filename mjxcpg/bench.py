"""Benchmark: rollouts per second for the MJX and native backends (a script, not a test).

Two workloads at each batch size: uniform random sets from the default space (the real mix,
where most robots fall within a second) and sets that survive the full 6 s (every robot walks
600 control steps). Both backends run in one process, so their figures share the machine's
load. Every program the sizes need is compiled first (`Backend.prepare`, timed and reported
apart), so each timed call only walks; medians of `--repeats` calls.

Beside the rollouts it measures each engine's bare-step ceiling in the same run: a bare
`lax.scan` of `mjx.step`, sharded over the devices, and `mujoco.batch` on all threads, each from
the stand pose and from walking states (survivors after 1.5 s of their gait, controls held). A
backend's rollout rate in physics steps per second (walked steps only, fallen robots not
counted) over a ceiling is the share of the engine's speed the rollout machinery keeps; the
walking ceiling is the fair one, because a walking robot's step costs MJX more than a standing
one's (docs/speed.md).
"""

from __future__ import annotations

import json
import platform
import resource
import time
from pathlib import Path

import numpy as np


def survivors(ev_native, space, n_pool: int = 4000, seed: int = 1) -> np.ndarray:
    """Parameter sets that stand or walk for the whole horizon (found with the native backend)."""
    rng = np.random.default_rng(seed)
    x = space.sample(rng, n_pool)
    x[:, :6] = space.low[:6] + 0.3 * (x[:, :6] - space.low[:6])  # small gains fall less
    res = ev_native(x)
    keep = x[~res.fell]
    if len(keep) == 0:
        raise RuntimeError("no surviving parameter sets found for the survivor workload")
    return keep


# Control steps survivors walk (natively) before their states seed the walking ceiling: past the
# 0.5 s blend into the gait, inside the first steps of the walk.
WALKING_AFTER = 150


def walking_states(space, pool: np.ndarray, n: int = 256) -> dict:
    """Physics states of up to n survivors after `WALKING_AFTER` control steps (MuJoCo C)."""
    from mjxcpg.evaluator import Evaluator
    from mjxcpg.rollout import WalkConfig

    ev = Evaluator(space=space, backend="native", cfg=WalkConfig(horizon=WALKING_AFTER))
    return ev.impl.walking_states(ev._params(pool[:n]))


def _time(ev, x, repeats):
    """Median of `repeats` calls (the programs are compiled beforehand: `Backend.prepare`)."""
    times = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        res = ev(x)
        times.append(time.perf_counter() - t0)
    med = float(np.median(times))
    return {
        "n": len(x),
        "median_s": med,
        "rollouts_per_s": len(x) / med,
        "physics_steps_per_s": float(res.steps.sum()) * ev.n_sub / med,
        "fell_fraction": float(res.fell.mean()),
    }


def run_bench(args) -> int:
    """The `bench` command."""
    import jax

    from mjxcpg.backends.speed import record_rates
    from mjxcpg.evaluator import Evaluator
    from mjxcpg.space import SearchSpace

    sizes = [int(s) for s in args.sizes.split(",")]
    backends = args.backends.split(",")
    space = SearchSpace.default()
    evs = {b: Evaluator(space=space, backend=b) for b in backends}
    native = evs.get("native") or Evaluator(space=space, backend="native")
    pool = survivors(native, space)
    walking = walking_states(space, pool)
    rng = np.random.default_rng(0)
    workloads = {
        "uniform": space.sample(rng, max(sizes)),
        "survivors": pool[rng.integers(0, len(pool), max(sizes))],
    }
    rows = []
    for b in backends:
        impl = evs[b].impl
        t0 = time.perf_counter()
        impl.prepare(sizes)  # every program the sizes below run, compiled (or loaded) first
        compile_s = time.perf_counter() - t0
        print(f"{b:6s} compile    {compile_s:5.1f} s (all programs of these sizes)", flush=True)
        rows.append({"backend": b, "compile_s": compile_s})
        batches = sorted({*sizes, *(impl.runs_at(n) for n in sizes)})
        ceil = {n: impl.ceiling(n, args.repeats) for n in batches}
        walk = {n: impl.ceiling(n, args.repeats, states=walking) for n in batches}
        for n in batches:
            print(
                f"{b:6s} bare step  batch={n:5d}  {ceil[n] / 1e3:7.1f}k steps/s from the stand "
                f"pose, {walk[n] / 1e3:7.1f}k from walking states",
                flush=True,
            )
            rows.append(
                {
                    "backend": b,
                    "ceiling_batch": n,
                    "ceiling_steps_per_s": ceil[n],
                    "walking_ceiling_steps_per_s": walk[n],
                }
            )
        for w, xs in workloads.items():
            for n in sizes:
                r = _time(evs[b], xs[:n], args.repeats)
                # the engine's best: its bare step at this batch or at the batch it really runs
                best = max(ceil[n], ceil[impl.runs_at(n)])
                best_walk = max(walk[n], walk[impl.runs_at(n)])
                r.update(
                    backend=b,
                    workload=w,
                    of_ceiling=r["physics_steps_per_s"] / best,
                    of_walking_ceiling=r["physics_steps_per_s"] / best_walk,
                )
                rows.append(r)
                print(
                    f"{b:6s} {w:9s} n={n:5d}  {r['rollouts_per_s']:8.1f} rollouts/s  "
                    f"{r['physics_steps_per_s'] / 1e3:7.1f}k steps/s  of bare step: "
                    f"{r['of_ceiling']:4.0%} (stand), {r['of_walking_ceiling']:4.0%} (walking)  "
                    f"fell {r['fell_fraction']:.0%}",
                    flush=True,
                )
        rows.append(
            {"backend": b, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
        )
    for w in workloads:
        for n in sizes:
            pick = {r["backend"]: r for r in rows if r.get("workload") == w and r["n"] == n}
            if "mjx" in pick and "native" in pick:
                ratio = pick["mjx"]["rollouts_per_s"] / pick["native"]["rollouts_per_s"]
                print(f"MJX / native, {w}, n={n}: {ratio:.2f}")
    record_rates(
        {
            r["backend"]: r["rollouts_per_s"]
            for r in rows
            if r.get("workload") == "uniform" and r["n"] == max(sizes)
        }
    )
    meta = {
        "machine": platform.processor() or platform.machine(),
        "platform": platform.platform(),
        "devices": [str(d) for d in jax.devices()],
        "device_kind": jax.devices()[0].device_kind,
        "repeats": args.repeats,
        "survivor_pool": len(pool),
    }
    print(f"devices: {meta['device_kind']} x {len(jax.devices())}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    print(f"wrote {out}")
    return 0
