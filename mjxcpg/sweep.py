"""Uniform random parameter sets: what the default search space holds.

`mjxcpg sweep -n 1200` draws n sets uniformly from the space, walks them all in one batch and
reports the reward distribution, the counts at the report's standard lines, the fall fraction,
and which of the qualified sets really walk (`gait.analyse`), with the best walker's parameters
and, on request, a GIF of it.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from mjxcpg import gait
from mjxcpg.reward import STANDARD_LINES


def summarise(rewards: np.ndarray, fell: np.ndarray) -> dict:
    """Distribution and standard-line counts of a set of rewards."""
    q = np.percentile(rewards, [0, 10, 25, 50, 75, 90, 99, 100])
    low, steady, good = STANDARD_LINES
    return {
        "n": int(len(rewards)),
        "fell_fraction": float(fell.mean()),
        "below_-0.1": int((rewards < low).sum()),
        "at_or_above_0.07": int((rewards >= steady).sum()),
        "at_or_above_0.1": int((rewards >= good).sum()),
        "fraction_at_or_above_0.07": float((rewards >= steady).mean()),
        "fraction_at_or_above_0.1": float((rewards >= good).mean()),
        "percentiles": dict(
            zip(
                ["min", "p10", "p25", "p50", "p75", "p90", "p99", "max"], map(float, q), strict=True
            )
        ),
    }


def run_sweep(args) -> int:
    """The `sweep` command."""
    from mjxcpg.cli import _evaluator

    out = Path(args.out)
    if out.exists() and any(out.iterdir()):
        print(f"error: {out} exists and is not empty; choose another --out", flush=True)
        return 2
    if args.n < 1:
        print(f"error: -n must be at least 1, got {args.n}")
        return 2
    out.mkdir(parents=True, exist_ok=True)
    ev = _evaluator(args)
    x = ev.space.sample(np.random.default_rng(args.seed), args.n)
    t0 = time.perf_counter()
    res = ev(x)
    wall = time.perf_counter() - t0
    np.savez(out / "sweep.npz", params=x, names=np.array(ev.space.names), **res.as_dict())

    summary = summarise(res.reward, res.fell)
    summary.update(
        backend=args.backend, seed=args.seed, wall_s=wall, diverged=int(res.diverged.sum())
    )
    qualified = np.flatnonzero(res.reward >= STANDARD_LINES[1])
    walkers = []
    for i in qualified[np.argsort(-res.reward[qualified])]:
        stats = gait.analyse(ev.model, ev.trace(x[i]).qpos)
        walkers.append({"index": int(i), "reward": float(res.reward[i]), **stats.as_dict()})
    summary["qualified_gaits"] = walkers
    summary["walking_at_or_above_0.1"] = sum(
        w["walking"] and w["reward"] >= STANDARD_LINES[2] for w in walkers
    )
    best = next((w for w in walkers if w["walking"]), None)
    if best is not None:
        summary["best_walker"] = {
            "index": best["index"],
            "reward": best["reward"],
            "params": dict(zip(ev.space.names, map(float, x[best["index"]]), strict=True)),
        }
    (out / "sweep.json").write_text(json.dumps(summary, indent=2))

    s = summary
    print(f"{s['n']} uniform random sets, backend {args.backend}, seed {args.seed}: {wall:.1f} s")
    p = s["percentiles"]
    print(
        f"reward: min {p['min']:+.3f}  p25 {p['p25']:+.3f}  median {p['p50']:+.3f}  "
        f"p90 {p['p90']:+.3f}  p99 {p['p99']:+.3f}  max {p['max']:+.3f}"
    )
    print(
        f"fell {s['fell_fraction']:.1%}   >= 0.07: {s['at_or_above_0.07']} "
        f"({s['fraction_at_or_above_0.07']:.2%})   >= 0.1: {s['at_or_above_0.1']} "
        f"({s['fraction_at_or_above_0.1']:.2%})   diverged {s['diverged']}"
    )
    print(
        f"of the {len(walkers)} sets >= 0.07, {sum(w['walking'] for w in walkers)} walk "
        f"(feet alternately leave the floor); {s['walking_at_or_above_0.1']} of them reach 0.1"
    )
    if best is not None:
        vals = ",".join(f"{v:.4f}" for v in x[best["index"]])
        print(f"best walker: reward {best['reward']:+.3f}  --params {vals}")
        if args.render_best:
            from mjxcpg.render import RenderError, render_walk

            try:
                tr = ev.trace(x[best["index"]])
                path = render_walk(ev.model, tr.qpos, out / "best_walk.gif")
                render_walk(ev.model, tr.qpos[:300], out / "best_walk_strip.png", fps=5)
                print(f"wrote {path}")
            except RenderError as err:
                print(f"render skipped: {err}")
    print(f"wrote {out / 'sweep.json'}")
    return 0
