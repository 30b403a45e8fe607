"""Genetic algorithm: evosax's SimpleGA (Such et al., 2017) on the unit cube, as the report's GA.

Population 30, as the report. Generation 0 is a uniform random population that is evaluated and
counted in the budget: the first `ask` returns it and the first `tell` seeds evosax with its
fitness (`SimpleGA.init(key, population, fitness, params)`). From then on evosax asks and tells.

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
`mjxcpg.search`): selection never sees a partial population.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax
from evosax.algorithms import SimpleGA
from flax import struct

from mjxcpg.algorithms.base import Algorithm, reflect, to_fitness


@struct.dataclass
class State:
    es: Any = None  # evosax SimpleGA state; None until generation 0 has been told
    generation: int = struct.field(pytree_node=False, default=0)


class GA(Algorithm):
    """evosax SimpleGA with a random, evaluated initial population and reflection at the cube."""

    name = "ga"

    def __init__(
        self,
        dim: int,
        population_size: int = 30,
        mutation_std: float = 0.1,
        crossover_rate: float = 0.5,
    ):
        super().__init__(dim)
        if population_size < 2:
            raise ValueError(f"population_size must be >= 2, got {population_size}")
        self.population_size = int(population_size)
        self.mutation_std = float(mutation_std)
        self.crossover_rate = float(crossover_rate)
        self._es = SimpleGA(
            population_size=self.population_size,
            solution=jnp.zeros(dim),
            std_schedule=optax.constant_schedule(self.mutation_std),
        )
        self._params = self._es.default_params.replace(crossover_rate=self.crossover_rate)

    @property
    def options(self) -> dict[str, Any]:
        return {
            "population_size": self.population_size,
            "mutation_std": self.mutation_std,
            "crossover_rate": self.crossover_rate,
        }

    @property
    def min_budget(self) -> int:
        return self.population_size

    def init(self, key: jax.Array) -> State:
        return State()

    def ask(self, key: jax.Array, state: State) -> tuple[np.ndarray, State]:
        if state.generation == 0:
            U = jax.random.uniform(key, (self.population_size, self.dim))
        else:
            population, es = self._es.ask(key, state.es, self._params)
            U = reflect(population)
            state = state.replace(es=es)
        return np.asarray(U, dtype=np.float64), state

    def tell(self, key: jax.Array, state: State, U, reward) -> State:
        U = jnp.asarray(U, dtype=jnp.float32)
        fitness = to_fitness(jnp.asarray(reward, dtype=jnp.float32))
        if state.generation == 0:
            es = self._es.init(key, U, fitness, self._params)
        else:
            es, _ = self._es.tell(key, U, fitness, state.es, self._params)
        return state.replace(es=es, generation=state.generation + 1)

    def diagnostics(self, state: State) -> dict[str, np.ndarray]:
        if state.es is None:
            return {}
        return {
            "generation": np.asarray(state.generation),
            "best_fitness": np.asarray(state.es.best_fitness),
            "mutation_std": np.asarray(state.es.std),
        }
