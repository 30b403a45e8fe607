"""The suite of problems (`walk.problems`): spaces, controllers, refusals, recorded contexts,
and a comparison over two problems with its aggregate (`compare.suite`)."""

import json

import numpy as np
import pytest

from mjxcpg.errors import UsageError
from mjxcpg.search import context
from mjxcpg.search.objective import make_evaluator, search_space
from mjxcpg.study.compare import CompareConfig
from mjxcpg.study.compare.suite import aggregate, problem_rows, profile
from mjxcpg.walk import problems
from mjxcpg.walk.rollout import WalkConfig


def test_each_problem_has_its_space_and_controller():
    dims = {name: p.space().dim for name, p in problems.PROBLEMS.items()}
    assert dims == {"report": 10, "open": 13, "reset": 10, "reset-open": 13}
    assert problems.get("report").reset is None and problems.get("reset").reset is not None
    assert problems.get("open").space().names[-3:] == ("kf", "k", "phase")
    cfg = problems.get("reset-open").walk(WalkConfig(), problems.get("reset-open").space())
    assert cfg.frontal and cfg.reset == problems.get("reset").reset
    assert problems.get("report").walk(WalkConfig(), problems.get("report").space()) == WalkConfig()


def test_open_modifies_a_problems_space_and_refuses_what_it_already_opens():
    assert search_space(["kf"], "reset").names[-1] == "kf"
    with pytest.raises(UsageError, match="problem 'open' already searches k.*drop it"):
        search_space(["k"], "open")
    with pytest.raises(UsageError, match="unknown problem 'walkies'.*report, open"):
        search_space((), "walkies")


def test_an_evaluator_refuses_settings_that_are_not_its_problems():
    from mjxcpg.evaluator import Evaluator
    from mjxcpg.walk import cpg

    with pytest.raises(ValueError, match="problem 'reset'.*no phase reset"):
        Evaluator(backend="native", cfg=WalkConfig(horizon=10), problem="reset")
    with pytest.raises(ValueError, match="problem 'report'.*a phase reset"):
        Evaluator(backend="native", cfg=WalkConfig(horizon=10, reset=cpg.Reset()))
    with pytest.raises(ValueError, match="unknown problem"):
        Evaluator(backend="native", cfg=WalkConfig(horizon=10), problem="nope")


def test_a_run_records_its_problem_and_an_older_run_reads_as_report():
    ev = make_evaluator("native", 10, problem="reset")
    ctx = context.walk_context(ev)
    assert ctx["problem"] == "reset" and ctx["walk"]["reset"]["load"] == 10.0
    old = json.loads(json.dumps(context.walk_context(make_evaluator("native", 10))))
    del old["problem"], old["walk"]["reset"], old["walk"]["frontal"]  # a 0.3.0 run's meta
    assert context.differences(old, context.walk_context(make_evaluator("native", 10))) == []
    assert problems.of_meta(old) == "report"
    diff = context.differences(old, ctx)
    assert diff[0] == "problem: saved 'report', given 'reset'"


def test_compare_config_crosses_problems_and_refuses_bad_ones():
    cfg = CompareConfig(problems="report,reset", budget=30)
    assert cfg.suite and cfg.of_problem("reset").problems == ("reset",)
    assert not CompareConfig().suite and CompareConfig().to_dict()["problems"] == ["report"]
    for bad, why in [("nope", "unknown problem 'nope'"), ("report,report", "twice"),
                     ((), "at least one")]:  # fmt: skip
        with pytest.raises(UsageError, match=why):
            CompareConfig(problems=bad)
    with pytest.raises(UsageError, match="already searches kf"):
        CompareConfig(problems=["report", "open"], open=["kf"])


def _board(iqm: dict) -> list[dict]:
    scores = {"seeds": 5, "success": 0.5, "success_lo": 0.1, "success_hi": 0.9}
    return [
        {"algorithm": a, "scores": {**scores, "iqm": v, "iqm_lo": v, "iqm_hi": v}}
        for a, v in iqm.items()
    ]


def test_aggregate_ranks_and_profiles_over_problems():
    """Ranks by IQM with shared ranks for ties; the profile on IQM + 1 is defined at 0."""
    cfg = CompareConfig(algos=("random", "bo", "cmaes"), problems=("report", "reset", "open"))
    boards = {
        "report": _board({"random": 0.0, "bo": 9.0, "cmaes": 4.0}),  # ratios 10, 1, 2
        "reset": _board({"random": 0.0, "bo": 0.0, "cmaes": 0.0}),  # all tie
        "open": _board({"random": 1.0, "bo": 3.0, "cmaes": 3.0}),  # ratios 2, 1, 1
    }
    rows = problem_rows(boards, cfg)
    rank = {(r["problem"], r["algorithm"]): r["rank"] for r in rows}
    assert rank["report", "bo"] == 1 and rank["reset", "bo"] == 2 and rank["open", "bo"] == 1.5
    agg = {r["algorithm"]: r for r in aggregate(rows, cfg)}
    assert agg["bo"]["mean_rank"] == pytest.approx((1 + 2 + 1.5) / 3)
    assert agg["random"]["mean_rank"] == pytest.approx((3 + 2 + 3) / 3)
    assert profile(rows, "cmaes", [1.0, 2.0]) == pytest.approx([2 / 3, 1.0])
    assert profile(rows, "random", [1.0, 2.0, 9.9, 10.0]) == pytest.approx([1 / 3, 2 / 3, 2 / 3, 1])
    assert agg["bo"]["rho_1"] == 1.0 and agg["bo"]["leads"] == "report reset open"
    assert [r["algorithm"] for r in aggregate(rows, cfg)] == ["bo", "cmaes", "random"]


def test_the_aggregate_ranks_only_the_algorithms_compared_on_every_problem():
    """An algorithm on one problem only (algos_on) gets no rank: it would shift the others'."""
    cfg = CompareConfig(
        algos=("random", "bo", "turbo"),
        problems=("report", "reset"),
        algos_on={"reset": ["random", "bo"]},
    )
    assert cfg.suite_algos == ("random", "bo")
    boards = {
        "report": _board({"random": 1.0, "bo": 4.0, "turbo": 99.0}),
        "reset": _board({"random": 3.0, "bo": 1.0}),
    }
    rows = problem_rows(boards, cfg)
    rank = {(r["problem"], r["algorithm"]): r["rank"] for r in rows}
    assert rank["report", "bo"] == 1 and rank["report", "random"] == 2
    assert np.isnan(rank["report", "turbo"])
    agg = {r["algorithm"]: r for r in aggregate(rows, cfg)}
    assert set(agg) == {"random", "bo"} and agg["bo"]["mean_rank"] == 1.5
    assert agg["bo"]["leads"] == "report" and profile(rows, "bo", [1.0]) == [0.5]


def test_a_comparison_over_two_problems_lays_out_one_comparison_each(tmp_path):
    """`compare --problem report,reset`: a comparison per problem in its own directory, each
    run recording its problem, and the aggregate beside them; `show` rebuilds it."""
    from mjxcpg.cli.main import main

    out = tmp_path / "suite"
    argv = ["compare", "--algos", "random", "--budget", "4", "--seeds", "1", "--horizon", "20"]
    code = main([*argv, "--backend", "native", "--problem", "report,reset", "--out", str(out)])
    assert code == 0
    for p in ("report", "reset"):
        meta = json.loads((out / p / "random" / "seed_0" / "meta.json").read_text())
        assert meta["problem"] == p
        assert (out / p / "counts.csv").is_file()
    agg = (out / "aggregate.csv").read_text().splitlines()
    assert agg[0].startswith("algorithm,problems,mean_rank") and len(agg) == 2
    assert (out / "problems.csv").read_text().count("\n") == 3
    assert main(["show", str(out)]) == 0
    assert np.isfinite(float(agg[1].split(",")[2]))
    page = tmp_path / "suite.html"
    assert main(["report", str(out), "--out", str(page)]) == 0
    html = page.read_text()
    assert "Over the problems" in html and "Problem report" in html and "Problem reset" in html
    assert "mean rank" in html
