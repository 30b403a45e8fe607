"""The command line, end to end at tiny horizons (native backend: no MJX compile)."""

import json

import pytest

from mjxcpg.cli import main

WALKER = "0.7648,0.6980,0.0975,0.2932,0.6865,0.2626,-0.0190,0.2211,-0.2239,0.5038"


def test_evaluate_json(capsys):
    assert (
        main(["evaluate", "--params", WALKER, "--backend", "native", "--horizon", "30", "--json"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"reward", "fell", "steps", "dx", "dy", "diverged", "gait", "params"}
    assert out["steps"] == 30 and not out["fell"]


def test_evaluate_rejects_nan_naming_it(capsys):
    bad = WALKER.replace("0.2211", "nan")
    assert main(["evaluate", "--params", bad, "--backend", "native"]) == 2
    assert "BIAS2 = nan" in capsys.readouterr().err


def test_evaluate_rejects_wrong_count(capsys):
    assert main(["evaluate", "--params", "0.1,0.2", "--backend", "native"]) == 2
    assert "GAIN1" in capsys.readouterr().err


def test_evaluate_renders_a_gif(tmp_path, capsys):
    from mjxcpg.render import RenderError, check_available

    try:
        check_available()
    except RenderError as err:
        pytest.skip(str(err))
    gif = tmp_path / "walk.gif"
    args = ["evaluate", "--params", WALKER, "--backend", "native", "--horizon", "20"]
    assert main([*args, "--render", str(gif)]) == 0
    assert gif.stat().st_size > 1000


def test_sweep_writes_summary(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert (
        main(["sweep", "-n", "8", "--backend", "native", "--horizon", "30", "--out", str(out)]) == 0
    )
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["n"] == 8
    assert (out / "sweep.npz").exists()
    # never overwrite
    assert main(["sweep", "-n", "8", "--backend", "native", "--out", str(out)]) == 2


def test_search_unknown_algorithm_lists_valid_ones(tmp_path, capsys):
    assert main(["search", "--algo", "nope", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "'nope'" in err and "random" in err and "bo" in err


def test_search_random_tiny_budget(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["search", "--algo", "random", "--budget", "10", "--out", str(out)]
    args += ["--backend", "native", "--horizon", "20", "--option", "batch_size=5"]
    assert main(args) == 0
    from mjxcpg.history import History

    h = History.load(out)
    assert h.n == 10
    assert h["params"].shape == (10, 10)
    assert main(args) == 2  # an existing run directory is not overwritten


def test_search_budget_zero_is_an_error(tmp_path, capsys):
    args = ["search", "--algo", "random", "--budget", "0", "--out", str(tmp_path / "r")]
    assert main([*args, "--backend", "native"]) == 2
    assert "budget" in capsys.readouterr().err


def test_evaluate_best_of_a_run(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["search", "--algo", "random", "--budget", "10", "--out", str(out)]
    assert main([*args, "--backend", "native", "--horizon", "20", "--option", "batch_size=5"]) == 0
    capsys.readouterr()
    ev = ["evaluate", "--best", str(out), "--backend", "native", "--horizon", "20", "--json"]
    assert main(ev) == 0
    from mjxcpg.history import History

    h = History.load(out)
    assert json.loads(capsys.readouterr().out)["reward"] == pytest.approx(h.reward.max())


def test_evaluate_best_of_a_missing_run_names_it(tmp_path, capsys):
    assert main(["evaluate", "--best", str(tmp_path / "nowhere"), "--backend", "native"]) == 2
    assert "nowhere" in capsys.readouterr().err
