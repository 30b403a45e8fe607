"""Stage study: the study of experiments/report.toml, read from its committed compact records.

The study runs in sessions (`mjxcpg compare --config experiments/report.toml --out
runs/docs/report --shard K/N [--only ALGOS] --resume`); this stage first adds the records of
every finished run found in runs/docs/report to docs/results/study (`mjxcpg compact`), then
reads the records alone (what the repository holds) and writes, for docs/results.md: how far the
study has got (runs finished of those planned, per problem and algorithm; the CPUs and the
runs' wall time), the leaderboard on the primary endpoint, the declared confirmatory family on
all seeds and on the seeds the pilots did not see, the report's claims at every rung of the
ladder, the fixed-target table, the suite's aggregate over the problems, and the seeds each
close pair of the family would need for 80 % power. Nothing here decides a number: every table
is `mjxcpg show`'s.
"""

from __future__ import annotations

import json
import shutil

import numpy as np

from docs_stages.common import DOCS, RESULTS, RUNS, save, splice, table

CONFIG = "experiments/report.toml"
RECORDS = RESULTS / "study"
SHOWN = RUNS / "study_shown"  # where show writes its files (not committed)
UNSEEN = 5  # the pilots ran seeds 0-4 (problems) and 0-2 (peers): the family again on seeds >= 5
POWER = 0.8


def _progress(cfg) -> tuple[list[list], dict]:
    """Per problem and algorithm, the records there of the runs planned; the CPUs and wall."""
    from mjxcpg.study.compare.config import all_runs, problem_dir, run_dir
    from mjxcpg.study.compare.records import RECORD_FILE, read_record

    rows, cpus, wall, done, planned = [], {}, 0.0, 0, 0
    for problem in cfg.problems:
        part = cfg.of_problem(problem)
        for algo in part.algos:
            seeds = [s for a, s in all_runs(part) if a == algo]
            have = []
            for s in seeds:
                path = run_dir(problem_dir(RECORDS, cfg, problem), algo, s)
                if (path / RECORD_FILE).exists():
                    _, _, text = read_record(path, algo, s)
                    have.append(s)
                    cpu = text["meta"].get("machine") or {}
                    key = f"{cpu.get('cpu', '?')}, {cpu.get('cores', '?')} cores"
                    cpus[key] = cpus.get(key, 0) + 1
                    wall += float(text["span_s"])
            done, planned = done + len(have), planned + len(seeds)
            rows.append([problem, algo, f"{len(have)} of {len(seeds)}", _spans(have)])
    return rows, {"cpus": cpus, "wall_s": wall, "done": done, "planned": planned}


def _spans(seeds: list[int]) -> str:
    """Seeds as ranges: [0, 1, 2, 5] -> "0-2, 5"."""
    out, start = [], None
    for i, s in enumerate(seeds):
        if start is None:
            start = s
        if i + 1 == len(seeds) or seeds[i + 1] != s + 1:
            out.append(f"{start}" if start == s else f"{start}-{s}")
            start = None
    return ", ".join(out) or "-"


def _family_table(rows: list[dict]) -> str:
    """The confirmatory family's tests as Markdown."""
    body = [
        [f"{r['a']} > {r['b']}", f"{r['n_a']} / {r['n_b']}", f"{r['iqm_a']:.1f}",
         f"{r['iqm_b']:.1f}", f"{r['effect']:.2f}", f"{r['p']:.2g}", f"{r['p_holm']:.2g}",
         "holds" if r["p_holm"] < 0.05 else "-"]
        for r in rows
    ]  # fmt: skip
    head = ["test", "seeds", "IQM A", "IQM B", "P(A > B)", "p", "Holm p", "at 5 %"]
    return table(head, body)


def _unseen_family(counts: dict, seeds: dict) -> list[dict]:
    """The confirmatory family on the seeds >= UNSEEN only (the pilots' seeds left out)."""
    from mjxcpg.study.stats import confirmatory

    unseen = {
        a: [c for c, s in zip(v, seeds[a], strict=True) if s >= UNSEEN] for a, v in counts.items()
    }
    return confirmatory({a: v for a, v in unseen.items() if len(v) >= 2})


def _power_rows(family: list[dict], counts: dict) -> list[list]:
    """For each test of the family that does not hold: the seeds per algorithm at which the
    rank test would show the direction the data favour (A > B where P(A > B) >= 0.5, else
    B > A) with 80 % power, resampling the observed counts, at Holm's first level (the family's
    5 % over its size: the worst case)."""
    from mjxcpg.study.stats import seeds_for_power

    alpha = 0.05 / max(len(family), 1)
    rows = []
    for r in family:
        if r["p_holm"] < 0.05:
            continue
        a, b, effect, tested = r["a"], r["b"], r["effect"], "yes"
        if effect < 0.5:
            a, b, effect, tested = b, a, 1.0 - effect, "no (the reverse)"
        n = seeds_for_power(counts[a], counts[b], alpha, POWER)
        rows.append([f"{a} > {b}", tested, f"{effect:.2f}", f"{r['n_a']} / {r['n_b']}",
                     str(n) if n else "> 100"])  # fmt: skip
    return rows


def run(fresh: bool) -> None:
    """Add the finished runs' records, then the study's tables from the records alone."""
    from mjxcpg.runtime.files import plain
    from mjxcpg.search.counts import LADDER, WALKING, final_counts
    from mjxcpg.study.compare import leaderboard_table, show
    from mjxcpg.study.compare.anytime import fixed_target_table
    from mjxcpg.study.compare.config import CompareConfig, problem_dir
    from mjxcpg.study.compare.leaderboard import leaderboard_rows
    from mjxcpg.study.compare.records import compact
    from mjxcpg.study.compare.results import CLAIMS, load_rewards
    from mjxcpg.study.compare.suite import aggregate_table
    from mjxcpg.walk.verdict import RUNGS

    runs = RUNS / "report"
    if fresh:
        shutil.rmtree(SHOWN, ignore_errors=True)
    if (runs / "config.json").exists():
        t = compact(runs, RECORDS)
        print(f"  records: {t['written']} written, {t['kept']} kept", flush=True)
    cfg = CompareConfig.from_toml(CONFIG)
    progress, where = _progress(cfg)
    shown = show(RECORDS, out=SHOWN)
    primary = cfg.problems[0]
    main = shown.problems[primary]
    seeds: dict = {}
    rewards, _ = load_rewards(problem_dir(RECORDS, cfg, primary), main.cfg, seeds=seeds)
    counts = {
        a: [final_counts(r[: cfg.budget], [WALKING])[WALKING] for r in runs_]
        for a, runs_ in rewards.items()
    }
    claims = []
    for rung in RUNGS:
        part = main if rung == "default" else show(RECORDS, out=SHOWN / rung, walking=rung)
        part = part.problems[primary] if part.problems else part
        tests = {(t["a"], t["b"]): t for t in part.tests if t["line"] == WALKING}
        for claim, a, b in CLAIMS:
            t = tests.get((a, b))
            if t is not None:
                claims.append([claim, rung, f"{t['effect']:.2f}", f"{t['p_holm']:.2g}",
                               "holds" if t["p_holm"] < 0.05 else "-"])  # fmt: skip
    unseen = _unseen_family(counts, seeds)
    power = _power_rows(main.confirmatory, counts)
    cpus = "; ".join(f"{k} ({n} runs)" for k, n in where["cpus"].items())
    text = (
        f"**{where['done']} of the {where['planned']} runs planned are finished** "
        f"(records in `docs/results/study/`, made on {cpus}; {where['wall_s'] / 3600:.1f} h of "
        "the runs' own time, first batch to last, summed; the shards ran two processes side by "
        "side). Until every run is in, each table below is of the runs "
        "finished, and the family's seeds are those of its runs.\n\n"
        + table(["problem", "algorithm", "runs", "seeds"], progress, "llrl")
        + "\n\n"
        + leaderboard_table(main.board, main.cfg).markdown()
        + "\n\nThe declared confirmatory family (walking sets at the budget, one-sided "
        "Mann-Whitney U, Holm within the family):\n\n"
        + _family_table(main.confirmatory)
        + f"\n\nThe same family on the seeds the pilots did not see (seeds >= {UNSEEN}):\n\n"
        + _family_table(unseen)
        + "\n\nThe report's claims on walks at every rung of the ladder (Holm over every pair "
        "at that rung):\n\n"
        + table(["claim", "rung", "P(A > B)", "Holm p", "at 5 %"], claims, "llrrl")
        + "\n\n"
        + fixed_target_table(main.fixed_target, main.cfg).markdown()
        + "\n\n"
        + (aggregate_table(shown.aggregate, cfg).markdown() if shown.aggregate else "")
    )
    if power:
        text += (
            "\n\nThe family's tests that do not hold, and the seeds per algorithm at which the "
            f"rank test would show the direction the data favour with {POWER:.0%} power "
            "(resampling the observed counts, at the family's 5 % over its size; '> 100' where "
            "no number of seeds up to 100 does):\n\n"
            + table(
                ["direction", "in the family", "P(A > B)", "seeds now", "seeds for 80 %"],
                power,
                "llrrr",
            )
        )
    shutil.copy(SHOWN / primary / "anytime.png", DOCS / "study_anytime.png")
    text += "\n\n![fixed-target ECDFs and win rates](study_anytime.png)"
    splice("study", text)
    save("study", plain({
        "progress": where, "leaderboard": leaderboard_rows(main.board),
        "confirmatory": main.confirmatory, "unseen": unseen, "claims": claims,
        "fixed_target": main.fixed_target, "aggregate": shown.aggregate,
        "walking_per_seed": counts, "ladder": LADDER,
    }))  # fmt: skip
    print(json.dumps({k: where[k] for k in ("done", "planned")}), np.round(where["wall_s"]))
