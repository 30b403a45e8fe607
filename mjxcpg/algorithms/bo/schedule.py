"""BO's kappa schedule: phases of (kappa, evaluations) repeated after the initial design.

The report's schedule (§II.C) is kappa = 1 for 50 evaluations, then kappa = 10 for 50,
alternating; a batch never straddles a phase, so the batch after n told evaluations is at most
the evaluations left in the current phase.
"""

from __future__ import annotations

Schedule = tuple[tuple[float, int], ...]

REPORT_SCHEDULE: Schedule = ((1.0, 50), (10.0, 50))


def check_schedule(schedule: Schedule) -> str | None:
    """What is wrong with a schedule (None if nothing): empty, kappa < 0 or a phase < 1."""
    if not schedule:
        return "a non-empty list of [kappa, evaluations] pairs"
    if any(k < 0.0 for k, _ in schedule):
        return "a list of pairs with kappa >= 0"
    if any(n < 1 for _, n in schedule):
        return "a list of pairs with evaluations >= 1"
    return None


def phase(schedule: Schedule, n_init: int, n_told: int) -> tuple[float, int]:
    """(kappa, evaluations left in its phase) for the next batch after n_told evaluations."""
    pos = (n_told - n_init) % sum(n for _, n in schedule)
    for kappa, n in schedule:
        if pos < n:
            return kappa, n - pos
        pos -= n
    raise AssertionError("unreachable")
