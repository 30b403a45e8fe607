"""CMA-ES (Hansen & Ostermeier, 2001; Hansen, 2016, arXiv:1604.00772) via evosax, on the unit cube.

Same initial-design handling as the GA (`evolution.Evolution`): generation 0 is a uniform random
population of `population_size` (30 by default), evaluated and counted in the budget. Its `tell`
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

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from evosax.algorithms import CMA_ES

from mjxcpg.algorithms.base import Options, check, reflect
from mjxcpg.algorithms.evolution import Evolution, State


@dataclasses.dataclass(frozen=True)
class CMAESOptions(Options):
    """CMA-ES's options: population and the initial step size in the cube."""

    population_size: int = 30
    sigma_init: float = 0.25

    def validate(self) -> None:
        check("population_size", self.population_size, self.population_size >= 2, "an int >= 2")
        check("sigma_init", self.sigma_init, self.sigma_init > 0.0, "> 0")


@jax.jit
def _recombine(U: jax.Array, fitness: jax.Array, weights: jax.Array) -> jax.Array:
    """Weighted mean of the best points, best first (weights: CMA's positive weights)."""
    order = jnp.argsort(fitness)
    w = jnp.where(weights > 0, weights, 0.0)
    return (w / jnp.sum(w)) @ U[order]


class CMAES(Evolution):
    """evosax CMA-ES with a random, evaluated initial population and reflection at the cube."""

    name = "cmaes"
    Options = CMAESOptions
    lamarckian = False  # told the genotypes: f(reflect(x)) is an ordinary function on R^d

    def __init__(self, dim: int, **options):
        super().__init__(dim, **options)
        c = self.config
        self._es = CMA_ES(population_size=c.population_size, solution=jnp.zeros(dim))
        self._params = self._es.default_params.replace(std_init=jnp.asarray(c.sigma_init))

    def start(self, key: jax.Array, population: jax.Array, fitness: jax.Array):
        mean = _recombine(population, fitness, self._params.weights)
        return self._es.init(key, mean, self._params)

    def diagnostics(self, state: State) -> dict[str, np.ndarray]:
        if state.es is None:
            return {}
        return {
            "generation": np.asarray(state.generation),
            "sigma": np.asarray(state.es.std),
            "mean": np.asarray(reflect(state.es.mean)),
            "best_fitness": np.asarray(state.es.best_fitness),
        }
