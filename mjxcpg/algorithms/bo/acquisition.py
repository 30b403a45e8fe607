"""BO's acquisition functions of the posterior mean and standard deviation (standardised units).

- `ucb`: GP-UCB, mu + kappa * sigma (Srinivas et al., 2010), kappa from the schedule.
- `level`: the straddle rule of Bryan et al. (2005), beta * sigma - |mu - tau|, which samples
  where it is most uncertain whether a point is above the line tau (the level-set boundary,
  where new qualified sets are found). It is increasing in sigma, so GP-BUCB's variance-only
  pending update spreads a batch exactly as for UCB. (The probability of exceeding the line,
  Phi((mu - tau) / sigma), is not offered: wherever mu > tau it *grows* as pending points
  shrink sigma, so a batch would collapse onto one point.)
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

ACQUISITIONS = ("ucb", "level")


def score(
    mu: Float[Array, " m"], sd: Float[Array, " m"], kappa, tau, acquisition: str
) -> Float[Array, " m"]:
    """Acquisition value from the posterior mean and std (standardised units)."""
    if acquisition == "ucb":
        return mu + kappa * sd
    if acquisition == "level":
        return kappa * sd - jnp.abs(mu - tau)
    raise ValueError(f"unknown acquisition {acquisition!r}; valid: {ACQUISITIONS}")
