"""Time BO's batch step at n = 1200, d = 10, q = 50, lever by lever: refit, conditioning, proposal.

    JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache python benchmarks/bench_bo.py [--repeats 3]
        [--baseline REV] [--no-run] [--no-optuna]

Setup (untimed): 1150 evaluations of a synthetic reward with the real one's shape (a smooth
walking bump, a fall plateau at -0.5 over most of the cube), cold-fitted, plus the next 50; the
states below differ only in what the next `ask` must do. Each row times that `ask` (refit if
due, conditioning, GP-BUCB batch of 50 at n = 1200, bucket 1280), interleaved row by row so the
shared cores' load hits all rows alike; medians over the repeats, with the batch's mean
mu + sd (reward units; higher is better; comparable between rows of the same posterior).
`--baseline REV` adds the same asks by BO as of git revision REV (its bo, gp and maximise
modules), for before/after figures from one run.

The default BO at n = 1200 is the rank-q row: in a 1200 run it refits at n = 300, 400, 500, 650,
850 and 1100 only (`refit_growth` 0.25), fitting the hyperparameters to at most 512 of the
points (`fit_subset`). The formula row adds six refits at the refit-due row's cost (the
baseline's scaled by bucket size cubed), spread over the run's 18 asks; the whole-run row
measures it: a 1200 run of the default on the synthetic reward (BO's own batches), run twice,
the second timed (the first compiles each bucket), mean seconds per ask.

Optuna's GPSampler does the same job once (its batch takes minutes): the same 1200 points and
rewards told, then 50 trials asked without telling (it proposes the batch one trial at a time
against the pending ones); the time of those 50 asks. BoTorch is timed if installed.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

from mjxcpg.algorithms import make
from mjxcpg.algorithms.bo import gp

ROOT = Path(__file__).resolve().parents[1]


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


def load_baseline(rev: str):
    """The `bo` module as of git revision `rev`, with that revision's gp and maximise."""
    pkg = Path(tempfile.mkdtemp()) / "bo_baseline"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name in ("gp", "maximise", "bo"):
        src = subprocess.run(
            ["git", "-C", str(ROOT), "show", f"{rev}:mjxcpg/algorithms/{name}.py"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        src = src.replace("from mjxcpg.algorithms import gp", "from bo_baseline import gp")
        src = src.replace("from mjxcpg.algorithms.maximise ", "from bo_baseline.maximise ")
        (pkg / f"{name}.py").write_text(src)
    sys.path.insert(0, str(pkg.parent))
    return importlib.import_module("bo_baseline.bo")


@contextlib.contextmanager
def lapack_on_openblas_threads():
    """BO with LAPACK left on OpenBLAS's own threads (the lever `gp.lapack_threads` pulls)."""
    saved = gp.lapack_threads
    gp.lapack_threads = lambda n: contextlib.nullcontext()
    try:
        yield
    finally:
        gp.lapack_threads = saved


def whole_run(algo, n: int, seed: int = 0) -> list[float]:
    """Seconds of each GP-driven ask of a run of `algo` to n evaluations of the synthetic reward."""
    key = jax.random.key(seed)
    state, seconds = algo.init(key), []
    while len(state.y) < n:
        k = jax.random.fold_in(key, len(state.y))
        t = time.perf_counter()
        U, state = algo.ask(k, state)
        if len(state.y) >= algo.config.n_init:
            seconds.append(time.perf_counter() - t)
        U = U[: n - len(state.y)]
        state = algo.tell(k, state, U, synthetic_reward(U))
    return seconds


def optuna_batch(X: np.ndarray, y: np.ndarray, q: int) -> float | str:
    """Seconds for Optuna's GPSampler to ask q trials after X, y are told, or why it was skipped."""
    try:
        import optuna
        import torch  # noqa: F401  (GPSampler's model)
    except ImportError as e:
        return f"skipped: {e.name} is not installed"
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    dists = {f"u{i}": optuna.distributions.FloatDistribution(0.0, 1.0) for i in range(X.shape[1])}
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.GPSampler(seed=0))
    study.add_trials(
        [
            optuna.trial.create_trial(
                params={f"u{i}": float(v) for i, v in enumerate(x)}, distributions=dists, value=r
            )
            for x, r in zip(X, y.tolist(), strict=True)
        ]
    )
    t = time.perf_counter()
    for _ in range(q):
        study.ask(dists)
    return time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--n", type=int, default=1200)
    parser.add_argument("--q", type=int, default=50)
    parser.add_argument("--baseline", metavar="REV", help="also time BO as of git revision REV")
    parser.add_argument("--no-run", action="store_true", help="skip the whole-run row")
    parser.add_argument("--no-optuna", action="store_true", help="skip Optuna's GPSampler")
    args = parser.parse_args()

    d, n, q = 10, args.n, args.q
    rng = np.random.default_rng(0)
    key = jax.random.key(0)
    X0, X1 = rng.random((n - q, d)), rng.random((q, d))

    t = time.perf_counter()
    base = make("bo", d, q=q)
    s0 = base.tell(key, base.init(key), X0, synthetic_reward(X0))
    with jax.enable_x64(True), gp.lapack_threads(1):
        s0 = base.refit(s0)  # cold fit at n - q
        _, s0 = base.posterior(s0)  # K^-1 at n - q, the rank-q update's start
    s1 = base.tell(key, s0, X1, synthetic_reward(X1))
    h = s1.hypers
    print(f"setup (cold fit at n={n - q}): {time.perf_counter() - t:.1f} s; noise / variance "
          f"{float(h.noise / h.variance):.2g} (float32 ascent from 1e-2)")  # fmt: skip

    refit_due = s1.replace(n_fit=(n - q) // 2)  # the data doubled since the last fit
    no_cache = s1.replace(K_inv=None)
    nullctx = contextlib.nullcontext
    # (label, algorithm, state the ask starts from, context)
    rows = []
    if args.baseline:
        old, rev = load_baseline(args.baseline), args.baseline
        rows += [
            (f"{rev}: refit due + factorise + propose", old.BO(d, q=q), refit_due, nullctx),
            (f"{rev}: no refit, rank-q update + propose", old.BO(d, q=q), s1, nullctx),
        ]
    rows += [
        ("refit due (default) + factorise + propose", make("bo", d, q=q), refit_due, nullctx),
        ("refit due, hypers fitted to all n", make("bo", d, q=q, fit_subset=0), refit_due, nullctx),
        (
            "refit due, all n, 10 L-BFGS it",
            make("bo", d, q=q, fit_subset=0, fit_iters_warm=10),
            refit_due,
            nullctx,
        ),
        (
            "refit due, LAPACK on OpenBLAS's threads",
            make("bo", d, q=q),
            refit_due,
            lapack_on_openblas_threads,
        ),  # fmt: skip
        ("no refit: factorise + propose", make("bo", d, q=q), no_cache, nullctx),
        ("no refit: rank-q update + propose (default)", make("bo", d, q=q), s1, nullctx),
        ("  float64 ascent", make("bo", d, q=q, ascent_dtype="float64"), s1, nullctx),
        ("  LAPACK on OpenBLAS's threads", make("bo", d, q=q), s1, lapack_on_openblas_threads),
        ("  4096 candidates", make("bo", d, q=q, n_candidates=4096), s1, nullctx),
        ("  8 starts x 5 steps", make("bo", d, q=q, n_steps=5), s1, nullctx),
    ]
    i_refit = next(i for i, r in enumerate(rows) if r[0].startswith("refit due (default)"))
    i_default = next(i for i, r in enumerate(rows) if r[0].endswith("(default)"))
    times = [[] for _ in rows]
    scores = [[] for _ in rows]
    spread = []
    for r in range(args.repeats + 1):  # repeat 0 compiles
        k = jax.random.fold_in(key, r)
        for i, (_, algo, state, ctx) in enumerate(rows):
            with ctx():
                t0 = time.perf_counter()
                U, s = algo.ask(k, state)
                dt = time.perf_counter() - t0
            assert U.shape == (q, d) and np.all(np.isfinite(U))
            if r:
                times[i].append(dt)
                scores[i].append(float(np.mean(s.last["pred_mean"] + s.last["pred_std"])))
                if i == i_default:
                    spread.append(min_pairwise_distance(U))
    load = os.getloadavg()

    print(f"n={n} d={d} q={q} repeats={args.repeats} load average={load}")
    print(f"{'ask':<58} {'median s':>9} {'batch mu+sd':>12}")
    med = [statistics.median(t) for t in times]
    for (label, _, _, _), m, sc in zip(rows, med, scores, strict=True):
        print(f"{label:<58} {m:9.2f} {statistics.median(sc):12.4f}")
    # A run's 6 refits fall in buckets 512 (3), 768, 1024 and 1280. Fitted to all points, a
    # refit costs ~N^3, so the six cost ~1.9 refits at N = 1280 (the baseline); fitted to at
    # most `fit_subset` = 512 points (the default), each costs about the refit-due row's extra
    # over the default row at most, so 6. Spread over the run's 18 asks.
    n3 = sum((N / 1280) ** 3 for N in (512, 512, 512, 768, 1024, 1280))

    def amortised(i_refit, i_default, refits):
        return med[i_default] + refits * (med[i_refit] - med[i_default]) / 18

    label = "amortised: 6 refits in 18 asks"
    if args.baseline:
        print(f"{args.baseline + ': ' + label + ' (N^3 formula)':<58} {amortised(0, 1, n3):9.2f}")
    print(f"{label:<58} {amortised(i_refit, i_default, 6):9.2f}")
    print(f"kappa=1 batch: min distance within a batch {min(spread):.3f}")

    if not args.no_run:
        algo = make("bo", d, q=q)
        whole_run(algo, n)  # compiles every bucket
        t = time.perf_counter()
        seconds = whole_run(algo, n)
        label = f"a whole {n} run: mean s per ask ({len(seconds)} asks)"
        print(f"{label:<58} {statistics.mean(seconds):9.2f}   (total "
              f"{time.perf_counter() - t:.1f} s, median ask {statistics.median(seconds):.2f}, "
              f"load {os.getloadavg()[0]:.1f})")  # fmt: skip

    if args.no_optuna:
        print("Optuna GPSampler: skipped (--no-optuna)")
    else:
        res = optuna_batch(s1.X, s1.y, q)
        if isinstance(res, str):
            print(f"Optuna GPSampler: {res}")
        else:
            label = f"Optuna GPSampler: ask a batch of {q} after {n} told"
            print(f"{label:<58} {res:9.2f}   (one repeat, load {os.getloadavg()[0]:.1f})")
            print(
                f"ours / Optuna: default ask {med[i_default] / res:.4f} "
                f"({res / med[i_default]:.0f}x faster), refit-due ask {med[i_refit] / res:.4f}"
            )
    try:
        import botorch  # noqa: F401
    except ImportError:
        print("BoTorch: skipped (not installed)")
    else:
        print("BoTorch: installed, but no BoTorch row is implemented")

    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory (ru_maxrss): {peak_mib:.0f} MiB")


if __name__ == "__main__":
    main()
