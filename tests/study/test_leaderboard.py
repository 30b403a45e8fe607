"""The leaderboard: algorithms ranked by walking sets at the budget, with what the rank tests
separate, distinct walking gaits and transfers beside."""

import csv

from mjxcpg.cli.main import main
from mjxcpg.study.compare import CompareConfig, leaderboard_table
from mjxcpg.study.compare.leaderboard import leaderboard

FAST = ["--backend", "native", "--horizon", "5"]


def _rows(counts: dict[str, list[int]], budget: int) -> list[dict]:
    """Count-table rows at the walking line, one per algorithm."""
    return [
        {
            "algorithm": a,
            "evaluations": budget,
            "line": "walking",
            "per_seed": " ".join(map(str, v)),
        }
        for a, v in counts.items()
    ]


def test_ranked_by_median_walking_sets_with_the_separated_pairs():
    cfg = CompareConfig(algos=("random", "ga", "bo"), budget=100, seeds=4)
    rows = _rows({"random": [0, 1, 0, 2], "ga": [3, 3, 4, 9], "bo": [10, 30, 20, 0]}, 100)
    tests = [
        {"line": "walking", "a": "bo", "b": "random", "p_holm": 0.01},
        {"line": "walking", "a": "bo", "b": "ga", "p_holm": 0.2},
        {"line": 0.07, "a": "ga", "b": "random", "p_holm": 0.001},  # another line: not counted
    ]
    extras = {"bo": [{"distinct_walking": d, "transfers": 1} for d in (5, 9, 7, 0)]}
    board = leaderboard(rows, tests, extras, cfg)
    assert [e["algorithm"] for e in board] == ["bo", "ga", "random"]
    assert [e["rank"] for e in board] == [1, 2, 3]
    assert board[0]["walking"]["median"] == 15.0 and board[0]["walking"]["q25"] == 7.5
    assert board[0]["beats"] == ["random"] and board[1]["beats"] == []
    assert board[0]["distinct_walking"]["median"] == 6.0 and board[1]["transfers"] is None
    text = leaderboard_table(board, cfg).text()
    assert "15.0 [7.5, 22.5]" in text and "random" in text.splitlines()[-2]


def test_ties_on_the_median_go_to_the_higher_mean():
    cfg = CompareConfig(algos=("random", "ga"), budget=10, seeds=3)
    board = leaderboard(_rows({"random": [0, 1, 1], "ga": [0, 1, 5]}, 10), [], {}, cfg)
    assert [e["algorithm"] for e in board] == ["ga", "random"]


def test_show_prints_and_writes_the_leaderboard_of_a_small_comparison(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "--algos", "random,sobol", "--budget", "10", "--seeds", "2", *FAST]
    assert main([*argv, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "leaderboard: walking sets in 10 evaluations" in printed
    rows = list(csv.DictReader((out / "leaderboard.csv").open()))
    assert [r["rank"] for r in rows] == ["1", "2"]
    assert {r["algorithm"] for r in rows} == {"random", "sobol"}


def test_the_leaderboard_reads_zero_inflated_counts_by_iqm_and_success():
    """Ranked by the interquartile mean (not the median, 0 for both here), with its BCa
    interval and the success rate's Clopper-Pearson interval; all-zero seeds are reported as
    degenerate, not given an interval BCa cannot compute."""
    cfg = CompareConfig(algos=("random", "bo"), budget=10, seeds=10)
    rows = _rows({"random": [0] * 10, "bo": [61, 48, 20, 3, 0, 0, 0, 66, 0, 1]}, 10)
    board = leaderboard(rows, [], {}, cfg)
    bo, rnd = board
    assert bo["algorithm"] == "bo" and bo["scores"]["iqm"] == 12.0  # mean of 0 0 1 3 20 48
    assert bo["scores"]["iqm_method"] == "BCa"
    assert bo["scores"]["iqm_lo"] < 12.0 < bo["scores"]["iqm_hi"]
    assert bo["scores"]["success_k"] == 6 and 0.26 < bo["scores"]["success_lo"] < 0.27
    assert rnd["scores"]["iqm_method"] == "degenerate" and rnd["scores"]["iqm_hi"] == 0.0
    assert 0.30 < rnd["scores"]["success_hi"] < 0.31  # 0 of 10 still allows up to 31 %
    text = leaderboard_table(board, cfg).text()
    assert "0.0 (all equal)" in text and "6/10 [26%, 88%]" in text
    table = leaderboard_table(board, cfg)
    assert table.rows[0][table.columns.index("mean")] == "19.9"  # (61+48+20+3+66+1) / 10
