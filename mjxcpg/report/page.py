"""The report page: one self-contained HTML file of a comparison or a single run, to share.

`mjxcpg report DIR [DIR ...] --out report.html` reads a comparison (several directories: the
shards of one, merged as `mjxcpg show` merges them) or one run directory (`mjxcpg search
--out`), and writes one HTML file that needs nothing else: inline CSS, no script, no network,
the figure as inline SVG and every animation as a data URI. It holds

- the settings: the comparison's config, the runs' recorded context (model file and SHA-256,
  walk, backend, search space, walking definition, objective, package version, algorithm
  options), the CPU that made the page, when the runs finished and how long they took;
- the counts table (median [25th, 75th percentile] over seeds, per-seed counts on hover), the
  distinct gaits and repeats, the rank tests and the report's claims, exactly as `compare.show`
  computes them: nothing is recomputed here, and every line and column the comparison reports
  is rendered from its rows;
- the figure (`compare.plot`, the same as counts.svg);
- per algorithm, its best gaits across seeds (`best_gaits`: the best walking sets, thinned as
  `metrics.distinct` thins them, then the best others where fewer walk), each re-walked on the
  native backend with the run's model, horizon and CPG start and rendered as a small animation,
  beside its reward, gait statistics and parameters in physical units.

Where no offscreen OpenGL backend loads, the page says so in place of the animations and
everything else is still written. The page is written atomically: a failure leaves nothing.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
import re
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from mjxcpg.errors import HistoryError, RunError, UsageError
from mjxcpg.runtime.files import json_scalar, write_text

SUFFIXES = (".html", ".htm")
GAITS = 3  # best gaits shown per algorithm
# The animations: small and cheap (software OpenGL renders them on the CPU), the whole walk.
FRAME_WIDTH, FRAME_HEIGHT = 200, 150
FPS = 10.0


def check_out(path: str | os.PathLike) -> Path:
    """The page to write: .html or .htm, in a directory that exists and can be written.

    Writability is tried for real (a temporary file made and removed), since permission bits
    do not bind every user.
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


# ------------------------------------------------------------------ what is read
@dataclass
class Source:
    """A comparison (or one run) as read from disk: what `compare.show` computes, the runs."""

    shown: object  # compare.Shown: config, count rows, rank tests, extras, damaged, missing
    runs: dict[str, list]  # algorithm -> its Histories, seed order
    svg: str  # the figure, inline SVG
    dirs: list[Path]
    single: bool  # one run directory, not a comparison
    timing: dict[str, dict] = field(default_factory=dict)  # timing file name -> its content


def load(dirs: Sequence[str | os.PathLike], skip_damaged: bool = False) -> Source:
    """Read a comparison from its directories (shards merged by `compare.show`) or one run."""
    from mjxcpg.search.history import META_FILE
    from mjxcpg.study.compare import CONFIG_FILE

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
        return _load_run(dirs[0])
    return _load_comparison(dirs, skip_damaged)


def _load_comparison(dirs: list[Path], skip_damaged: bool) -> Source:
    from mjxcpg.search.history import History
    from mjxcpg.study.compare import all_runs, run_dir, show

    with tempfile.TemporaryDirectory() as tmp:  # show's files go here; the page holds them
        shown = show(dirs, skip_damaged=skip_damaged, out=Path(tmp))
        svg = _inline_svg((Path(tmp) / "counts.svg").read_text())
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
    return Source(shown, runs, svg, dirs, single=False, timing=timing)


def _load_run(path: Path) -> Source:
    from mjxcpg.search.history import History
    from mjxcpg.study.compare import (
        CompareConfig,
        Shown,
        count_table,
        plot,
        run_extras,
        run_outcomes,
    )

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
            checkpoints=(*(c for c in defaults if c < budget), budget),
        )
    except (UsageError, TypeError) as err:
        raise RunError(f"{path}/meta.json is damaged: {err}") from None
    rewards = {cfg.algos[0]: [run_outcomes(h)]}
    rows = count_table(rewards, cfg)
    extras = {cfg.algos[0]: [run_extras(h, cfg.budget)]}
    missing = [] if h.n >= budget else [f"{cfg.algos[0]}: {h.n} of {budget} evaluations run"]
    with tempfile.TemporaryDirectory() as tmp:
        paths = plot(rewards, cfg, Path(tmp))
        svg = _inline_svg((Path(tmp) / "counts.svg").read_text())
    shown = Shown(cfg, rows, [], paths, [], missing, extras)
    return Source(shown, {cfg.algos[0]: [h]}, svg, [path], single=True)


def _inline_svg(text: str) -> str:
    """Matplotlib's SVG file as an inline element: no XML prolog, DOCTYPE or metadata block."""
    start = text.find("<svg")
    text = text[start:] if start >= 0 else text
    return re.sub(r"<metadata>.*?</metadata>\s*", "", text, flags=re.S)


# ------------------------------------------------------------------ the best gaits
@dataclass
class Gait:
    """One evaluated set shown on the page: where it came from, what it scored, its walk."""

    algorithm: str
    seed: int
    index: int  # evaluation index in its run
    reward: float  # as recorded by the search
    walking_line: bool  # reward >= 0.07 and walks (metrics.WALKING)
    record: dict  # every recorded field of the evaluation (fell, dx, dy, the gait, ...)
    params: np.ndarray  # physical units, in the run's space's order
    names: tuple[str, ...]
    docs: tuple[str, ...]
    image: str | None = None  # a data URI of the animation
    rewalk: dict | None = None  # the re-walk's result (native backend)


def _space(meta: dict):
    from mjxcpg.walk.space import SearchSpace

    try:
        return SearchSpace.from_config(meta["space"])
    except (KeyError, TypeError, ValueError):  # a run without a recorded space: the default
        return SearchSpace.default()


def _far(u: np.ndarray, kept: list[np.ndarray], radius: float) -> bool:
    """The thinning of `metrics.distinct`: farther than `radius` from every kept point."""
    return all(np.linalg.norm(u - k) > radius for k in kept)


def best_gaits(runs: Sequence, n: int = GAITS) -> list[Gait]:
    """An algorithm's best `n` sets across its runs (seeds): walking sets first (the walking
    line, best reward first), then, where fewer walk, the best of the rest; each farther than
    `metrics.DISTINCT_RADIUS` in the unit cube from every set chosen before it."""
    from mjxcpg.search.counts import DISTINCT_RADIUS, on_walking_line
    from mjxcpg.study.compare import run_outcomes

    pool = []  # (history, arrays, outcomes) per run that holds evaluations
    for h in runs:
        if h.n:
            pool.append((h, h.arrays(), run_outcomes(h)))
    if not pool:
        return []
    reward = np.concatenate([o["reward"] for _, _, o in pool])
    walks = np.concatenate([on_walking_line(o["reward"], o["walking"]) for _, _, o in pool])
    u = np.concatenate([a["U"] for _, a, _ in pool])
    run = np.concatenate([np.full(len(o), i) for i, (_, _, o) in enumerate(pool)])
    local = np.concatenate([np.arange(len(o)) for _, _, o in pool])
    finite = np.isfinite(reward)
    order = np.argsort(-np.where(finite, reward, -np.inf), kind="stable")
    chosen: list[int] = []
    for want_walking in (True, False):
        for i in order:
            if len(chosen) == n:
                break
            if not finite[i] or bool(walks[i]) != want_walking:
                continue
            if _far(u[i], [u[j] for j in chosen], DISTINCT_RADIUS):
                chosen.append(int(i))
    out = []
    for i in chosen:
        h, a, _ = pool[run[i]]
        k = int(local[i])
        space = _space(h.meta)
        params = a["params"][k] if "params" in a else space.from_unit(u[i][None])[0]
        record = {
            name: json_scalar(a[name][k])
            for name in h.field_names
            if name not in ("params", "reward_told") and np.ndim(a[name][k]) == 0
        }
        out.append(
            Gait(
                algorithm=str(h.meta.get("algorithm")),
                seed=int(h.meta.get("seed", 0)),
                index=k,
                reward=float(reward[i]),
                walking_line=bool(walks[i]),
                record=record,
                params=np.asarray(params, np.float64),
                names=space.names,
                docs=tuple(p.doc for p in space.params),
            )
        )
    return out


def _encode(images: list[np.ndarray], fps: float) -> str:
    """Frames as an animated WebP data URI (a GIF where Pillow has no WebP)."""
    from PIL import Image, features

    pil = [Image.fromarray(f) for f in images]
    buf = io.BytesIO()
    kind = "webp" if features.check("webp") else "gif"
    extra = {"quality": 60, "method": 2} if kind == "webp" else {}
    duration = int(round(1000 / fps))
    pil[0].save(
        buf,
        format=kind.upper(),
        save_all=True,
        append_images=pil[1:],
        duration=duration,
        loop=0,
        **extra,
    )
    return f"data:image/{kind};base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def animate(
    gaits: list[Gait],
    horizon: int,
    model_path,
    cpg_start: str | None,
    space,
    progress: Callable[[str], None] | None = None,
) -> str | None:
    """Re-walk every gait (native backend, the run's model, horizon and CPG start) and render
    it; fills `Gait.image` and `Gait.rewalk`. Returns why there are no animations, or None.

    The frames of every gait are rendered in one `render.frames` call (one GL context).
    """
    from mjxcpg.media import render
    from mjxcpg.search.objective import make_evaluator

    if not gaits:
        return None
    ev = make_evaluator("native", horizon, model_path, space, cpg_start)
    try:
        render.check_available(ev.model)
    except render.RenderError as err:
        return str(err)
    every = max(1, round(1.0 / (FPS * ev.cfg.control_dt)))
    rows, lengths = [], []
    for k, g in enumerate(gaits):
        if progress:
            progress(f"re-walking gait {k + 1}/{len(gaits)} ({g.algorithm} seed {g.seed})")
        tr = ev.trace(g.params)
        g.rewalk = {
            key: tr.result[key] for key in ("reward", "fell", "steps", "dx", "dy", "walking")
        }
        q = tr.qpos[::every]
        rows.append(q)
        lengths.append(len(q))
    if progress:
        progress(f"rendering {sum(lengths)} frames")
    try:
        images = render.frames(
            ev.model, np.concatenate(rows), FRAME_WIDTH, FRAME_HEIGHT, shadows=False
        )
    except render.RenderError as err:
        return str(err)
    fps = 1.0 / (every * ev.cfg.control_dt)
    start = 0
    for g, n in zip(gaits, lengths, strict=True):
        g.image = _encode(images[start : start + n], fps)
        start += n
    return None


# ------------------------------------------------------------------ the page
_CSS = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0 auto;
max-width:1180px;padding:0 16px 40px;color:#1d2430;background:#fff}
h1{font-size:24px;margin:24px 0 4px}h2{font-size:19px;margin:32px 0 8px;border-bottom:2px solid
#d9dee7;padding-bottom:4px}h3{font-size:16px;margin:20px 0 6px}
.sub{color:#5a6475;margin:0 0 16px}
table{border-collapse:collapse;margin:6px 0 12px;font-variant-numeric:tabular-nums}
th,td{border:1px solid #d9dee7;padding:3px 8px;text-align:left;vertical-align:top}
th{background:#f1f4f8;font-weight:600}td.n{text-align:right;white-space:nowrap}
tr:nth-child(even) td{background:#fafbfc}
.note{background:#fff6e0;border:1px solid #f0c96a;padding:8px 12px;margin:10px 0;border-radius:4px}
.gl{background:#eef3fb;border:1px solid #9db7e0}
.figure svg{max-width:100%;height:auto}
.gaits{display:flex;flex-wrap:wrap;gap:14px}
.gait{border:1px solid #d9dee7;border-radius:6px;padding:10px;width:352px;box-sizing:border-box}
.gait img{display:block;width:200px;height:150px;margin:0 auto 6px;background:#223;
image-rendering:auto}
.gait .noimg{width:200px;height:150px;margin:0 auto 6px;background:#eef0f4;color:#5a6475;
display:flex;align-items:center;justify-content:center;text-align:center;font-size:12px}
.gait table{font-size:12px;width:100%}.gait h4{margin:2px 0 4px;font-size:14px}
.yes{color:#176b2c;font-weight:600}.no{color:#8a2a1c}
code,pre{font:12px/1.4 ui-monospace,SFMono-Regular,Menlo,Consolas,monospace}
pre{background:#f6f8fa;padding:8px;overflow-x:auto}
code.cmd{display:block;word-break:break-all;background:#f6f8fa;padding:4px;margin-top:4px}
nav a{margin-right:12px}details{margin:8px 0}
"""


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _table(
    head: Sequence[str] | None, rows: Sequence[Sequence], numeric: Sequence[bool] = ()
) -> str:
    """An HTML table (no header row where `head` is None); cells are escaped text, or
    (text, title) pairs for a hover note."""
    out = ["<table>"]
    if head is not None:
        out.append("<tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>")
    for row in rows:
        cells = []
        for j, c in enumerate(row):
            cls = ' class="n"' if j < len(numeric) and numeric[j] else ""
            if isinstance(c, tuple):
                text, title = c
                cells.append(f'<td{cls} title="{_e(title)}">{_e(text)}</td>')
            else:
                cells.append(f"<td{cls}>{_e(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out) + "</table>"


def _label(line) -> str:
    from mjxcpg.search.counts import line_label
    from mjxcpg.study.compare import TESTED_EXTRAS

    if line in TESTED_EXTRAS:
        return TESTED_EXTRAS[line]
    try:
        return line_label(line)
    except (TypeError, ValueError):  # a line the metrics module does not know: its own name
        return str(line)


def _num(v) -> str:
    v = float(v)
    if not math.isfinite(v):
        return str(v)
    return f"{v:.0f}" if v == round(v) else f"{v:.1f}"


def _value(v) -> str:
    """A setting's value as text: JSON for structures, as is otherwise."""
    if isinstance(v, dict | list | tuple):
        return json.dumps(v, sort_keys=True)
    return str(v)


def _counts_html(shown) -> str:
    rows = shown.rows
    lines: list = []
    for r in rows:
        if r["line"] not in lines:
            lines.append(r["line"])
    by = {(r["algorithm"], r["evaluations"], r["line"]): r for r in rows}
    keys = []
    for r in rows:
        if (r["algorithm"], r["evaluations"]) not in keys:
            keys.append((r["algorithm"], r["evaluations"]))
    body = []
    for algo, cp in keys:
        found = [by.get((algo, cp, line)) for line in lines]
        seeds = max(r["seeds"] for r in found if r)
        cells = []
        for r in found:
            if r is None:
                cells.append("-")
            elif r["seeds"] > 1:
                text = f"{_num(r['median'])} [{_num(r['q25'])}, {_num(r['q75'])}]"
                cells.append((text, f"per seed: {r['per_seed']}; mean {r['mean']:.1f}"))
            else:
                cells.append((_num(r["median"]), f"per seed: {r['per_seed']}"))
        body.append([algo, cp, seeds, *cells])
    head = ["algorithm", "evaluations", "seeds", *(_label(x) for x in lines)]
    note = (
        "<p>Cells: the median [25th, 75th percentile] over seeds of the count within the first "
        "<i>evaluations</i> of each seed; hover a cell for the per-seed counts.</p>"
        if any(r["seeds"] > 1 for r in rows)
        else "<p>Cells: the count within the first <i>evaluations</i> (one seed).</p>"
    )
    return _table(head, body, [False, True, True, *([True] * len(lines))]) + note


def _extras_html(shown) -> str:
    from mjxcpg.search.counts import DISTINCT_RADIUS, REPEAT_TOL

    extras = shown.extras
    if not extras:
        return ""
    keys: list[str] = []
    for runs in extras.values():
        for r in runs:
            keys += [k for k in r if k != "evaluations" and k not in keys]
    body = []
    for algo in shown.cfg.algos:
        runs = extras.get(algo)
        if not runs:
            continue
        cells = []
        for k in keys:
            vals = [r[k] for r in runs if isinstance(r.get(k), int | float)]
            if not vals:
                cells.append("-")
            elif len(vals) == 1:
                cells.append(_num(vals[0]))
            else:
                q25, q50, q75 = np.percentile(vals, [25, 50, 75])
                per = " ".join(_num(v) for v in vals)
                cells.append((f"{_num(q50)} [{_num(q25)}, {_num(q75)}]", f"per seed: {per}"))
        body.append([algo, *cells])
    head = ["algorithm", *(k.replace("_", " ") for k in keys)]
    return (
        "<h3>What a count cannot show</h3>"
        + _table(head, body, [False, *([True] * len(keys))])
        + f"<p>distinct walking: walking sets &ge; 0.07 thinned greedily, best first, to "
        f"{DISTINCT_RADIUS:g} apart in the unit cube; repeats: evaluations within {REPEAT_TOL:g} "
        "of an earlier one (median [IQR] over seeds where there are several).</p>"
    )


def _fmt_p(p) -> str:
    return f"{float(p):.2g}"


def _tests_html(shown) -> str:
    cfg, tests = shown.cfg, shown.tests
    if not tests:
        why = (
            "a single run has no rank tests"
            if len(cfg.algos) == 1
            else "rank tests need at least two finished seeds per algorithm"
        )
        return f"<p>No rank tests: {_e(why)}.</p>"
    out = [
        f"<p>One-sided Mann-Whitney U over seeds at {cfg.budget} evaluations: each cell is the "
        "Holm-adjusted p-value (over the pairs of that line) of &ldquo;the row's algorithm finds "
        "more than the column's&rdquo;; hover for the raw p, the effect size P(row &gt; column) "
        "and the method.</p>"
    ]
    lines: list = []
    for t in tests:
        if t["line"] not in lines:
            lines.append(t["line"])
    for line in lines:
        rows = [t for t in tests if t["line"] == line]
        names = [a for a in cfg.algos if any(t["a"] == a for t in rows)]
        by = {(t["a"], t["b"]): t for t in rows}
        body = []
        for a in names:
            cells = []
            for b in names:
                t = by.get((a, b))
                if a == b or t is None:
                    cells.append("–")
                else:
                    title = (
                        f"p = {_fmt_p(t['p'])}, P({a} > {b}) = {t['effect']:.2f}, "
                        f"medians {_num(t['median_a'])} vs {_num(t['median_b'])}, {t['method']}"
                    )
                    cells.append((_fmt_p(t["p_holm"]), title))
            body.append([a, *cells])
        out.append(f"<h3>{_e(_label(line))}</h3>")
        out.append(_table(["row > column", *names], body, [False, *([True] * len(names))]))
    from mjxcpg.study.compare import CLAIMS

    claims = []
    for what, a, b in CLAIMS:
        for line in lines:
            t = next((t for t in tests if (t["a"], t["b"], t["line"]) == (a, b, line)), None)
            if t is not None:
                claims.append(
                    [
                        what,
                        _label(line),
                        f"{_num(t['median_a'])} vs {_num(t['median_b'])}",
                        f"{t['effect']:.2f}",
                        _fmt_p(t["p"]),
                        _fmt_p(t["p_holm"]),
                    ]
                )
    if claims:
        out.append("<h3>The report's claims, tested</h3>")
        head = ["claim", "line", "medians", "P(A > B)", "p", "p (Holm)"]
        out.append(_table(head, claims, [False, False, True, True, True, True]))
    keys = list(tests[0])
    full = [[_label(t[k]) if k == "line" else _cell(t[k]) for k in keys] for t in tests]
    out.append(
        "<details><summary>Every rank test (as in rank_tests.csv)</summary>"
        + _table(keys, full)
        + "</details>"
    )
    return "\n".join(out)


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _settings_html(src: Source, model_path, cpu: str) -> str:
    from mjxcpg.search.context import KEYS
    from mjxcpg.search.counts import WALKING_REWARD

    shown = src.shown
    out = []
    if not src.single:
        cfg = shown.cfg.to_dict()
        out.append("<h3>The comparison (config.json)</h3>")
        out.append(_table(["setting", "value"], [[k, _value(v)] for k, v in cfg.items()]))
    # The runs' recorded context, once where every run agrees, per run where they differ.
    histories = [h for runs in src.runs.values() for h in runs]
    per_algo = {"algorithm", "options", "seed", "budget"}
    skip = per_algo | {"format", "dim", "model"}  # the model: its own two rows
    keys = [k for k in KEYS if k not in skip]
    keys += sorted({k for h in histories for k in h.meta} - set(keys) - skip)
    rows = []
    for k in keys:
        values: dict[str, list[str]] = {}
        for h in histories:
            if k in h.meta:
                tag = f"{h.meta.get('algorithm')} seed {h.meta.get('seed')}"
                values.setdefault(_value(h.meta[k]), []).append(tag)
        if len(values) == 1:
            rows.append([k, next(iter(values))])
        elif values:
            rows += [[f"{k} ({', '.join(tags)})", v] for v, tags in values.items()]
    model = next((h.meta["model"] for h in histories if isinstance(h.meta.get("model"), dict)), {})
    out.append("<h3>The runs' recorded context (meta.json)</h3>")
    ident = [
        ["model file", model.get("file", "not recorded")],
        ["model SHA-256", model.get("sha256", "not recorded")],
        [
            "walking line",
            f"reward >= {WALKING_REWARD:g} and a walking gait (the gait row: its definition)",
        ],
    ]
    out.append(_table(["what", "value"], ident + rows))
    opts = []
    for algo, runs in src.runs.items():
        if runs:
            opts.append(
                [
                    algo,
                    " ".join(str(h.meta.get("seed")) for h in runs),
                    _value(runs[0].meta.get("options", {})),
                ]
            )
    out.append("<h3>Algorithms</h3>")
    out.append(_table(["algorithm", "seeds", "options (as recorded)"], opts))
    finished = [b.finished_at for h in histories for b in h.batches]
    made = [
        ["CPU (this page)", cpu],
        ["package version (this page)", _version()],
        ["page made", datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")],
        ["directories", ", ".join(str(d) for d in src.dirs)],
        ["re-walk model file", str(model_path) if model_path else "the packaged NAO model"],
    ]
    if finished:
        first, last = (
            datetime.fromtimestamp(t, UTC).strftime("%Y-%m-%d %H:%M UTC")
            for t in (min(finished), max(finished))
        )
        made.append(["runs' batches finished", f"{first} to {last}"])
    wall = sum(sum(b.wall_time for b in h.batches) for h in histories)
    made.append(["walk time of every batch, summed", f"{wall / 60:.1f} min"])
    for name, t in src.timing.items():
        if isinstance(t, dict) and "wall_s" in t:
            made.append([f"wall time ({Path(name).name})", f"{float(t['wall_s']) / 60:.1f} min"])
    out.append("<h3>Where and when</h3>")
    out.append(_table(["what", "value"], made))
    out.append(
        "<p>The runs record their CPU only where their context holds it (listed above if so); "
        "the CPU named here is the one that made this page.</p>"
    )
    return "\n".join(out)


def _version() -> str:
    from mjxcpg.search.context import package_version

    return package_version()


_GAIT_ROWS = (  # (label, left field, right field or None, format)
    ("lifts", "lifts_l", "lifts_r", "{:.0f}"),
    ("air time (s)", "air_time_l", "air_time_r", "{:.2f}"),
    ("loaded-sole slip (m)", "slip_l", "slip_r", "{:.3f}"),
    ("forward travel in the air (m)", "air_dx_l", "air_dx_r", "{:.3f}"),
    ("forward travel in stance (m)", "stance_dx_l", "stance_dx_r", "{:.3f}"),
    ("both feet up (fraction)", "both_air", None, "{:.3f}"),
    ("alternation", "alternation", None, "{:.2f}"),
    ("slip, larger foot (m)", "slip", None, "{:.3f}"),
)


def _f(fmt: str, v) -> str:
    try:
        return fmt.format(float(v))
    except (TypeError, ValueError):
        return str(v)


def _gait_card(
    g: Gait, rank: int, notice: str | None, horizon: int, control_dt: float, flags: str
) -> str:
    from mjxcpg.walk.gait import GAIT_FIELDS

    rec = g.record
    walks = bool(rec.get("walking", False))
    verdict = (
        '<span class="yes">walking line</span>'
        if g.walking_line
        else (
            '<span class="no">steps, below 0.07</span>'
            if walks
            else '<span class="no">does not walk</span>'
        )
    )
    alt = f"{g.algorithm} seed {g.seed}, evaluation {g.index}: reward {g.reward:+.3f}"
    if g.image:
        img = f'<img src="{g.image}" alt="{_e(alt)}" width="{FRAME_WIDTH}" height="{FRAME_HEIGHT}">'
    else:
        img = f'<div class="noimg">{_e(notice or "no animation")}</div>'
    fell = f"yes, after {rec.get('steps')} of {horizon} steps" if rec.get("fell") else "no"
    top = [
        ["reward (recorded)", f"{g.reward:+.4f}"],
        ["dx / dy (m)", f"{_f('{:+.3f}', rec.get('dx'))} / {_f('{:+.3f}', rec.get('dy'))}"],
        ["fell", fell],
    ]
    if "report_reward" in rec:
        top.insert(1, ["report's reward", f"{float(rec['report_reward']):+.4f}"])
    if g.rewalk is not None:
        r = g.rewalk
        top.append(
            [
                "re-walked (native)",
                f"{r['reward']:+.4f}, fell {bool(r['fell'])}, walking {bool(r['walking'])}",
            ]
        )
    steps = max(int(rec.get("steps", horizon) or horizon), 1)
    gait_rows = []
    shown_fields = set()
    for label, left, right, fmt in _GAIT_ROWS:
        if left not in rec:
            continue
        shown_fields |= {left, right}
        value = _f(fmt, rec[left]) + (f" / {_f(fmt, rec[right])}" if right else "")
        gait_rows.append([label + (" L / R" if right else ""), value])
    if "slip" in rec:
        gait_rows.append(
            ["slip per second walked (m/s)", f"{rec['slip'] / (steps * control_dt):.4f}"]
        )
    for name in GAIT_FIELDS:  # any gait field without a row above
        if name in rec and name not in shown_fields and name != "walking":
            gait_rows.append([name, _cell(rec[name])])
    gait_rows.append(["walking (gait verdict)", str(walks)])
    params = [[n, f"{v:.4f}", d] for n, v, d in zip(g.names, g.params, g.docs, strict=True)]
    values = ",".join(repr(float(v)) for v in g.params)
    cmd = f"mjxcpg evaluate --params {values} --horizon {horizon}{flags}"
    return (
        '<div class="gait">'
        + img
        + f"<h4>#{rank} &middot; {_e(g.algorithm)} seed {g.seed}, evaluation {g.index} &middot; "
        + verdict
        + "</h4>"
        + _table(None, top)
        + _table(["gait", "value"], gait_rows)
        + _table(["parameter", "value", "what"], params)
        + f'<code class="cmd">{_e(cmd)}</code>'
        + "</div>"
    )


def _gaits_html(
    src: Source, gaits: dict[str, list[Gait]], notice: str | None, n: int, model_path
) -> str:
    from mjxcpg.search.counts import DISTINCT_RADIUS

    cfg = src.shown.cfg
    horizon = cfg.horizon
    walk = next((h.meta.get("walk") or {} for runs in src.runs.values() for h in runs), {})
    control_dt = float(walk.get("control_dt", 0.01))
    flags = f" --model {model_path}" if model_path else ""
    if walk.get("cpg_start"):
        flags += f" --cpg-start {walk['cpg_start']}"
    out = [
        f"<p>Per algorithm, its best {n} sets across its seeds: the walking line's sets (reward "
        "&ge; 0.07 and a walking gait), best reward first, then where fewer walk the best of the "
        f"rest; each one more than {DISTINCT_RADIUS:g} from every set before it in the unit "
        "cube, so near-"
        "duplicates are left out. Reward, gait and fall are as the search recorded them. "
        f"Each animation re-walks the set on the native backend (MuJoCo C) with the run's "
        f"model, horizon ({horizon} steps, {horizon * control_dt:g} s) and CPG start, and shows "
        f"the whole walk (until the fall, if it falls) at {FPS:g} frames per second, "
        f"{FRAME_WIDTH}&times;{FRAME_HEIGHT}, without shadows; a run walked on MJX may end a "
        "little differently on the native backend (the re-walked reward is shown).</p>"
    ]
    if notice:
        out.append(f'<div class="note gl">No animations: {_e(notice)}</div>')
    for algo in cfg.algos:
        out.append(f'<h3 id="gaits-{_e(algo)}">{_e(algo)}</h3>')
        found = gaits.get(algo, [])
        if not found:
            out.append("<p>No evaluated sets.</p>")
            continue
        if not any(g.walking_line for g in found):
            out.append("<p>None of its sets is on the walking line: its best sets overall.</p>")
        cards = [
            _gait_card(g, k + 1, notice, horizon, control_dt, flags) for k, g in enumerate(found)
        ]
        out.append('<div class="gaits">' + "".join(cards) + "</div>")
    return "\n".join(out)


def page(
    src: Source,
    gaits: dict[str, list[Gait]],
    notice: str | None,
    n: int,
    model_path,
    cpu: str,
    seconds: float | None = None,
) -> str:
    """The whole HTML page as text."""
    from mjxcpg.study.compare import format_extras, format_table, format_tests

    shown, cfg = src.shown, src.shown.cfg
    if src.single:
        h = src.runs[cfg.algos[0]][0]
        title = f"mjxcpg run: {cfg.algos[0]}, seed {h.meta.get('seed')}"
        sub = f"{h.n} evaluations of a budget of {cfg.budget}, horizon {cfg.horizon} steps"
    else:
        title = f"mjxcpg comparison: {', '.join(cfg.algos)}"
        sub = (
            f"{cfg.seeds} seed{'s' if cfg.seeds != 1 else ''} per algorithm, {cfg.budget} "
            f"evaluations per run, horizon {cfg.horizon} steps, objective {cfg.objective}"
        )
    histories = [h for runs in src.runs.values() for h in runs]
    model = next((h.meta["model"] for h in histories if isinstance(h.meta.get("model"), dict)), {})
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
            ("counts", "Counts"),
            ("figure", "Figure"),
            ("tests", "Rank tests"),
            ("gaits", "Best gaits"),
            ("settings", "Settings, model, machine"),
        )
    )
    made = f" in {seconds:.0f} s" if seconds is not None else ""
    body = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
        f'<p class="sub">{_e(sub)}</p>',
        f"<nav>{nav}</nav>",
        *(f'<div class="note">{_e(m)}</div>' for m in notes),
        '<h2 id="counts">Counts at the lines</h2>',
        _counts_html(shown),
        _extras_html(shown),
        '<h2 id="figure">Figure</h2>',
        "<p>Cumulative counts against evaluations, one panel per line: the median over seeds, "
        "the band the interquartile range.</p>",
        f'<div class="figure">{src.svg}</div>',
        '<h2 id="tests">Rank tests</h2>',
        _tests_html(shown),
        '<h2 id="gaits">Best gaits</h2>',
        _gaits_html(src, gaits, notice, n, model_path),
        '<h2 id="settings">Settings</h2>',
        _settings_html(src, model_path, cpu),
        "<details><summary>The tables as <code>mjxcpg show</code> prints them</summary>"
        f"<pre>{_e(printed)}</pre></details>",
        f'<p class="sub">Made by mjxcpg {_e(_version())} (<code>mjxcpg report</code>){made}.</p>',
        "</body></html>",
    ]
    return "\n".join(body)


@dataclass
class Made:
    """What `make_report` wrote."""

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
) -> Made:
    """Check everything, read the comparison or run, re-walk and render its best gaits, and
    write the page. Bad input raises (UsageError, RunError, HistoryError, ModelError) before
    anything is written."""
    from mjxcpg.search.context import check_same_model
    from mjxcpg.study.bench import cpu_name
    from mjxcpg.validate import positive_int

    t0 = time.perf_counter()
    positive_int("--gaits", gaits)
    out = check_out(out)
    src = load(dirs, skip_damaged)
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
    chosen = {algo: best_gaits(runs, gaits) for algo, runs in src.runs.items()}
    every = [g for algo in cfg.algos for g in chosen.get(algo, [])]
    notice = "left out (--no-animations)" if not animations else None
    if animations and every:
        first = next(h for runs in src.runs.values() for h in runs)
        walk = first.meta.get("walk") or {}
        notice = animate(
            every, cfg.horizon, model_path, walk.get("cpg_start"), _space(first.meta), progress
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
