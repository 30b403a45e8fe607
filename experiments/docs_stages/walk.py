"""Stage walk: the comparison under `--objective walk` (experiments/walk.toml: random, BO, CMA-ES,
Optuna's CMA-ES; 10 seeds): what a search finds when only walks pay."""

from __future__ import annotations

import shutil

from docs_stages.common import DOCS, save, splice
from docs_stages.comparison import comparison_text, run_comparison


def run(fresh: bool) -> None:
    """The comparison under `--objective walk` (experiments/walk.toml)."""
    out, wall = run_comparison("walk", "experiments/walk.toml", fresh)
    shutil.copy(out / "counts.png", DOCS / "compare_walk.png")
    text, data = comparison_text(out, "experiments/walk.toml", wall)
    splice("walk", text)
    save("walk", data)
