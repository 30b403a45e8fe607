"""Stage compare: the 10-seed comparison (experiments/report.toml) as shard processes side by
side, then `mjxcpg show`: counts, per-run measures, rank tests, the report's claims, the
leaderboard, the figure; and the README's headline tables."""

from __future__ import annotations

import shutil

from docs_stages.common import DOCS, ROOT, save, splice
from docs_stages.comparison import comparison_text, headline_text, run_comparison


def run(fresh: bool) -> None:
    """The docs' 10-seed comparison (experiments/report.toml)."""
    import tomllib

    if "problems" in tomllib.loads((ROOT / "experiments" / "report.toml").read_text()):
        raise SystemExit(
            "experiments/report.toml is the study now (a suite with seeds per algorithm): its "
            "tables come from `make_docs.py study`; this stage's blocks (and the soles, "
            "bo_repeats and robustness stages that read its runs) are rewritten from the study "
            "once all its runs are in (docs/results.md, 'The study')"
        )
    out, wall = run_comparison("report", "experiments/report.toml", fresh)
    shutil.copy(out / "counts.png", DOCS / "compare.png")
    for name in ("counts", "rank_tests", "extras", "leaderboard"):
        shutil.copy(out / f"{name}.csv", DOCS / f"compare_{name}.csv")
    text, data = comparison_text(out, "experiments/report.toml", wall)
    splice("compare", text)
    save("compare", data)
    readme_headline(headline_text(out, "experiments/report.toml", data["leaderboard"]))


def readme_headline(text: str) -> None:
    """Put `text` in the README's "Headline result" section, in place of what stands from its
    first table to the comparison figure (the front page holds no generated-block markers)."""
    readme = ROOT / "README.md"
    doc = readme.read_text()
    head = doc.index("## Headline result")
    start = doc.index("\n| algorithm |", head) + 1
    end = doc.index("\n![cumulative counts", start) + 1
    readme.write_text(doc[:start] + text.strip() + "\n\n" + doc[end:])
