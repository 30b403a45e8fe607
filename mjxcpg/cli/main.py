"""mjxcpg: tune a CPG walk for a simulated NAO by batched black-box search.

The command line, and the package's one error boundary.

Start-up order matters: XLA reads its device count and MuJoCo its GL backend when first
imported, so `main` sets both (and the compilation cache) before importing anything that
imports JAX or MuJoCo.

Every command checks everything it is given before any work starts, and the library raises
typed errors (`errors.py`, `robot.ModelError`, `render.RenderError`); `main` alone turns them
into one line on stderr, `mjxcpg: error: <message naming the bad value>`, and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from mjxcpg.model.constants import CPG_STARTS

EXIT_OK, EXIT_NOTHING, EXIT_ERROR, EXIT_INTERRUPTED = 0, 1, 2, 130
PROG = "mjxcpg"


def _startup(quiet: bool = True) -> None:
    from mjxcpg.runtime import cache
    from mjxcpg.runtime.devices import use_cpu_cores, use_offscreen_gl

    use_cpu_cores()
    use_offscreen_gl()
    cache.configure()
    if quiet:
        cache.quiet_loader()
    # mujoco.mjx prints "Failed to import warp" to stdout when the optional Warp backend is
    # absent; that would corrupt `--json` output, so the import happens here, quietly.
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        import mujoco.mjx  # noqa: F401


def _say(*lines: str) -> None:
    """Progress and file notes go to stderr, so stdout carries only results (--json)."""
    for line in lines:
        print(line, file=sys.stderr, flush=True)


# ------------------------------------------------------------------ argument types
def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def _positive(text: str) -> int:
    value = _int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value}")
    return value


def _seed(text: str) -> int:
    from mjxcpg.validate import SEED_MAX

    value = _int(text)
    if not 0 <= value <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"must be an integer in [0, {SEED_MAX}], got {value}")
    return value


def _finite(text: str) -> float:
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _positive_list(text: str) -> list[int]:
    parts = [p.strip() for p in text.split(",")]
    if not text.strip() or any(not p for p in parts):
        raise argparse.ArgumentTypeError(
            f"expected comma-separated positive integers, got {text!r}"
        )
    return [_positive(p) for p in parts]


def _names(text: str) -> list[str]:
    parts = [p.strip() for p in text.split(",")]
    if not text.strip() or any(not p for p in parts):
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    if len(set(parts)) != len(parts):
        raise argparse.ArgumentTypeError(f"a name is given twice in {text!r}")
    return parts


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is raised (one line from `main`), not printed and exited."""

    def error(self, message: str):
        from mjxcpg.errors import UsageError

        command = self.prog.removeprefix(PROG).strip()
        raise UsageError(f"{command}: {message}" if command else message)


def _walk_options(
    p: argparse.ArgumentParser, defaults: bool = True, backend: bool = True, run: bool = False
) -> None:
    """--backend, --horizon, --model; `run`: the horizon defaults to a given run's."""
    from mjxcpg.search.objective import default_walk
    from mjxcpg.validate import BACKEND_CHOICES

    walk = default_walk()
    if backend:
        p.add_argument(
            "--backend",
            choices=BACKEND_CHOICES,
            default="auto" if defaults else None,
            help="auto: the backend `mjxcpg bench` measured faster on this host (never benched: "
            "native on a CPU, mjx with an accelerator)",
        )
    p.add_argument(
        "--horizon",
        type=_positive,
        default=walk.horizon if defaults and not run else None,
        help=f"control steps of {walk.control_dt * 1000:g} ms "
        + ("(default: the run's, else " if run else "(default ")
        + f"{walk.horizon} = {walk.horizon * walk.control_dt:g} s)",
    )
    p.add_argument("--model", type=Path, default=None, help="an MJCF file instead of NAO's")
    p.add_argument(
        "--cpg-start",
        choices=CPG_STARTS,
        default=None,
        help=f"how the CPG starts (default {walk.cpg_start}: the pacemaker on its limit cycle; "
        "report: the report's kick, a negative extensor potential)",
    )


def _objective_option(p: argparse.ArgumentParser, default: str | None = "report") -> None:
    from mjxcpg.search.objective import OBJECTIVES

    p.add_argument(
        "--objective",
        type=_objective_name,
        default=default,
        help=f"what the search maximises, one of {', '.join(OBJECTIVES)} (default report: the "
        "report's reward; walk: the report's reward where the walk walks, at most 0 where it "
        "does not)",
    )


def _objective_name(text: str) -> str:
    from mjxcpg.search.objective import OBJECTIVES

    if text not in OBJECTIVES:
        raise argparse.ArgumentTypeError(
            f"unknown objective {text!r}; choose one of {', '.join(OBJECTIVES)}"
        )
    return text


def _evaluator(args, space=None):
    from mjxcpg.search.objective import make_evaluator

    return make_evaluator(args.backend, args.horizon, args.model, space, args.cpg_start)


# ------------------------------------------------------------------ commands
def cmd_render_model(args) -> int:
    from mjxcpg.media.render import render_model
    from mjxcpg.model.robot import load_model
    from mjxcpg.validate import out_file

    out = out_file(args.out, "image")
    model = load_model(args.model)
    _say(f"wrote {render_model(out, model=model, size=(args.width, args.height))}")
    return EXIT_OK


def _run_walk(args, h) -> None:
    """Walk a run's sets as it walked them: its model (checked), its horizon unless given."""
    from mjxcpg.search.context import check_same_model
    from mjxcpg.search.objective import default_walk

    check_same_model(h, args.model)
    walk = h.meta.get("walk") or {}
    if args.horizon is None:
        args.horizon = walk.get("horizon") or default_walk().horizon
    if args.cpg_start is None:
        args.cpg_start = walk.get("cpg_start")


def _best_of_run(args):
    """The physical parameters of the best evaluation recorded in a search run directory."""
    from mjxcpg.errors import UsageError
    from mjxcpg.search.history import History

    run = args.best
    h = History.load(run)
    _run_walk(args, h)
    if h.n == 0 or "params" not in h.field_names:
        raise UsageError(f"{run} holds no evaluated parameter sets")
    i = int(h["reward_told"].argmax())  # the told reward: a NaN is never the best
    _say(f"best of {run}: evaluation {i}, recorded reward {h.reward[i]:+.4f}")
    return h["params"][i]


def cmd_evaluate(args) -> int:
    from mjxcpg.errors import UsageError
    from mjxcpg.search.objective import check_model, default_walk
    from mjxcpg.validate import out_file
    from mjxcpg.walk import gait
    from mjxcpg.walk.space import SearchSpace

    space = SearchSpace.default()
    if args.best is not None:
        x = _best_of_run(args)
    else:
        args.horizon = args.horizon or default_walk().horizon
        try:
            x = space.validate(space.parse(args.params)[None])[0]
        except ValueError as err:
            raise UsageError(f"--params {args.params}: {err}") from None
    for flag in ("render", "plot", "export"):
        if getattr(args, flag) is not None:
            out_file(getattr(args, flag), f"--{flag} file")
    if args.render is not None and args.render.suffix.lower() not in (".gif", ".png"):
        raise UsageError(f"--render {args.render}: write a .gif, or a .png frame strip")
    if args.plot is not None:
        from matplotlib.figure import Figure

        kinds = Figure().canvas.get_supported_filetypes()
        if args.plot.suffix.lower().lstrip(".") not in kinds:
            raise UsageError(f"--plot {args.plot}: the suffix must be one of .{', .'.join(kinds)}")
    if args.view:
        from mjxcpg.media.view import ViewError, check_display, seconds_from_env

        view_seconds = seconds_from_env()
        try:
            check_display()
        except ViewError as err:
            raise UsageError(f"--view needs a display: {err}") from None
    check_model(args.model)
    ev = _evaluator(args, space)
    trace = ev.trace(x)
    res = dict(trace.result)
    res["gait"] = gait.analyse(ev.model, trace.qpos).as_dict()
    res["params"] = dict(zip(space.names, map(float, x), strict=True))
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(
            f"reward {res['reward']:+.4f}  fell {res['fell']}  steps {res['steps']}  "
            f"dx {res['dx']:+.4f} m  dy {res['dy']:+.4f} m"
            + ("  (diverged)" if res["diverged"] else "")
        )
        g = res["gait"]
        print(
            f"gait: lifts L/R {g['lifts'][0]}/{g['lifts'][1]}, alternation {g['alternation']:.2f}, "
            f"travel in the air L/R {g['air_travel'][0]:.0%}/{g['air_travel'][1]:.0%}, "
            f"walking {g['walking']}"
        )
    if args.export:
        from mjxcpg.export.naoqi import fall_note, write_naoqi

        _say(f"wrote {write_naoqi(trace, args.export, space)}")
        if note := fall_note(trace):
            _say(f"note: {note}")
    if args.plot:
        from mjxcpg.media.plots import plot_walk

        _say(f"wrote {plot_walk(ev.model, trace, args.plot)}")
    if args.render:
        from mjxcpg.media.render import render_walk

        _say(f"wrote {render_walk(ev.model, trace.qpos, args.render, trace.control_dt)}")
    if args.view:  # last: it runs until its window is closed (Ctrl-C: exit code 130)
        from mjxcpg.media.view import replay

        def opened() -> None:
            _say("replaying the walk in the viewer at real time; close its window to end")

        replay(ev.model, trace.qpos, trace.control_dt, seconds=view_seconds, on_open=opened)
    return EXIT_OK


def cmd_sweep(args) -> int:
    from mjxcpg.search.objective import check_model
    from mjxcpg.study.sweep import report, run_sweep
    from mjxcpg.validate import new_dir

    new_dir(args.out, "sweep directory")
    check_model(args.model)
    summary = run_sweep(
        _evaluator(args), args.n, args.seed, args.out, args.render_best, args.objective
    )
    print("\n".join(report(summary)))
    return EXIT_OK


def _options(pairs: list[str] | None) -> dict:
    """--option KEY=VALUE pairs; values are read as JSON where they parse (numbers, true)."""
    from mjxcpg.errors import UsageError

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
    from mjxcpg.search.counts import short_label

    return "  ".join(f"{short_label(line)} {n:4d}" for line, n in counts.items())


def _print_progress(p: dict) -> None:
    tag = " (replayed from disk)" if p["replayed"] else ""
    _say(
        f"[{p['algorithm']}] {p['done']:5d}/{p['budget']}  best {p['best_reward']:+.3f}  "
        f"{_counts_text(p['counts'])}  batch {p['wall_time']:.1f} s{tag}"
    )


def cmd_search(args) -> int:
    from mjxcpg.algorithms import budget_fits
    from mjxcpg.algorithms import build as algorithm
    from mjxcpg.search.counts import final_counts
    from mjxcpg.search.loop import check_out_dir, run_search
    from mjxcpg.search.objective import check_model, make_objective
    from mjxcpg.walk.space import SearchSpace

    space = SearchSpace.default()
    algo = algorithm(args.algo, space.dim, _options(args.option))
    budget_fits(algo, args.budget)
    check_out_dir(args.out, args.resume)
    if args.resume and (args.out / "meta.json").exists():
        from mjxcpg.search.history import History

        History.load(args.out)  # a damaged or edited run is refused before the model loads
    check_model(args.model)
    ev = _evaluator(args, space)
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
        _say(f"interrupted: every finished batch is in {args.out}; rerun with --resume")
        return EXIT_INTERRUPTED
    from mjxcpg.search.counts import STANDARD_LINES, WALKING
    from mjxcpg.study.compare import run_outcomes

    counts = final_counts(run_outcomes(history), (*STANDARD_LINES, WALKING))
    print(
        f"{args.algo}: {history.n} evaluations, best {history['reward_told'].max():+.3f}; "
        f"{_counts_text(counts)}  ({args.out})"
    )
    return EXIT_OK


def _print_shown(shown) -> None:
    from mjxcpg.study.compare import format_extras, format_table, format_tests

    for d in shown.damaged:
        _say(f"left out damaged run {d}")
    for m in shown.missing:
        _say(f"not finished: {m}")
    print(format_table(shown.rows, shown.cfg))
    extras = format_extras(shown.extras, shown.cfg)
    if extras:
        print()
        print(extras)
    tests = format_tests(shown.tests, shown.cfg)
    if tests:
        print()
        print(tests)
    print("wrote " + ", ".join(str(p) for p in shown.paths))


def cmd_compare(args) -> int:
    from mjxcpg.study.compare import CompareConfig, Shard, check, run_compare

    shard = Shard.parse(args.shard) if args.shard is not None else Shard()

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
        }.items()
        if v is not None
    }
    cfg = CompareConfig(**{**base.to_dict(), **over})
    check(cfg, args.out, args.resume, shard)
    try:
        shown = run_compare(cfg, args.out, resume=args.resume, shard=shard)
    except KeyboardInterrupt:
        _say(
            ("\n" if sys.stderr.isatty() else "")  # a terminal's status line ends first
            + f"interrupted: every finished batch is in {args.out}; "
            "rerun the same command with --resume to carry on"
        )
        return EXIT_INTERRUPTED
    _print_shown(shown)
    return EXIT_OK


def cmd_show(args) -> int:
    from mjxcpg.study.compare import show

    _print_shown(show(args.dir, skip_damaged=args.skip_damaged, out=args.out))
    return EXIT_OK


def cmd_robustness(args) -> int:
    from mjxcpg.search.context import walk_context
    from mjxcpg.search.history import History
    from mjxcpg.search.objective import check_model, make_evaluator
    from mjxcpg.study.robustness import recheck
    from mjxcpg.validate import existing_dir, out_file

    existing_dir(args.run, "run directory")
    h = History.load(args.run)
    path = out_file(Path(args.run) / "robustness.json", "robustness report")
    check_model(args.model)
    _run_walk(args, h)
    if h.n == 0 or "params" not in h.field_names:
        _say(f"{args.run} holds no evaluated parameter sets")
        return EXIT_NOTHING
    x = h["params"][h["reward_told"] >= args.line]
    if len(x) == 0:
        _say(f"no parameter set in {args.run} reached {args.line}")
        return EXIT_NOTHING
    # Per-walk perturbed models need mujoco.batch: the native backend, whatever the run used.
    ev = make_evaluator("native", args.horizon, args.model, cpg_start=args.cpg_start)
    out = recheck(ev, x, trials=args.trials, seed=args.seed)
    out["line"], out["n_sets"] = args.line, len(x)
    out["context"] = walk_context(ev)
    path.write_text(json.dumps(out, indent=1))
    print(
        f"{len(x)} sets >= {args.line}, {args.trials} perturbed walks each: "
        f"fell {out['fell_fraction']:.1%}, still >= 0.07 {out['fraction_at_or_above_0.07']:.1%}, "
        f"still >= 0.1 {out['fraction_at_or_above_0.1']:.1%}, "
        f"still walking {out['fraction_walking']:.1%}  (wrote {path})"
    )
    return EXIT_OK


def cmd_bench(args) -> int:
    from mjxcpg.errors import UsageError
    from mjxcpg.study.bench import run_bench
    from mjxcpg.validate import BACKENDS, out_file

    bad = [b for b in args.backends if b not in BACKENDS]
    if bad:
        raise UsageError(f"--backends: unknown backend(s) {bad}; choose among {BACKENDS}")
    out = Path(args.out)
    if not out.parent.exists():  # bench makes its directory (runs/ on a fresh clone)
        from mjxcpg.validate import new_dir

        new_dir(out.parent, "--out directory")
    else:
        out_file(out, "--out file")
    from mjxcpg.search.objective import check_model
    from mjxcpg.study import bench

    for m in args.model or []:
        check_model(m)
    sizes = args.sizes or list(bench.LONG_SIZES if args.long else bench.SHORT_SIZES)
    repeats = args.repeats or (bench.LONG_REPEATS if args.long else bench.SHORT_REPEATS)
    # bench.run_bench reads its arguments as the command line gave them.
    ns = argparse.Namespace(
        sizes=",".join(map(str, sizes)),
        backends=",".join(args.backends),
        repeats=repeats,
        out=out,
        models=args.model,
    )
    return run_bench(ns)


def cmd_table(args) -> int:
    from mjxcpg.export import optuna as studies
    from mjxcpg.export import table

    out = table.check_out(args.out)
    if studies.is_storage(out):  # Optuna storage: one study per run, for optuna-dashboard
        done = studies.write(table.load_runs(args.source), out, progress=_say)
        _say(
            f"wrote {out} ({done.trials} evaluations, {len(done.studies)} "
            f"{'study' if len(done.studies) == 1 else 'studies'}); "
            f"view it with: optuna-dashboard {studies.storage_url(out)}"
        )
        return EXIT_OK
    cols = table.collect(args.source)
    n = len(next(iter(cols.values())))
    _say(f"wrote {table.write(cols, out)} ({n} evaluations)")
    return EXIT_OK


def cmd_report(args) -> int:
    from mjxcpg.report.page import make_report

    made = make_report(
        args.dir,
        args.out,
        gaits=args.gaits,
        animations=not args.no_animations,
        skip_damaged=args.skip_damaged,
        model=args.model,
        progress=_say,
    )
    for d in made.damaged:
        _say(f"left out damaged run {d}")
    for m in made.missing:
        _say(f"not finished: {m}")
    if made.notice:
        _say(f"no animations: {made.notice}")
    size = made.path.stat().st_size / 1e6
    _say(
        f"wrote {made.path} ({size:.1f} MB; {made.gaits} gaits, {made.animated} animated; "
        f"{made.seconds:.0f} s)"
    )
    return EXIT_OK


# ------------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for the tests)."""
    from mjxcpg.algorithms import ALGORITHMS
    from mjxcpg.study.compare import CompareConfig
    from mjxcpg.validate import BACKENDS

    algos = ", ".join(ALGORITHMS)
    report = CompareConfig.__dataclass_fields__  # the report's defaults: budget, seeds
    p = _Parser(prog=PROG, description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("render-model", help="render NAO standing to a PNG")
    r.add_argument("out", type=Path)
    r.add_argument("--width", type=_positive, default=640)
    r.add_argument("--height", type=_positive, default=480)
    r.add_argument("--model", type=Path, default=None, help="an MJCF file instead of NAO's")
    r.set_defaults(func=cmd_render_model)

    e = sub.add_parser("evaluate", help="walk one parameter set and print its reward")
    which = e.add_mutually_exclusive_group(required=True)
    which.add_argument("--params", help="GAIN1..GAIN6,BIAS1..BIAS4 comma-separated, physical units")
    which.add_argument("--best", type=Path, help="the best set of a search run directory")
    _walk_options(e, run=True)
    e.add_argument("--json", action="store_true", help="print the result as JSON")
    e.add_argument("--render", type=Path, help="write the walk as a GIF (or .png frame strip)")
    e.add_argument("--plot", type=Path, help="PNG of joint targets, measured angles, feet path")
    e.add_argument("--export", type=Path, help="NAOqi angleInterpolation JSON of the walk")
    e.add_argument(
        "--view",
        action="store_true",
        help="then replay the walk in MuJoCo's interactive viewer at real time, looping until "
        "its window is closed (needs a display); goes with --json, --render, --plot and "
        "--export, which are done first",
    )
    e.set_defaults(func=cmd_evaluate)

    s = sub.add_parser("sweep", help="uniform random parameter sets: reward distribution")
    s.add_argument("-n", type=_positive, default=report["budget"].default)
    s.add_argument("--seed", type=_seed, default=0)
    s.add_argument("--out", type=Path, default=Path("runs/sweep"))
    s.add_argument("--render-best", action="store_true", help="GIF of the best walking set")
    _walk_options(s)
    _objective_option(s)
    s.set_defaults(func=cmd_sweep)

    c = sub.add_parser("compare", help="the report's comparison: algorithms x seeds, counts")
    default_algos = ",".join(report["algos"].default)
    c.add_argument(
        "--algos", type=_names, help=f"comma-separated among {algos} (default {default_algos})"
    )
    budget, seeds = report["budget"].default, report["seeds"].default
    c.add_argument("--budget", type=_positive, help=f"evaluations per run (default {budget})")
    c.add_argument("--seeds", type=_positive, help=f"independent repetitions (default {seeds})")
    _walk_options(c, defaults=False)  # unset: the --config file's value, else the default
    _objective_option(c, default=None)
    c.add_argument("--config", type=Path, help="TOML settings, e.g. experiments/report.toml")
    c.add_argument("--out", type=Path, default=Path("runs/compare"))
    c.add_argument("--resume", action="store_true", help="continue an interrupted comparison")
    c.add_argument(
        "--shard",
        metavar="K/N",
        help="run only shard K of N of the (algorithm, seed) runs (an array job's task); "
        "`mjxcpg show` merges the shards",
    )
    c.set_defaults(func=cmd_compare)

    w = sub.add_parser(
        "show", help="reprint the tables and redraw the figure of a comparison (merging shards)"
    )
    w.add_argument("dir", type=Path, nargs="+", help="comparison directories (shards of one)")
    w.add_argument(
        "--out", type=Path, help="where the merged tables and figure go (default: the first DIR)"
    )
    w.add_argument("--skip-damaged", action="store_true", help="leave damaged runs out, named")
    w.set_defaults(func=cmd_show)

    q = sub.add_parser("search", help="run one search algorithm against the walk")
    q.add_argument("--algo", required=True, help=algos)
    q.add_argument("--budget", type=_positive, default=report["budget"].default)
    q.add_argument("--seed", type=_seed, default=0)
    q.add_argument("--out", type=Path, required=True, help="run directory (never overwritten)")
    q.add_argument("--resume", action="store_true", help="continue an interrupted run in --out")
    q.add_argument("--option", action="append", help="algorithm option KEY=VALUE (repeatable)")
    _walk_options(q)
    _objective_option(q)
    q.set_defaults(func=cmd_search)

    r = sub.add_parser("robustness", help="re-walk a run's qualified sets on perturbed robots")
    r.add_argument("run", type=Path, help="a search run directory (mjxcpg search --out)")
    r.add_argument("--line", type=_finite, default=0.1, help="re-check the sets at or above this")
    r.add_argument("--trials", type=_positive, default=16)
    r.add_argument("--seed", type=_seed, default=0)
    _walk_options(r, backend=False, run=True)  # perturbed models run on the native backend
    r.set_defaults(func=cmd_robustness)

    b = sub.add_parser("bench", help="rollouts per second, MJX and native")
    b.add_argument(
        "--sizes",
        type=_positive_list,
        default=None,
        help="batch sizes (default 32; with --long 1,30,300,1200)",
    )
    b.add_argument("--repeats", type=_positive, default=None, help="default 1; with --long 3")
    b.add_argument(
        "--long",
        action="store_true",
        help="the long form: batches of 1 to 1200, 3 repeats (tens of minutes on 2 cores)",
    )
    b.add_argument(
        "--model",
        type=Path,
        action="append",
        default=None,
        help="an MJCF file to bench (repeatable: several are benched in one run, with the "
        "ratios of the first to the others); default NAO's",
    )
    b.add_argument("--out", type=Path, default=Path("runs/bench.json"))
    b.add_argument(
        "--backends",
        type=_names,
        default=list(BACKENDS),
        help="comma-separated among " + ", ".join(BACKENDS),
    )
    b.set_defaults(func=cmd_bench)

    t = sub.add_parser("table", help="every evaluation of a run or comparison as CSV/Parquet")
    t.add_argument("source", type=Path, help="a run (search --out) or comparison directory")
    t.add_argument(
        "--out",
        type=Path,
        required=True,
        help="FILE.csv or FILE.parquet; FILE.db/.sqlite (SQLite) or FILE.log (journal): Optuna "
        "storage for optuna-dashboard, one study per run",
    )
    t.set_defaults(func=cmd_table)

    h = sub.add_parser(
        "report", help="one self-contained HTML page of a comparison or run, to share"
    )
    h.add_argument("dir", type=Path, nargs="+", help="a comparison (or its shards), or one run")
    h.add_argument("--out", type=Path, required=True, help="the page: FILE.html or FILE.htm")
    h.add_argument("--gaits", type=_positive, default=3, help="best gaits per algorithm (3)")
    h.add_argument("--no-animations", action="store_true", help="no re-walks, no animations")
    h.add_argument("--skip-damaged", action="store_true", help="leave damaged runs out, named")
    h.add_argument(
        "--model",
        type=Path,
        default=None,
        help="the model file the runs were walked on, to "
        "re-walk their gaits (default: the comparison's, else NAO's)",
    )
    h.set_defaults(func=cmd_report)
    return p


def _handled() -> tuple[type[BaseException], ...]:
    """The errors `main` reports in one line: the package's own, and the OS's (a path)."""
    from mjxcpg.media.render import RenderError
    from mjxcpg.model.robot import ModelError

    return (ValueError, ModelError, RenderError, OSError)


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    if isinstance(err, OSError) and err.filename is not None and str(err.filename) not in text:
        text = f"{err.filename}: {text}"
    return text


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `mjxcpg` console script; returns the exit code.

    Called with `argv` (tests, notebooks) it leaves the process's stderr descriptor alone: the
    caller (pytest's capture, a kernel) owns it.
    """
    _startup(quiet=argv is None)
    if argv is None:  # the console script: a library warning is one line too
        import warnings

        warnings.formatwarning = lambda message, *_, **__: f"{PROG}: warning: {message}\n"
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except SystemExit as exc:  # --help, --version: argparse's own exit
        return exc.code if isinstance(exc.code, int) else EXIT_OK
    except KeyboardInterrupt:  # search and compare say how to resume; elsewhere nothing to keep
        print(f"{PROG}: interrupted", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    except _handled() as err:
        if os.environ.get("MJXCPG_DEBUG"):  # a developer chasing where an error came from
            raise
        print(f"{PROG}: error: {_one_line(err)}", file=sys.stderr, flush=True)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
