"""Helpers every docs stage shares: paths, running `mjxcpg`, Markdown tables, saving raw results,
and `splice`, which writes a generated block into the docs page that holds it."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent.parent
DOCS = ROOT / "docs"
RESULTS = DOCS / "results"
RUNS = ROOT / "runs" / "docs"
WALKERS = ROOT / "tests" / "data" / "walkers.json"

# block name -> the docs page that holds it between `<!-- make_docs:NAME -->` markers
PAGES = {
    "welded": DOCS / "model.md",
    "servos": DOCS / "model.md",
    "model_choices": DOCS / "model.md",
    "contacts": DOCS / "walking.md",
    "contact": DOCS / "walking.md",
    "soles": DOCS / "walking.md",
    "bo_repeats": DOCS / "algorithms.md",
    "peers_pilot": DOCS / "algorithms.md",
    "problems_pilot": DOCS / "results.md",
    "study": DOCS / "results.md",
    "sweep": DOCS / "results.md",
    "default": DOCS / "results.md",
    "compare": DOCS / "results.md",
    "walk": DOCS / "results.md",
    "variants": DOCS / "results.md",
    "robustness": DOCS / "results.md",
}


def mjxcpg(*args: str) -> str:
    """Run one `mjxcpg` command; its stdout. A failure stops the stage with the command's stderr."""
    exe = Path(sys.executable).parent / "mjxcpg"  # the console script, as a user runs it
    cmd = [str(exe) if exe.exists() else "mjxcpg", *map(str, args)]
    print("$ mjxcpg " + " ".join(map(str, args)), flush=True)
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"failed ({res.returncode}): {' '.join(cmd)}\n{res.stderr[-3000:]}")
    print(f"  ({time.perf_counter() - t0:.0f} s)", flush=True)
    return res.stdout


def splice(name: str, text: str, page: Path | None = None) -> None:
    """Put `text` between the markers of block `name` in its docs page (`PAGES[name]` unless
    `page` is given); the markers must exist."""
    path = page if page is not None else PAGES[name]
    start, end = f"<!-- make_docs:{name} -->", f"<!-- /make_docs:{name} -->"
    doc = path.read_text()
    if start not in doc or end not in doc:
        raise SystemExit(f"{path.relative_to(ROOT)} has no {start} ... {end} block")
    head, rest = doc.split(start, 1)
    _, tail = rest.split(end, 1)
    path.write_text(f"{head}{start}\n{text.strip()}\n{end}{tail}")


def save(stage: str, data: dict) -> None:
    """Write a stage's raw results to docs/results/<stage>.json."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{stage}.json").write_text(json.dumps(data, indent=1))


def table(head: list[str], rows: list[list], align: str | None = None) -> str:
    """A Markdown table; `align` one of l/r per column (default: first left, rest right)."""
    align = align or "l" + "r" * (len(head) - 1)
    sep = ["---" if a == "l" else "---:" for a in align]
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join(sep) + " |"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def machine() -> str:
    """CPU model and core count, for the tables' captions."""
    from mjxcpg.study.bench import cpu_name

    return cpu_name()


def run_dir(out: Path, algo: str, seed: int) -> Path:
    """Where a comparison keeps one algorithm's run of one seed."""
    from mjxcpg.study import compare

    return compare.run_dir(out, algo, seed)


def run_rewards(run: Path) -> tuple[np.ndarray, np.ndarray]:
    """(params (n, 10), reward (n,)) of a search run, in evaluation order."""
    from mjxcpg.search.history import History

    h = History.load(run)
    return np.asarray(h["params"]), np.asarray(h.reward)


def counts(run: Path, lines=(0.07, 0.1)) -> dict:
    """Falls (< -0.1) and sets at or above each line in a run's first 1200 evaluations."""
    _, r = run_rewards(run)
    out = {"fell": int((r[:1200] < -0.1).sum())}
    out.update({f">={x}": int((r[:1200] >= x).sum()) for x in lines})
    return out


def finished(run: Path, budget: int) -> bool:
    """Whether a search run directory holds `budget` evaluations."""
    from mjxcpg.search.history import History

    try:
        return History.load(run).n >= budget
    except (OSError, ValueError):
        return False
