"""The ask/tell protocol every search algorithm implements, evosax-style.

All algorithms search the unit cube [0, 1]^d and *maximise* reward; only `SearchSpace` knows
physical units. Keys come first in every signature, state is a PyTree
(`flax.struct.dataclass`) updated with `.replace`, sizes are plain Python attributes:

    state = algo.init(key)
    U, state = algo.ask(key, state)          # U: (n, d) in [0, 1]^d, n is the algorithm's business
    state = algo.tell(key, state, U, reward)  # reward: (n,), finite (the loop sanitises NaN)

`ask` and `tell` are plain Python that call jitted kernels, so an algorithm may branch on sizes
(BO's initial design, the GA's first generation) without retracing.

evosax minimises; the sign flip from reward to fitness lives here, in `to_fitness`, and nowhere
else in the package.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

PyTree = Any


def to_fitness(reward: Float[Array, " n"]) -> Float[Array, " n"]:
    """Fitness for evosax (which minimises) from reward (which we maximise): the one sign flip."""
    return -jnp.asarray(reward)


def reflect(x: Float[Array, ...]) -> Float[Array, ...]:
    """Fold any real array into [0, 1] by mirror reflection at the faces (a triangle wave)."""
    y = jnp.mod(x, 2.0)
    return jnp.where(y > 1.0, 2.0 - y, y)


def seed_from_key(key: jax.Array) -> int:
    """A Python int seed (for numpy/scipy samplers) drawn deterministically from a JAX key."""
    return int(jax.random.randint(key, (), 0, np.iinfo(np.int32).max))


class Algorithm(abc.ABC):
    """Base class: an ask/tell optimiser over the unit cube that maximises reward."""

    name: ClassVar[str]

    def __init__(self, dim: int):
        if not isinstance(dim, int) or dim < 1:
            raise ValueError(f"dim must be a positive int, got {dim!r}")
        self.dim = dim

    @property
    @abc.abstractmethod
    def options(self) -> dict[str, Any]:
        """The constructor options (JSON-serialisable) that, with `dim`, rebuild this algorithm."""

    @property
    def min_budget(self) -> int:
        """The smallest budget that does not truncate the first batch the algorithm needs."""
        return 1

    @abc.abstractmethod
    def init(self, key: jax.Array) -> PyTree:
        """The initial state."""

    @abc.abstractmethod
    def ask(self, key: jax.Array, state: PyTree) -> tuple[Float[Array, "n d"], PyTree]:
        """The next batch to evaluate, in the unit cube, and the updated state."""

    @abc.abstractmethod
    def tell(
        self, key: jax.Array, state: PyTree, U: Float[Array, "n d"], reward: Float[Array, " n"]
    ) -> PyTree:
        """The state after learning the (finite) rewards of the batch `U` returned by `ask`."""

    def diagnostics(self, state: PyTree) -> dict[str, np.ndarray]:
        """Small figures about the batch just asked (the loop records them with the batch)."""
        return {}

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.options.items())
        return f"{type(self).__name__}(dim={self.dim}{', ' if opts else ''}{opts})"
