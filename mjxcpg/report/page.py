"""The report page: one self-contained HTML file of a comparison or a single run, to share.

`mjxcpg report DIR [DIR ...] --out report.html` reads a comparison (several directories: the
shards of one, merged as `mjxcpg show` merges them) or one run directory, and writes one HTML
file that needs nothing else: inline CSS, no script, no network, the figure as inline SVG and
every animation as a data URI. It holds the settings and the runs' recorded context; the counts
table, distinct gaits, repeats, rank tests and the report's claims exactly as `compare.show`
computes them (nothing is recomputed here); the figure (`compare.figure`, counts.svg); and per
algorithm its best gaits across seeds (`best_gaits`), each re-walked on the native backend and
rendered as a small animation beside its reward, gait statistics and parameters.

Where no offscreen OpenGL backend loads, the page says so in place of the animations and
everything else is still written. The page is written atomically: a failure leaves nothing.
What the page shows, in full: docs/commands.md, "Sharing a comparison: the report page".
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from mjxcpg.errors import RunError, UsageError
from mjxcpg.report.cards import gaits_html
from mjxcpg.report.data import Source, load, recorded_model
from mjxcpg.report.gaits import FPS, FRAME_HEIGHT, FRAME_WIDTH, GAITS, Gait, animate, best_gaits
from mjxcpg.report.html import CSS, escape
from mjxcpg.report.sections import (
    anytime_html,
    counts_html,
    extras_html,
    leaderboard_html,
    settings_html,
    tests_html,
    version,
)
from mjxcpg.runtime.files import write_text
from mjxcpg.search.context import run_problem, run_space

# What this module offers; the reading and the gaits are re-exported from `report.data` and
# `report.gaits`, where they live.
__all__ = [
    "FPS",
    "FRAME_HEIGHT",
    "FRAME_WIDTH",
    "GAITS",
    "SUFFIXES",
    "Gait",
    "Made",
    "Source",
    "animate",
    "best_gaits",
    "check_out",
    "load",
    "make_report",
    "page",
]

SUFFIXES = (".html", ".htm")


def check_out(path: str | os.PathLike) -> Path:
    """The page to write: .html or .htm, in a directory that exists and can be written.

    Writability is tried for real (a temporary file made and removed), since permission bits
    do not bind every user.

    Args:
        path: the page's path.

    Returns:
        The path, checked.

    Raises:
        UsageError: a path `validate.out_file` refuses, a suffix other than .html or .htm, or
            a directory where no file can be made.
    """
    from mjxcpg.validate import out_file

    path = out_file(path, "report")
    if path.suffix.lower() not in SUFFIXES:
        raise UsageError(f"report {path}: the file must end in {' or '.join(SUFFIXES)}")
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as err:
        raise UsageError(
            f"report {path}: directory {path.parent} is not writable ({err.strerror})"
        ) from None
    os.close(fd)
    os.unlink(tmp)
    return path


def page(
    src: Source,
    gaits: dict[str, list[Gait]],
    notice: str | None,
    n: int,
    model_path,
    cpu: str,
    seconds: float | None = None,
) -> str:
    """The whole HTML page as text.

    Args:
        src: the comparison or run, as `load` read it.
        gaits: algorithm -> its best gaits (`best_gaits`, animated or not).
        notice: why there are no animations, or None.
        n: the number of gaits asked per algorithm.
        model_path: the model the gaits were re-walked with (None: the packaged one).
        cpu: the CPU that makes the page.
        seconds: how long the page took, or None to leave it unsaid.

    Returns:
        The page: one self-contained HTML document.
    """
    from mjxcpg.study.compare.text import format_extras, format_table, format_tests

    shown, cfg = src.shown, src.shown.cfg
    if src.single:
        h = src.runs[cfg.algos[0]][0]
        title = f"mjxcpg run: {cfg.algos[0]}, seed {h.meta.get('seed')}"
        sub = (
            f"problem {cfg.problems[0]}; {h.n} evaluations of a budget of {cfg.budget}, "
            f"horizon {cfg.horizon} steps"
        )
    else:
        title = f"mjxcpg comparison: {', '.join(cfg.algos)}"
        sub = (
            f"problem {', '.join(cfg.problems)}; {cfg.seeds_text()}, {cfg.budget} evaluations "
            f"per run, horizon {cfg.horizon} steps, objective {cfg.objective}"
        )
    model = recorded_model(src)
    if model:
        sub += f"; model {model.get('file')} (SHA-256 {str(model.get('sha256'))[:12]}…)"
    notes = [f"Left out, damaged: {d}" for d in shown.damaged]
    notes += [f"Not finished: {m}" for m in shown.missing]
    text = format_table(shown.rows, cfg)
    extras = format_extras(shown.extras, cfg)
    tests = format_tests(shown.tests, cfg)
    printed = "\n\n".join(t for t in (text, extras, tests) if t)
    nav = "".join(
        f'<a href="#{a}">{t}</a>'
        for a, t in (
            ("leaderboard", "Leaderboard"),
            ("counts", "Counts"),
            ("figure", "Figure"),
            ("gait-space", "Gait space"),
            ("anytime", "Anytime"),
            ("tests", "Rank tests"),
            ("gaits", "Best gaits"),
            ("settings", "Settings, model, machine"),
        )
    )
    body = [
        *_head(title, sub, notes, nav),
        '<h2 id="leaderboard">Leaderboard</h2>',
        leaderboard_html(shown),
        '<h2 id="counts">Counts at the lines</h2>',
        counts_html(shown),
        extras_html(shown),
        '<h2 id="figure">Figure</h2>',
        "<p>Cumulative counts against evaluations, one panel per line: the median over seeds, "
        "the band the interquartile range.</p>",
        f'<div class="figure">{src.svg}</div>',
        '<h2 id="gait-space">Gait space</h2>',
        "<p>Each algorithm's walking sets in the grid over forward speed and duty factor that "
        "every algorithm shares, its seeds merged: a cell's colour is the best reward of a "
        "walking set in it; coverage counts the cells, the QD-score sums their best rewards "
        "(per run in the table above).</p>",
        f'<div class="figure">{src.archive_svg}</div>'
        if src.archive_svg
        else "<p>No run of this comparison records the gait descriptors' fields.</p>",
        '<h2 id="anytime">Anytime: how soon, and seed against seed</h2>',
        anytime_html(shown, src.anytime_svg),
        '<h2 id="tests">Rank tests</h2>',
        tests_html(shown),
        '<h2 id="gaits">Best gaits</h2>',
        gaits_html(src, gaits, notice, n, model_path),
        '<h2 id="settings">Settings</h2>',
        settings_html(src, model_path, cpu),
        "<details><summary>The tables as <code>mjxcpg show</code> prints them</summary>"
        f"<pre>{escape(printed)}</pre></details>",
        *_foot(seconds),
    ]
    return "\n".join(body)


def _head(title: str, sub: str, notes: list[str], nav: str | None = None) -> list[str]:
    """A page's head: the document's opening, its title and subtitle, its navigation and the
    notes (damaged or unfinished runs)."""
    return [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(title)}</title><style>{CSS}</style></head><body>",
        f"<h1>{escape(title)}</h1>",
        f'<p class="sub">{escape(sub)}</p>',
        *([f"<nav>{nav}</nav>"] if nav else []),
        *(f'<div class="note">{escape(m)}</div>' for m in notes),
    ]


def _foot(seconds: float | None) -> list[str]:
    """A page's foot: the version that made it, and how long it took where known."""
    made = f" in {seconds:.0f} s" if seconds is not None else ""
    return [
        f'<p class="sub">Made by mjxcpg {escape(version())} '
        f"(<code>mjxcpg report</code>){made}.</p>",
        "</body></html>",
    ]


def _is_suite(dirs) -> bool:
    """Whether the first directory holds a comparison over several problems."""
    from mjxcpg.study.compare.config import CONFIG_FILE, load_config

    first = Path(dirs[0]) if dirs else None
    return first is not None and (first / CONFIG_FILE).is_file() and load_config(first).suite


def suite_page(shown, profile_png: bytes | None, cpu: str, seconds: float | None) -> str:
    """The page of a comparison over problems: the aggregate over them (average rank, the
    performance profile) and, per problem, its leaderboard and counts; each problem's own page
    (`mjxcpg report DIR/<problem>`) has its figures, tests and best gaits.

    Args:
        shown: the suite's `Shown` (`compare.suite.show_suite`).
        profile_png: profile.png's bytes, or None where there is none.
        cpu: the CPU that makes the page.
        seconds: how long the page took, or None to leave it unsaid.

    Returns:
        The page: one self-contained HTML document.
    """
    import base64

    from mjxcpg.study.compare.suite import aggregate_table
    from mjxcpg.study.tables import Table
    from mjxcpg.walk.problems import get

    cfg = shown.cfg
    title = f"mjxcpg comparison over problems: {', '.join(cfg.problems)}"
    sub = (
        f"{', '.join(cfg.algos)}; {cfg.seeds_text()} on each problem, {cfg.budget} evaluations "
        f"per run, horizon {cfg.horizon} steps, objective {cfg.objective}; made on {cpu}"
    )
    agg = aggregate_table(shown.aggregate, cfg)
    notes = [f"Left out, damaged: {d}" for d in shown.damaged]
    notes += [f"Not finished: {m}" for m in shown.missing]
    body = [
        *_head(title, sub, notes),
        '<h2 id="aggregate">Over the problems</h2>',
        f"<p>{escape(agg.title)}.</p>",
        Table(agg.columns, agg.rows, note=agg.note, align=agg.align).html(),
    ]
    if profile_png:
        data = base64.b64encode(profile_png).decode()
        body.append(f'<div class="figure"><img alt="performance profile" '
                    f'src="data:image/png;base64,{data}"></div>')  # fmt: skip
    for problem, part in shown.problems.items():
        body += [
            f'<h2 id="problem-{escape(problem)}">Problem {escape(problem)}</h2>',
            f"<p>{escape(get(problem).doc)}. Its own page, with its figures, tests and best "
            f"gaits: <code>mjxcpg report DIR/{escape(problem)}</code>.</p>",
            leaderboard_html(part),
            counts_html(part),
        ]
    body += _foot(seconds)
    return "\n".join(body)


def _make_suite_report(dirs, out: Path, skip_damaged: bool, walking, t0: float) -> Made:
    """`make_report` of a comparison over problems (`suite_page`)."""
    from mjxcpg.study.bench import cpu_name
    from mjxcpg.study.compare.shown import show

    with tempfile.TemporaryDirectory() as tmp:  # show's files go here; the page holds them
        shown = show([Path(d) for d in dirs], skip_damaged=skip_damaged, out=Path(tmp),
                     walking=walking)  # fmt: skip
        png = Path(tmp) / "profile.png"
        profile = png.read_bytes() if png.exists() else None
    text = suite_page(shown, profile, cpu_name(), time.perf_counter() - t0)
    write_text(out, text)
    return Made(out, time.perf_counter() - t0, 0, 0, "a suite's page has no gaits: see each "
                "problem's page", shown.damaged, shown.missing)  # fmt: skip


@dataclass
class Made:
    """What `make_report` wrote.

    Attributes:
        path: the page.
        seconds: how long making it took.
        gaits: the gaits shown.
        animated: how many of them have an animation.
        notice: why there are no animations, where there are none (else None).
        damaged: the damaged runs left out.
        missing: the runs not finished.
    """

    path: Path
    seconds: float
    gaits: int  # gaits shown
    animated: int  # of them with an animation
    notice: str | None  # why there are no animations, where there are none
    damaged: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)


def make_report(
    dirs: Sequence[str | os.PathLike],
    out: str | os.PathLike,
    gaits: int = GAITS,
    animations: bool = True,
    skip_damaged: bool = False,
    model: str | os.PathLike | None = None,
    progress: Callable[[str], None] | None = None,
    walking: str | None = None,
) -> Made:
    """Check everything, read the comparison or run, re-walk and render its best gaits, and
    write the page (atomically, with `runtime.files.write_text`).

    Args:
        dirs: a comparison's directories (one, or its shards) or one run directory.
        out: the page to write (.html or .htm).
        gaits: the best gaits shown per algorithm.
        animations: re-walk and animate the gaits; False leaves the animations out.
        skip_damaged: leave out damaged runs instead of raising.
        model: the model to re-walk with; None: the comparison's (or the packaged one).
        progress: called with a line of text as the re-walks and rendering go on.
        walking: the rung of the ladder the walking line stands for (`--walking`), re-judged
            from the recorded fields; the best gaits are chosen at it too.

    Returns:
        What was written, as a `Made`.

    Raises:
        UsageError, RunError, HistoryError, ModelError: bad input, raised before anything is
            written. Where no offscreen OpenGL loads, the page says so instead of raising.
    """
    from mjxcpg.search.context import check_same_model
    from mjxcpg.study.bench import cpu_name
    from mjxcpg.validate import positive_int

    t0 = time.perf_counter()
    positive_int("--gaits", gaits)
    out = check_out(out)
    if _is_suite(dirs):
        return _make_suite_report(dirs, out, skip_damaged, walking, t0)
    src = load(dirs, skip_damaged, walking)
    cfg = src.shown.cfg
    model_path = model if model is not None else cfg.model
    if animations:
        from mjxcpg.search.objective import check_model

        check_model(model_path)
        for runs in src.runs.values():
            if runs:
                try:
                    check_same_model(runs[0], model_path)
                except RunError as err:
                    raise RunError(f"{err}, or --no-animations") from None
    chosen = {algo: best_gaits(runs, gaits, walking) for algo, runs in src.runs.items()}
    every = [g for algo in cfg.algos for g in chosen.get(algo, [])]
    notice = "left out (--no-animations)" if not animations else None
    if animations and every:
        first = next(h for runs in src.runs.values() for h in runs)
        walk = first.meta.get("walk") or {}
        notice = animate(
            every,
            cfg.horizon,
            model_path,
            walk.get("cpg_start"),
            run_space(first.meta),
            progress,
            run_problem(first.meta),
        )
    seconds = time.perf_counter() - t0
    text = page(src, chosen, notice, gaits, model_path, cpu_name(), seconds)
    write_text(out, text)
    return Made(
        out,
        time.perf_counter() - t0,
        len(every),
        sum(g.image is not None for g in every),
        notice,
        list(src.shown.damaged),
        list(src.shown.missing),
    )
