"""Time BO's batch step at n = 1200, d = 10, q = 50, lever by lever: refit, conditioning, proposal.

    JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache python benchmarks/bench_bo.py [--repeats 5]

Setup (untimed): 1150 evaluations of a synthetic reward with the real one's shape (a smooth
walking bump, a fall plateau at -0.5 over most of the cube), cold-fitted, plus the next 50; the
states below differ only in what the next `ask` must do. Each row times that `ask` (refit if
due, conditioning, GP-BUCB batch of 50 at n = 1200, bucket 1280), interleaved row by row so the
shared cores' load hits all rows alike; medians over the repeats, with the mean acquisition
score of the batch (higher is better; comparable between rows of the same posterior).
The default BO at n = 1200 is the rank-q row with 1024 candidates: in a 1200 run it refits at
n = 300, 400, 500, 650, 850 and 1100 only (`refit_growth` 0.25); the amortised row adds those
six refits, scaled by bucket size cubed, spread over the run's 18 asks.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

import jax
import numpy as np

from mjxcpg.algorithms import make


def synthetic_reward(U: np.ndarray) -> np.ndarray:
    """Reward-like on [0,1]^d: falls (-0.5 - ...) outside a tilted slab, a walking bump inside."""
    c = np.full(U.shape[1], 0.6)
    walk = 0.25 * np.exp(-np.sum((U - c) ** 2, 1) / 0.3) - 0.05
    slab = np.abs(U[:, 6] + U[:, 7] + U[:, 8] - 1.5) < 0.35
    fall = -0.5 - 0.1 * U[:, 0]
    return np.where(slab, walk, fall)


def min_pairwise_distance(X: np.ndarray) -> float:
    """The smallest distance between two points of a batch (GP-BUCB should keep it > 0)."""
    D = np.sqrt(((X[:, None] - X[None]) ** 2).sum(-1))
    return float(D[np.triu_indices(len(X), 1)].min())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--n", type=int, default=1200)
    parser.add_argument("--q", type=int, default=50)
    args = parser.parse_args()

    d, n, q = 10, args.n, args.q
    rng = np.random.default_rng(0)
    key = jax.random.key(0)
    X0, X1 = rng.random((n - q, d)), rng.random((q, d))

    t = time.perf_counter()
    base = make("bo", d, q=q, fit_iters_cold=50)
    s0 = base.tell(key, base.init(key), X0, synthetic_reward(X0))
    with jax.enable_x64(True):
        s0 = base.refit(s0)  # cold fit at n - q
        _, s0 = base.posterior(s0)  # K^-1 at n - q, the rank-q update's start
    s1 = base.tell(key, s0, X1, synthetic_reward(X1))
    print(f"setup (cold fit at n={n - q}): {time.perf_counter() - t:.1f} s")

    refit_due = s1.replace(n_fit=(n - q) // 2)  # the data doubled since the last fit
    no_cache = s1.replace(K_inv=None)
    # (label, algorithm options, state the ask starts from)
    c4096 = {"n_candidates": 4096}
    rows = [
        ("old batch: refit 10 L-BFGS it + factorise + propose 4096", c4096, refit_due),
        ("refit 5 L-BFGS it + factorise + propose 4096", c4096 | {"fit_iters_warm": 5}, refit_due),
        ("no refit: factorise + propose 4096", c4096, no_cache),
        ("no refit: rank-q update + propose 4096", c4096, s1),
        ("no refit: rank-q update + propose 1024 (default)", {}, s1),
        ("no refit: rank-q update + propose 1024, 8 starts x 5 steps", {"n_steps": 5}, s1),
        ("refit due (10 L-BFGS it) + factorise + propose 1024", {}, refit_due),
    ]
    algos = [make("bo", d, q=q, fit_iters_cold=50, **opts) for _, opts, _ in rows]
    times = [[] for _ in rows]
    scores = [[] for _ in rows]
    spread = []
    for r in range(args.repeats + 1):  # repeat 0 compiles
        k = jax.random.fold_in(key, r)
        for i, (algo, (_, _, state)) in enumerate(zip(algos, rows, strict=True)):
            t0 = time.perf_counter()
            U, s = algo.ask(k, state)
            dt = time.perf_counter() - t0
            assert U.shape == (q, d) and np.all(np.isfinite(U))
            if r:
                times[i].append(dt)
                scores[i].append(float(np.mean(s.last["pred_mean"] + s.last["pred_std"])))
                if i == 4:
                    spread.append(min_pairwise_distance(U))

    print(f"n={n} d={d} q={q} repeats={args.repeats} load average={os.getloadavg()}")
    print(f"{'lever':<58} {'median s':>9} {'batch mu+sd':>12}")
    med = [statistics.median(t) for t in times]
    for (label, _, _), m, sc in zip(rows, med, scores, strict=True):
        print(f"{label:<58} {m:9.2f} {statistics.median(sc):12.4f}")
    # A run's 6 refits fall in buckets 512 (3), 768, 1024 and 1280; a refit costs ~N^3, so all
    # six together cost ~1.9 refits at N = 1280, spread over 18 asks.
    refit_cost = med[6] - med[4]
    n3 = sum((N / 1280) ** 3 for N in (512, 512, 512, 768, 1024, 1280))
    amortised = med[4] + n3 * refit_cost / 18
    print(f"{'default, amortised over a 1200 run (6 refits in 18 asks)':<58} {amortised:9.2f}")
    print(f"kappa=1 batch: min distance within a batch {min(spread):.3f}")
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory (ru_maxrss): {peak_mib:.0f} MiB")


if __name__ == "__main__":
    main()
