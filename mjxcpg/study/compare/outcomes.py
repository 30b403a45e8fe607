"""What one run yields: its outcome records (reward and the walking verdict at every rung of the
ladder, judged from its recorded fields) and the measures a count cannot show (distinct walking
gaits, coverage, QD-score, repeats, transfers), in its first `budget` evaluations. `results`
reads them for every run of a comparison, `records` keeps them in a run's compact record."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from mjxcpg.search.counts import WALKING, outcomes, rung_line
from mjxcpg.walk import verdict

__all__ = ["run_extras", "run_outcomes"]


def run_outcomes(history, at: str | None = None) -> np.ndarray:
    """A run's outcome records (`counts.outcomes`): reward and the walking verdict at every rung
    of the ladder per evaluation, judged from its recorded fields (`verdict.is_walking`).

    Args:
        history: the run's `History`.
        at: the rung the `WALKING` line stands for (default: the default rung; `--walking`).

    Returns:
        The outcome records, one per evaluation. A rung whose fields the run did not record (a
        run of an earlier definition) walks none, with a warning naming the run and the rung;
        the walking line then shows the run's own recorded verdict (none where it has none).
    """
    at = verdict.rung(at or verdict.DEFAULT_RUNG).name
    names = set(history.field_names)
    verdicts, missing = {}, {}
    for name in verdict.RUNGS:
        try:
            verdicts[name] = verdict.is_walking({f: history[f] for f in names & _READ}, name)
        except KeyError as err:
            verdicts[name], missing[name] = None, err.args[0]
    walking = verdicts[at]
    if walking is None and "walking" in names:  # a run of an earlier definition
        walking = history["walking"]
    if missing and "walking" in names:
        where = getattr(history, "path", "a run")
        lacks = ", ".join(sorted(set(missing.values())))
        said = "; its walking line is its own recorded verdict" if verdicts[at] is None else ""
        warnings.warn(
            f"{where}: recorded under an earlier walking definition (no {lacks}): walking at "
            f"{', '.join(missing)} cannot be judged from its fields{said}",
            stacklevel=2,
        )
    lines = {rung_line(n): v for n, v in verdicts.items() if v is not None}
    lines.pop(WALKING, None)  # the walking line stands for `at`
    steps = slide = skid = None
    if not missing:
        fields = {f: history[f] for f in _READ}
        steps = verdict.is_walking(fields, verdict.STEPPING)
        slide, skid = (verdict.larger_foot(fields, k) for k in ("slide_max", "skid"))
    return outcomes(history.reward, walking, lines, steps, slide, skid)


_READ = frozenset(verdict.VERDICT_FIELDS)


def run_extras(history, budget: int, path: Path | None = None, walking: str | None = None) -> dict:
    """What a count cannot show, in a run's first `budget` evaluations.

    Args:
        history: the run's `History`.
        budget: how many of its evaluations to look at.
        path: the run directory, where its transfer check (`transfer.py`) may be stored.
        walking: the rung the walking sets are judged at (`run_outcomes`); the transfer check
            walked the panel at the default rung, so at another it is not shown (None).

    Returns:
        distinct_walking (`counts.distinct` of the walking sets), coverage and qd_score (the
        walking sets in the descriptors' grid, `search.diversity`; None for a run without the
        descriptors' fields), repeats (`counts.repeats`),
        evaluations, and transfers: how many of the gaits checked transfer, None where `path`
        holds no transfer check of these evaluations; with one, also transfer_checked,
        transfer_walks and transfer_seconds.
    """
    from mjxcpg.search import diversity
    from mjxcpg.search.counts import distinct, on_walking_line, repeats
    from mjxcpg.study import transfer

    u = history["U"][:budget]
    rec = run_outcomes(history, walking)[:budget]
    walks = on_walking_line(rec["reward"], rec["walking"])
    arch = diversity.run_archive(history, walks, budget)
    out = {
        "distinct_walking": distinct(u, rec["reward"], walks),
        "coverage": None if arch is None else diversity.coverage(arch),
        "qd_score": None if arch is None else diversity.qd_score(arch),
        "archive": arch,  # (cells,) best reward per cell, NaN where empty; not in extras.csv
        "repeats": repeats(u),
        "evaluations": len(u),
        "transfers": None,
    }
    rejudged = walking is not None and verdict.rung(walking).name != verdict.DEFAULT_RUNG
    checked = transfer.load(path) if path is not None and not rejudged else None
    if checked is not None and checked["key"]["evaluations"] == len(u):
        out |= {
            "transfers": checked["transferred"],
            "transfer_checked": checked["checked"],
            "transfer_walks": checked["walks_run"],
            "transfer_seconds": checked["seconds"],
        }
    return out
