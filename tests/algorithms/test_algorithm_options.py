"""Algorithm options: every bad one fails at `make` with an OptionError naming it and its value."""

from __future__ import annotations

import json
import math

import pytest

from mjxcpg.algorithms import ALGORITHMS, OptionError, make, peers

# (algorithm, options, the option the message names, the value text it shows)
BAD = [
    ("random", {"batch_size": 2.5}, "batch_size", "2.5"),
    ("random", {"batch_size": 0}, "batch_size", "0"),
    ("random", {"batch_size": True}, "batch_size", "True"),  # a bool is not an int
    ("random", {"batch_size": "50"}, "batch_size", "'50'"),  # a string where a number goes
    ("random", {"sobol": 1}, "sobol", "1"),
    ("sobol", {"batch_size": -64}, "batch_size", "-64"),
    ("ga", {"mutation_std": -0.1}, "mutation_std", "-0.1"),
    ("ga", {"crossover_rate": 2}, "crossover_rate", "2"),
    ("ga", {"population_size": 1}, "population_size", "1"),
    ("ga", {"population_size": 30.0}, "population_size", "30.0"),
    ("cmaes", {"sigma_init": 0}, "sigma_init", "0"),
    ("cmaes", {"sigma_init": math.nan}, "sigma_init", "nan"),
    ("cmaes", {"sigma_init": math.inf}, "sigma_init", "inf"),
    ("cmaes", {"sigma_init": "big"}, "sigma_init", "'big'"),
    ("bo", {"kappa_schedule": [[1, 50], [10]]}, "kappa_schedule", "[[1, 50], [10]]"),
    ("bo", {"kappa_schedule": []}, "kappa_schedule", "[]"),
    ("bo", {"kappa_schedule": [[1, 0]]}, "kappa_schedule", "0]]"),
    ("bo", {"kappa_schedule": [[-1, 50]]}, "kappa_schedule", "-1"),
    ("bo", {"kappa_schedule": [[1, 2.5]]}, "kappa_schedule", "2.5"),
    ("bo", {"kappa_schedule": "1,50"}, "kappa_schedule", "'1,50'"),
    ("bo", {"acquisition": "ei"}, "acquisition", "'ei'"),
    ("bo", {"q": 0}, "q", "0"),
    ("bo", {"n_init": 2.5}, "n_init", "2.5"),
    ("bo", {"refit_growth": -1}, "refit_growth", "-1"),
    ("bo", {"fit_subset": -1}, "fit_subset", "-1"),
    ("bo", {"line": None}, "line", "None"),
    ("bo-level", {"beta": -1.96}, "beta", "-1.96"),
    ("optuna-tpe", {"batch_size": 0}, "batch_size", "0"),
    ("optuna-tpe", {"batch_size": 8.0}, "batch_size", "8.0"),
    ("optuna-cmaes", {"population_size": 1}, "population_size", "1"),
    ("optuna-gp", {"batch_size": "10"}, "batch_size", "'10'"),
]


def skip_without_extra(name: str) -> None:
    """Skip unless the algorithm's optional dependencies (the peers' extra) are installed."""
    missing = peers.missing_modules(getattr(ALGORITHMS[name], "requires", ()))
    if missing:
        pytest.skip(f"{name} needs the 'peers' extra ({', '.join(missing)} not installed)")


@pytest.mark.parametrize(("name", "options", "option", "shown"), BAD)
def test_a_bad_option_raises_an_option_error_naming_option_and_value(name, options, option, shown):
    skip_without_extra(name)
    with pytest.raises(OptionError) as err:
        make(name, 4, **options)
    message = str(err.value)
    assert isinstance(err.value, ValueError)
    assert "\n" not in message
    assert option in message and shown in message


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_an_unknown_option_name_lists_the_valid_ones(name):
    skip_without_extra(name)
    with pytest.raises(OptionError, match=f"unknown option 'nope' for {name}; valid: ") as err:
        make(name, 4, nope=1)
    for option in make(name, 4).options:
        assert option in str(err.value)


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_options_round_trip_through_json_and_rebuild_the_algorithm(name):
    skip_without_extra(name)
    algo = make(name, 4)
    options = json.loads(json.dumps(algo.options))
    assert make(name, 4, **options).options == algo.options
    assert make(name, 4, **options).config == algo.config


def test_numbers_may_arrive_as_ints_where_floats_go_and_schedules_as_lists():
    bo = make("bo", 4, kappa_schedule=[[1, 50], [10, 50]], line=0, beta=2)
    assert bo.config.kappa_schedule == ((1.0, 50), (10.0, 50))
    assert bo.config.line == 0.0 and isinstance(bo.config.line, float)
    assert make("cmaes", 4, sigma_init=1).config.sigma_init == 1.0


def test_options_are_frozen():
    with pytest.raises(AttributeError):
        make("ga", 4).config.mutation_std = 0.5
