"""Stage robustness: `mjxcpg robustness` on each algorithm's seed-0 run of the comparison."""

from __future__ import annotations

import json

from docs_stages.common import RUNS, mjxcpg, run_dir, save, splice, table


def run(fresh: bool) -> None:
    """Every set >= 0.1 of the seed-0 runs re-walked on perturbed robots: the shares that hold."""
    rows, data = [], {}
    for algo in ("random", "ga", "bo"):
        run = run_dir(RUNS / "report", algo, 0)
        path = run / "robustness.json"
        if fresh or not path.exists():
            mjxcpg("robustness", run, "--line", 0.1, "--trials", 16)
        if not path.exists():
            rows.append([algo, "–", "–", "–"])
            continue
        r = json.loads(path.read_text())
        data[algo] = r
        cells = []
        for key in ("fraction_at_or_above_0.1", "fraction_walking"):
            share = r.get(key)
            cells.append(f"{share:.0%}" if share is not None else "–")
        rows.append([algo, r["n_sets"], *cells])
    head = ["algorithm", "sets ≥ 0.1 (seed 0)", "perturbed walks still ≥ 0.1"]
    text = table(head + ["perturbed walks walking (≥ 0.07, walking)"], rows)
    splice("robustness", text)
    save("robustness", data)
