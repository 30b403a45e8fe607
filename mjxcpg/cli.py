"""The `mjxcpg` command line.

Start-up order matters: XLA reads its device count and MuJoCo its GL backend when first
imported, so `main` sets both before importing anything that imports JAX or MuJoCo.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def _startup() -> None:
    from mjxcpg.devices import use_cpu_cores, use_offscreen_gl

    use_cpu_cores()
    use_offscreen_gl()
    os.environ.setdefault(
        "JAX_COMPILATION_CACHE_DIR", str(Path.home() / ".cache" / "mjxcpg" / "jax")
    )
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "1")
    # mujoco.mjx prints "Failed to import warp" to stdout when the optional Warp backend is
    # absent; that would corrupt `--json` output, so the import happens here, quietly.
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        import mujoco.mjx  # noqa: F401


def _walk_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--backend",
        choices=("auto", "mjx", "native"),
        default="auto",
        help="auto: native (MuJoCo C) on a CPU-only host, mjx where JAX sees a GPU",
    )
    p.add_argument("--horizon", type=int, default=600, help="control steps of 10 ms (600 = 6 s)")
    p.add_argument("--model", type=Path, default=None, help="an MJCF to use instead of NAO's")


def _evaluator(args, space=None):
    from mjxcpg.evaluator import Evaluator
    from mjxcpg.robot import load_model
    from mjxcpg.rollout import WalkConfig
    from mjxcpg.space import SearchSpace

    return Evaluator(
        space=space or SearchSpace.default(),
        backend=args.backend,
        cfg=WalkConfig(horizon=args.horizon),
        model=load_model(args.model),
    )


def cmd_render_model(args) -> int:
    from mjxcpg.render import RenderError, render_model

    try:
        out = render_model(args.out, size=(args.width, args.height))
    except RenderError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


def _best_of_run(run: Path):
    """The physical parameters of the best evaluation recorded in a search run directory."""
    from mjxcpg.history import History

    h = History.load(run)
    if h.n == 0 or "params" not in h.field_names:
        raise ValueError(f"{run} holds no evaluated parameter sets")
    i = int(h.reward.argmax())
    print(f"best of {run}: evaluation {i}, recorded reward {h.reward[i]:+.4f}", file=sys.stderr)
    return h["params"][i]


def cmd_evaluate(args) -> int:
    from mjxcpg import gait
    from mjxcpg.space import SearchSpace

    space = SearchSpace.default()
    try:
        if args.best is not None:
            x = _best_of_run(args.best)
        else:
            x = space.parse(args.params)
        space.validate(x[None])
    except (ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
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
        from mjxcpg.export import LimitError, write_naoqi

        try:
            print(f"wrote {write_naoqi(trace, args.export, space)}", file=sys.stderr)
        except LimitError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
    if args.plot:
        from mjxcpg.plots import plot_walk

        print(f"wrote {plot_walk(ev.model, trace, args.plot)}", file=sys.stderr)
    if args.render:
        from mjxcpg.render import RenderError, render_walk

        try:
            out = render_walk(ev.model, trace.qpos, args.render, control_dt=trace.control_dt)
        except RenderError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        print(f"wrote {out}", file=sys.stderr)
    return 0


def cmd_sweep(args) -> int:
    from mjxcpg.sweep import run_sweep

    return run_sweep(args)


def _options(pairs: list[str]) -> dict:
    """--option KEY=VALUE pairs; values are read as JSON where they parse (numbers, true)."""
    out = {}
    for pair in pairs or []:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ValueError(f"--option expects KEY=VALUE, got {pair!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def make_objective(evaluator):
    """The search objective: unit-cube points -> walk results, parameters in physical units."""

    def objective(u):
        x = evaluator.space.from_unit(u)
        return {**evaluator(x).as_dict(), "params": x}

    return objective


def _print_progress(p: dict) -> None:
    c = p["counts"]
    tag = " (replayed from disk)" if p["replayed"] else ""
    print(
        f"[{p['algorithm']}] {p['done']:5d}/{p['budget']}  best {p['best_reward']:+.3f}  "
        f"fell(<-0.1) {c[-0.1]:4d}  >=0.07 {c[0.07]:3d}  >=0.1 {c[0.1]:3d}  "
        f"batch {p['wall_time']:.1f} s{tag}",
        file=sys.stderr,
        flush=True,
    )


def cmd_search(args) -> int:
    from mjxcpg import algorithms
    from mjxcpg.metrics import final_counts
    from mjxcpg.search import run_search
    from mjxcpg.space import SearchSpace

    space = SearchSpace.default()
    try:  # bad names and options fail before any model is built
        algo = algorithms.make(args.algo, space.dim, **_options(args.option))
    except (ValueError, TypeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    ev = _evaluator(args, space)
    try:
        history = run_search(
            algo,
            make_objective(ev),
            args.budget,
            args.seed,
            args.out,
            resume=args.resume,
            progress=_print_progress,
        )
    except (ValueError, FileExistsError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            f"interrupted: every finished batch is in {args.out}; rerun with --resume",
            file=sys.stderr,
        )
        return 130
    counts = final_counts(history.reward)
    print(
        f"{args.algo}: {history.n} evaluations, best {history.reward.max():+.3f}; "
        f"< -0.1: {counts[-0.1]}, >= 0.07: {counts[0.07]}, >= 0.1: {counts[0.1]}  ({args.out})"
    )
    return 0


def cmd_compare(args) -> int:
    from mjxcpg.compare import CompareConfig, run_compare

    try:
        base = CompareConfig.from_toml(args.config) if args.config else CompareConfig()
        over = {
            k: v
            for k, v in {
                "algos": tuple(args.algos.split(",")) if args.algos else None,
                "budget": args.budget,
                "seeds": args.seeds,
                "backend": args.backend,
                "horizon": args.horizon,
            }.items()
            if v is not None
        }
        cfg = CompareConfig(**{**base.to_dict(), **over})
    except (ValueError, TypeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return run_compare(cfg, args.out, resume=args.resume)


def cmd_show(args) -> int:
    from mjxcpg.compare import show

    return show(args.dir)


def cmd_robustness(args) -> int:
    from mjxcpg.history import History, HistoryError
    from mjxcpg.robustness import recheck

    try:
        h = History.load(args.run)
    except (HistoryError, FileNotFoundError, OSError) as err:
        print(f"error: cannot read run {args.run}: {err}", file=sys.stderr)
        return 2
    x = h["params"][h.reward >= args.line]
    if len(x) == 0:
        print(f"no parameter set in {args.run} reached {args.line}", file=sys.stderr)
        return 1
    args.backend = "native"  # per-walk perturbed models run on mujoco.batch
    out = recheck(_evaluator(args), x, trials=args.trials, seed=args.seed)
    out["line"], out["n_sets"] = args.line, len(x)
    path = Path(args.run) / "robustness.json"
    path.write_text(json.dumps(out, indent=1))
    print(
        f"{len(x)} sets >= {args.line}, {args.trials} perturbed walks each: "
        f"fell {out['fell_fraction']:.1%}, still >= 0.07 {out['fraction_at_or_above_0.07']:.1%}, "
        f"still >= 0.1 {out['fraction_at_or_above_0.1']:.1%}  (wrote {path})"
    )
    return 0


def cmd_bench(args) -> int:
    from mjxcpg.bench import run_bench

    return run_bench(args)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for the tests)."""
    p = argparse.ArgumentParser(prog="mjxcpg", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("render-model", help="render NAO standing to a PNG")
    r.add_argument("out", type=Path)
    r.add_argument("--width", type=int, default=640)
    r.add_argument("--height", type=int, default=480)
    r.set_defaults(func=cmd_render_model)

    e = sub.add_parser("evaluate", help="walk one parameter set and print its reward")
    which = e.add_mutually_exclusive_group(required=True)
    which.add_argument("--params", help="GAIN1..GAIN6,BIAS1..BIAS4 comma-separated, physical units")
    which.add_argument("--best", type=Path, help="the best set of a search run directory")
    _walk_options(e)
    e.add_argument("--json", action="store_true", help="print the result as JSON")
    e.add_argument("--render", type=Path, help="write the walk as a GIF (or .png frame strip)")
    e.add_argument("--plot", type=Path, help="PNG of joint targets, measured angles, feet path")
    e.add_argument("--export", type=Path, help="NAOqi angleInterpolation JSON of the walk")
    e.set_defaults(func=cmd_evaluate)

    s = sub.add_parser("sweep", help="uniform random parameter sets: reward distribution")
    s.add_argument("-n", type=int, default=1200)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--out", type=Path, default=Path("runs/sweep"))
    s.add_argument("--render-best", action="store_true", help="GIF of the best walking set")
    _walk_options(s)
    s.set_defaults(func=cmd_sweep)

    c = sub.add_parser("compare", help="the report's comparison: algorithms x seeds, counts")
    c.add_argument("--algos", help="comma-separated (default random,ga,bo)")
    c.add_argument("--budget", type=int, help="evaluations per run (default 1200)")
    c.add_argument("--seeds", type=int, help="independent repetitions (default 1)")
    c.add_argument("--backend", choices=("auto", "mjx", "native"))
    c.add_argument("--horizon", type=int, help="control steps of 10 ms (default 600)")
    c.add_argument("--config", type=Path, help="TOML settings, e.g. experiments/report.toml")
    c.add_argument("--out", type=Path, default=Path("runs/compare"))
    c.add_argument("--resume", action="store_true", help="continue an interrupted comparison")
    c.set_defaults(func=cmd_compare)

    w = sub.add_parser("show", help="reprint the table and redraw the figure of a comparison")
    w.add_argument("dir", type=Path)
    w.set_defaults(func=cmd_show)

    q = sub.add_parser("search", help="run one search algorithm against the walk")
    q.add_argument("--algo", required=True, help="random, sobol, ga, cmaes, bo, bo-level")
    q.add_argument("--budget", type=int, default=1200)
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--out", type=Path, required=True, help="run directory (never overwritten)")
    q.add_argument("--resume", action="store_true", help="continue an interrupted run in --out")
    q.add_argument("--option", action="append", help="algorithm option KEY=VALUE (repeatable)")
    _walk_options(q)
    q.set_defaults(func=cmd_search)

    r = sub.add_parser("robustness", help="re-walk a run's qualified sets on perturbed robots")
    r.add_argument("run", type=Path, help="a search run directory (mjxcpg search --out)")
    r.add_argument("--line", type=float, default=0.1, help="re-check the sets at or above this")
    r.add_argument("--trials", type=int, default=16)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--horizon", type=int, default=600)
    r.add_argument("--model", type=Path, default=None)
    r.set_defaults(func=cmd_robustness)

    b = sub.add_parser("bench", help="rollouts per second, MJX and native")
    b.add_argument("--sizes", default="1,30,300,1200")
    b.add_argument("--repeats", type=int, default=3)
    b.add_argument("--out", type=Path, default=Path("runs/bench.json"))
    b.add_argument("--backends", default="mjx,native")
    b.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `mjxcpg` console script."""
    _startup()
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
