"""The commands that run searches and read their results: search, compare, show, bench, table,
report; and what every command shares (exit codes, notes on stderr, the evaluator).

Each `cmd_*` takes the parsed arguments, checks everything before any work starts, and returns
the exit code. Where the library has a pre-flight, the command uses it rather than checks of its
own: `cmd_search` leaves the budget, seed and run directory to `run_search` (`check_search`, once,
before the first walk), `cmd_compare` leaves all to `run_compare` (which checks before it makes
its evaluator). Modules that import JAX or MuJoCo
are imported inside the command that needs them, so that importing the CLI starts neither (see
`cli.main`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mjxcpg import validate
from mjxcpg.errors import UsageError
from mjxcpg.export import optuna
from mjxcpg.report.page import make_report
from mjxcpg.search.counts import STANDARD_LINES, WALKING, final_counts, short_label
from mjxcpg.search.objective import check_model, make_evaluator, make_objective
from mjxcpg.study import bench
from mjxcpg.study.compare import (
    CompareConfig,
    Shard,
    format_extras,
    format_table,
    format_tests,
    run_compare,
    run_outcomes,
    show,
)

EXIT_OK, EXIT_NOTHING, EXIT_ERROR, EXIT_INTERRUPTED = 0, 1, 2, 130


def say(*lines: str) -> None:
    """Progress and file notes go to stderr, so stdout carries only results (--json)."""
    for line in lines:
        print(line, file=sys.stderr, flush=True)


def evaluator(args, space=None):
    """The evaluator the arguments name: backend, horizon, model, CPG start, problem."""
    problem = getattr(args, "problem", None)
    return make_evaluator(args.backend, args.horizon, args.model, space, args.cpg_start, problem)


# ------------------------------------------------------------------ search
def _options(pairs: list[str] | None) -> dict:
    """--option KEY=VALUE pairs; values are read as JSON where they parse (numbers, true)."""
    out = {}
    for pair in pairs or []:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise UsageError(f"--option expects KEY=VALUE, got {pair!r}")
        if key in out:
            raise UsageError(f"--option {key} is given twice")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def _counts_text(counts: dict) -> str:
    """The counts at each line, one short label and number each."""
    return "  ".join(f"{short_label(line)} {n:4d}" for line, n in counts.items())


def _print_progress(p: dict) -> None:
    """One line on stderr per finished batch of a search."""
    tag = " (replayed from disk)" if p["replayed"] else ""
    say(
        f"[{p['algorithm']}] {p['done']:5d}/{p['budget']}  best {p['best_reward']:+.3f}  "
        f"{_counts_text(p['counts'])}  batch {p['wall_time']:.1f} s{tag}"
    )


def cmd_search(args) -> int:
    """mjxcpg search: run one algorithm against the walk into a run directory."""
    from mjxcpg.algorithms import build as algorithm
    from mjxcpg.search.loop import run_search
    from mjxcpg.search.objective import search_space

    space = search_space(args.open, args.problem)
    algo = algorithm(args.algo, space.dim, _options(args.option))
    check_model(args.model)  # the budget, seed and run directory: run_search's one pre-flight
    ev = evaluator(args, space)
    try:
        history = run_search(
            algo,
            make_objective(ev, args.objective),
            args.budget,
            args.seed,
            args.out,
            resume=args.resume,
            progress=_print_progress,
        )
    except KeyboardInterrupt:
        say(f"interrupted: every finished batch is in {args.out}; rerun with --resume")
        return EXIT_INTERRUPTED
    counts = final_counts(run_outcomes(history), (*STANDARD_LINES, WALKING))
    print(
        f"{args.algo}: {history.n} evaluations, best {history['reward_told'].max():+.3f}; "
        f"{_counts_text(counts)}  ({args.out})"
    )
    return EXIT_OK


# ------------------------------------------------------------------ problems
def cmd_problems(args) -> int:
    """mjxcpg problems: the problems a search can be set, with their spaces and controllers."""
    from dataclasses import asdict

    from mjxcpg.walk.problems import PROBLEMS

    rows = []
    for p in PROBLEMS.values():
        space = p.space()
        rows.append(
            {
                "name": p.name,
                "doc": p.doc,
                "dim": space.dim,
                "open": list(p.open),
                "reset": asdict(p.reset) if p.reset is not None else None,
                "frontal": "phase" in space.names,
            }
        )
    if args.json:
        print(json.dumps(rows, indent=2))
        return EXIT_OK
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        reset = r["reset"]
        feedback = (
            f"reset at {reset['load']:g} N, delay {reset['delay']} steps" if reset else "open loop"
        )
        print(f"{r['name']:<{width}}  {r['dim']:2d} parameters  {feedback:<30}  {r['doc']}")
    return EXIT_OK


# ------------------------------------------------------------------ compare, show
def _print_shown(shown) -> None:
    """A comparison's tables on stdout (a suite's: each problem's, then the aggregate); what
    was left out, and the files written."""
    for d in shown.damaged:
        say(f"left out damaged run {d}")
    for m in shown.missing:
        say(f"not finished: {m}")
    if shown.problems:
        from mjxcpg.study.compare.suite import aggregate_table

        for part in shown.problems.values():
            print(_problem_line(part))
            _print_tables(part)
            print()
        print(aggregate_table(shown.aggregate, shown.cfg).text())
    else:
        say(_problem_line(shown))  # stdout's tables stay those of every comparison before
        _print_tables(shown)
    print("wrote " + ", ".join(str(p) for p in shown.paths))


def _problem_line(shown) -> str:
    """The line naming a comparison's problem and what it searches."""
    from mjxcpg.walk.problems import get

    problem = shown.cfg.problems[0]
    return f"problem {problem}: {get(problem).doc}"


def _print_tables(shown) -> None:
    """One problem's tables: counts, leaderboard, extras, fixed-target, confirmatory, tests."""
    from mjxcpg.study.compare.leaderboard import leaderboard_table

    print(format_table(shown.rows, shown.cfg))
    if len(shown.board) > 1:
        print()
        print(leaderboard_table(shown.board, shown.cfg).text())
    extras = format_extras(shown.extras, shown.cfg)
    if extras:
        print()
        print(extras)
    if shown.fixed_target:
        from mjxcpg.study.compare.anytime import fixed_target_table

        print()
        print(fixed_target_table(shown.fixed_target, shown.cfg).text())
    if shown.confirmatory:
        print()
        print(_confirmatory_text(shown.confirmatory))
    tests = format_tests(shown.tests, shown.cfg)
    if tests:
        print()
        print(tests)


def _confirmatory_text(rows: list[dict]) -> str:
    """The declared family's tests, one line each."""
    lines = [
        f"confirmatory family ({rows[0]['family']} one-sided tests of walking sets at "
        f"{rows[0]['evaluations']} evaluations, Holm within the family):"
    ]
    for r in rows:
        mark = " *" if r["p_holm"] < 0.05 else ""
        lines.append(
            f"  {r['a']} > {r['b']}: IQM {r['iqm_a']:.1f} vs {r['iqm_b']:.1f}, "
            f"p = {r['p']:.3g}, Holm p = {r['p_holm']:.3g}{mark}"
        )
    return "\n".join(lines)


def _compare_config(args) -> CompareConfig:
    """The --config file's settings (else the report's), overridden by the flags given."""
    base = CompareConfig.from_toml(args.config) if args.config else CompareConfig()
    over = {
        k: v
        for k, v in {
            "algos": tuple(args.algos) if args.algos is not None else None,
            "budget": args.budget,
            "seeds": args.seeds,
            "backend": args.backend,
            "horizon": args.horizon,
            "model": str(args.model) if args.model is not None else None,
            "cpg_start": args.cpg_start,
            "objective": args.objective,
            "open": tuple(args.open) if args.open is not None else None,
            "problems": tuple(args.problem) if args.problem is not None else None,
        }.items()
        if v is not None
    }
    return CompareConfig(**{**base.to_dict(), **over})


def cmd_compare(args) -> int:
    """mjxcpg compare: the report's comparison, algorithms x seeds."""
    shard = Shard.parse(args.shard) if args.shard is not None else Shard()
    if args.only is not None:
        shard = Shard(shard.k, shard.n, args.only)
        if not shard.only:
            raise UsageError(f"--only must name at least one algorithm, got {args.only!r}")
    cfg = _compare_config(args)
    try:  # run_compare's pre-flight refuses bad input before any model loads
        shown = run_compare(cfg, args.out, resume=args.resume, shard=shard, records=args.records)
    except KeyboardInterrupt:
        say(
            ("\n" if sys.stderr.isatty() else "")  # a terminal's status line ends first
            + f"interrupted: every finished batch is in {args.out}; "
            "rerun the same command with --resume to carry on"
        )
        return EXIT_INTERRUPTED
    _print_shown(shown)
    return EXIT_OK


def _say_rung(walking: str | None) -> None:
    """Where the walking line stands for another rung than the default, say so."""
    from mjxcpg.walk.verdict import DEFAULT_RUNG, limits_text

    if walking is not None and walking != DEFAULT_RUNG:
        say(
            f"the walking line at rung {walking} ({limits_text(walking)}), re-judged from the "
            "recorded fields; transfers need a re-walk at that rung and are not shown"
        )


def cmd_show(args) -> int:
    """mjxcpg show: reprint a comparison's tables (merging shards)."""
    _say_rung(args.walking)
    _print_shown(show(args.dir, skip_damaged=args.skip_damaged, out=args.out, walking=args.walking))
    return EXIT_OK


def cmd_compact(args) -> int:
    """mjxcpg compact: the compact records of a comparison's finished runs."""
    from mjxcpg.study.compare.records import compact

    if args.dir.resolve() == args.out.resolve():
        raise UsageError(f"--out {args.out} is the comparison itself; name another directory")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} is a file, not a directory")
    t = compact(args.dir, args.out)
    say(
        f"{args.out}: {t['written']} records written ({t['bytes'] / 1024:.0f} KiB), "
        f"{t['kept']} kept, {t['unfinished']} runs unfinished (left out)"
    )
    return EXIT_OK


# ------------------------------------------------------------------ bench, table, report
def cmd_bench(args) -> int:
    """mjxcpg bench: rollouts per second of each backend."""
    bad = [b for b in args.backends if b not in validate.BACKENDS]
    if bad:
        raise UsageError(f"--backends: unknown backend(s) {bad}; choose among {validate.BACKENDS}")
    out = Path(args.out)
    if not out.parent.exists():  # bench makes its directory (runs/ on a fresh clone)
        validate.new_dir(out.parent, "--out directory")
    else:
        validate.out_file(out, "--out file")
    for m in args.model or []:
        check_model(m)
    for name in args.problem or []:
        from mjxcpg.search.objective import check_problem

        check_problem(name)
    sizes = args.sizes or list(bench.LONG_SIZES if args.long else bench.SHORT_SIZES)
    repeats = args.repeats or (bench.LONG_REPEATS if args.long else bench.SHORT_REPEATS)
    # bench.run_bench reads its arguments as the command line gave them.
    ns = argparse.Namespace(
        sizes=",".join(map(str, sizes)),
        backends=",".join(args.backends),
        repeats=repeats,
        out=out,
        models=args.model,
        problems=args.problem,
    )
    return bench.run_bench(ns)


def cmd_table(args) -> int:
    """mjxcpg table: every evaluation as CSV/Parquet, or Optuna storage."""
    from mjxcpg.export import table

    out = table.check_out(args.out)
    if optuna.is_storage(out):  # Optuna storage: one study per run, for optuna-dashboard
        done = optuna.write(table.load_runs(args.source), out, progress=say)
        say(
            f"wrote {out} ({done.trials} evaluations, {len(done.studies)} "
            f"{'study' if len(done.studies) == 1 else 'studies'}); "
            f"view it with: optuna-dashboard {optuna.storage_url(out)}"
        )
        return EXIT_OK
    _say_rung(args.walking)
    cols = table.collect(args.source, args.walking)
    n = len(next(iter(cols.values())))
    say(f"wrote {table.write(cols, out)} ({n} evaluations)")
    return EXIT_OK


def cmd_report(args) -> int:
    """mjxcpg report: one self-contained HTML page of a comparison or run."""
    made = make_report(
        args.dir,
        args.out,
        gaits=args.gaits,
        animations=not args.no_animations,
        skip_damaged=args.skip_damaged,
        model=args.model,
        progress=say,
        walking=args.walking,
    )
    _say_rung(args.walking)
    for d in made.damaged:
        say(f"left out damaged run {d}")
    for m in made.missing:
        say(f"not finished: {m}")
    if made.notice:
        say(f"no animations: {made.notice}")
    size = made.path.stat().st_size / 1e6
    say(
        f"wrote {made.path} ({size:.1f} MB; {made.gaits} gaits, {made.animated} animated; "
        f"{made.seconds:.0f} s)"
    )
    return EXIT_OK
