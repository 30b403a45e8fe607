"""`evosax:<Strategy>`: every runnable strategy through the search loop; refusals; options."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from mjxcpg.algorithms import evosax_family as family
from mjxcpg.algorithms.base import Algorithm, OptionError
from mjxcpg.errors import UsageError
from mjxcpg.search.history import History
from mjxcpg.search.loop import run_search
from tests.search.test_search import Killer  # the search tests' kill-at-call-n objective

D = 10
POPULATION = 10  # small, even and >= 4: every strategy takes it; 100 evaluations = 10 batches
BUDGET = 100


def quadratic(U: np.ndarray) -> dict[str, np.ndarray]:
    """A cheap smooth reward on the cube, its maximum 0 at U = 0.65."""
    return {"reward": -np.sum((U - 0.65) ** 2, axis=1) / U.shape[1]}


@pytest.fixture(scope="module")
def algorithms():
    """One instance per strategy, shared by the tests, so each strategy is compiled once."""
    built: dict[str, Algorithm] = {}

    def get(strategy: str) -> Algorithm:
        if strategy not in built:
            built[strategy] = family.algorithm_class(strategy)(D, population_size=POPULATION)
        return built[strategy]

    return get


def test_the_families_split_the_strategies_and_name_the_classes():
    assert family.STRATEGIES == tuple(sorted(family.STRATEGIES))
    assert not set(family.STRATEGIES) & set(family.REFUSED)
    for strategy in ("CMA_ES", "PSO", "LearnedES", "LearnedGA", "EvoTF_ES", "CMAAnchoredLES"):
        assert strategy in family.STRATEGIES
    cls = family.algorithm_class("CMA_ES")
    assert cls.name == "evosax:CMA_ES" and issubclass(cls, Algorithm)
    assert family.algorithm_class("CMA_ES") is cls  # cached
    assert family.algorithm_class("LES") is family.algorithm_class("LearnedES")  # evosax's key
    assert cls.distribution and not family.algorithm_class("PSO").distribution


@pytest.mark.parametrize("strategy", family.STRATEGIES)
def test_every_strategy_runs_in_the_cube_and_the_same_seed_asks_the_same(
    strategy, algorithms, tmp_path
):
    algo = algorithms(strategy)
    first = run_search(algo, quadratic, BUDGET, 3, tmp_path / "a")
    assert first.n == BUDGET and History.load(tmp_path / "a").n == BUDGET
    assert [b.n for b in first.batches] == [POPULATION] * (BUDGET // POPULATION)
    assert np.all(first.U >= 0.0) and np.all(first.U <= 1.0)
    assert np.all(np.isfinite(first.reward))
    last = first.batches[-1].diagnostics
    assert int(last["generation"]) == BUDGET // POPULATION - 1
    assert np.isfinite(first.batches[-1].diagnostics["best_fitness"]) or algo.distribution
    again = run_search(algo, quadratic, BUDGET, 3, tmp_path / "b")
    np.testing.assert_array_equal(again.U, first.U)
    assert History.load(tmp_path / "a").meta["algorithm"] == "evosax:" + strategy


@pytest.mark.parametrize("strategy", ["CMA_ES", "PSO"])
def test_a_resumed_run_re_asks_identically(strategy, algorithms, tmp_path):
    algo = algorithms(strategy)
    whole = run_search(algo, quadratic, 55, 4, tmp_path / "whole")  # 5 batches and a cut one
    with pytest.raises(KeyboardInterrupt):
        run_search(algo, Killer(quadratic, at=3), 55, 4, tmp_path / "run")
    again = Killer(quadratic)
    resumed = run_search(algo, again, 55, 4, tmp_path / "run", resume=True)
    assert again.calls == len(whole.batches) - 3
    for field in ("U", "reward", "reward_told"):
        np.testing.assert_array_equal(resumed[field], whole[field])


@pytest.mark.parametrize("strategy", sorted(family.REFUSED))
def test_every_refused_strategy_says_why(strategy):
    with pytest.raises(UsageError, match="not offered") as err:
        family.algorithm_class(strategy)
    assert strategy in str(err.value) and family.REFUSED[strategy] in str(err.value)


def test_an_unknown_strategy_is_named_with_the_runnable_ones():
    with pytest.raises(UsageError, match="NoSuchES") as err:
        family.algorithm_class("NoSuchES")
    assert "CMA_ES" in str(err.value) and "PSO" in str(err.value)


def test_options_reach_the_strategy():
    de = family.algorithm_class("DifferentialEvolution")(D, crossover_rate=0.3, elitism=False)
    assert de.params.crossover_rate == 0.3 and de.params.elitism is False
    assert de.options["crossover_rate"] == 0.3 and "sigma_init" not in de.options
    rm = family.algorithm_class("Rm_ES")(D, T=7)
    assert rm.params.T == 7 and rm.options["T"] == 7
    # sigma_init: Params.std_init (CMA_ES) or the constructor's std_schedule (Open_ES)
    for strategy in ("CMA_ES", "Open_ES"):
        algo = family.algorithm_class(strategy)(D, sigma_init=0.125)
        state = algo.init(jax.random.key(0))
        U, state = algo.ask(jax.random.key(1), state)
        state = algo.tell(jax.random.key(2), state, U, quadratic(U)["reward"])
        np.testing.assert_allclose(np.asarray(state.es.std), 0.125)


def test_a_left_out_option_takes_evosaxs_default_for_the_dimension():
    cls = family.algorithm_class("CR_FM_NES")
    at_10, at_3 = cls(10), cls(3)
    assert at_10.options["h_inv"] != at_3.options["h_inv"]
    assert at_3.params.h_inv == at_3.options["h_inv"]
    assert cls(3, **at_3.options).options == at_3.options  # the recorded options rebuild it


@pytest.mark.parametrize(
    ("strategy", "options", "named"),
    [
        ("PSO", {"inertia_coeff": float("nan")}, "inertia_coeff"),
        ("PSO", {"social_coeff": "2"}, "social_coeff"),
        ("DifferentialEvolution", {"elitism": 1}, "elitism"),
        ("Rm_ES", {"T": 2.5}, "T"),
        ("Open_ES", {"population_size": 11}, "population_size"),
        ("DifferentialEvolution", {"population_size": 3}, "population_size"),
        ("CMA_ES", {"sigma_init": 0.0}, "sigma_init"),
        ("PSO", {"sigma_init": 0.1}, "sigma_init"),  # PSO has no spread
    ],
)
def test_a_bad_option_is_refused_by_name(strategy, options, named):
    with pytest.raises(OptionError, match=named):
        family.algorithm_class(strategy)(D, **options)
