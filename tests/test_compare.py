"""`compare` end to end at a tiny budget and horizon; `show` from disk; resume after Ctrl-C."""

import csv
import json

import numpy as np
import pytest

from mjxcpg.compare import CompareConfig, load_rewards, run_compare, show
from mjxcpg.evaluator import Evaluator
from mjxcpg.rollout import WalkConfig

CFG = dict(algos=("random", "ga"), budget=60, seeds=2, horizon=20, backend="native")


@pytest.fixture(scope="module")
def evaluator(space):
    return Evaluator(space=space, backend="native", cfg=WalkConfig(horizon=20))


class Interrupting:
    """An evaluator that raises KeyboardInterrupt (Ctrl-C) on its n-th call."""

    def __init__(self, inner, n):
        self.inner, self.n, self.calls = inner, n, 0
        self.space, self.model = inner.space, inner.model

    def __call__(self, x):
        self.calls += 1
        if self.calls == self.n:
            raise KeyboardInterrupt
        return self.inner(x)


def test_compare_writes_every_output(tmp_path, evaluator, capsys):
    out = tmp_path / "cmp"
    assert run_compare(CompareConfig(**CFG), out, evaluator=evaluator) == 0
    for name in ("config.json", "counts.csv", "counts.png", "counts.svg", "timing.json"):
        assert (out / name).exists(), name
    for algo in CFG["algos"]:
        for seed in range(CFG["seeds"]):
            assert (out / algo / f"seed_{seed}" / "meta.json").exists()
    rows = list(csv.DictReader(open(out / "counts.csv")))
    assert {r["algorithm"] for r in rows} == set(CFG["algos"])
    assert {int(r["evaluations"]) for r in rows} == {60}  # checkpoints past the budget drop
    assert json.loads((out / "config.json").read_text())["budget"] == 60


def test_show_reproduces_the_table_from_disk(tmp_path, evaluator, capsys):
    out = tmp_path / "cmp"
    run_compare(CompareConfig(**CFG), out, evaluator=evaluator)
    first = capsys.readouterr().out
    table_csv = (out / "counts.csv").read_text()
    assert show(out) == 0
    again = capsys.readouterr().out

    def table(text):
        return [line for line in text.splitlines() if line.split()[:1] in (["random"], ["ga"])]

    assert len(table(first)) == 2
    assert table(again) == table(first)
    assert (out / "counts.csv").read_text() == table_csv


def test_existing_directory_is_not_overwritten(tmp_path, evaluator, capsys):
    out = tmp_path / "cmp"
    run_compare(CompareConfig(**CFG), out, evaluator=evaluator)
    assert run_compare(CompareConfig(**CFG), out, evaluator=evaluator) == 2
    assert "--resume" in capsys.readouterr().err


def test_interrupted_compare_resumes_to_the_same_result(tmp_path, evaluator):
    whole = tmp_path / "whole"
    run_compare(CompareConfig(**CFG), whole, evaluator=evaluator)
    cut = tmp_path / "cut"
    assert run_compare(CompareConfig(**CFG), cut, evaluator=Interrupting(evaluator, 4)) == 130
    assert run_compare(CompareConfig(**CFG), cut, resume=True, evaluator=evaluator) == 0
    a = load_rewards(whole, CompareConfig(**CFG))
    b = load_rewards(cut, CompareConfig(**CFG))
    for algo in CFG["algos"]:
        for ra, rb in zip(a[algo], b[algo], strict=True):
            np.testing.assert_array_equal(ra, rb)


def test_resume_with_other_settings_is_refused(tmp_path, evaluator, capsys):
    out = tmp_path / "cmp"
    run_compare(CompareConfig(**CFG), out, evaluator=evaluator)
    other = CompareConfig(**{**CFG, "budget": 90})
    assert run_compare(other, out, resume=True, evaluator=evaluator) == 2
    assert "budget" in capsys.readouterr().err


def test_unknown_algorithm_lists_the_valid_ones():
    with pytest.raises(ValueError, match="valid names: .*bo.*random"):
        CompareConfig(algos=("random", "simplex"))


def test_config_file_round_trip_and_unknown_keys(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text('algos = ["random"]\nbudget = 100\nseeds = 2\n')
    cfg = CompareConfig.from_toml(good)
    assert cfg.budget == 100 and cfg.algos == ("random",)
    bad = tmp_path / "bad.toml"
    bad.write_text("budgett = 100\n")
    with pytest.raises(ValueError, match="budgett"):
        CompareConfig.from_toml(bad)
    with pytest.raises(ValueError, match="not found"):
        CompareConfig.from_toml(tmp_path / "missing.toml")


def test_budget_zero_is_an_error():
    with pytest.raises(ValueError, match="budget"):
        CompareConfig(budget=0)
