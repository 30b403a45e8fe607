"""The leaderboard: every algorithm of a comparison ranked by its walking gaits at the budget.

An algorithm's score is the number of sets on the walking line (reward >= 0.07 and a walking
gait) its runs found in the comparison's budget, as a referee reads counts that are often 0: the
interquartile mean over seeds with its 95 % BCa bootstrap interval, and beside it the success
rate (seeds with at least one walking set) with its Clopper-Pearson interval (`stats.scores`).
Ties on the IQM go to the higher mean, then the higher success rate, then the name. Beside them:
the median [IQR], the ladder's other rungs, distinct walking gaits, coverage and QD-score, the
gaits that transfer, and which algorithms the rank tests separate it from (those it finds more
walking sets than, one-sided Mann-Whitney U over seeds, Holm-adjusted p < `ALPHA`).
"""

from __future__ import annotations

import numpy as np

from mjxcpg.search.counts import LADDER, WALKING
from mjxcpg.study.compare.config import CompareConfig
from mjxcpg.study.stats import scores
from mjxcpg.study.tables import Table

__all__ = ["ALPHA", "leaderboard", "leaderboard_rows", "leaderboard_table"]

ALPHA = 0.05  # the family-wise level at which a rank test separates two algorithms


def _iqr(values) -> dict | None:
    if not values:
        return None
    v = np.asarray(values, float)
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "q25": float(q25), "q75": float(q75), "mean": float(v.mean())}


def leaderboard(
    rows: list[dict], tests: list[dict], extras: dict, cfg: CompareConfig
) -> list[dict]:
    """The algorithms ranked by walking sets at the budget, best first.

    Args:
        rows: the count rows (`results.count_rows`).
        tests: the rank tests (`results.rank_tests` and `results.extra_tests`).
        extras: per algorithm, each run's `run_extras` (distinct walking gaits, transfers).
        cfg: the comparison's settings.

    Returns:
        One dict per algorithm with finished runs: rank, algorithm, seeds, walking (median,
        q25, q75, mean), distinct_walking and transfers (the same, or None where not measured),
        and beats: the algorithms it finds more walking sets than at Holm-adjusted p < ALPHA.
    """
    at_budget = {
        r["algorithm"]: r for r in rows if r["line"] == WALKING and r["evaluations"] == cfg.budget
    }
    rungs = {  # the ladder's other rungs, shown beside the ranked one
        (r["algorithm"], r["line"]): r
        for r in rows
        if r["line"] in LADDER and r["line"] != WALKING and r["evaluations"] == cfg.budget
    }
    board = []
    for algo in cfg.algos:
        if algo not in at_budget:
            continue
        per_seed = [int(x) for x in str(at_budget[algo]["per_seed"]).split()]
        runs = extras.get(algo, [])

        def measure(key, runs=runs):
            vals = [r.get(key) for r in runs]
            return _iqr([float(v) for v in vals]) if vals and None not in vals else None

        beats = sorted(
            t["b"] for t in tests if t["line"] == WALKING and t["a"] == algo and t["p_holm"] < ALPHA
        )
        board.append(
            {
                "algorithm": algo,
                "seeds": len(per_seed),
                "scores": scores(per_seed),
                "walking": _iqr(per_seed),
                **{
                    line: _iqr([int(x) for x in str(rungs[algo, line]["per_seed"]).split()])
                    if (algo, line) in rungs
                    else None
                    for line in OTHER_RUNGS
                },
                "distinct_walking": measure("distinct_walking"),
                "coverage": measure("coverage"),
                "qd_score": measure("qd_score"),
                "transfers": measure("transfers"),
                "beats": beats,
            }
        )
    board.sort(
        key=lambda e: (-e["scores"]["iqm"], -e["scores"]["mean"], -e["scores"]["success"],
                       e["algorithm"])
    )  # fmt: skip
    for i, e in enumerate(board, 1):
        e["rank"] = i
    return [{"rank": e.pop("rank"), **e} for e in board]


OTHER_RUNGS = tuple(line for line in LADDER if line != WALKING)  # "walking:strict", ...


def _iqm_cell(s: dict) -> str:
    if s["iqm_method"] == "degenerate":
        return f"{s['iqm']:.1f} (all equal)"
    if s["iqm_method"] != "BCa":
        return f"{s['iqm']:.1f} ({s['iqm_method']})"
    return f"{s['iqm']:.1f} [{s['iqm_lo']:.1f}, {s['iqm_hi']:.1f}]"


def _success_cell(s: dict) -> str:
    return f"{s['success_k']}/{s['seeds']} [{s['success_lo']:.0%}, {s['success_hi']:.0%}]"


def _cell(s: dict | None, seeds: int, decimals: int = 0) -> str:
    if s is None:
        return "-"
    if seeds == 1:
        return f"{s['median']:.{decimals}f}"
    d = max(decimals, 1)
    return f"{s['median']:.{d}f} [{s['q25']:.{d}f}, {s['q75']:.{d}f}]"


def leaderboard_table(board: list[dict], cfg: CompareConfig) -> Table:
    """The leaderboard as a `Table` (text for `show`, HTML for the report, Markdown for docs).

    Args:
        board: `leaderboard`'s entries, best first.
        cfg: the comparison's settings (its budget names the table).

    Returns:
        The table.
    """
    body = [
        [
            str(e["rank"]),
            e["algorithm"],
            str(e["seeds"]),
            _iqm_cell(e["scores"]),
            f"{e['scores']['mean']:.1f}",
            _success_cell(e["scores"]),
            _cell(e["walking"], e["seeds"]),
            *(_cell(e.get(line), e["seeds"]) for line in OTHER_RUNGS),
            _cell(e["distinct_walking"], e["seeds"]),
            _cell(e.get("coverage"), e["seeds"]),
            _cell(e.get("qd_score"), e["seeds"], 2),
            _cell(e["transfers"], e["seeds"]),
            ", ".join(e["beats"]) or "-",
        ]
        for e in board
    ]
    return Table(
        [
            "rank",
            "algorithm",
            "seeds",
            "walking sets, IQM [95% CI]",
            "mean",
            "success [95% CI]",
            "median [IQR]",
            *(f"at {line.split(':')[1]}" for line in OTHER_RUNGS),
            "distinct walking",
            "coverage",
            "QD-score",
            "transfer",
            "beats",
        ],
        body,
        title=f"leaderboard: walking sets in {cfg.budget} evaluations, best first",
        note=(
            "walking sets at the default rung, ranked by their interquartile mean over seeds "
            "(95% BCa bootstrap interval; 'all equal' where every seed gave the same count, BCa "
            "being undefined there), ties to the higher mean (then the higher success rate, then "
            "the name: every seed at 0 is IQM 0 (all equal), success 0, a tie listed by name); "
            "mean: over seeds; success: seeds with at least one "
            "walking set (Clopper-Pearson 95%); other cells: median [25th, 75th percentile] "
            "over seeds; at strict and lenient (shown); coverage and QD-score of the walking sets "
            "in the gait descriptors' grid; beats: the algorithms it finds more "
            f"walking sets than (one-sided Mann-Whitney U, Holm-adjusted p < {ALPHA:g})"
        ),
        align=(
            "r",
            "l",
            "r",
            "r",
            "r",
            "r",
            "r",
            *("r" for _ in OTHER_RUNGS),
            "r",
            "r",
            "r",
            "r",
            "l",
        ),  # fmt: skip
    )


def leaderboard_rows(board: list[dict]) -> list[dict]:
    """The leaderboard flattened for leaderboard.csv.

    Args:
        board: `leaderboard`'s entries.

    Returns:
        One row per algorithm: rank, algorithm, seeds, the walking sets' `stats.scores`
        (walking_iqm, walking_iqm_lo, ..., walking_success_hi), median/q25/q75 of them (at the
        default rung, then walking_strict_median, ... at the others), distinct walking gaits
        and transfers, and beats (space-separated).
    """
    out = []
    for e in board:
        row = {"rank": e["rank"], "algorithm": e["algorithm"], "seeds": e["seeds"]}
        row |= {f"walking_{k}": v for k, v in e["scores"].items() if k != "seeds"}
        for key in ("walking", *OTHER_RUNGS, "distinct_walking", "coverage", "qd_score",
                    "transfers"):  # fmt: skip
            s = e.get(key) or {}
            col = key.replace(":", "_")  # walking:strict -> walking_strict
            row |= {f"{col}_{k}": s.get(k) for k in ("median", "q25", "q75")}
        row["beats"] = " ".join(e["beats"])
        out.append(row)
    return out
