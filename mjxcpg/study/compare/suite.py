"""A comparison over a suite of problems: the aggregate over its problems' tables (`show` of
a suite writes them, `shown.show`).

Each problem is a comparison of its own in `<out>/<problem>/` (`config.problem_dir`), shown as a
one-problem comparison is (its counts.csv, leaderboard.csv, ...). Over the problems, in `<out>`:

- problems.csv: per problem and algorithm, the walking sets' IQM over seeds with its interval and
  the success rate (`stats.scores`, as the leaderboard gives them), the measure below and the
  algorithm's rank on that problem among the suite's algorithms (those compared on every
  problem, `CompareConfig.suite_algos`; tied measures share their average rank; NaN for an
  algorithm compared on some problems only: a rank among 14 is not a rank among 6);
- aggregate.csv: per algorithm, its average rank over the problems and its performance profile
  at the factors `TAUS`;
- profile.png: the performance profiles as curves over tau.

The measure is the IQM of walking sets at the budget plus one: positive, and defined where an
algorithm found none (where no seed walks, a ratio of raw counts or of success rates is 0/0 or
infinite). On problem p the ratio of algorithm a is r(p, a) = max_b m(p, b) / m(p, a) >= 1, and
its profile rho_a(tau) is the share of problems with r(p, a) <= tau (Dolan and More, 2002): the
value at tau = 1 is the share it leads (ties included), its rise the factor it trails by. A
referee reads the profile beside the average rank: the rank says how often an algorithm is
ahead, the profile by how much.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mjxcpg.study.compare.config import CompareConfig
from mjxcpg.study.tables import Table

__all__ = [
    "TAUS",
    "aggregate",
    "aggregate_table",
    "problem_rows",
    "profile",
    "profile_curves",
]

TAUS = (1.0, 1.25, 1.5, 2.0, 4.0)  # the factors aggregate.csv gives each profile at


def problem_rows(boards: dict[str, list[dict]], cfg: CompareConfig) -> list[dict]:
    """Per problem and algorithm, the walking sets' scores, the measure and the rank.

    Args:
        boards: per problem, its leaderboard (`leaderboard.leaderboard`).
        cfg: the suite's settings (the order of problems and algorithms).

    Returns:
        Rows of problem, algorithm, seeds, walking_iqm (with _lo, _hi), walking_success (with
        _lo, _hi), measure (IQM + 1) and rank (1 best; ties share their average rank), for
        every algorithm with finished runs on the problem; the rank is among the suite's
        algorithms (`CompareConfig.suite_algos`), NaN for the others.
    """
    from scipy.stats import rankdata

    rows, common = [], set(cfg.suite_algos)
    for problem in cfg.problems:
        board = {e["algorithm"]: e for e in boards.get(problem, [])}
        algos = [a for a in cfg.algos if a in board]
        measure = [board[a]["scores"]["iqm"] + 1.0 for a in algos]
        ranked = [m for a, m in zip(algos, measure, strict=True) if a in common]
        order = iter(rankdata(-np.asarray(ranked, float), method="average") if ranked else [])
        ranks = [next(order) if a in common else float("nan") for a in algos]
        for a, m, r in zip(algos, measure, ranks, strict=True):
            s = board[a]["scores"]
            rows.append(
                {
                    "problem": problem,
                    "algorithm": a,
                    "seeds": s["seeds"],
                    **{f"walking_{k}": s[k] for k in ("iqm", "iqm_lo", "iqm_hi")},
                    **{f"walking_{k}": s[k] for k in ("success", "success_lo", "success_hi")},
                    "measure": m,
                    "rank": float(r),
                }
            )
    return rows


def _ranked(rows: list[dict]) -> list[dict]:
    """The rows of the suite's algorithms (those with a rank)."""
    return [r for r in rows if not np.isnan(r["rank"])]


def profile(rows: list[dict], algo: str, taus: Sequence[float]) -> list[float]:
    """The performance profile of `algo` at `taus`: the share of problems on which its measure
    is within a factor tau of the best of the suite's algorithms' there.

    Args:
        rows: `problem_rows` (those of algorithms outside the suite's are left out).
        algo: the algorithm.
        taus: the factors (>= 1).

    Returns:
        rho(tau) for each tau, over the problems on which `algo` has finished runs.
    """
    ratios, rows = [], _ranked(rows)
    for problem in dict.fromkeys(r["problem"] for r in rows):
        here = [r for r in rows if r["problem"] == problem]
        mine = [r["measure"] for r in here if r["algorithm"] == algo]
        if mine:
            ratios.append(max(r["measure"] for r in here) / mine[0])
    if not ratios:
        return [float("nan") for _ in taus]
    ratios = np.asarray(ratios)
    return [float(np.mean(ratios <= tau * (1 + 1e-12))) for tau in taus]


def profile_curves(rows: list[dict], cfg: CompareConfig, points: int = 400) -> dict:
    """Per algorithm, its profile (taus, rho) on a log grid of tau from 1 to the largest ratio
    seen (at least 4): what profile.png draws."""
    ratios, rows = [], _ranked(rows)
    for problem in cfg.problems:
        here = [r["measure"] for r in rows if r["problem"] == problem]
        ratios += [max(here) / m for m in here]
    if not ratios:
        return {}
    taus = np.geomspace(1.0, max(4.0, max(ratios) * 1.05), points)
    return {
        algo: (taus, profile(rows, algo, taus))
        for algo in cfg.algos
        if any(r["algorithm"] == algo for r in rows)
    }


def aggregate(rows: list[dict], cfg: CompareConfig) -> list[dict]:
    """Per algorithm of the suite's (compared on every problem), its average rank over the
    problems and its profile at `TAUS`, best average rank first.

    Args:
        rows: `problem_rows`.
        cfg: the suite's settings.

    Returns:
        Rows of algorithm, problems (how many it has finished runs on), mean_rank, leads (the
        problems it leads, ties included) and rho_<tau> for each tau in TAUS.
    """
    out, rows = [], _ranked(rows)
    for algo in cfg.suite_algos:
        mine = [r for r in rows if r["algorithm"] == algo]
        if not mine:
            continue
        rho = profile(rows, algo, TAUS)
        out.append(
            {
                "algorithm": algo,
                "problems": len(mine),
                "mean_rank": float(np.mean([r["rank"] for r in mine])),
                "leads": " ".join(
                    r["problem"]
                    for r in mine
                    if r["measure"]
                    >= max(q["measure"] for q in rows if q["problem"] == r["problem"])
                ),
                **{f"rho_{tau:g}": v for tau, v in zip(TAUS, rho, strict=True)},
            }
        )
    out.sort(key=lambda r: (r["mean_rank"], -r[f"rho_{TAUS[0]:g}"], r["algorithm"]))
    return out


def aggregate_table(agg: list[dict], cfg: CompareConfig) -> Table:
    """The aggregate as a `Table` (text for `show`, HTML for the report, Markdown for docs)."""
    body = [
        [
            r["algorithm"],
            str(r["problems"]),
            f"{r['mean_rank']:.2f}",
            *(f"{r[f'rho_{tau:g}']:.2f}" for tau in TAUS),
            r["leads"] or "-",
        ]
        for r in agg
    ]
    return Table(
        ["algorithm", "problems", "mean rank", *(f"rho({tau:g})" for tau in TAUS), "leads on"],
        body,
        title=f"over {len(cfg.problems)} problems ({', '.join(cfg.problems)}): walking sets in "
        f"{cfg.budget} evaluations",
        note=(
            "rank on each problem by the walking sets' IQM over seeds (ties share the average "
            "rank), averaged over the problems; rho(tau): the share of problems on which the "
            "algorithm's IQM + 1 is within a factor tau of the best algorithm's (Dolan-More "
            "performance profile); leads on: the problems it ranks first on, ties included"
        ),
        align=("l", "r", "r", *("r" for _ in TAUS), "l"),
    )
