"""Search algorithms over the unit cube behind one ask/tell protocol, and their registry.

`ALGORITHMS` maps a name to a class; the CLI and the tests read it. `make(name, dim, **options)`
builds one; each class's options are one frozen dataclass (`cls.Options`), and a bad option
raises `OptionError` (a ValueError) naming it and its value. Every algorithm maximises reward
over [0, 1]^d (see `base.Algorithm`).

The Optuna peers (`optuna-tpe`, `optuna-cmaes`, `optuna-gp`, in `peers`) are always registered;
building one without the optional extra 'peers' installed raises `peers.MissingExtra` (a
UsageError) with the install command.
"""

from __future__ import annotations

from typing import Any

from mjxcpg.algorithms.base import Algorithm, OptionError, Options, reflect, to_fitness
from mjxcpg.algorithms.bo import BO, BOLevel
from mjxcpg.algorithms.cmaes import CMAES
from mjxcpg.algorithms.ga import GA
from mjxcpg.algorithms.peers import PEERS, OptunaCmaEs, OptunaGP, OptunaTPE
from mjxcpg.algorithms.random_search import RandomSearch, SobolSearch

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


__all__ = [
    "ALGORITHMS",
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
