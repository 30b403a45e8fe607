"""Batch Bayesian optimisation with a GPJax GP and GP-UCB / GP-BUCB (the report's BO).

Schedule (report §II.C): `n_init` = 300 uniform random evaluations first (one ask), then UCB
mu + kappa*sigma (Srinivas et al., 2010, GP-UCB) with kappa = 1 for 50 evaluations and kappa =
10 for 50, alternating (`kappa_schedule`). A batch never straddles a schedule phase.

Batches (Desautels, Krause & Burdick, 2014, GP-BUCB): the GP is refitted once per batch and q
points are then chosen one after another; each chosen point enters the posterior *variance* as
a pending observation (same noise model, mean unchanged: conditioning on a hallucinated
observation equal to the posterior mean changes nothing but the variance), so later points of
the batch are pushed away from earlier ones. q = 50 is one schedule phase; q = 1 is the report's
sequential loop.

Maximising the acquisition over the cube: score a scrambled Sobol' set (4096 points, plus 32
jittered copies of the best observed points) once per batch, keep the `pool_size` = 512 best,
and for each point of the batch run projected Adam ascent (jax.grad + optax, clipped to the
cube, cosine-decayed step 0.05 -> 0.005) from the `n_starts` best pool points under the current
pending set; the best point visited wins, so a point is never worse than its best start (a test
checks that it beats the best Sobol' point). 8 starts x 10 evaluations were chosen by
measurement: on a fitted 10-D GP they reach within ~2-3 % of the batch score of 16 starts x 100
steps at a tenth of the cost, and 16 starts gave no better batch than 8. The expensive term is
k(x, X) K^-1 k(X, x); its gradient 2 K^-1 k(X, x) reuses the forward product (`_quad`), so
each ascent step costs one (starts x N) by (N x N) product.

With kappa = 1 and a near-noiseless GP a batch may cluster tightly around the mean's maximum:
GP-BUCB only lowers sigma near pending points, and where mu dominates the next point still
lands close by. That is the method (it exploits), not a bug; kappa = 10 batches spread widely.

Second acquisition, `acquisition="level"` (registered as "bo-level"), for the report's real goal
of finding many parameter sets above a standard line tau (0.07 by default, reward units): the
straddle rule of Bryan et al. (2005), beta*sigma - |mu - tau| with beta = 1.96, which samples
where it is most uncertain whether a point is above the line (the level-set boundary, where new
qualified sets are found and the qualified region is mapped). It is increasing in sigma, so
GP-BUCB's variance-only pending update spreads a batch exactly as for UCB. (The probability of
exceeding the line, Phi((mu - tau)/sigma), is not used: wherever mu > tau it *grows* as pending
points shrink sigma, so a batch would collapse onto one point.)

float64 and shapes: see `gp.py`. Every GP computation here runs inside `jax.enable_x64(True)`
on data padded to a bucket, so `condition`, `fit` and `propose` compile once per bucket.
"""

from __future__ import annotations

import time
import warnings
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np
import optax
from flax import struct
from scipy.stats import qmc

from mjxcpg.algorithms import gp
from mjxcpg.algorithms.base import Algorithm, seed_from_key

ACQUISITIONS = ("ucb", "level")


def score(mu, sd, kappa, tau, acquisition: str):
    """Acquisition value from the posterior mean and std (standardised units)."""
    if acquisition == "ucb":
        return mu + kappa * sd
    if acquisition == "level":
        return kappa * sd - jnp.abs(mu - tau)
    raise ValueError(f"unknown acquisition {acquisition!r}; valid: {ACQUISITIONS}")


@jax.custom_vjp
def _quad(k: jax.Array, A: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Row-wise (k A k^T, k A) for a symmetric A; the gradient 2 k A reuses the product.

    The second output is for bookkeeping only: its cotangent is ignored.
    """
    kA = k @ A
    return jnp.sum(k * kA, -1), kA


def _quad_fwd(k, A):
    out = _quad(k, A)
    return out, out[1]


def _quad_bwd(kA, g):
    return 2.0 * g[0][:, None] * kA, None


_quad.defvjp(_quad_fwd, _quad_bwd)


@partial(
    jax.jit,
    static_argnames=("acquisition", "batch_size", "n_starts", "n_steps", "pool_size"),
)
def propose(
    post: gp.Posterior,
    candidates: jax.Array,
    kappa,
    tau,
    lr,
    *,
    acquisition: str,
    batch_size: int,
    n_starts: int,
    n_steps: int,
    pool_size: int,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """A GP-BUCB batch of `batch_size` points in the cube, and each point's score, mean and std.

    Point j maximises the acquisition under the posterior variance given the data and the
    pending points 0..j-1. The variance bookkeeping is the sequential (Gram-Schmidt) form of
    conditioning on pending points: with c0(x, p) = k(x, p) - k(x, X) K^-1 k(X, p) the
    covariance given the data and M = c0(P, P) + noise I, the pending set removes
    c0(x, P) M^-1 c0(P, x) from var(x); M's Cholesky factor grows by one row per point.
    """
    h = post.hypers
    q = batch_size
    N, d = post.X.shape

    # Score the candidate set once; keep the best `pool_size` as start points for the batch.
    Kc = gp.cross_cov(post, candidates)
    Bc = Kc @ post.K_inv
    mu_c = h.mean + Kc @ post.alpha
    var_c = h.variance - jnp.sum(Kc * Bc, -1)
    s_c = score(mu_c, jnp.sqrt(jnp.maximum(var_c, 0.0)), kappa, tau, acquisition)
    _, top = jax.lax.top_k(s_c, pool_size)
    pool, B_pool, mu_pool, var_pool0 = candidates[top], Bc[top], mu_c[top], var_c[top]

    def pending_reduction(c, R):
        """Variance removed by the pending points: c (s, q) data-conditioned covariances."""
        W = jsl.solve_triangular(R, c.T, lower=True)
        return jnp.sum(W * W, 0)

    def acq(x, pend):
        """Scores at x (s, d) given the pending set; aux: mean, std and k(x, X) K^-1."""
        P, U, R, chosen = pend
        kx = gp.cross_cov(post, x)
        mu = h.mean + kx @ post.alpha
        quad, kA = _quad(kx, post.K_inv)
        c = (gp.matern52(x, P, h.lengthscale, h.variance) - kx @ U) * chosen
        var = h.variance - quad - pending_reduction(c, R)
        sd = jnp.sqrt(jnp.maximum(var, 1e-12 * h.variance))
        return score(mu, sd, kappa, tau, acquisition), (mu, sd, jax.lax.stop_gradient(kA))

    # Adam with a cosine-decayed step (lr -> lr/10): long strides first, local refinement last.
    opt = optax.adam(optax.cosine_decay_schedule(lr, max(n_steps - 1, 1), alpha=0.1))

    def choose(carry, j):
        P, U, Cpp, Cpool, chosen = carry
        M = Cpp * (chosen[:, None] * chosen[None, :]) + jnp.diag(chosen * h.noise + 1.0 - chosen)
        R = jnp.linalg.cholesky(M)
        pend = (P, U, R, chosen)

        var_pool = var_pool0 - pending_reduction(Cpool * chosen, R)
        s_pool = score(mu_pool, jnp.sqrt(jnp.maximum(var_pool, 0.0)), kappa, tau, acquisition)
        _, idx = jax.lax.top_k(s_pool, n_starts)
        x0 = pool[idx]

        def evaluate(x):
            s, vjp, aux = jax.vjp(lambda x: acq(x, pend), x, has_aux=True)
            (g,) = vjp(jnp.ones_like(s))
            return s, jnp.nan_to_num(g), aux

        def step(_, st):
            # Evaluate at x (keeping the best point visited per start), then move uphill.
            x, o, best = st
            s, g, aux = evaluate(x)
            better = s > best[1]
            best = jax.tree.map(
                lambda new, old: jnp.where(better.reshape((-1,) + (1,) * (new.ndim - 1)), new, old),
                (x, s, *aux),
                best,
            )
            upd, o = opt.update(-g, o, x)
            return jnp.clip(x + upd, 0.0, 1.0), o, best

        # The first evaluation scores the starts; each of the n_steps - 1 others follows a step.
        s0, g0, aux0 = evaluate(x0)
        upd, o = opt.update(-g0, opt.init(x0), x0)
        x = jnp.clip(x0 + upd, 0.0, 1.0)
        _, _, (xb, sb, mub, sdb, kAb) = jax.lax.fori_loop(1, n_steps, step, (x, o, (x0, s0, *aux0)))
        b = jnp.argmax(sb)
        p = xb[b]

        # p becomes pending: its data-conditioned covariance with everything we track.
        kp = gp.cross_cov(post, p[None])[0]
        U = U.at[:, j].set(kAb[b])  # K^-1 k(X, p)
        P = P.at[j].set(p)
        cP = gp.matern52(P, p[None], h.lengthscale, h.variance)[:, 0] - U.T @ kp
        Cpp = Cpp.at[:, j].set(cP).at[j, :].set(cP)
        Cpool = Cpool.at[:, j].set(
            gp.matern52(pool, p[None], h.lengthscale, h.variance)[:, 0] - B_pool @ kp
        )
        chosen = chosen.at[j].set(1.0)
        return (P, U, Cpp, Cpool, chosen), (p, sb[b], mub[b], sdb[b], s0.max())

    dt = post.X.dtype
    carry = (
        jnp.zeros((q, d), dt),
        jnp.zeros((N, q), dt),
        jnp.zeros((q, q), dt),
        jnp.zeros((pool_size, q), dt),
        jnp.zeros((q,), dt),
    )
    _, (X_new, s_new, mu_new, sd_new, s_start) = jax.lax.scan(choose, carry, jnp.arange(q))
    return X_new, {"score": s_new, "mu": mu_new, "sd": sd_new, "start_score": s_start}


@struct.dataclass
class State:
    X: np.ndarray  # (n, d) told points
    y: np.ndarray  # (n,) told rewards (finite)
    hypers: Any = None  # gp.Hypers of the last fit; None before the first
    nll: np.ndarray = struct.field(default_factory=lambda: np.asarray(np.nan))
    fit_seconds: np.ndarray = struct.field(default_factory=lambda: np.asarray(np.nan))
    last: Any = None  # dict of the last proposal's figures (kappa, predictions, timing)


class BO(Algorithm):
    """GP-UCB Bayesian optimisation with the report's schedule and GP-BUCB batches."""

    name = "bo"
    default_acquisition = "ucb"

    def __init__(
        self,
        dim: int,
        n_init: int = 300,
        q: int = 50,
        kappa_schedule: tuple[tuple[float, int], ...] = ((1.0, 50), (10.0, 50)),
        acquisition: str | None = None,
        line: float = 0.07,
        beta: float = 1.96,
        n_candidates: int = 4096,
        n_best: int = 32,
        pool_size: int = 512,
        n_starts: int = 8,
        n_steps: int = 10,
        ascent_lr: float = 0.05,
        local_std: float = 0.02,
        fit_iters_cold: int = 100,
        fit_iters_warm: int = 10,
        bucket: int = 256,
    ):
        super().__init__(dim)
        acquisition = acquisition or self.default_acquisition
        if acquisition not in ACQUISITIONS:
            raise ValueError(f"unknown acquisition {acquisition!r}; valid: {ACQUISITIONS}")
        if n_init < 2 or q < 1:
            raise ValueError(f"need n_init >= 2 and q >= 1, got n_init={n_init}, q={q}")
        schedule = tuple((float(k), int(n)) for k, n in kappa_schedule)
        if not schedule or any(n < 1 for _, n in schedule):
            raise ValueError(f"kappa_schedule needs phases of >= 1 evaluation, got {schedule}")
        self.n_init, self.q = int(n_init), int(q)
        self.kappa_schedule = schedule
        self.acquisition = acquisition
        self.line, self.beta = float(line), float(beta)
        self.n_candidates, self.n_best = int(n_candidates), int(n_best)
        self.pool_size = min(int(pool_size), self.n_candidates + self.n_best)
        self.n_starts = min(int(n_starts), self.pool_size)
        self.n_steps, self.ascent_lr = int(n_steps), float(ascent_lr)
        self.local_std = float(local_std)
        self.fit_iters_cold, self.fit_iters_warm = int(fit_iters_cold), int(fit_iters_warm)
        self.bucket = int(bucket)

    @property
    def options(self) -> dict[str, Any]:
        return {
            "n_init": self.n_init,
            "q": self.q,
            "kappa_schedule": [list(p) for p in self.kappa_schedule],
            "acquisition": self.acquisition,
            "line": self.line,
            "beta": self.beta,
            "n_candidates": self.n_candidates,
            "n_best": self.n_best,
            "pool_size": self.pool_size,
            "n_starts": self.n_starts,
            "n_steps": self.n_steps,
            "ascent_lr": self.ascent_lr,
            "local_std": self.local_std,
            "fit_iters_cold": self.fit_iters_cold,
            "fit_iters_warm": self.fit_iters_warm,
            "bucket": self.bucket,
        }

    @property
    def min_budget(self) -> int:
        return self.n_init

    def phase(self, n_told: int) -> tuple[float, int]:
        """(kappa, evaluations left in its phase) for the next batch after n_told evaluations."""
        if self.acquisition == "level":
            return self.beta, self.q
        pos = (n_told - self.n_init) % sum(n for _, n in self.kappa_schedule)
        for kappa, n in self.kappa_schedule:
            if pos < n:
                return kappa, n - pos
            pos -= n
        raise AssertionError("unreachable")

    def init(self, key: jax.Array) -> State:
        return State(X=np.zeros((0, self.dim)), y=np.zeros(0))

    def _padded(self, state: State):
        N = gp.bucket_size(len(state.y), self.bucket)
        Xp, yp, mask = gp.pad(state.X, state.y, N)
        ys, y_mean, y_std = gp.standardise(jnp.asarray(yp), jnp.asarray(mask))
        return Xp, ys, mask, float(y_mean), float(y_std)

    def candidates(self, key: jax.Array, state: State) -> np.ndarray:
        """A fresh scrambled Sobol' set plus jittered copies of the best observed points.

        The copies are jittered (std `local_std`) because an observed point itself has
        sigma ~ 0: started there, the ascent's first step can overshoot and the start would win,
        re-proposing a point whose (deterministic) reward is already known.
        """
        seed = seed_from_key(key)
        sobol = qmc.Sobol(self.dim, scramble=True, seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # n not a power of two
            S = sobol.random(self.n_candidates)
        order = np.argsort(-state.y, kind="stable")
        best = state.X[order[np.arange(self.n_best) % len(order)]]
        noise = np.random.default_rng(seed).normal(scale=self.local_std, size=best.shape)
        return np.concatenate([S, np.clip(best + noise, 0.0, 1.0)])

    def ask(self, key: jax.Array, state: State) -> tuple[np.ndarray, State]:
        n = len(state.y)
        with jax.enable_x64(True):
            if n < self.n_init:
                U = jax.random.uniform(key, (self.n_init - n, self.dim), dtype=jnp.float64)
                return np.asarray(U), state.replace(last={"kappa": np.asarray(np.nan)})
            t0 = time.perf_counter()
            kappa, left = self.phase(n)
            Xp, ys, mask, y_mean, y_std = self._padded(state)
            post = gp.condition(state.hypers, Xp, ys, mask)
            U, info = propose(
                post,
                jnp.asarray(self.candidates(key, state)),
                kappa,
                (self.line - y_mean) / y_std,
                self.ascent_lr,
                acquisition=self.acquisition,
                batch_size=min(self.q, left),
                n_starts=self.n_starts,
                n_steps=self.n_steps,
                pool_size=self.pool_size,
            )
            U = np.clip(np.asarray(U), 0.0, 1.0)
            last = {
                "kappa": np.asarray(kappa),
                "pred_mean": y_mean + y_std * np.asarray(info["mu"]),
                "pred_std": y_std * np.asarray(info["sd"]),
                "bucket": np.asarray(len(mask)),
                "propose_seconds": np.asarray(time.perf_counter() - t0),
            }
        return U, state.replace(last=last)

    def tell(self, key: jax.Array, state: State, U, reward) -> State:
        U = np.asarray(U, dtype=np.float64).reshape(-1, self.dim)
        reward = np.asarray(reward, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(reward)):
            raise ValueError("BO.tell got non-finite rewards; the search loop must sanitise them")
        state = state.replace(X=np.concatenate([state.X, U]), y=np.concatenate([state.y, reward]))
        if len(state.y) < self.n_init:
            return state
        t0 = time.perf_counter()
        with jax.enable_x64(True):
            Xp, ys, mask, _, _ = self._padded(state)
            cold = state.hypers is None
            h0 = gp.Hypers.default(self.dim) if cold else state.hypers
            iters = self.fit_iters_cold if cold else self.fit_iters_warm
            h, nll = gp.fit(h0, Xp, ys, mask, iters)
            h = jax.tree.map(np.asarray, h)
        return state.replace(
            hypers=h, nll=np.asarray(nll), fit_seconds=np.asarray(time.perf_counter() - t0)
        )

    def diagnostics(self, state: State) -> dict[str, np.ndarray]:
        out = dict(state.last or {})
        if state.hypers is not None:
            out |= {
                "lengthscale": state.hypers.lengthscale,
                "signal_variance": state.hypers.variance,
                "noise_variance": state.hypers.noise,
                "gp_mean": state.hypers.mean,
                "nll": state.nll,
                "fit_seconds": state.fit_seconds,
            }
        return out


class BOLevel(BO):
    """BO with the straddle level-set acquisition around the standard line (`line`)."""

    name = "bo-level"
    default_acquisition = "level"
