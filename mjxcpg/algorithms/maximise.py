"""Maximising the acquisition over the cube for a GP-BUCB batch (Desautels et al., 2014).

`propose` chooses q points one after another; each chosen point enters the posterior *variance*
as a pending observation (same noise model, mean unchanged: conditioning on a hallucinated
observation equal to the posterior mean changes nothing but the variance), so later points of
the batch are pushed away from earlier ones.

Per batch, a candidate set (scrambled Sobol' plus jittered best points, built by the caller) is
scored once and its `pool_size` best kept; for each point of the batch, projected Adam ascent
(jax.grad + optax, clipped to the cube, cosine-decayed step lr -> lr/10) runs from the
`n_starts` best pool points under the current pending set, and the best point visited wins, so a
point is never worse than its best start. 8 starts x 10 evaluations were chosen by measurement:
on a fitted 10-D GP they reach within ~2-3 % of the batch score of 16 starts x 100 steps at a
tenth of the cost, and 16 starts gave no better batch than 8. The expensive term is
k(x, X) K^-1 k(X, x); its gradient 2 K^-1 k(X, x) reuses the forward product (`_quad`), so each
ascent step costs one (starts x N) by (N x N) product.

With kappa = 1 and a near-noiseless GP a batch may cluster tightly around the mean's maximum:
GP-BUCB only lowers sigma near pending points, and where mu dominates the next point still lands
close by. That is the method (it exploits), not a bug; kappa = 10 batches spread widely.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import optax

from mjxcpg.algorithms import gp
from mjxcpg.algorithms.acquisition import score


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
