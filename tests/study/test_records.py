"""A study's allocation (seeds per problem and algorithm, algorithms per problem), `--only`, and
the runs' compact records: `show` of the records equals `show` of the runs, and merges them."""

import json

import numpy as np
import pytest

from mjxcpg.errors import HistoryError, RunError, UsageError
from mjxcpg.evaluator import Evaluator
from mjxcpg.search.history import History
from mjxcpg.study.compare import CompareConfig, Shard, run_compare, show
from mjxcpg.study.compare.config import all_runs, shard_runs
from mjxcpg.study.compare.records import RECORD_FILE, compact, read_record
from mjxcpg.study.compare.runner import timing_file
from mjxcpg.walk.rollout import WalkConfig

CFG = dict(algos=("random", "ga"), budget=60, seeds=2, horizon=20, backend="native")


@pytest.fixture(scope="module")
def evaluator(space):
    return Evaluator(space=space, backend="native", cfg=WalkConfig(horizon=20))


@pytest.fixture(scope="module")
def runs(tmp_path_factory, evaluator):
    out = tmp_path_factory.mktemp("cmp") / "runs"
    run_compare(CompareConfig(**CFG), out, evaluator=evaluator, progress=False)
    return out


def test_seeds_and_algorithms_per_problem():
    cfg = CompareConfig(
        algos=("random", "ga", "bo"),
        problems=("report", "reset"),
        seeds=2,
        seeds_on={"report": {"bo": 4}},
        algos_on={"reset": ["bo", "random"]},
        options={"ga": {"population_size": 10}},
    )
    report, reset = cfg.of_problem("report"), cfg.of_problem("reset")
    assert all_runs(report) == [
        ("random", 0), ("ga", 0), ("bo", 0), ("random", 1), ("ga", 1), ("bo", 1),
        ("bo", 2), ("bo", 3),
    ]  # fmt: skip
    assert reset.algos == ("random", "bo")  # algos' order, whatever order algos_on gives
    assert reset.options == {} and report.options == {"ga": {"population_size": 10}}
    assert all_runs(reset) == [("random", 0), ("bo", 0), ("random", 1), ("bo", 1)]
    assert cfg.most_seeds == 4 and reset.most_seeds == 2
    assert cfg.seeds_text() == "2 seeds per algorithm (bo: 4 on report)"
    assert CompareConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg


@pytest.mark.parametrize(
    "bad, match",
    [
        (dict(seeds_on={"open": {"random": 3}}), "seeds_on names problems not compared"),
        (dict(seeds_on={"report": {"bo": 3}}), "seeds_on.report names algorithms not compared"),
        (dict(seeds_on={"report": {"random": 0}}), "seeds_on.report.random"),
        (dict(seeds_on={"report": {"random": 2.5}}), "seeds_on.report.random"),
        (dict(seeds_on={"report": 3}), "seeds_on.report must map algorithm"),
        (dict(algos_on={"report": ["bo"]}), "algos_on.report must name distinct algorithms"),
        (dict(algos_on={"report": []}), "algos_on.report must name distinct algorithms"),
        (dict(algos_on={"reset": ["random"]}), "algos_on names problems not compared"),
        (
            dict(algos_on={"report": ["ga"]}, seeds_on={"report": {"random": 3}}),
            "not compared there",
        ),
    ],
)
def test_a_bad_allocation_is_named(bad, match):
    with pytest.raises(UsageError, match=match):
        CompareConfig(algos=("random", "ga"), **bad)


def test_only_makes_the_named_algorithms_runs_and_show_names_the_rest(tmp_path, evaluator, runs):
    cfg = CompareConfig(**CFG)
    assert shard_runs(cfg, Shard(1, 2, ("ga",))) == [("ga", 1)]  # (1 + 1) mod 2
    assert not Shard(1, 1, ("ga",)).whole and Shard().whole
    assert (
        timing_file(Shard(1, 2, ("evosax:SNES", "ga"))) == "timing_shard_1_of_2_evosax-SNES_ga.json"
    )
    with pytest.raises(
        UsageError, match=r"--only names algorithms the comparison does not run: \['bo'\]"
    ):
        run_compare(
            cfg, tmp_path / "x", evaluator=evaluator, progress=False, shard=Shard(1, 1, "bo")
        )
    suite = CompareConfig(**{**CFG, "problems": ("report", "reset")})
    with pytest.raises(UsageError, match=r"--only names algorithms .*: \['bo'\]"):
        run_compare(suite, tmp_path / "y", progress=False, shard=Shard(1, 1, "bo"))
    assert not (tmp_path / "y").exists()  # refused before anything is written
    out = tmp_path / "only"
    first = run_compare(cfg, out, evaluator=evaluator, progress=False, shard=Shard(1, 1, "ga"))
    assert first.missing == ["random: 2 of 2 seeds unfinished"]
    assert sorted(p.name for p in (out / "random").glob("*")) == []
    rest = run_compare(cfg, out, evaluator=evaluator, progress=False, shard=Shard(1, 1, "random"))
    assert rest.missing == [] and rest.rows == show(runs, out=tmp_path / "s").rows


def test_show_of_the_records_is_show_of_the_runs(tmp_path, runs):
    rec = tmp_path / "records"
    t = compact(runs, rec)
    assert (t["written"], t["kept"], t["unfinished"]) == (4, 0, 0)
    assert not list(rec.glob("*/seed_*/batches"))  # no raw batches
    a, b = show(runs, out=tmp_path / "a"), show(rec, out=tmp_path / "b")
    assert a.rows == b.rows and a.tests == b.tests and a.confirmatory == b.confirmatory
    assert a.fixed_target == b.fixed_target and a.wins == b.wins
    assert [e["algorithm"] for e in a.board] == [e["algorithm"] for e in b.board]
    for name in ("counts.csv", "extras.csv", "leaderboard.csv", "fixed_target.csv"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text(), name
    strict_a = show(runs, out=tmp_path / "sa", walking="strict")
    strict_b = show(rec, out=tmp_path / "sb", walking="strict")
    assert strict_a.rows == strict_b.rows
    assert show([rec, runs], out=tmp_path / "m").rows == a.rows  # records and runs merge
    assert compact(runs, rec)["kept"] == 4  # a second pass keeps what is there
    _, _, text = read_record(rec / "ga" / "seed_1", "ga", 1)
    assert text["meta"]["machine"]["cpu"] and 0 < text["walk_s"] <= text["span_s"]
    assert text["meta"]["problem"] == "report" and text["evaluations"] == CFG["budget"]
    h = History.load(runs / "ga" / "seed_1")  # the distinct walking gaits' exact parameters
    g = text["gaits"]
    np.testing.assert_array_equal(g["params"], np.asarray(h["params"])[g["index"]])


def test_a_record_that_disagrees_or_is_of_another_run_is_refused(tmp_path, runs):
    rec = tmp_path / "records"
    compact(runs, rec)
    file = rec / "random" / "seed_0" / RECORD_FILE
    with np.load(file) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["outcomes"]["reward"][7] += 1.0
    np.savez_compressed(file, **arrays)
    with pytest.raises(RunError, match="random seed 0 is in .* with different evaluations"):
        show([runs, rec], out=tmp_path / "m")
    with pytest.raises(RunError, match="disagrees with the run"):
        compact(runs, rec)
    (rec / "ga" / "seed_0" / RECORD_FILE).write_bytes(
        (rec / "ga" / "seed_1" / RECORD_FILE).read_bytes()
    )
    with pytest.raises(HistoryError, match="holds ga seed 1, not ga seed 0"):
        show(rec, out=tmp_path / "m2")
    (rec / "ga" / "seed_1" / RECORD_FILE).write_bytes(b"not a record")
    with pytest.raises(HistoryError, match="not a readable run record"):
        read_record(rec / "ga" / "seed_1", "ga", 1)


def test_records_of_another_comparison_are_refused(tmp_path, evaluator, runs):
    other = tmp_path / "other"
    run_compare(CompareConfig(**{**CFG, "seeds": 1}), other, evaluator=evaluator, progress=False)
    rec = tmp_path / "records"
    compact(runs, rec)
    with pytest.raises(RunError, match="seeds: saved 2, given 1"):
        compact(other, rec)


def test_a_record_made_before_its_runs_transfer_check_is_made_again(tmp_path, runs):
    import shutil

    src = tmp_path / "runs"
    shutil.copytree(runs, src)
    check = src / "ga" / "seed_0" / "transfers.json"
    saved = check.read_bytes()
    check.unlink()  # the run finished, its check not yet written
    rec = tmp_path / "records"
    compact(src, rec)
    assert read_record(rec / "ga" / "seed_0", "ga", 0)[1]["transfers"] is None
    check.write_bytes(saved)
    t = compact(src, rec)
    assert (t["written"], t["kept"]) == (1, 3)
    assert read_record(rec / "ga" / "seed_0", "ga", 0)[1]["transfers"] is not None


def test_a_study_continued_from_its_records_makes_only_the_runs_they_lack(
    tmp_path, evaluator, runs
):
    import shutil

    rec = tmp_path / "records"
    compact(runs, rec)
    shutil.rmtree(rec / "ga" / "seed_1")
    cfg = CompareConfig(**CFG)
    out = tmp_path / "next"
    run_compare(cfg, out, evaluator=evaluator, progress=False, records=rec)
    made = sorted(str(p.relative_to(out)) for p in out.glob("*/seed_*"))
    assert made == ["ga/seed_1"]
    merged = show([rec, out], out=tmp_path / "m")
    assert merged.missing == [] and merged.rows == show(runs, out=tmp_path / "a").rows
    other = tmp_path / "other"
    with pytest.raises(RunError, match="seeds: saved 2, given 3"):
        run_compare(CompareConfig(**{**CFG, "seeds": 3}), other, evaluator=evaluator, records=rec)
