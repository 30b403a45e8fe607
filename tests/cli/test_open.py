"""--open kf,k: the report's space with the controller constants searched too, recorded in the
run and used by everything that re-walks the run's sets."""

import csv
import json

import pytest

from mjxcpg.cli.main import main
from mjxcpg.search.history import History

FAST = ["--backend", "native", "--horizon", "5"]
WALKER = "0.7648,0.6980,0.0975,0.2932,0.6865,0.2626,-0.0190,0.2211,-0.2239,0.5038"


@pytest.fixture(scope="module")
def opened(tmp_path_factory):
    out = tmp_path_factory.mktemp("open") / "run"
    argv = ["search", "--algo", "random", "--budget", "10", "--open", "kf,k", *FAST]
    assert main([*argv, "--out", str(out)]) == 0
    return out


def test_a_search_with_open_constants_records_its_space(opened):
    h = History.load(opened)
    assert h.meta["space"]["open"] == ["kf", "k"] and h.meta["dim"] == 12
    assert h["params"].shape == (10, 12)


def test_resume_refuses_another_space(opened, capsys):
    argv = ["search", "--algo", "random", "--budget", "20", *FAST, "--out", str(opened)]
    assert main([*argv, "--resume"]) == 2
    assert "space" in capsys.readouterr().err


def test_evaluate_best_walks_in_the_runs_own_space(opened, capsys):
    assert main(["evaluate", "--best", str(opened), "--backend", "native", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["params"]) >= {"kf", "k"} and len(out["params"]) == 12


def test_evaluate_params_takes_twelve_values_with_open(capsys):
    twelve = WALKER + ",0.8,0.5"
    assert main(["evaluate", "--params", twelve, "--open", "kf,k", *FAST, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["params"]["kf"] == 0.8 and out["params"]["k"] == 0.5
    assert main(["evaluate", "--params", WALKER, "--open", "kf,k", *FAST]) == 2
    assert "kf" in capsys.readouterr().err


@pytest.mark.parametrize("bad", ["kx", "k,k", "kf,gain"])
def test_a_bad_open_is_one_error_line_exit_2(tmp_path, capsys, bad):
    out = tmp_path / "run"
    argv = ["search", "--algo", "random", "--budget", "10", "--open", bad, *FAST]
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mjxcpg: error:") and not out.exists()


def test_a_comparison_with_open_constants_and_its_table(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "--algos", "random", "--budget", "10", "--open", "k", *FAST]
    assert main([*argv, "--out", str(out)]) == 0
    assert json.loads((out / "config.json").read_text())["open"] == ["k"]
    assert History.load(out / "random" / "seed_0").meta["dim"] == 11
    assert main(["table", str(out), "--out", str(tmp_path / "t.csv")]) == 0
    assert "k" in next(csv.reader((tmp_path / "t.csv").open()))
