"""Running a comparison: the pre-flight `check_compare` (everything that can be refused before a
walk) and `run_compare`, which runs every (algorithm, seed) of it, or of one shard, into a
directory."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from mjxcpg.errors import RunError
from mjxcpg.runtime.files import write_text
from mjxcpg.runtime.lock import LOCK_FILE, DirLock
from mjxcpg.study.compare.config import (
    CONFIG_FILE,
    CompareConfig,
    Shard,
    check_same_config,
    problem_dir,
    run_dir,
    shard_runs,
)
from mjxcpg.study.compare.progress import Progress
from mjxcpg.study.compare.results import check_transfers
from mjxcpg.study.compare.shown import Shown, show

__all__ = ["check_compare", "run_compare", "timing_file"]


def check_compare(
    cfg: CompareConfig, out: Path, resume: bool = False, shard: Shard | None = None
) -> dict:
    """Check everything before a walk: algorithms and options, budgets, out, resume, model.

    A shard may join a directory that holds the same comparison (other shards' runs), but its
    own runs must be new unless `resume`.

    Args:
        cfg: the comparison's settings.
        out: the comparison directory.
        resume: carry on the runs already in `out`.
        shard: the shard to run; None: the whole comparison.

    Returns:
        The built algorithms by name (for the dimension of the default space).

    Raises:
        UsageError: bad algorithm options, a budget an algorithm cannot use, `out` not new
            where it must be, a bad model file.
        RunError: `out` holds other settings, or a shard's run exists without `resume`.
        HistoryError: with `resume`, one of the shard's runs is damaged.
    """
    from mjxcpg.algorithms import budget_fits
    from mjxcpg.algorithms import build as algorithm
    from mjxcpg.search.history import History
    from mjxcpg.search.objective import check_model
    from mjxcpg.validate import new_dir

    shard = shard or Shard()
    if cfg.suite:
        return _check_suite(cfg, Path(out), resume, shard)
    shard.check(cfg)
    dim = cfg.space().dim
    algs = {}
    for name in cfg.algos:
        algs[name] = algorithm(name, dim, dict(cfg.options.get(name, {})))
        budget_fits(algs[name], cfg.budget)
    out = Path(out)
    has_content = out.is_dir() and any(p.name != LOCK_FILE for p in out.iterdir())
    if has_content and (resume or not shard.whole):
        check_same_config(cfg, out)
        for algo, seed in shard_runs(cfg, shard):
            path = run_dir(out, algo, seed)
            if not (path / "meta.json").exists():
                continue
            if not resume:
                raise RunError(
                    f"{path} exists: shard {shard} has run here before; pass --resume to carry "
                    "it on (runs are never overwritten)"
                )
            History.load(path)  # a damaged or edited run is refused before any walk
    else:
        new_dir(out, "comparison directory")
    check_model(cfg.model)
    return algs


def _check_suite(cfg: CompareConfig, out: Path, resume: bool, shard: Shard) -> dict:
    """`check_compare` of a suite: its directory, then every problem's comparison in it.

    Returns:
        The built algorithms by problem, then by name.
    """
    from mjxcpg.validate import new_dir

    shard.check(cfg)
    has_content = out.is_dir() and any(p.name != LOCK_FILE for p in out.iterdir())
    if has_content and (resume or not shard.whole):
        check_same_config(cfg, out)
    else:
        new_dir(out, "comparison directory")
    return {
        p: check_compare(cfg.of_problem(p), problem_dir(out, cfg, p), resume, on)
        for p in cfg.problems
        if (on := _on(shard, cfg, p)) is not None
    }


def _on(shard: Shard, cfg: CompareConfig, problem: str) -> Shard | None:
    """`shard` on one problem of a suite: its `only` cut to the algorithms compared there;
    None where it names none of them (the shard makes no run there)."""
    if not shard.only:
        return shard
    there = tuple(a for a in shard.only if a in cfg.algos_on.get(problem, cfg.algos))
    return Shard(shard.k, shard.n, there) if there else None


def timing_file(shard: Shard) -> str:
    """The file a run of `shard` records its wall time in.

    Args:
        shard: the shard (the whole comparison by default).

    Returns:
        "timing.json", or "timing_shard_K_of_N.json" for a shard (with the `only` algorithms'
        directory names after it, "timing_shard_1_of_2_random_ga.json").
    """
    if shard.whole:
        return "timing.json"
    from mjxcpg.algorithms.registry import dir_name

    only = "".join(f"_{dir_name(a)}" for a in shard.only)
    return f"timing_shard_{shard.k}_of_{shard.n}{only}.json"


def _write_config(cfg: CompareConfig, out: Path) -> None:
    """config.json, written whole (shards sharing a directory may race to write the same text)."""
    path = out / CONFIG_FILE
    if path.exists():
        # Again under the lock, on purpose: another shard may have written it since the pre-flight.
        check_same_config(cfg, out)
        return
    write_text(path, json.dumps(cfg.to_dict(), indent=2))


def run_compare(
    cfg: CompareConfig,
    out: Path,
    resume: bool = False,
    evaluator=None,
    progress: bool = True,
    shard: Shard | None = None,
    records: Path | None = None,
) -> Shown:
    """Run the comparison (or shard `shard` of it) into `out`, then tabulate what is there.

    Ctrl-C (KeyboardInterrupt) propagates: every finished batch is on disk, and the same
    call with resume=True carries on. An unsharded comparison holds the directory's lock
    throughout; a shard holds it only while it writes config.json (its runs lock themselves),
    so shards sharing a directory run side by side. Each finished run gets its transfer check.

    Args:
        cfg: the comparison's settings.
        out: the comparison directory.
        resume: carry on the runs already in `out`.
        evaluator: what walks the parameter sets; None: one made from `cfg`.
        progress: print the status line (`Progress`) and transfer checks on stderr.
        shard: the shard to run; None: the whole comparison.
        records: a directory of the same comparison's compact records (`records.compact`):
            the runs it holds a record of are not made again (a study continued in another
            session, its earlier runs kept only as records); None: none skipped.

    Returns:
        `show(out)`: the tables of everything in `out`, including other shards' runs.

    Raises:
        UsageError, RunError, HistoryError: as `check_compare` (before any model loads).
        RunLocked: another process writes `out`.
        KeyboardInterrupt: Ctrl-C.
    """
    from mjxcpg import algorithms
    from mjxcpg.search.loop import run_search
    from mjxcpg.search.objective import make_evaluator, make_objective

    shard = shard or Shard()
    out = Path(out)
    if records is not None:
        check_same_config(cfg, Path(records))  # the records must be of this comparison
    if cfg.suite:
        return _run_suite(cfg, out, resume, evaluator, progress, shard, records)
    algs = check_compare(cfg, out, resume, shard)  # the pre-flight, before the evaluator is made
    runs = [r for r in shard_runs(cfg, shard) if not _recorded(records, *r)]
    if evaluator is None:
        evaluator = make_evaluator(
            cfg.backend,
            cfg.horizon,
            cfg.model,
            cfg.space(),
            cpg_start=cfg.cpg_start,
            problem=cfg.problems[0],
        )
    objective = make_objective(evaluator, cfg.objective)
    out.mkdir(parents=True, exist_ok=True)
    lock = DirLock(out)
    lock.acquire()
    try:
        _write_config(cfg, out)
        if not shard.whole:
            lock.release()
        meter = Progress([a for a, _ in runs], cfg.budget)
        checker = None  # the transfer checks' evaluator (per-walk models), made when first needed
        for algo, seed in runs:
            path = run_dir(out, algo, seed)
            meter.start_run(seed)
            run_search(
                algorithms.make(algo, algs[algo].dim, **cfg.options.get(algo, {})),
                objective,
                cfg.budget,
                seed,
                path,
                resume=resume and path.exists(),
                progress=meter if progress else None,
            )
            if checker is None:
                checker = evaluator.with_capability("per_walk_models")
            check_transfers(path, algo, seed, cfg.budget, checker, progress)
            if progress and sys.stderr.isatty():
                print(file=sys.stderr)  # ends the run's status line
        timing = {"wall_s": meter.elapsed(), "shard": str(shard), "runs": len(runs)}
        write_text(out / timing_file(shard), json.dumps(timing, indent=2))
    finally:
        lock.release()
    return show([out])


def _recorded(records: Path | None, algo: str, seed: int) -> bool:
    """Whether `records` holds the compact record of `algo`'s run of `seed`."""
    from mjxcpg.study.compare.records import RECORD_FILE

    return records is not None and (run_dir(records, algo, seed) / RECORD_FILE).exists()


def _run_suite(
    cfg: CompareConfig,
    out: Path,
    resume: bool,
    evaluator,
    progress: bool,
    shard: Shard,
    records: Path | None = None,
) -> Shown:
    """`run_compare` of a suite: its config.json, then each problem's comparison in
    `problem_dir`, one after the other (each with its own evaluator), then `show` of them all."""
    from mjxcpg.errors import UsageError

    if evaluator is not None:
        raise UsageError(
            f"a comparison over problems ({', '.join(cfg.problems)}) walks each on its own "
            "evaluator; pass none"
        )
    _check_suite(cfg, out, resume, shard)  # every problem's pre-flight before the first walk
    out.mkdir(parents=True, exist_ok=True)
    with DirLock(out):
        _write_config(cfg, out)
    for problem in cfg.problems:
        on = _on(shard, cfg, problem)
        if on is None:
            continue
        where = problem_dir(out, cfg, problem)
        if progress:
            print(f"problem {problem}: {where}", file=sys.stderr, flush=True)
        part = None if records is None else problem_dir(Path(records), cfg, problem)
        if part is not None and not (part / CONFIG_FILE).is_file():
            part = None  # no record of this problem yet
        run_compare(cfg.of_problem(problem), where, resume, None, progress, on, part)
    return show([out])
