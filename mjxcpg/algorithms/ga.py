"""Genetic algorithm: evosax's SimpleGA (Such et al., 2017) on the unit cube, as the report's GA.

Population 30, as the report. Generation 0 is a uniform random population that is evaluated and
counted in the budget (`evolution.Evolution`, shared with CMA-ES); its `tell` seeds evosax with
its fitness (`SimpleGA.init(key, population, fitness, params)`). From then on evosax asks and tells.

Operators, set on purpose for a unit cube (evosax's defaults, mutation std 1.0 and crossover
rate 0, are for unbounded problems):
- mutation std 0.1: a uniform population's per-coordinate spread is 1/sqrt(12) ~ 0.29, so a
  0.1 step keeps a child in its parents' neighbourhood while still exploring; std 1.0 would
  scatter children over the whole cube, i.e. random search with extra steps.
- crossover rate 0.5: uniform crossover takes each coordinate from either elite parent with
  equal odds; the CPG's gains and biases act on different joints, so mixing good coordinates
  from two parents is useful.
- truncation selection: parents drawn uniformly from the best half (SimpleGA's elite ratio);
  SimpleGA keeps no elites, every generation is all offspring.

Bounds: a child is *reflected* into the cube (mirror at the faces, `base.reflect`), not clipped,
so mutations near a face are not piled onto it; the reflected child is what is evaluated and
what evosax stores (Lamarckian repair).

A generation cut short by the budget is evaluated and recorded but never told (see
`mjxcpg.search.loop`): selection never sees a partial population.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import optax
from evosax.algorithms import SimpleGA

from mjxcpg.algorithms.base import Options, check
from mjxcpg.algorithms.evolution import Evolution, State


@dataclasses.dataclass(frozen=True)
class GAOptions(Options):
    """The GA's options (defaults: the report's population, operators set for the cube)."""

    population_size: int = 30
    mutation_std: float = 0.1
    crossover_rate: float = 0.5

    def validate(self) -> None:
        check("population_size", self.population_size, self.population_size >= 2, "an int >= 2")
        check("mutation_std", self.mutation_std, self.mutation_std >= 0.0, ">= 0")
        check("crossover_rate", self.crossover_rate, 0.0 <= self.crossover_rate <= 1.0, "in [0, 1]")


class GA(Evolution):
    """evosax SimpleGA with a random, evaluated initial population and reflection at the cube."""

    name = "ga"
    Options = GAOptions
    lamarckian = True  # the reflected child is what evosax stores

    def __init__(self, dim: int, **options):
        super().__init__(dim, **options)
        c = self.config
        self._es = SimpleGA(
            population_size=c.population_size,
            solution=jnp.zeros(dim),
            std_schedule=optax.constant_schedule(c.mutation_std),
        )
        self._params = self._es.default_params.replace(crossover_rate=c.crossover_rate)

    def start(self, key: jax.Array, population: jax.Array, fitness: jax.Array):
        return self._es.init(key, population, fitness, self._params)

    def diagnostics(self, state: State) -> dict[str, np.ndarray]:
        if state.es is None:
            return {}
        return {
            "generation": np.asarray(state.generation),
            "best_fitness": np.asarray(state.es.best_fitness),
            "mutation_std": np.asarray(state.es.std),
        }
