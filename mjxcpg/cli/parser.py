"""The `mjxcpg` argument parser: one small function per subcommand, shared option groups.

The argument types (`type=`) parse the text and leave every check of the value to
`mjxcpg.validate`, the checks the library itself makes; `_argument_type` is the one place a
check's UsageError becomes argparse's ArgumentTypeError.

Importing this module imports neither JAX nor MuJoCo (the CLI sets XLA's device flags and
MuJoCo's GL backend before either starts); `build_parser` imports the algorithms' registry,
which imports JAX, when called.
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from mjxcpg import validate
from mjxcpg.cli import commands, walks
from mjxcpg.errors import UsageError
from mjxcpg.model.constants import CPG_STARTS
from mjxcpg.search.objective import OBJECTIVES, check_problem, default_walk
from mjxcpg.study.compare import CompareConfig

PROG = "mjxcpg"
DESCRIPTION = "mjxcpg: tune a CPG walk for a simulated NAO by batched black-box search."
MODEL_HELP = "an MJCF file instead of NAO's"
SKIP_DAMAGED_HELP = "leave damaged runs out, named"
# argparse names the argument ("argument --horizon: must be ..."), so the checks of
# `mjxcpg.validate` are given no name of their own; `_argument_type` strips the space left.
_NAMED_BY_ARGPARSE = ""

T = TypeVar("T")


# ------------------------------------------------------------------ argument types
def _argument_type(parse: Callable[[str], T]) -> Callable[[str], T]:
    """An argparse `type=` callable from `parse`: its UsageError becomes ArgumentTypeError."""

    @functools.wraps(parse)
    def typed(text: str) -> T:
        """`parse(text)`, its UsageError raised as ArgumentTypeError."""
        try:
            return parse(text)
        except UsageError as err:
            raise argparse.ArgumentTypeError(str(err).strip()) from None

    return typed


def _integer(text: str) -> int:
    """`text` as an int, or UsageError."""
    try:
        return int(text)
    except ValueError:
        raise UsageError(f"expected an integer, got {text!r}") from None


def _positive_integer(text: str) -> int:
    """`text` as an int >= 1 (`validate.positive_int`)."""
    return validate.positive_int(_NAMED_BY_ARGPARSE, _integer(text))


def _parts(text: str, what: str) -> list[str]:
    """The comma-separated parts of `text`, none of them empty."""
    parts = [p.strip() for p in text.split(",")]
    if not text.strip() or any(not p for p in parts):
        raise UsageError(f"expected comma-separated {what}, got {text!r}")
    return parts


_positive = _argument_type(_positive_integer)


@_argument_type
def _seed(text: str) -> int:
    """A seed (`validate.seed`)."""
    return validate.seed(_integer(text), name=_NAMED_BY_ARGPARSE)


@_argument_type
def _finite(text: str) -> float:
    """A finite number (`validate.finite`)."""
    try:
        float(text)
    except ValueError:
        raise UsageError(f"expected a number, got {text!r}") from None
    return validate.finite(_NAMED_BY_ARGPARSE, text)


@_argument_type
def _positive_list(text: str) -> list[int]:
    """Comma-separated positive integers."""
    return [_positive_integer(p) for p in _parts(text, "positive integers")]


@_argument_type
def _names(text: str) -> list[str]:
    """Comma-separated names, each given once."""
    parts = _parts(text, "names")
    if len(set(parts)) != len(parts):
        raise UsageError(f"a name is given twice in {text!r}")
    return parts


@_argument_type
def _objective_name(text: str) -> str:
    """One of the search objectives."""
    if text not in OBJECTIVES:
        raise UsageError(f"unknown objective {text!r}; choose one of {', '.join(OBJECTIVES)}")
    return text


@_argument_type
def _problem_name(text: str) -> str:
    """One of the problems (`walk.problems.PROBLEMS`)."""
    return check_problem(text)


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is raised (one line from `main`), not printed and exited."""

    def error(self, message: str):
        """Raise UsageError naming the subcommand, if any."""
        command = self.prog.removeprefix(PROG).strip()
        raise UsageError(f"{command}: {message}" if command else message)


# ------------------------------------------------------------------ shared option groups
def _walk_options(
    p: argparse.ArgumentParser, defaults: bool = True, backend: bool = True, run: bool = False
) -> None:
    """--backend, --horizon, --model; `run`: the horizon defaults to a given run's."""
    walk = default_walk()
    if backend:
        p.add_argument(
            "--backend",
            choices=validate.BACKEND_CHOICES,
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
    p.add_argument("--model", type=Path, default=None, help=MODEL_HELP)
    p.add_argument(
        "--cpg-start",
        choices=CPG_STARTS,
        default=None,
        help=f"how the CPG starts (default {walk.cpg_start}: the pacemaker on its limit cycle; "
        "report: the report's kick, a negative extensor potential)",
    )


def _objective_option(p: argparse.ArgumentParser, default: str | None = "report") -> None:
    """--objective."""
    p.add_argument(
        "--objective",
        type=_objective_name,
        default=default,
        help=f"what the search maximises, one of {', '.join(OBJECTIVES)} (default report: the "
        "report's reward; walk: the report's reward where the walk walks, at most 0 where it "
        "does not)",
    )


def _report_default(name: str):
    """The report's default for a comparison setting (budget, seeds, algos)."""
    return CompareConfig.__dataclass_fields__[name].default


# ------------------------------------------------------------------ subcommands
def _add_render_model(sub) -> None:
    """mjxcpg render-model."""
    r = sub.add_parser("render-model", help="render NAO standing to a PNG")
    r.add_argument("out", type=Path)
    r.add_argument("--width", type=_positive, default=640)
    r.add_argument("--height", type=_positive, default=480)
    r.add_argument("--model", type=Path, default=None, help=MODEL_HELP)
    r.set_defaults(func=walks.cmd_render_model)


def _open_option(p: argparse.ArgumentParser, default=()) -> None:
    """--open: controller constants searched beside the report's 10 parameters."""
    p.add_argument(
        "--open",
        type=_names,
        default=default,
        help="controller constants to search too, beside the problem's, comma-separated among "
        "kf,k,phase (default none: the problem's space)",
    )


def _problem_option(p: argparse.ArgumentParser, default="report", several=False) -> None:
    """--problem: the controller and search space walked (`walk.problems`, `mjxcpg problems`)."""
    from mjxcpg.walk.problems import PROBLEMS  # imports JAX: after the CLI's start-up

    names = ", ".join(PROBLEMS)
    if several:
        p.add_argument(
            "--problem",
            type=_names,
            default=default,
            help=f"the problems, comma-separated among {names}, each crossed with the "
            "algorithms and seeds (default: the --config file's, else report)",
        )
        return
    given = "the run's" if default is None else default
    p.add_argument(
        "--problem",
        type=_problem_name,
        default=default,
        help=f"the controller and search space walked, one of {names} (default {given}; "
        "`mjxcpg problems` lists them)",
    )


def _add_evaluate(sub) -> None:
    """mjxcpg evaluate."""
    e = sub.add_parser("evaluate", help="walk one parameter set and print its reward")
    which = e.add_mutually_exclusive_group(required=True)
    which.add_argument(
        "--params",
        help="GAIN1..GAIN6,BIAS1..BIAS4 comma-separated, physical units (then the problem's "
        "constants and --open's: kf, k, phase)",
    )
    which.add_argument("--best", type=Path, help="the best set of a search run directory")
    _walk_options(e, run=True)
    _problem_option(e, default=None)
    _open_option(e, default=None)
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
    e.set_defaults(func=walks.cmd_evaluate)


def _add_sweep(sub) -> None:
    """mjxcpg sweep."""
    s = sub.add_parser("sweep", help="uniform random parameter sets: reward distribution")
    s.add_argument("-n", type=_positive, default=_report_default("budget"))
    s.add_argument("--seed", type=_seed, default=0)
    s.add_argument("--out", type=Path, default=Path("runs/sweep"))
    s.add_argument("--render-best", action="store_true", help="GIF of the best walking set")
    _walk_options(s)
    _problem_option(s)
    _open_option(s)
    _objective_option(s)
    s.set_defaults(func=walks.cmd_sweep)


def _add_compare(sub, algos: str) -> None:
    """mjxcpg compare."""
    c = sub.add_parser("compare", help="the report's comparison: algorithms x seeds, counts")
    default_algos = ",".join(_report_default("algos"))
    c.add_argument(
        "--algos", type=_names, help=f"comma-separated among {algos} (default {default_algos})"
    )
    budget, seeds = _report_default("budget"), _report_default("seeds")
    c.add_argument("--budget", type=_positive, help=f"evaluations per run (default {budget})")
    c.add_argument("--seeds", type=_positive, help=f"independent repetitions (default {seeds})")
    _walk_options(c, defaults=False)  # unset: the --config file's value, else the default
    _objective_option(c, default=None)
    _problem_option(c, default=None, several=True)
    _open_option(c, default=None)
    c.add_argument("--config", type=Path, help="TOML settings, e.g. experiments/report.toml")
    c.add_argument("--out", type=Path, default=Path("runs/compare"))
    c.add_argument("--resume", action="store_true", help="continue an interrupted comparison")
    c.add_argument(
        "--shard",
        metavar="K/N",
        help="run only shard K of N of the (algorithm, seed) runs (an array job's task); "
        "`mjxcpg show` merges the shards",
    )
    c.add_argument(
        "--only",
        default=None,
        help="make only these algorithms' runs now, comma-separated (of the comparison's); the "
        "others stay to run, and `mjxcpg show` names them",
    )
    c.add_argument(
        "--records",
        type=Path,
        default=None,
        help="the same comparison's compact records (mjxcpg compact): the runs they hold are "
        "not made again (a study continued in another session)",
    )
    c.set_defaults(func=commands.cmd_compare)


def _add_reader(sub, name: str, help: str, dirs: str, out: str, out_required: bool = False):
    """A command that reads comparison directories: its parser with `dir` (one or more) and
    `--out`."""
    p = sub.add_parser(name, help=help)
    p.add_argument("dir", type=Path, nargs="+", help=dirs)
    p.add_argument("--out", type=Path, required=out_required, help=out)
    return p


def _walking_option(p: argparse.ArgumentParser) -> None:
    """--walking RUNG: the rung of the ladder of limits on the soles the walking line stands for."""
    from mjxcpg.walk.verdict import DEFAULT_RUNG, RUNGS

    p.add_argument(
        "--walking",
        choices=tuple(RUNGS),
        default=None,
        metavar="RUNG",
        help=f"the rung the walking line is judged at, one of {', '.join(RUNGS)} (default "
        f"{DEFAULT_RUNG}), re-judged from the recorded fields without re-walking; the "
        "transfers, walked at the default, are not shown at another",
    )


def _add_show(sub) -> None:
    """mjxcpg show."""
    what = "reprint the tables and redraw the figure of a comparison (merging shards)"
    out = "where the merged tables and figure go (default: the first DIR)"
    w = _add_reader(sub, "show", what, dirs="comparison directories (shards of one)", out=out)
    w.add_argument("--skip-damaged", action="store_true", help=SKIP_DAMAGED_HELP)
    _walking_option(w)
    w.set_defaults(func=commands.cmd_show)


def _add_compact(sub) -> None:
    """mjxcpg compact."""
    c = sub.add_parser(
        "compact",
        help="write the compact records of a comparison's finished runs (what show needs, "
        "about 1 % of a run), in its layout, to keep or commit",
    )
    c.add_argument("dir", type=Path, help="the comparison directory")
    c.add_argument(
        "--out",
        type=Path,
        required=True,
        help="the records directory: new, or holding records of the same comparison (kept)",
    )
    c.set_defaults(func=commands.cmd_compact)


def _add_search(sub, algos: str) -> None:
    """mjxcpg search."""
    q = sub.add_parser("search", help="run one search algorithm against the walk")
    q.add_argument("--algo", required=True, help=algos)
    q.add_argument("--budget", type=_positive, default=_report_default("budget"))
    q.add_argument("--seed", type=_seed, default=0)
    q.add_argument("--out", type=Path, required=True, help="run directory (never overwritten)")
    q.add_argument("--resume", action="store_true", help="continue an interrupted run in --out")
    q.add_argument("--option", action="append", help="algorithm option KEY=VALUE (repeatable)")
    _walk_options(q)
    _problem_option(q)
    _open_option(q)
    _objective_option(q)
    q.set_defaults(func=commands.cmd_search)


def _add_robustness(sub) -> None:
    """mjxcpg robustness."""
    r = sub.add_parser("robustness", help="re-walk a run's qualified sets on perturbed robots")
    r.add_argument("run", type=Path, help="a search run directory (mjxcpg search --out)")
    r.add_argument("--line", type=_finite, default=0.1, help="re-check the sets at or above this")
    r.add_argument("--trials", type=_positive, default=16)
    r.add_argument("--seed", type=_seed, default=0)
    _walk_options(r, backend=False, run=True)  # perturbed models run on the native backend
    _problem_option(r, default=None)
    r.set_defaults(func=walks.cmd_robustness)


def _add_bench(sub) -> None:
    """mjxcpg bench."""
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
    from mjxcpg.walk.problems import PROBLEMS

    b.add_argument(
        "--problem",
        type=_names,
        default=None,
        help="also bench these problems' walks, comma-separated among "
        + ", ".join(PROBLEMS)
        + ": each one's time per walk against the report's open-loop walk and its per-step "
        "path (any feedback's), in the same run",
    )
    b.add_argument("--out", type=Path, default=Path("runs/bench.json"))
    b.add_argument(
        "--backends",
        type=_names,
        default=list(validate.BACKENDS),
        help="comma-separated among " + ", ".join(validate.BACKENDS),
    )
    b.set_defaults(func=commands.cmd_bench)


def _add_table(sub) -> None:
    """mjxcpg table."""
    t = sub.add_parser("table", help="every evaluation of a run or comparison as CSV/Parquet")
    t.add_argument("source", type=Path, help="a run (search --out) or comparison directory")
    t.add_argument(
        "--out",
        type=Path,
        required=True,
        help="FILE.csv or FILE.parquet; FILE.db/.sqlite (SQLite) or FILE.log (journal): Optuna "
        "storage for optuna-dashboard, one study per run",
    )
    _walking_option(t)
    t.set_defaults(func=commands.cmd_table)


def _add_problems(sub) -> None:
    """mjxcpg problems."""
    p = sub.add_parser("problems", help="list the problems a search can be set (--problem)")
    p.add_argument("--json", action="store_true", help="print them as JSON")
    p.set_defaults(func=commands.cmd_problems)


def _add_report(sub) -> None:
    """mjxcpg report."""
    what = "one self-contained HTML page of a comparison or run, to share"
    dirs, out = "a comparison (or its shards), or one run", "the page: FILE.html or FILE.htm"
    h = _add_reader(sub, "report", what, dirs=dirs, out=out, out_required=True)
    h.add_argument("--gaits", type=_positive, default=3, help="best gaits per algorithm (3)")
    h.add_argument("--no-animations", action="store_true", help="no re-walks, no animations")
    h.add_argument("--skip-damaged", action="store_true", help=SKIP_DAMAGED_HELP)
    model = "the model file the runs were walked on, to re-walk their gaits (default: the "
    h.add_argument("--model", type=Path, default=None, help=model + "comparison's, else NAO's)")
    _walking_option(h)
    h.set_defaults(func=commands.cmd_report)


def build_parser() -> argparse.ArgumentParser:
    """The `mjxcpg` argument parser.

    Returns:
        An ArgumentParser whose `parse_args` gives a namespace with `func`, the command to call
        with it; a usage error is raised as UsageError, not printed.
    """
    from mjxcpg.algorithms import ALGORITHMS  # imports JAX: after the CLI's start-up

    algos = ", ".join(ALGORITHMS)
    p = _Parser(prog=PROG, description=DESCRIPTION)
    sub = p.add_subparsers(dest="command", required=True)
    _add_render_model(sub)
    _add_evaluate(sub)
    _add_sweep(sub)
    _add_compare(sub, algos)
    _add_show(sub)
    _add_compact(sub)
    _add_search(sub, algos)
    _add_robustness(sub)
    _add_bench(sub)
    _add_table(sub)
    _add_report(sub)
    _add_problems(sub)
    return p
