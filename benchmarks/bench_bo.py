"""Time BO's batch step at n = 1200, d = 10, q = 50: warm-started GP refit and GP-BUCB proposal.

    JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache python benchmarks/bench_bo.py [--repeats 5]

Setup (untimed): a BO state holding 1150 evaluations of a synthetic reward with the real one's
shape (a smooth walking bump, a fall plateau at -0.5 over most of the cube), cold-fitted; the
first proposal compiles the n in (1024, 1280] bucket. Each repeat then times, from that state:
`tell` of 50 new evaluations (append + warm-started L-BFGS refit at n = 1200) and `ask` (GP-BUCB
batch of 50 at n = 1200). Prints medians, the load average (the 2 cores are shared), and peak
memory. For scale: Optuna GPSampler ~38-41 s and BoTorch ~39 s for the same job here.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

import jax
import numpy as np

from mjxcpg.algorithms import gp, make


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
    bo = make("bo", d, q=q)
    key = jax.random.key(0)

    t = time.perf_counter()
    state = bo.init(key)
    X0 = rng.random((n - q, d))
    state = bo.tell(key, state, X0, synthetic_reward(X0))  # cold fit at n - q
    U, _ = bo.ask(key, state)  # compiles condition/propose for the bucket
    print(f"setup (cold fit at n={n - q}, compiles): {time.perf_counter() - t:.1f} s")
    print(f"bucket: n={n} is padded to {gp.bucket_size(n, bo.bucket)}")

    fits, proposes, spreads, to_data, nlls = [], [], [], [], []
    for r in range(args.repeats + 1):
        k = jax.random.fold_in(key, r)
        X1 = rng.random((q, d))
        t0 = time.perf_counter()
        s1 = bo.tell(k, state, X1, synthetic_reward(X1))  # warm refit at n
        t1 = time.perf_counter()
        U, s1 = bo.ask(k, s1)  # GP-BUCB batch at n
        t2 = time.perf_counter()
        assert U.shape == (q, d) and np.all(np.isfinite(U))
        if r == 0:
            continue  # warm-up: the first refit at this bucket may still compile
        fits.append(t1 - t0)
        proposes.append(t2 - t1)
        spreads.append(min_pairwise_distance(U))
        to_data.append(float(np.sqrt(((U[:, None] - s1.X[None]) ** 2).sum(-1)).min()))
        nlls.append(float(s1.nll))

    # How close is a 10-iteration warm refit to a long one?
    with jax.enable_x64(True):
        Xp, ys, mask, _, _ = bo._padded(s1)
        _, nll_long = gp.fit(s1.hypers, Xp, ys, mask, 200)

    fit_med, prop_med = statistics.median(fits), statistics.median(proposes)
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"n={n} d={d} q={q} repeats={args.repeats} load average={os.getloadavg()}")
    print(f"  refit (warm, {bo.fit_iters_warm} L-BFGS iters): median {fit_med:.2f} s  {fits}")
    print(
        f"  propose (GP-BUCB, {bo.n_starts} starts x {bo.n_steps} steps): median {prop_med:.2f} s"
    )
    print(f"  propose all: {[round(p, 2) for p in proposes]}")
    print(f"  total per batch: median {statistics.median(np.add(fits, proposes)):.2f} s")
    print(
        f"  NLL after warm refit {nlls[-1]:.2f}; after 200 more L-BFGS iters {float(nll_long):.2f}"
    )
    kappa = float(s1.last["kappa"])
    print(f"  kappa={kappa:g} batches: min distance within a batch {min(spreads):.3f}", end="")
    print(f", from the batch to the data {min(to_data):.3f}")
    print(f"  peak memory (ru_maxrss): {peak_mib:.0f} MiB")


if __name__ == "__main__":
    main()
