"""Optuna's samplers as peers: TPE, CMA-ES and GP-BO as they come, behind our ask/tell protocol.

Three registered names, each one Optuna sampler driven through Optuna's own ask/tell interface
(`study.ask()` / `study.tell()`) on an in-memory study:

- `optuna-tpe`: `TPESampler(seed=..., constant_liar=True)`. Optuna's answer to parallel and
  batch asks is the constant liar: trials asked but not yet told count as the worst values,
  so the trials of one batch push each other apart instead of landing together. Optuna 5
  already defaults to it (and to the multivariate TPE for a single objective); it is named
  anyway, since batches depend on it. Batch 50 by default: the random baseline's batch and
  BO's q, so it feeds the simulator as they do. The first batch is random (TPE's start-up
  needs 10 told trials, and none is told before the first batch is asked).
- `optuna-cmaes`: `CmaEsSampler(seed=..., popsize=population_size)`. One batch is one
  generation: `population_size` trials asked together, told together, and the sampler updates
  its distribution when the next generation is asked. The default population is CMA-ES's own,
  4 + floor(3 ln d) (10 at d = 10), filled in from the dimension and recorded with the run's
  options. A larger batch would only add samples of the same generation that the update never
  uses. The first batch is random (the sampler learns the search space from told trials, so
  trials asked before any is told are sampled independently); CMA-ES then starts at the cube's
  centre with sigma = 1/6 (Optuna's default), bounded by the cube.
- `optuna-gp`: `GPSampler(seed=...)`: a Matern-5/2 ARD GP with log EI; with trials pending
  (the rest of the batch) it switches to q-batch log EI over the pending points and proposes
  the batch greedily, one trial at a time. Batch 10 by default: its 10 start-up trials are
  then exactly the first batch, and every later batch is GP-driven. Its cost is one GP fit and
  one acquisition search per trial, whatever the batch size, and grows with the number of told
  trials (docs/measurements.md). Needs
  torch (PyTorch's CPU wheel is enough); greenlet, when installed, lets Optuna run its local
  searches batched.

Everything else is Optuna's default; no code here optimises anything. Optuna's per-trial INFO
log lines are silenced while a peer asks or tells (its verbosity is restored after).

Same unit cube, same budget, same History: each peer searches [0, 1]^d with one
`FloatDistribution(0, 1)` per dimension (`u0`, `u1`, ...), maximising reward, exactly as our
algorithms do; `search.run_search` drives it with the same budget rule (a batch that would
overshoot is cut, evaluated and recorded but not told), the same sanitised rewards and the
same run directory, so a peer's History reads, compares and resumes like any other. The
points returned by `ask` are the float64 values Optuna suggested, unchanged.

Determinism and resume. The sampler is seeded once, from the init key (`seed_from_key`); the
per-batch keys are not used. Optuna's samplers draw only from their own seeded numpy
generators (the GP's QMC seeds too; its torch code has no randomness of its own and fits and
searches single-threaded), the in-memory study is filled in the same order, and Optuna sorts
parameter names where Python's string hashing would otherwise order them, so the same seed
gives the same asks, bit for bit, in any process. Resume is replay (see `search`): the loop
re-runs a peer from the seed and tells it the recorded rewards, which rebuilds the study
trial by trial as it was, so the re-asked points equal the recorded ones. As for every
algorithm, that holds with the same library versions; should another machine's arithmetic
change a last bit, the loop refuses the resume (`ResumeMismatch`) rather than mix runs.

State. The study is a mutable Python object held in the state; `ask` and `tell` advance it in
place, so a state is used once: asking or telling from a state that a later call has already
moved past raises an error instead of silently diverging. The state is not a PyTree.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import math
from typing import Any, ClassVar

import jax
import numpy as np

from mjxcpg.algorithms.base import Algorithm, Options, check, seed_from_key
from mjxcpg.errors import UsageError

EXTRA = "peers"
INSTALL = 'pip install -e ".[peers]"'


class MissingExtra(UsageError):
    """An algorithm whose optional dependencies are not installed."""


def import_extra(module: str):
    """Import a module of the optional `peers` extra (optuna, cmaes, torch).

    The one place the peers import their extra: `missing_modules` and the peers look it up at
    call time, so replacing it (e.g. with pytest's monkeypatch) makes a module look uninstalled.

    Args:
        module: the module's import name.

    Returns:
        The imported module.

    Raises:
        ImportError: the module is not installed.
    """
    return importlib.import_module(module)


def missing_modules(modules: tuple[str, ...]) -> list[str]:
    """The modules of `modules` that cannot be imported."""
    missing = []
    for module in modules:
        try:
            import_extra(module)
        except ImportError:
            missing.append(module)
    return missing


@contextlib.contextmanager
def _quiet(optuna):
    """Optuna at WARNING level (no per-trial INFO lines); its verbosity is restored after."""
    old = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        yield
    finally:
        optuna.logging.set_verbosity(old)


class Handle:
    """The mutable half of a peer's state: its Python optimiser (an Optuna study, a Nevergrad
    optimiser), updated in place, and how many ask/tell calls it has seen."""

    def __init__(self, optimizer):
        self.optimizer = optimizer
        self.calls = 0


@dataclasses.dataclass(frozen=True)
class State:
    """A peer's state: the handle (mutable), the batch asked and not yet told, and the handle's
    call count when this state was returned (a state moved past cannot be asked again)."""

    handle: Handle
    pending: tuple  # the trials or candidates of the last batch asked, not yet told
    calls: int  # the handle's call count when this state was returned


@dataclasses.dataclass(frozen=True)
class BatchOptions(Options):
    """A peer's batch size: the trials asked together (and evaluated in one objective call)."""

    batch_size: int = 50

    def validate(self) -> None:
        check("batch_size", self.batch_size, self.batch_size >= 1, "an int >= 1")


@dataclasses.dataclass(frozen=True)
class TPEOptions(BatchOptions):
    """TPE's options: batches of 50 asked with the constant liar."""

    batch_size: int = 50


@dataclasses.dataclass(frozen=True)
class GPOptions(BatchOptions):
    """GPSampler's options: batches of 10 (its start-up design is the first batch)."""

    batch_size: int = 10


@dataclasses.dataclass(frozen=True)
class CmaEsOptions(Options):
    """CMA-ES's options: the population, i.e. the batch (default 4 + floor(3 ln d))."""

    population_size: int = 10  # the default at d = 10; `OptunaCmaEs` fills in the dimension's

    def validate(self) -> None:
        check("population_size", self.population_size, self.population_size >= 2, "an int >= 2")


def default_population(dim: int) -> int:
    """CMA-ES's default population for dimension `dim` (Hansen's 4 + floor(3 ln d))."""
    return 4 + math.floor(3 * math.log(dim))


class BatchedPeer(Algorithm):
    """A stateful Python optimiser behind ask/tell, asked `batch` points at a time.

    What every such peer shares: the optimiser lives in a `Handle` updated in place, so a state
    already moved past is refused (`advance`), and a tell must give the batch asked, with a
    finite reward per point (`told_rewards`).
    """

    @property
    def batch(self) -> int:
        """Points per ask."""
        return self.config.batch_size

    def advance(self, state: State) -> Handle:
        """The handle, its call count advanced.

        Raises:
            RuntimeError: the state was already used (re-run from `init` to ask again).
        """
        handle = state.handle
        if state.calls != handle.calls:
            raise RuntimeError(
                f"{self.name}: this state was already used (the optimiser is updated in place); "
                "re-run from init to ask again"
            )
        handle.calls += 1
        return handle

    def told_rewards(self, state: State, U, reward, asked: np.ndarray) -> np.ndarray:
        """The rewards of a tell as float64, checked against the batch asked.

        Args:
            state: the state the batch was asked with.
            U: the points told.
            reward: their rewards.
            asked: the points of `state.pending`, as asked.

        Raises:
            ValueError: a count that is not the batch's, a non-finite reward, or points that
                are not the batch asked.
        """
        reward = np.asarray(reward, dtype=np.float64)
        n = len(state.pending)
        if len(reward) != n or len(U) != n:
            raise ValueError(
                f"{self.name}: told {len(reward)} rewards for {len(U)} points; "
                f"the batch asked holds {n}"
            )
        if not np.all(np.isfinite(reward)):
            raise ValueError(f"{self.name}: non-finite reward told (the loop sanitises them)")
        if not np.array_equal(np.asarray(U, dtype=np.float64), asked):
            raise ValueError(f"{self.name}: told points that are not the batch asked")
        return reward


class OptunaPeer(BatchedPeer):
    """An Optuna sampler on the unit cube, asked `batch` trials at a time."""

    requires: ClassVar[tuple[str, ...]] = ("optuna",)

    def __init__(self, dim: int, **options: Any):
        missing = missing_modules(self.requires)
        if missing:
            raise MissingExtra(
                f"{self.name} needs the optional extra '{EXTRA}' ({', '.join(missing)} "
                f"not installed): {INSTALL}"
            )
        super().__init__(dim, **options)
        self._optuna = import_extra("optuna")
        self._space = {
            f"u{j}": self._optuna.distributions.FloatDistribution(0.0, 1.0) for j in range(self.dim)
        }

    def sampler(self, seed: int):
        """The Optuna sampler, seeded."""
        raise NotImplementedError

    def init(self, key: jax.Array) -> State:
        optuna = self._optuna
        with _quiet(optuna):
            study = optuna.create_study(
                sampler=self.sampler(seed_from_key(key)),
                direction="maximize",
                study_name=self.name,
            )
        return State(handle=Handle(study), pending=(), calls=0)

    def _points(self, trials: tuple) -> np.ndarray:
        """The trials' points in the cube, float64."""
        return np.array([[t.params[name] for name in self._space] for t in trials], np.float64)

    def ask(self, key: jax.Array, state: State) -> tuple[np.ndarray, State]:
        handle = self.advance(state)
        with _quiet(self._optuna):
            trials = tuple(handle.optimizer.ask(self._space) for _ in range(self.batch))
        return self._points(trials), State(handle=handle, pending=trials, calls=handle.calls)

    def tell(self, key: jax.Array, state: State, U, reward) -> State:
        trials = state.pending
        reward = self.told_rewards(state, U, reward, self._points(trials))
        handle = self.advance(state)
        with _quiet(self._optuna):
            for trial, r in zip(trials, reward, strict=True):
                handle.optimizer.tell(trial, float(r))
        return State(handle=handle, pending=(), calls=handle.calls)


class OptunaTPE(OptunaPeer):
    """Optuna's TPESampler with the constant liar, in batches of `batch_size`."""

    name = "optuna-tpe"
    Options = TPEOptions

    def sampler(self, seed: int):
        return self._optuna.samplers.TPESampler(seed=seed, constant_liar=True)


class OptunaCmaEs(OptunaPeer):
    """Optuna's CmaEsSampler, one generation of `population_size` per batch."""

    name = "optuna-cmaes"
    Options = CmaEsOptions
    requires = ("optuna", "cmaes")

    def __init__(self, dim: int, **options: Any):
        super().__init__(dim, **options)
        if "population_size" not in options:
            self.config = dataclasses.replace(
                self.config, population_size=default_population(self.dim)
            )

    @property
    def batch(self) -> int:
        return self.config.population_size

    def sampler(self, seed: int):
        return self._optuna.samplers.CmaEsSampler(seed=seed, popsize=self.batch)


class OptunaGP(OptunaPeer):
    """Optuna's GPSampler (q-batch log EI over the pending trials), in batches of `batch_size`."""

    name = "optuna-gp"
    Options = GPOptions
    requires = ("optuna", "torch")

    def sampler(self, seed: int):
        return self._optuna.samplers.GPSampler(seed=seed)


PEERS: tuple[type[OptunaPeer], ...] = (OptunaTPE, OptunaCmaEs, OptunaGP)
