"""What the report reads: a comparison (its shards merged as `compare.show` merges them) or one
run directory, as a `Source`: what `compare.show` computes, the runs' histories, the figure as
inline SVG and the comparison's timing files."""

from __future__ import annotations

import json
import os
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from mjxcpg.errors import HistoryError, RunError, UsageError


@dataclass
class Source:
    """A comparison (or one run) as read from disk: what `compare.show` computes, the runs.

    Attributes:
        shown: the `compare.Shown` of the comparison: config, count rows, rank tests, extras,
            damaged and missing runs.
        runs: algorithm -> its Histories, in seed order.
        svg: the figure, as an inline SVG element.
        archive_svg: the gait-space archives per algorithm (`compare.figure.plot_archive`), as
            an inline SVG element; "" where no run has one.
        anytime_svg: the fixed-target ECDFs and the win-rate matrix
            (`compare.figure.plot_anytime`), inline SVG; "" for a single run.
        dirs: the directories read.
        single: True for one run directory, False for a comparison.
        timing: timing file name -> its content (a comparison's timing*.json files).
        walking: the rung the walking line stands for (None: the default).
    """

    shown: object  # compare.Shown: config, count rows, rank tests, extras, damaged, missing
    runs: dict[str, list]  # algorithm -> its Histories, seed order
    svg: str  # the figure, inline SVG
    archive_svg: str  # the gait-space archives, inline SVG ("" where none)
    dirs: list[Path]
    single: bool  # one run directory, not a comparison
    anytime_svg: str = ""  # the fixed-target ECDFs and win rates, inline SVG ("" where none)
    timing: dict[str, dict] = field(default_factory=dict)  # timing file name -> its content
    walking: str | None = None  # the rung the walking line stands for (None: the default)


def load(
    dirs: Sequence[str | os.PathLike], skip_damaged: bool = False, walking: str | None = None
) -> Source:
    """Read a comparison from its directories (shards merged by `compare.show`) or one run.

    Args:
        dirs: the comparison's directories (one, or its shards), or one run directory.
        skip_damaged: leave out damaged runs (named in `shown.damaged`) instead of raising.
        walking: the rung the walking line stands for (`compare.show`).

    Returns:
        The `Source`.

    Raises:
        UsageError: no directory, or a run directory given with others.
        RunError: a directory that is missing, a file, neither a run nor a comparison, or a
            run with no evaluations or a damaged meta.json.
        HistoryError: a damaged run, unless `skip_damaged`.
    """
    from mjxcpg.search.history import META_FILE
    from mjxcpg.study.compare.config import CONFIG_FILE

    dirs = [Path(d) for d in dirs]
    if not dirs:
        raise UsageError("report needs a comparison or run directory")
    for d in dirs:
        if not d.is_dir():
            why = "is a file" if d.exists() else "does not exist"
            raise RunError(f"{d} {why}: give a comparison or run directory")
        if not (d / META_FILE).exists() and not (d / CONFIG_FILE).exists():
            raise RunError(
                f"{d} is neither a run ({META_FILE}) nor a comparison directory ({CONFIG_FILE})"
            )
    if (dirs[0] / META_FILE).exists():
        if len(dirs) > 1:
            raise UsageError(
                f"{dirs[0]} is a run directory: report one run alone, or several shards of "
                "one comparison"
            )
        return _load_run(dirs[0], walking)
    return _load_comparison(dirs, skip_damaged, walking)


def _load_comparison(dirs: list[Path], skip_damaged: bool, walking: str | None) -> Source:
    """A comparison: `compare.show` over its directories, its runs and its timing files."""
    from mjxcpg.search.history import History
    from mjxcpg.study.compare.config import all_runs, run_dir
    from mjxcpg.study.compare.shown import show

    with tempfile.TemporaryDirectory() as tmp:  # show's files go here; the page holds them
        shown = show(dirs, skip_damaged=skip_damaged, out=Path(tmp), walking=walking)
        svg = _inline_svg((Path(tmp) / "counts.svg").read_text())
        archive = Path(tmp) / "archive.svg"
        archive_svg = _inline_svg(archive.read_text()) if archive.exists() else ""
        anytime = Path(tmp) / "anytime.svg"
        anytime_svg = _inline_svg(anytime.read_text()) if anytime.exists() else ""
    runs: dict[str, list] = {}
    for algo, seed in sorted(
        all_runs(shown.cfg), key=lambda r: (shown.cfg.algos.index(r[0]), r[1])
    ):
        for d in dirs:
            path = run_dir(d, algo, seed)
            if not (path / "meta.json").exists():
                continue
            try:
                runs.setdefault(algo, []).append(History.load(path))
            except HistoryError:  # left out by show (--skip-damaged), named in shown.damaged
                continue
            break
    timing = {}
    for d in dirs:
        for p in sorted(d.glob("timing*.json")):
            try:
                timing[str(p)] = json.loads(p.read_text())
            except (OSError, ValueError):
                continue
    return Source(
        shown, runs, svg, archive_svg, dirs, single=False, anytime_svg=anytime_svg,
        timing=timing, walking=walking,
    )  # fmt: skip


def _load_run(path: Path, walking: str | None) -> Source:
    """One run directory, as a comparison of one algorithm and one seed."""
    from mjxcpg.search.context import run_problem
    from mjxcpg.search.history import History
    from mjxcpg.study.compare.config import CompareConfig
    from mjxcpg.study.compare.figure import plot, plot_archive
    from mjxcpg.study.compare.outcomes import run_extras, run_outcomes
    from mjxcpg.study.compare.results import count_rows
    from mjxcpg.study.compare.shown import Shown

    h = History.load(path)
    if h.n == 0:
        raise RunError(f"{path} holds no evaluations yet")
    meta, walk = h.meta, h.meta.get("walk") or {}
    budget = meta.get("budget", h.n)
    try:
        defaults = CompareConfig.__dataclass_fields__["checkpoints"].default
        cfg = CompareConfig(
            algos=(meta.get("algorithm"),),
            budget=budget,
            seeds=1,
            backend=meta.get("backend", "auto"),
            horizon=walk.get("horizon"),
            cpg_start=walk.get("cpg_start"),
            objective=meta.get("objective", "report"),
            problems=(run_problem(meta),),
            checkpoints=(*(c for c in defaults if c < budget), budget),
        )
    except (UsageError, TypeError) as err:
        raise RunError(f"{path}/meta.json is damaged: {err}") from None
    rewards = {cfg.algos[0]: [run_outcomes(h, walking)]}
    rows = count_rows(rewards, cfg)
    extras = {cfg.algos[0]: [run_extras(h, cfg.budget, walking=walking)]}
    missing = [] if h.n >= budget else [f"{cfg.algos[0]}: {h.n} of {budget} evaluations run"]
    with tempfile.TemporaryDirectory() as tmp:
        paths = plot(rewards, cfg, Path(tmp))
        svg = _inline_svg((Path(tmp) / "counts.svg").read_text())
        archive = plot_archive(extras, cfg, Path(tmp))
        archive_svg = _inline_svg(archive[1].read_text()) if archive else ""
    shown = Shown(cfg, rows, [], paths, [], missing, extras)
    return Source(
        shown, {cfg.algos[0]: [h]}, svg, archive_svg, [path], single=True, walking=walking
    )


def _inline_svg(text: str) -> str:
    """Matplotlib's SVG file as an inline element: no XML prolog, DOCTYPE or metadata block."""
    start = text.find("<svg")
    text = text[start:] if start >= 0 else text
    return re.sub(r"<metadata>.*?</metadata>\s*", "", text, flags=re.S)


def first_walk(src: Source) -> dict:
    """The walk settings (horizon, control step, CPG start) the first run recorded, or {}."""
    return next((h.meta.get("walk") or {} for runs in src.runs.values() for h in runs), {})


def recorded_model(src: Source) -> dict:
    """The model (file, SHA-256) the first run that records one recorded, or {}."""
    histories = [h for runs in src.runs.values() for h in runs]
    return next((h.meta["model"] for h in histories if isinstance(h.meta.get("model"), dict)), {})
