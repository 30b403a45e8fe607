"""The report's standard-line counts (report §III.C).

A reward >= 0.07 walks steadily, >= 0.1 walks well, < -0.1 fell. The report compares algorithms
by how many of their first 1200 evaluations reach each line.
"""

from __future__ import annotations

import numpy as np

from mjxcpg.reward import STANDARD_LINES

__all__ = [
    "LINE_LABELS",
    "STANDARD_LINES",
    "counts_at_lines",
    "final_counts",
    "line_label",
    "short_label",
]

# How tables and figures name each standard line.
LINE_LABELS = {-0.1: "fell (reward < -0.1)", 0.07: "reward >= 0.07", 0.1: "reward >= 0.1"}


def short_label(line: float) -> str:
    """A progress line's name for a count: "<-0.1" for falls, ">=0.07" for a line reached."""
    line = float(line)
    return f"<{line:g}" if line < 0 else f">={line:g}"


def line_label(line: float) -> str:
    """The label of a line: the standard one, or what the count means for any other."""
    line = float(line)
    return LINE_LABELS.get(line, f"reward < {line}" if line < 0 else f"reward >= {line}")


def counts_at_lines(rewards, lines=STANDARD_LINES) -> dict[float, np.ndarray]:
    """Cumulative counts vs evaluation index: >= line for a line >= 0, < line (falls) below 0.

    Non-finite rewards (failed rollouts) never reach a positive line and count as falls.
    """
    r = np.asarray(rewards, dtype=np.float64).reshape(-1)
    out = {}
    for line in lines:
        line = float(line)
        hit = (r >= line) if line >= 0 else ~(r >= line)
        out[line] = np.cumsum(hit)
    return out


def final_counts(rewards, lines=STANDARD_LINES) -> dict[float, int]:
    """Total count at each line over all rewards given (see `counts_at_lines`)."""
    counts = counts_at_lines(rewards, lines)
    return {line: int(c[-1]) if len(c) else 0 for line, c in counts.items()}
