"""A comparison's results: the runs' outcomes and extra measures (`outcomes`) read back from
runs and compact records (`records`), shards merged; the transfer check that makes a run's
transfers; the count rows and the rank tests."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mjxcpg.errors import HistoryError, RunError
from mjxcpg.search.counts import WALKING, final_counts
from mjxcpg.search.history import META_FILE
from mjxcpg.study.compare.config import CompareConfig, all_lines, all_runs, run_dir
from mjxcpg.study.compare.outcomes import run_extras, run_outcomes
from mjxcpg.study.compare.records import RECORD_FILE, read_record

__all__ = [
    "CLAIMS",
    "TESTED_EXTRAS",
    "check_transfers",
    "count_rows",
    "extra_tests",
    "extras_rows",
    "load_rewards",
    "rank_tests",
]

# The report's claims, each a one-sided rank test "A finds more than B" (a row of rank_tests),
# tested on the report's lines and on walks (`show`, the report page, the README).
CLAIMS = (
    ("BO finds more than random search", "bo", "random"),
    ("BO finds more than the GA", "bo", "ga"),
    ("random search finds more than the GA (the GA weakest)", "random", "ga"),
)

# Per-run measures beside the counts (`run_extras`), each tested like a count line (more is
# better): distinct walking gaits, and those of them that transfer (`transfer.py`).
TESTED_EXTRAS = {
    "distinct_walking": "distinct walking gaits",
    "transfers": "transferring gaits (walk on >= 80 % of the floor panel)",
}

# The columns of extras.csv after algorithm, run and evaluations, in order.
_EXTRAS_COLUMNS = ("distinct_walking", "coverage", "qd_score", "repeats", "transfers",
                   "transfer_checked", "transfer_walks", "transfer_seconds")  # fmt: skip


def _load_run(path: Path, algo: str, seed: int):
    """The History in `path`, refused (HistoryError) unless it is `algo`'s run of `seed`."""
    from mjxcpg.search.history import History

    h = History.load(path)
    if (h.meta.get("algorithm"), h.meta.get("seed")) != (algo, seed):
        raise HistoryError(
            f"{path} holds {h.meta.get('algorithm')} seed {h.meta.get('seed')}, "
            f"not {algo} seed {seed}"
        )
    return h


def load_rewards(
    out: Path | Sequence[Path],
    cfg: CompareConfig,
    skip_damaged: bool = False,
    extras: dict | None = None,
    walking: str | None = None,
    seeds: dict | None = None,
) -> tuple[dict[str, list[np.ndarray]], list[str]]:
    """Every run's outcome records per algorithm (seed order), from one or several directories.

    A run may sit in any of the directories (shards), as a run or as its compact record
    (`records.RECORD_FILE`); found in two, the two must hold the same outcomes (over the
    evaluations both hold), and the one holding more is read.

    Args:
        out: the comparison directory, or several (shards of one comparison).
        cfg: the comparison's settings.
        skip_damaged: leave a damaged run out (and name it) instead of raising.
        extras: a dict to fill, per algorithm, with each run's `run_extras` (seed order); None
            for none.
        walking: the rung the walking line is judged at (`run_outcomes`; default: the default).
        seeds: a dict to fill, per algorithm, with the seed of each run found (seed order);
            None for none.

    Returns:
        The outcome records (`run_outcomes`) per algorithm of the runs found, and the damaged
        runs left out, each a line naming it and why.

    Raises:
        HistoryError: a damaged run (unreadable, edited, from other settings), unless
            `skip_damaged`.
        RunError: a run found in two directories with different evaluations.
    """
    dirs = [Path(out)] if isinstance(out, str | os.PathLike) else [Path(d) for d in out]
    rewards: dict[str, list[np.ndarray]] = {}
    damaged: list[str] = []
    for algo, seed in sorted(all_runs(cfg), key=lambda r: (cfg.algos.index(r[0]), r[1])):
        found = []  # (path, outcome records, extras thunk)
        for d in dirs:
            path = run_dir(d, algo, seed)
            try:
                if (path / META_FILE).exists():
                    h = _load_run(path, algo, seed)
                    found.append(
                        (path, run_outcomes(h, walking), _extras_of(h, cfg, path, walking))
                    )
                elif (path / RECORD_FILE).exists():
                    rec, ext, _ = read_record(path, algo, seed, walking)
                    found.append((path, rec, lambda ext=ext: ext))
            except HistoryError as err:
                if not skip_damaged:
                    raise HistoryError(
                        f"damaged run {path}: {err} (--skip-damaged leaves it out)"
                    ) from None
                damaged.append(f"{path}: {err}")
        if not found:
            continue
        found.sort(key=lambda f: -len(f[1]))  # the longest first: a record holds `budget`
        (p0, r0, e0), *others = found
        for p1, r1, _ in others:
            n = min(len(r0), len(r1), cfg.budget)
            if not np.array_equal(r0[:n], r1[:n]):
                raise RunError(
                    f"{algo} seed {seed} is in {p0} and {p1} with different evaluations; "
                    "merge only shards (or records) of one comparison"
                )
        rewards.setdefault(algo, []).append(r0)
        if seeds is not None:
            seeds.setdefault(algo, []).append(seed)
        if extras is not None:  # per run, in seed order as the rewards
            extras.setdefault(algo, []).append(e0())
    return rewards, damaged


def _extras_of(history, cfg: CompareConfig, path: Path, walking: str | None):
    """`run_extras` of a run, made only when asked for (a thunk)."""
    return lambda: run_extras(history, cfg.budget, path, walking)


def check_transfers(path: Path, algo: str, seed: int, budget: int, evaluator, say) -> None:
    """Make (or find) a finished run's transfer check (`transfer.ensure`).

    Args:
        path: the run directory; a run short of `budget` evaluations is left as it is.
        algo: the run's algorithm, for the message.
        seed: the run's seed, for the message.
        budget: the comparison's budget.
        evaluator: an evaluator with per-walk models (`Evaluator.with_capability`).
        say: whether to print the check's outcome and cost on stderr.
    """
    from mjxcpg.search.history import History
    from mjxcpg.study import transfer

    h = History.load(path)
    if h.n < budget:
        return
    t = transfer.ensure(path, h, evaluator, budget)
    if say:
        print(
            f"[{algo} seed {seed}] transfers: {t['transferred']} of {t['checked']} distinct "
            f"walking gaits walk on >= {transfer.TRANSFER_SHARE:.0%} of the floor panel "
            f"({t['walks_run']} walks, {t['seconds']:.1f} s)",
            file=sys.stderr,
            flush=True,
        )


def _counts_at(rewards: dict[str, list[np.ndarray]], cp: int, line: float):
    """Per algorithm, the count at `line` (>= a line >= 0, falls below a negative one:
    `counts.counts_at_lines`) within the first `cp` evaluations of each seed that has made them."""
    return {
        algo: [final_counts(r[:cp], [line])[line] for r in runs if len(r) >= cp]
        for algo, runs in rewards.items()
    }


def count_rows(rewards: dict[str, list[np.ndarray]], cfg: CompareConfig) -> list[dict]:
    """The counts at each checkpoint and line, per algorithm, summarised over seeds.

    Args:
        rewards: per algorithm, each run's outcome records (`load_rewards`).
        cfg: the comparison's settings (checkpoints, lines, algorithm order).

    Returns:
        The rows of counts.csv: algorithm, evaluations, line, seeds, `stats.describe` of the
        per-seed counts and per_seed (the counts, space-separated); a seed short of a
        checkpoint is left out of that checkpoint's row.
    """
    from mjxcpg.study.stats import describe

    rows = []
    for cp in cfg.checkpoints:
        for line in all_lines(cfg):
            for algo, vals in _counts_at(rewards, cp, line).items():
                if vals:
                    rows.append(
                        {
                            "algorithm": algo,
                            "evaluations": cp,
                            "line": line,
                            "seeds": len(vals),
                            **describe(vals),
                            "per_seed": " ".join(map(str, vals)),
                        }
                    )
    rows.sort(key=lambda r: (cfg.algos.index(r["algorithm"]), r["evaluations"]))
    return rows


def rank_tests(rewards: dict[str, list[np.ndarray]], cfg: CompareConfig) -> list[dict]:
    """At the full budget, per line, every ordered pair's one-sided Mann-Whitney U test.

    Only algorithms with at least two finished seeds are tested (one seed is no sample).

    Args:
        rewards: per algorithm, each run's outcome records (`load_rewards`).
        cfg: the comparison's settings.

    Returns:
        Rows of rank_tests.csv: line, evaluations and `stats.pairwise`'s fields. The walking
        line is tested at the rung it stands for only: the ladder's other rungs are shown, not
        tested, so they do not widen the Holm family.
    """
    from mjxcpg.study.stats import pairwise

    rows = []
    for line in (*cfg.lines, WALKING):
        counts = {a: v for a, v in _counts_at(rewards, cfg.budget, line).items() if len(v) >= 2}
        for r in pairwise(counts):
            rows.append({"line": line, "evaluations": cfg.budget, **r})
    return rows


def _extra_values(extras: dict, key: str) -> dict[str, list[float]]:
    """Per algorithm, the per-seed values of an extra measure, where every seed has one."""
    out = {}
    for algo, runs in extras.items():
        vals = [r.get(key) for r in runs]
        if vals and all(v is not None for v in vals):
            out[algo] = [float(v) for v in vals]
    return out


def extra_tests(extras: dict, cfg: CompareConfig) -> list[dict]:
    """Rank tests of the per-run measures in TESTED_EXTRAS, as `rank_tests` does for lines.

    Args:
        extras: per algorithm, each run's `run_extras`.
        cfg: the comparison's settings.

    Returns:
        Rows as `rank_tests`', their line the measure's key; an algorithm is tested on a
        measure only where every run of it has the measure and it has at least two runs.
    """
    from mjxcpg.study.stats import pairwise

    rows = []
    for key in TESTED_EXTRAS:
        vals = {a: v for a, v in _extra_values(extras, key).items() if len(v) >= 2}
        vals = {a: vals[a] for a in cfg.algos if a in vals}
        for r in pairwise(vals):
            rows.append({"line": key, "evaluations": cfg.budget, **r})
    return rows


def extras_rows(extras: dict, cfg: CompareConfig) -> list[dict]:
    """The rows of extras.csv: one per run (algorithm, then seed order) of its extra measures.

    Args:
        extras: per algorithm, each run's `run_extras`.
        cfg: the comparison's settings (algorithm order).

    Returns:
        Rows of algorithm, run, evaluations and the measures (None where not measured).
    """
    rows = []
    for algo in cfg.algos:
        for k, r in enumerate(extras.get(algo, [])):
            rows.append({"algorithm": algo, "run": k, "evaluations": r["evaluations"]}
                        | {key: r.get(key) for key in _EXTRAS_COLUMNS})  # fmt: skip
    return rows


def confirmatory_tests(rewards: dict[str, list[np.ndarray]], cfg: CompareConfig) -> list[dict]:
    """Rows of confirmatory.csv: the declared family (`stats.confirmatory`: every algorithm
    against random search, every other against BO, Holm within it) on the primary endpoint,
    walking sets at the budget (finished runs; an algorithm needs at least two)."""
    from mjxcpg.study.stats import confirmatory

    counts = {a: v for a, v in _counts_at(rewards, cfg.budget, WALKING).items() if len(v) >= 2}
    return [{"line": WALKING, "evaluations": cfg.budget, **r} for r in confirmatory(counts)]
