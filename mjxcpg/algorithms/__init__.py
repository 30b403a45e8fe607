"""Search algorithms over the unit cube behind one ask/tell protocol, and their registry.

`ALGORITHMS` maps a name to a class; the CLI and the tests read it. `make(name, dim, **options)`
builds one; each class's options are one frozen dataclass (`cls.Options`), and a bad option
raises `OptionError` (a ValueError) naming it and its value. Every algorithm maximises reward
over [0, 1]^d (see `base.Algorithm`).

The Optuna peers (`optuna-tpe`, `optuna-cmaes`, `optuna-gp`, in `peers`) are always registered;
building one without the optional extra 'peers' installed raises `peers.MissingExtra` (a
UsageError) with the install command.

The `algorithms` layer may import `mjxcpg.errors`, `mjxcpg.validate` and `runtime`; it knows
nothing of the walk (every algorithm sees only the unit cube and rewards).
"""

from __future__ import annotations

from typing import Any

from mjxcpg.algorithms.base import Algorithm, OptionError, Options, reflect, to_fitness
from mjxcpg.algorithms.bo.algorithm import BO, BOLevel
from mjxcpg.algorithms.cmaes import CMAES
from mjxcpg.algorithms.ga import GA
from mjxcpg.algorithms.peers import PEERS, OptunaCmaEs, OptunaGP, OptunaTPE
from mjxcpg.algorithms.random_search import RandomSearch, SobolSearch
from mjxcpg.errors import UsageError

ALGORITHMS: dict[str, type[Algorithm]] = {
    cls.name: cls for cls in (RandomSearch, SobolSearch, GA, CMAES, BO, BOLevel, *PEERS)
}


def make(name: str, dim: int, **options: Any) -> Algorithm:
    """The registered algorithm `name` on the d-dimensional unit cube, with its options."""
    try:
        cls = ALGORITHMS[name]
    except KeyError:
        valid = ", ".join(sorted(ALGORITHMS))
        raise OptionError(f"unknown algorithm {name!r}; valid names: {valid}") from None
    return cls(dim, **options)


def build(name: str, dim: int, options: dict) -> Algorithm:
    """The registered algorithm built with its options (a bad option is a UsageError)."""
    try:
        return make(name, dim, **options)
    except TypeError as err:  # an unknown keyword: name the algorithm and what it was given
        raise UsageError(f"algorithm {name!r}: {err}; options given: {sorted(options)}") from None
    except ValueError as err:
        if isinstance(err, UsageError):
            raise
        raise UsageError(str(err)) from None


def budget_fits(alg, budget: int) -> None:
    """A budget at least the first batch the algorithm needs (BO's design, a GA generation)."""
    if budget < alg.min_budget:
        raise UsageError(
            f"budget {budget} is smaller than the first batch {alg.name!r} needs: "
            f"minimum budget {alg.min_budget}"
        )


__all__ = [
    "ALGORITHMS",
    "build",
    "budget_fits",
    "Algorithm",
    "BO",
    "BOLevel",
    "CMAES",
    "GA",
    "OptionError",
    "Options",
    "OptunaCmaEs",
    "OptunaGP",
    "OptunaTPE",
    "RandomSearch",
    "SobolSearch",
    "make",
    "reflect",
    "to_fitness",
]
