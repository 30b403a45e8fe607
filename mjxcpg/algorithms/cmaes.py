"""CMA-ES (Hansen & Ostermeier, 2001; Hansen, 2016, arXiv:1604.00772) via evosax, on the unit cube.

Same initial-design handling as the GA: generation 0 is a uniform random population of
`population_size` (30 by default), evaluated and counted in the budget. Its first `tell`
initialises CMA-ES with the mean at the weighted recombination of that population's best half
(CMA's own positive recombination weights), so the first distribution already leans towards
the better random points; evosax then asks and tells.

sigma_init = 0.25: Hansen's tutorial advises an initial step of about a quarter to a third of
the search interval when the optimum's location is unknown; with the mean near the centre,
mean +- 2 sigma spans the cube.

Bounds: CMA-ES samples genotypes in R^d; the point evaluated is the genotype reflected into the
cube (`base.reflect`, a piecewise-linear version of pycma's BoundTransform). evosax is told the
*unrepaired* genotypes with the fitness of their reflections, i.e. it optimises f(reflect(x)),
an ordinary function on R^d, so its covariance and step-size updates stay unbiased by repair.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from evosax.algorithms import CMA_ES
from flax import struct

from mjxcpg.algorithms.base import Algorithm, reflect, to_fitness


@struct.dataclass
class State:
    es: Any = None  # evosax CMA_ES state; None until generation 0 has been told
    genotypes: Any = None  # the last asked population before reflection, (pop, d)
    generation: int = struct.field(pytree_node=False, default=0)


@jax.jit
def _recombine(U: jax.Array, fitness: jax.Array, weights: jax.Array) -> jax.Array:
    """Weighted mean of the best points, best first (weights: CMA's positive weights)."""
    order = jnp.argsort(fitness)
    w = jnp.where(weights > 0, weights, 0.0)
    return (w / jnp.sum(w)) @ U[order]


class CMAES(Algorithm):
    """evosax CMA-ES with a random, evaluated initial population and reflection at the cube."""

    name = "cmaes"

    def __init__(self, dim: int, population_size: int = 30, sigma_init: float = 0.25):
        super().__init__(dim)
        if population_size < 2:
            raise ValueError(f"population_size must be >= 2, got {population_size}")
        self.population_size = int(population_size)
        self.sigma_init = float(sigma_init)
        self._es = CMA_ES(population_size=self.population_size, solution=jnp.zeros(dim))
        self._params = self._es.default_params.replace(std_init=jnp.asarray(self.sigma_init))

    @property
    def options(self) -> dict[str, Any]:
        return {"population_size": self.population_size, "sigma_init": self.sigma_init}

    @property
    def min_budget(self) -> int:
        return self.population_size

    def init(self, key: jax.Array) -> State:
        return State()

    def ask(self, key: jax.Array, state: State) -> tuple[np.ndarray, State]:
        if state.generation == 0:
            genotypes = jax.random.uniform(key, (self.population_size, self.dim))
            U = genotypes
        else:
            genotypes, es = self._es.ask(key, state.es, self._params)
            U = reflect(genotypes)
            state = state.replace(es=es)
        return np.asarray(U, dtype=np.float64), state.replace(genotypes=genotypes)

    def tell(self, key: jax.Array, state: State, U, reward) -> State:
        if np.shape(U) != state.genotypes.shape:
            raise ValueError(f"tell got U of shape {np.shape(U)}, asked {state.genotypes.shape}")
        fitness = to_fitness(jnp.asarray(reward, dtype=jnp.float32))
        if state.generation == 0:
            mean = _recombine(state.genotypes, fitness, self._params.weights)
            es = self._es.init(key, mean, self._params)
        else:
            es, _ = self._es.tell(key, state.genotypes, fitness, state.es, self._params)
        return state.replace(es=es, generation=state.generation + 1)

    def diagnostics(self, state: State) -> dict[str, np.ndarray]:
        if state.es is None:
            return {}
        return {
            "generation": np.asarray(state.generation),
            "sigma": np.asarray(state.es.std),
            "mean": np.asarray(reflect(state.es.mean)),
            "best_fitness": np.asarray(state.es.best_fitness),
        }
