"""Random search over the unit cube: the report's baseline (Bergstra & Bengio, 2012).

Uniform samples by default. With `sobol=True` the points are a scrambled Sobol' sequence
(Owen scrambling, scipy.stats.qmc.Sobol) seeded from the init key; batches continue one
sequence, so batch i holds points [i*b, (i+1)*b) of it whatever the batch size b is.
"""

from __future__ import annotations

import warnings
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from scipy.stats import qmc

from mjxcpg.algorithms.base import Algorithm, seed_from_key


@struct.dataclass
class State:
    asked: jax.Array  # points handed out so far
    seed: jax.Array  # the Sobol scrambling seed (unused for uniform sampling)


class RandomSearch(Algorithm):
    """Uniform (or scrambled-Sobol) random search in batches of `batch_size`."""

    name = "random"

    def __init__(self, dim: int, batch_size: int = 50, sobol: bool = False):
        super().__init__(dim)
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        self.batch_size = int(batch_size)
        self.sobol = bool(sobol)

    @property
    def options(self) -> dict[str, Any]:
        return {"batch_size": self.batch_size, "sobol": self.sobol}

    def init(self, key: jax.Array) -> State:
        return State(asked=jnp.asarray(0), seed=jnp.asarray(seed_from_key(key)))

    def ask(self, key: jax.Array, state: State) -> tuple[np.ndarray, State]:
        n = self.batch_size
        if self.sobol:
            sampler = qmc.Sobol(self.dim, scramble=True, seed=int(state.seed))
            if int(state.asked) > 0:  # scipy's fast_forward(0) underflows
                sampler.fast_forward(int(state.asked))
            with warnings.catch_warnings():
                # Balance needs powers of two; a continued sequence is still low-discrepancy.
                warnings.simplefilter("ignore", UserWarning)
                U = sampler.random(n)
        else:
            U = np.asarray(jax.random.uniform(key, (n, self.dim)), dtype=np.float64)
        return U, state.replace(asked=state.asked + n)

    def tell(self, key: jax.Array, state: State, U, reward) -> State:
        return state


class SobolSearch(RandomSearch):
    """Random search on a scrambled Sobol' sequence (`RandomSearch(sobol=True)`)."""

    name = "sobol"

    def __init__(self, dim: int, batch_size: int = 64, sobol: bool = True):
        super().__init__(dim, batch_size=batch_size, sobol=sobol)
