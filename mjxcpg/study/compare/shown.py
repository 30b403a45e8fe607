"""`show`: a comparison's tables and figures rebuilt from what is on disk, computing nothing
new, from one directory or several (shards of one comparison), written as counts.csv,
extras.csv, rank_tests.csv, confirmatory.csv, leaderboard.csv, fixed_target.csv, win_rate.csv
and the figures."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from mjxcpg.errors import RunError, UsageError
from mjxcpg.runtime.files import write_text
from mjxcpg.study.compare.anytime import fixed_target_rows, hits, win_rate_rows
from mjxcpg.study.compare.config import (
    CompareConfig,
    check_same_config,
    load_config,
    problem_dir,
)
from mjxcpg.study.compare.figure import plot, plot_anytime, plot_archive, plot_profile
from mjxcpg.study.compare.leaderboard import leaderboard, leaderboard_rows
from mjxcpg.study.compare.results import (
    confirmatory_tests,
    count_rows,
    extra_tests,
    extras_rows,
    load_rewards,
    rank_tests,
)
from mjxcpg.study.compare.suite import aggregate, problem_rows, profile_curves

__all__ = ["Shown", "show", "write_csv"]


@dataclass
class Shown:
    """A comparison's tables as read from disk, the files written, and the runs left out.

    Args:
        cfg: the comparison's settings.
        rows: the count rows (`count_rows`), as in counts.csv.
        tests: the rank tests of lines and extra measures, as in rank_tests.csv.
        paths: the files written.
        damaged: the damaged runs left out, each a line naming it and why.
        missing: per algorithm, a line saying how many seeds are not (fully) run.
        extras: per algorithm, per seed, the run's `run_extras`.
        board: the leaderboard (`leaderboard.leaderboard`), best first.
        fixed_target: evaluations to the 1st, 5th and 10th walking set (`anytime`).
        wins: P(A > B) over seeds for every ordered pair (`anytime.win_rate_rows`).
        confirmatory: the declared family's tests (`results.confirmatory_tests`).
        problems: a suite's (`suite.show_suite`): per problem, its comparison's `Shown`; empty
            for a one-problem comparison, whose tables are the fields above.
        per_problem: a suite's problems.csv rows (`suite.problem_rows`).
        aggregate: a suite's aggregate.csv rows (`suite.aggregate`): average ranks, profiles.
    """

    cfg: CompareConfig
    rows: list[dict]
    tests: list[dict]
    paths: list[Path]
    damaged: list[str]
    missing: list[str] = field(default_factory=list)  # per algorithm, seeds not (fully) run
    extras: dict = field(default_factory=dict)  # per algorithm, per seed: run_extras
    board: list[dict] = field(default_factory=list)  # the leaderboard, best first
    fixed_target: list[dict] = field(default_factory=list)  # evaluations to 1st, 5th, 10th
    wins: list[dict] = field(default_factory=list)  # P(A > B) over seeds, ordered pairs
    confirmatory: list[dict] = field(default_factory=list)  # the declared family's tests
    problems: dict = field(default_factory=dict)  # a suite's: per problem, its Shown
    per_problem: list[dict] = field(default_factory=list)  # a suite's problems.csv
    aggregate: list[dict] = field(default_factory=list)  # a suite's aggregate.csv


def write_csv(path: Path, rows: list[dict]) -> Path:
    """Write `rows` as a CSV file (header from the first row's keys; empty for no rows).

    Args:
        path: the file, written atomically (`runtime.files.write_text`).
        rows: the rows, all with the same keys.

    Returns:
        `path`.
    """
    buf = io.StringIO(newline="")
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return write_text(path, buf.getvalue())


def show(
    dirs: Path | Sequence[Path],
    skip_damaged: bool = False,
    out: Path | None = None,
    walking: str | None = None,
) -> Shown:
    """Rebuild the tables and the figure of one comparison from one or several directories;
    of a suite over problems, every problem's and the aggregate (`suite.show_suite`).

    Args:
        dirs: the comparison directory, or several holding shards of one comparison.
        skip_damaged: leave damaged runs out (named in `Shown.damaged`) instead of raising.
        out: where the merged counts.csv, extras.csv, rank_tests.csv (where there are tests),
            leaderboard.csv and figure go; default: the first directory.
        walking: the rung of the ladder the walking line stands for (`--walking`), re-judged
            from the runs' recorded fields; default: the default rung. At another rung the
            transfers (walked at the default) are not shown.

    Returns:
        The tables, the files written and the runs left out or unfinished.

    Raises:
        UsageError: no directory given, or `out` is a file.
        RunError: a directory holds no or damaged settings, or other settings than the first;
            no finished runs; a run found twice with different evaluations.
        HistoryError: a damaged run, unless `skip_damaged`.
    """
    dirs = [Path(dirs)] if isinstance(dirs, str | os.PathLike) else [Path(d) for d in dirs]
    if not dirs:
        raise UsageError("show needs at least one comparison directory")
    cfg = load_config(dirs[0])
    for d in dirs[1:]:
        try:
            check_same_config(cfg, d)
        except RunError as err:
            raise RunError(f"cannot merge {d} with {dirs[0]}: {err}") from None
    if cfg.suite:
        return _show_suite(dirs, cfg, skip_damaged, out, walking)
    out = Path(out) if out is not None else dirs[0]
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} is a file, not a directory")
    extras: dict = {}
    rewards, damaged = load_rewards(dirs, cfg, skip_damaged, extras, walking)
    if not rewards:
        raise RunError(f"{', '.join(map(str, dirs))} hold(s) no finished runs yet")
    rows = count_rows(rewards, cfg)
    tests = rank_tests(rewards, cfg) + extra_tests(extras, cfg)
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        write_csv(out / "counts.csv", rows),
        write_csv(out / "extras.csv", extras_rows(extras, cfg)),
    ]
    if tests:
        paths.append(write_csv(out / "rank_tests.csv", tests))
    board = leaderboard(rows, tests, extras, cfg)
    paths.append(write_csv(out / "leaderboard.csv", leaderboard_rows(board)))
    confirm = confirmatory_tests(rewards, cfg)
    if confirm:
        paths.append(write_csv(out / "confirmatory.csv", confirm))
    fixed = fixed_target_rows(rewards, cfg)
    wins = win_rate_rows(rewards, cfg)
    paths.append(write_csv(out / "fixed_target.csv", fixed))
    if wins:
        paths.append(write_csv(out / "win_rate.csv", wins))
    paths += plot(rewards, cfg, out)
    paths += plot_archive(extras, cfg, out)
    paths += plot_anytime(hits(rewards, cfg), wins, cfg, out)
    n_done = {a: sum(1 for r in runs if len(r) >= cfg.budget) for a, runs in rewards.items()}
    missing = [
        f"{algo}: {n - n_done.get(algo, 0)} of {n} seeds unfinished"
        for algo in cfg.algos
        if n_done.get(algo, 0) < (n := cfg.seeds_of(algo))
    ]
    return Shown(cfg, rows, tests, paths, damaged, missing, extras, board, fixed, wins, confirm)


def _show_suite(
    dirs: Sequence[Path],
    cfg: CompareConfig,
    skip_damaged: bool = False,
    out: Path | None = None,
    walking: str | None = None,
):
    """`show` of a suite: every problem's comparison, then the aggregate over the problems
    (`suite`).

    Args:
        dirs: the suite's directory, or several holding shards of one suite.
        cfg: the suite's settings (its config.json).
        skip_damaged, walking: as `show`.
        out: where the aggregate goes, each problem's tables in `out/<problem>`; default: the
            first directory.

    Returns:
        A `Shown` of the suite: per problem its `Shown` (`problems`), the rows of problems.csv
        (`per_problem`) and of aggregate.csv (`aggregate`), what was left out or unfinished
        (each line naming its problem) and every file written. A problem with no finished runs
        yet is named in `missing`.

    Raises:
        RunError: no problem has finished runs.
    """
    out = Path(out) if out is not None else Path(dirs[0])
    parts, missing, damaged, paths = {}, [], [], []
    for problem in cfg.problems:
        where = [problem_dir(d, cfg, problem) for d in dirs]
        if not any((w / "config.json").is_file() for w in where):
            missing.append(f"problem {problem}: not started")
            continue
        try:
            shown = show(where, skip_damaged, problem_dir(out, cfg, problem), walking)
        except RunError as err:
            if "no finished runs" not in str(err):
                raise
            missing.append(f"problem {problem}: no finished runs yet")
            continue
        parts[problem] = shown
        damaged += [f"{problem}: {d}" for d in shown.damaged]
        missing += [f"{problem}: {m}" for m in shown.missing]
        paths += shown.paths
    if not parts:
        raise RunError(f"{', '.join(map(str, dirs))} hold(s) no finished runs on any problem yet")
    rows = problem_rows({p: s.board for p, s in parts.items()}, cfg)
    agg = aggregate(rows, cfg)
    out.mkdir(parents=True, exist_ok=True)
    paths += [write_csv(out / "problems.csv", rows), write_csv(out / "aggregate.csv", agg)]
    paths += plot_profile(profile_curves(rows, cfg), cfg, out)
    return Shown(cfg, [], [], paths, damaged, missing, problems=parts, per_problem=rows,
                 aggregate=agg)  # fmt: skip
