"""Stage bo_repeats: BO without its minimum separation (experiments/bo_repeats.toml, 10 seeds)
against the compare stage's default BO: repeats and distinct walking gaits, rank-tested."""

from __future__ import annotations

import numpy as np

from docs_stages.common import RUNS, machine, mjxcpg, save, splice, table
from docs_stages.comparison import run_comparison


def run(fresh: bool) -> None:
    """BO with and without the minimum separation, 10 seeds each: repeats and distinct walking
    gaits (the default BO runs are the 10-seed comparison's)."""
    import csv

    from mjxcpg.study.stats import rank_test

    base, wall = run_comparison("bo_repeats", "experiments/bo_repeats.toml", fresh)
    report = RUNS / "report"
    if not (report / "extras.csv").exists():
        raise SystemExit("run the compare stage first: its BO runs are the default BO")
    mjxcpg("show", report)
    got = {}
    for label, d in (("min_separation 0.01 (default)", report), ("min_separation 0", base)):
        rows = [r for r in csv.DictReader((d / "extras.csv").open()) if r["algorithm"] == "bo"]
        got[label] = {k: [float(r[k]) for r in rows] for k in ("distinct_walking", "repeats")}
        counts = {
            r["line"]: r
            for r in csv.DictReader((d / "counts.csv").open())
            if r["algorithm"] == "bo" and int(r["evaluations"]) == 1200
        }
        got[label]["walking"] = [float(v) for v in counts["walking"]["per_seed"].split()]
        got[label]["0.07"] = [float(v) for v in counts["0.07"]["per_seed"].split()]
    a, b = got.values()
    rows = []
    for label, g in got.items():
        cells = []
        for k in ("repeats", "0.07", "walking", "distinct_walking"):
            q25, med, q75 = np.percentile(g[k], [25, 50, 75])
            cells.append(f"{med:.0f} [{q25:.0f}, {q75:.0f}]")
        rows.append([label, *cells])
    test = rank_test(a["distinct_walking"], b["distinct_walking"])
    worse = rank_test(b["distinct_walking"], a["distinct_walking"])
    text = table(["BO", "repeats", "≥ 0.07", "walking", "distinct walking gaits"], rows)
    text += (
        f"\n\n10 seeds each, 1200 evaluations, native backend, {machine()}. Repeats: evaluations "
        "within 1e-3 (unit cube) of an earlier one, out of 1200. One-sided Mann-Whitney U on "
        f"distinct walking gaits: the default finds more, p = {test['p']:.2g} "
        f"(P(A > B) = {test['effect']:.2f}); finds fewer, p = {worse['p']:.2g}."
    )
    splice("bo_repeats", text)
    save("bo_repeats", {"runs": got, "more": test, "fewer": worse, "shard_wall_s": wall})
