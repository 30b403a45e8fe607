"""Regenerate every result the README states: one command, so no number can drift from the code.

    python experiments/make_docs.py                 # every stage, in order (~1 h on 2 cores)
    python experiments/make_docs.py sweep fidelity  # some stages

Stages (each runs the user-facing `mjxcpg` commands or the library's measurements, writes its raw
results to docs/results/<stage>.json and its table into the README between the markers
`<!-- make_docs:NAME -->` and `<!-- /make_docs:NAME -->`):

- welded: the welded default model against `assets/nao/nao_v2.xml` (all 24 hinges) on the same
  1200 uniform sets and the README walkers: fall agreement, reward quantiles, counts, gaits.
- contact: the contact decision: the no-slip post-solver, the main solver's convergence and
  torsional friction on an in-place sway, the README walkers and BO's distinct walking gaits; the
  share of the walkers' stance slide made at the friction cone.
- sweep: `mjxcpg sweep -n 1200 --backend native --render-best` for seeds 0 and 1; the sweep table,
  the best walker's GIF, and tests/data/walkers.json (every walking set >= 0.1 of the two sweeps,
  which tests/test_fidelity.py holds to the contact limits).
- fidelity: servo step, push and contact measurements (mjxcpg.fidelity) on the model and on the
  0.1 model (assets/nao/nao_v1.xml): the servo and contact tables.
- default: the default `mjxcpg compare` (random, GA, BO, seed 0), timed, with the walking line,
  distinct walking gaits, transfers and repeats.
- compare: `mjxcpg compare --config experiments/report.toml` (random, GA, BO, CMA-ES and the
  Optuna peers; 1200 each; 10 seeds) as shard processes side by side, then `mjxcpg show`: the
  counts table with the walking line (median and quartiles), distinct walking gaits, those that
  transfer and repeats per run, the rank tests and the report's claims on its lines and on walks,
  the figure.
- walk: the same under `--objective walk` (experiments/walk.toml: random, BO, CMA-ES, Optuna's
  CMA-ES; 10 seeds): what a search finds when only walks pay.
- bo_repeats: BO without its minimum separation (experiments/bo_repeats.toml, 10 seeds) against
  the compare stage's default BO: repeats and distinct walking gaits, rank-tested.
- variants: the 1200-evaluation comparison of random, GA, BO and CMA-ES (seed 0) on model variants
  (servos as in 0.1, friction 0.7 / 1.3, the report's CPG start): does the ranking hold?
- robustness: `mjxcpg robustness` on each algorithm's seed-0 run of the comparison.

Runs go to runs/docs/ (kept: a stage reuses a finished run, and `--fresh` starts again).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from mjxcpg.search.counts import DISTINCT_RADIUS  # NumPy only: JAX is not started here

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
RESULTS = DOCS / "results"
RUNS = ROOT / "runs" / "docs"
README = ROOT / "README.md"
WALKERS = ROOT / "tests" / "data" / "walkers.json"
V1 = ROOT / "assets" / "nao" / "nao_v1.xml"
# the 0.1 README's walker, found on the 0.1 model: its contact figures there
V1_WALKER = "0.7648,0.6980,0.0975,0.2932,0.6865,0.2626,-0.0190,0.2211,-0.2239,0.5038"

SWEEP_SEEDS = (0, 1)
VARIANT_ALGOS = ("random", "ga", "bo", "cmaes")


# ------------------------------------------------------------------ plumbing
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


def splice(name: str, text: str) -> None:
    """Put `text` into the README between the markers of `name` (which must exist)."""
    start, end = f"<!-- make_docs:{name} -->", f"<!-- /make_docs:{name} -->"
    readme = README.read_text()
    if start not in readme or end not in readme:
        raise SystemExit(f"README.md has no {start} ... {end} block")
    head, rest = readme.split(start, 1)
    _, tail = rest.split(end, 1)
    README.write_text(f"{head}{start}\n{text.strip()}\n{end}{tail}")


def save(stage: str, data: dict) -> None:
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


# -------------------------------------------------------------------- stages
def stage_sweep(fresh: bool) -> None:
    from mjxcpg.evaluator import Evaluator
    from mjxcpg.model.robot import load_model
    from mjxcpg.study import fidelity

    rows, walkers, data = [], [], {}
    model = load_model()
    ev = Evaluator(backend="native", model=model)
    for seed in SWEEP_SEEDS:
        out = RUNS / f"sweep_s{seed}"
        if fresh or not (out / "sweep.json").exists():
            shutil.rmtree(out, ignore_errors=True)
            args = ["-n", 1200, "--seed", seed, "--backend", "native", "--out", out]
            mjxcpg("sweep", *args, *(["--render-best"] if seed == 0 else []))
        s = json.loads((out / "sweep.json").read_text())
        npz = np.load(out / "sweep.npz")
        data[f"seed{seed}"] = s
        gaits = s["qualified_gaits"]
        walking = [g for g in gaits if g["walking"]]
        p = s["percentiles"]
        rows.append(
            [
                seed,
                f"{s['fell_fraction']:.1%}",
                f"{p['p50']:+.3f} / {p['p99']:+.3f} / {p['max']:+.3f}",
                s["at_or_above_0.07"],
                s["at_or_above_0.1"],
                f"{len(walking)} of {len(gaits)}",
                s["walking_at_or_above_0.1"],
                s["diverged"],
                f"{s['wall_s']:.1f} s",
            ]
        )
        for g in walking:
            if g["reward"] < 0.1:
                continue
            x = npz["params"][g["index"]]
            tr = ev.trace(x)
            st = fidelity.contact_stats(model, tr.targets)
            walkers.append(
                {
                    "sweep_seed": seed,
                    "index": g["index"],
                    "reward": float(tr.result["reward"]),
                    "params": [float(v) for v in x],
                    "lifts": g["lifts"],
                    "peak_penetration_mm": 1000 * st.peak_penetration,
                    "creep_mm_per_s": 1000 * st.creep_rate,
                    "creep_contact_s": st.creep_time,
                }
            )
        if seed == 0:
            for name in ("best_walk.gif", "best_walk_strip.png"):
                if (out / name).exists():
                    shutil.copy(out / name, DOCS / name)
    walkers.sort(key=lambda w: -w["reward"])
    WALKERS.write_text(
        json.dumps(
            {
                "about": "every walking set >= 0.1 of `mjxcpg sweep -n 1200 --backend native` "
                "seeds 0 and 1 on assets/nao/nao.xml, written by experiments/make_docs.py",
                "walkers": walkers,
            },
            indent=1,
        )
    )
    save("sweep", {"sweeps": data, "walkers": walkers})
    head = ["seed", "fell", "reward median / p99 / max", "≥ 0.07", "≥ 0.1"]
    head += ["walking of ≥ 0.07", "walking ≥ 0.1", "diverged", "wall"]
    text = table(head, rows)
    text += f"\n\n({machine()}.) The walkers ≥ 0.1 (`tests/data/walkers.json`):\n\n"
    wrows = []
    for w in walkers:
        params = ",".join(f"{v:.4f}" for v in w["params"])
        wrows.append(
            [
                f"{w['reward']:+.3f}",
                f"{w['lifts'][0]} / {w['lifts'][1]}",
                f"{w['peak_penetration_mm']:.2f} mm",
                f"{w['creep_mm_per_s']:.2f} mm/s",
                f"`{params}`",
            ]
        )
    text += table(["reward", "lifts L / R", "sole sink", "creep below cone", "params"], wrows)
    text += (
        "\n\nThe 4-decimal parameters above round the sets the sweep walked; walks are chaotic, so "
        "`mjxcpg evaluate --params` on them can end elsewhere. The full-precision sets are in "
        "`tests/data/walkers.json`."
    )
    splice("sweep", text)


def stage_fidelity(fresh: bool) -> None:
    from mjxcpg.model import constants as C
    from mjxcpg.model.robot import actuator_ids, load_model
    from mjxcpg.study import fidelity
    from mjxcpg.walk import cpg

    joints = ("LHipPitch", "LKneePitch", "LAnklePitch", "LHipRoll", "LAnkleRoll")
    joints += ("LHipYawPitch", "LShoulderPitch", "LShoulderRoll", "HeadYaw", "LWristYaw")
    rows, data = [], {"servos": []}
    for j in joints:
        sv = C.JOINT_SERVO[j]
        new = fidelity.servo_step(C.MODEL_XML, j, step=1.0)
        old = fidelity.servo_step(V1, j, step=1.0)
        rise_new = fidelity.servo_step(C.MODEL_XML, j, step=0.3).rise_time
        rise_old = fidelity.servo_step(V1, j, step=0.3).rise_time
        # NAO slews at its top speed at best: 10-90 % of a 0.3 rad step takes at least this long
        rise_nao = 0.24 / C.JOINT_VELOCITY[j]
        data["servos"].append(
            {
                "joint": j,
                "servo": sv.name,
                "top_speed": new.top_speed,
                "top_speed_v1": old.top_speed,
                "nao_speed": C.JOINT_VELOCITY[j],
                "hold_torque": new.hold_torque,
                "hold_torque_v1": old.hold_torque,
                "nao_stall_torque": sv.stall_torque,
                "nao_rated_effort": C.JOINT_EFFORT[j],
                "rise_ms": 1000 * rise_new,
                "rise_ms_v1": 1000 * rise_old,
                "rise_ms_nao_bound": 1000 * rise_nao,
                "envelope_excess": new.envelope_excess,
            }
        )
        rows.append(
            [
                j,
                f"{sv.motor.model}, {sv.reduction:g}:1",
                f"**{new.top_speed:.2f}** / {old.top_speed:.2f} / {C.JOINT_VELOCITY[j]:.2f}",
                f"**{new.hold_torque:.2f}** / {old.hold_torque:.2f} / {sv.stall_torque:.2f}",
                f"**{1000 * rise_new:.0f}** / {1000 * rise_old:.0f} / ≥ {1000 * rise_nao:.0f}",
            ]
        )
    head = ["joint", "motor, reduction", "top speed rad/s", "holding torque N·m", "0.3 rad rise ms"]
    servo_text = table(head, rows, "llrrr")
    servo_text += (
        "\n\nEach cell: **this model** / the 0.1 model (`nao_v1.xml`) / NAO. NAO's speed is the "
        "published maximum joint speed; NAO's torque the motor's stall torque through the "
        "reduction before gear losses (Aldebaran quotes no efficiency; the model takes 0.7); "
        "NAO's rise time is the 10-90 % travel (0.24 rad) at that top speed, a lower bound. "
        "Measured in MuJoCo C with the torso held, gravity and contacts off, the target stepped "
        "by 1 rad (speed) or 0.3 rad (rise); holding torque is the drive's cap, met by a locked "
        f"joint. Torque stayed inside the motor's line in every step (worst excess "
        f"{max(s['envelope_excess'] for s in data['servos']):.1e} N·m)."
    )
    splice("servos", servo_text)

    walkers = json.loads(WALKERS.read_text())["walkers"] if WALKERS.exists() else []
    crow = []
    for label, path in (("this model", C.MODEL_XML), ("0.1 model", V1)):
        m = load_model(path)
        stand = np.asarray(m.key(C.STAND_KEYFRAME).ctrl)[actuator_ids(m, cpg.CPG_JOINTS)]
        st = fidelity.contact_stats(m, np.tile(stand, (200, 1)))
        fwd, side = fidelity.push(m), fidelity.push(m, (0.0, 5.0, 0.0))
        entry = {
            "push_forward_mm": 1000 * fwd,
            "push_sideways_mm": 1000 * side,
            "standing_penetration_mm": 1000 * st.peak_penetration,
        }
        data[label] = entry
        crow.append(
            [label, f"{1000 * fwd:.2f} / {1000 * side:.2f}", f"{1000 * st.peak_penetration:.2f}"]
        )
    if walkers:
        pen = max(w["peak_penetration_mm"] for w in walkers)
        creep = max(w["creep_mm_per_s"] for w in walkers)
        crow[0] += [f"{pen:.2f}", f"{creep:.2f}"]
    else:
        crow[0] += ["–", "–"]
    # the 0.1 model's figures while walking, measured on its own README walker
    from mjxcpg.walk.space import parse_params

    v1_walker = parse_params(V1_WALKER)
    from mjxcpg.evaluator import Evaluator

    m1 = load_model(V1)
    tr = Evaluator(backend="native", model=m1, model_path=V1).trace(v1_walker)
    st1 = fidelity.contact_stats(m1, tr.targets)
    crow[1] += [f"{1000 * st1.peak_penetration:.2f}", f"{1000 * st1.creep_rate:.2f}"]
    data["v1_walker"] = {"reward": tr.result["reward"], "pen": st1.peak_penetration}
    head = ["model", "5 N push, slide in 1 s (fwd / side) mm", "standing sink mm"]
    head += ["walking sink mm (max)", "creep below cone mm/s (max)"]
    text = table(head, crow, "lrrrr")
    text += (
        f"\n\nWalking figures: the worst of the {len(walkers)} walkers ≥ 0.1 above (this model) "
        "and the 0.1 model's README walker (`--params 0.7648,...,0.5038`) on the 0.1 model. "
        "Creep is per contact point, the net drift of the sole's material point over each control "
        "step "
        "while that point carries over 1.3 N and its friction force is below 0.8·μ·Fz "
        "(`mjxcpg.fidelity.contact_stats`)."
    )
    splice("contacts", text)
    save("fidelity", data)


def _counts(run: Path, lines=(0.07, 0.1)) -> dict:
    _, r = run_rewards(run)
    out = {"fell": int((r[:1200] < -0.1).sum())}
    out.update({f">={x}": int((r[:1200] >= x).sum()) for x in lines})
    return out


COMPARE_SHARDS = 2  # shard processes run side by side (`mjxcpg compare --shard K/N`)
# the lines and per-run measures the comparison tables show, as counts.csv / rank_tests.csv
# name them, and how the README heads them
SHOWN_LINES = (("-0.1", "fell (< −0.1)"), ("0.07", "≥ 0.07"), ("0.1", "≥ 0.1"),
               ("walking", "walking"))  # fmt: skip
SHOWN_EXTRAS = (("distinct_walking", "distinct walking gaits"), ("transfers", "transfer"),
                ("repeats", "repeats"))  # fmt: skip
TESTED = (("0.07", "≥ 0.07"), ("walking", "walking"), ("distinct_walking", "distinct walking"),
          ("transfers", "transfer"))  # fmt: skip


def _cell(r: dict) -> str:
    return f"{float(r['median']):.0f} [{float(r['q25']):.0f}, {float(r['q75']):.0f}]"


def _line_key(text: str) -> str:
    """counts.csv / rank_tests.csv name a line "-0.1", "0.07", "walking", "transfers", ...:
    one spelling for floats and names alike."""
    try:
        return f"{float(text):g}"
    except ValueError:
        return text


def _run_comparison(name: str, config: str, fresh: bool) -> tuple[Path, list[float]]:
    """`mjxcpg compare --config CONFIG` as COMPARE_SHARDS shard processes side by side into
    runs/docs/NAME (reused when finished), then `mjxcpg show`; (directory, shard wall times)."""
    out = RUNS / name
    if fresh:
        shutil.rmtree(out, ignore_errors=True)
    timing = [
        out / f"timing_shard_{k}_of_{COMPARE_SHARDS}.json" for k in range(1, 1 + COMPARE_SHARDS)
    ]
    if not all(t.exists() for t in timing):
        # N shard processes into one directory, side by side: how an array job fills it
        exe = Path(sys.executable).parent / "mjxcpg"
        procs = []
        for k in range(1, COMPARE_SHARDS + 1):
            args = ["compare", "--config", config, "--out", str(out)]
            args += ["--shard", f"{k}/{COMPARE_SHARDS}"]
            if out.exists():
                args.append("--resume")
            print("$ mjxcpg " + " ".join(args), flush=True)
            log = open(RUNS / f"{name}_shard_{k}.log", "w")
            procs.append(subprocess.Popen([str(exe), *args], cwd=ROOT, stdout=log, stderr=log))
            time.sleep(5)  # the first shard writes config.json
        codes = [p.wait() for p in procs]
        if any(codes):
            raise SystemExit(f"a shard failed {codes}: see {RUNS}/{name}_shard_*.log")
    mjxcpg("show", out)
    return out, [json.loads(t.read_text())["wall_s"] for t in timing]


def comparison_text(out: Path, config: str, shard_wall: list[float]) -> tuple[str, dict]:
    """The README's text for a finished comparison: counts, per-run measures, rank tests and
    the report's claims on the report's lines and on walks; and the raw figures."""
    import csv
    import tomllib

    cfg = tomllib.loads((ROOT / config).read_text())
    algos, seeds, budget = cfg["algos"], cfg["seeds"], cfg["budget"]
    rows_csv = list(csv.DictReader((out / "counts.csv").open()))
    tests = list(csv.DictReader((out / "rank_tests.csv").open()))
    extras = list(csv.DictReader((out / "extras.csv").open()))
    by = {(r["algorithm"], int(r["evaluations"]), _line_key(r["line"])): r for r in rows_csv}
    rows = []
    for algo in algos:
        for cp in cfg["checkpoints"]:
            if (algo, cp, "0.07") in by:
                n = by[(algo, cp, "0.07")]["seeds"]
                rows.append([algo, cp, n] + [_cell(by[(algo, cp, k)]) for k, _ in SHOWN_LINES])
    text = table(["algorithm", "evals", "seeds", *(h for _, h in SHOWN_LINES)], rows)
    per_run: dict[str, dict[str, list[float]]] = {}
    for r in extras:
        for key, _ in SHOWN_EXTRAS:
            v = r[key]
            per_run.setdefault(r["algorithm"], {}).setdefault(key, []).append(
                float(v) if v not in ("", "None") else np.nan
            )
    erows = []
    for algo in algos:
        cells = []
        for key, _ in SHOWN_EXTRAS:
            v = np.array(per_run.get(algo, {}).get(key, []), float)
            v = v[np.isfinite(v)]
            if len(v) == 0:
                cells.append("–")
                continue
            q25, med, q75 = np.percentile(v, [25, 50, 75])
            cells.append(f"{med:.0f} [{q25:.0f}, {q75:.0f}]")
        per_seed = " ".join(f"{v:.0f}" for v in per_run.get(algo, {}).get("transfers", []))
        erows.append([algo, *cells, per_seed])
    walks = sum(float(r["transfer_walks"] or 0) for r in extras)
    secs = sum(float(r["transfer_seconds"] or 0) for r in extras)
    text += (
        f"\n\nMedian [25th, 75th percentile] over seeds 0-{seeds - 1}, native backend, "
        f"{machine()}; {COMPARE_SHARDS} shard processes side by side "
        f"(`mjxcpg compare --config {config} --shard K/{COMPARE_SHARDS}`), "
        f"{max(shard_wall) / 60:.0f} min wall ({sum(shard_wall) / 60:.0f} min of shard time). "
        'Walking: ≥ 0.07 and a walking gait ("What counts as walking"). Per run, at '
        f"{budget} evaluations: distinct walking gaits (walking sets thinned to "
        f"{DISTINCT_RADIUS} apart in the unit cube, best first), how many of them transfer "
        '(walk on ≥ 80 % of the floor and robot panel, "Floors a real NAO meets"), and '
        "repeats (evaluations within 1e-3 of an earlier one):\n\n"
    )
    text += table(["algorithm", *(h for _, h in SHOWN_EXTRAS), "transfer, per seed"], erows)
    text += (
        f"\n\nThe transfer checks cost {walks:.0f} native walks, {secs / 60:.1f} min in all "
        "(inside the wall time above)."
    )
    # p-values of "row finds more than column" at the full budget, Holm-adjusted per line
    for key, head in TESTED:
        tl = {(t["a"], t["b"]): t for t in tests if _line_key(t["line"]) == key}
        if not tl:
            continue
        prow = [
            [a] + ["–" if a == b else f"{float(tl[(a, b)]['p_holm']):.2g}" for b in algos]
            for a in algos
        ]
        text += (
            f"\n\nOne-sided Mann-Whitney U over seeds, {head}: Holm-adjusted p of \"the row's "
            "algorithm finds more than the column's\":\n\n"
        )
        text += table(["row > column", *algos], prow, "l" + "r" * len(algos))
    from mjxcpg.study.compare import CLAIMS

    claims = []
    for what, a, b in CLAIMS:
        if a in algos and b in algos:
            for key, head in (("0.07", "≥ 0.07"), ("0.1", "≥ 0.1"), *TESTED[1:]):
                t = next(
                    (t for t in tests if (t["a"], t["b"], _line_key(t["line"])) == (a, b, key)),
                    None,
                )
                if t is None:
                    continue
                claims.append(
                    [
                        what,
                        head,
                        f"{float(t['median_a']):.0f} vs {float(t['median_b']):.0f}",
                        f"{float(t['effect']):.2f}",
                        f"{float(t['p']):.2g}",
                        f"{float(t['p_holm']):.2g}",
                        "holds" if float(t["p_holm"]) < 0.05 else "not shown",
                    ]
                )
    if claims:
        text += "\n\nThe report's claims, tested on its lines and on walks:\n\n" + table(
            ["claim", "measure", "medians", "P(A > B)", "p", "p (Holm)", "at 5 %"],
            claims,
            "llrrrrl",
        )
    lead, most = {}, []
    for key, head in (("walking", "walking sets"), ("distinct_walking", "distinct walking "
                      "gaits"), ("transfers", "gaits that transfer")):  # fmt: skip
        med = {}
        for algo in algos:
            if key == "walking":
                r = by.get((algo, budget, "walking"))
                med[algo] = float(r["median"]) if r else np.nan
            else:
                v = np.array(per_run.get(algo, {}).get(key, []), float)
                med[algo] = float(np.nanmedian(v)) if np.isfinite(v).any() else np.nan
        best = max(algos, key=lambda a: -np.inf if np.isnan(med[a]) else med[a])
        lead[key] = {"best": best, "medians": med}
        most.append(f"Most {head}: **{best}** (median {med[best]:.0f}).")
    text += "\n\n" + " ".join(most)
    data = {"config": cfg, "rows": rows_csv, "tests": tests, "extras": extras,
            "shard_wall_s": shard_wall, "lead": lead, "transfer_walks": walks,
            "transfer_seconds": secs}  # fmt: skip
    return text, data


def stage_compare(fresh: bool) -> None:
    """The README's 10-seed comparison (experiments/report.toml)."""
    out, wall = _run_comparison("report", "experiments/report.toml", fresh)
    shutil.copy(out / "counts.png", DOCS / "compare.png")
    for name in ("counts", "rank_tests", "extras"):
        shutil.copy(out / f"{name}.csv", DOCS / f"compare_{name}.csv")
    text, data = comparison_text(out, "experiments/report.toml", wall)
    splice("compare", text)
    save("compare", data)


def stage_walk(fresh: bool) -> None:
    """The comparison under `--objective walk` (experiments/walk.toml)."""
    out, wall = _run_comparison("walk", "experiments/walk.toml", fresh)
    shutil.copy(out / "counts.png", DOCS / "compare_walk.png")
    text, data = comparison_text(out, "experiments/walk.toml", wall)
    splice("walk", text)
    save("walk", data)


def stage_bo_repeats(fresh: bool) -> None:
    """BO with and without the minimum separation, 10 seeds each: repeats and distinct walking
    gaits (the default BO runs are the 10-seed comparison's)."""
    import csv

    from mjxcpg.study.stats import rank_test

    base, wall = _run_comparison("bo_repeats", "experiments/bo_repeats.toml", fresh)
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


def stage_default(fresh: bool) -> None:
    """The default `mjxcpg compare` (random, GA, BO; seed 0), timed: counts with the walking
    line, distinct walking gaits, transfers and repeats."""
    import csv

    out = RUNS / "default"
    if fresh or not (out / "timing.json").exists():
        shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        mjxcpg("compare", "--out", out)
        wall = time.perf_counter() - t0
    else:
        wall = json.loads((out / "timing.json").read_text())["wall_s"]
        mjxcpg("show", out)
    counts = {
        (r["algorithm"], _line_key(r["line"])): r
        for r in csv.DictReader((out / "counts.csv").open())
        if int(r["evaluations"]) == 1200
    }
    extras = {r["algorithm"]: r for r in csv.DictReader((out / "extras.csv").open())}
    rows = []
    for algo in extras:
        c = [f"{float(counts[(algo, k)]['median']):.0f}" for k, _ in SHOWN_LINES]
        e = extras[algo]
        rows.append(
            [
                algo,
                *c,
                e["distinct_walking"],
                f"{e['transfers']} of {e['transfer_checked']}",
                e["repeats"],
            ]  # fmt: skip
        )
    head = ["algorithm", *(h for _, h in SHOWN_LINES), "distinct walking gaits"]
    text = table(head + ["transfer (of those checked)", "repeats"], rows)
    text += (
        f"\n\n{machine()}, {wall / 60:.1f} min wall (the whole command, with the transfer "
        "checks; warm compile caches)."
    )
    splice("default", text)
    save("default", {"counts": list(counts.values()), "extras": list(extras.values()),
                     "wall_s": wall})  # fmt: skip


def _variant_models() -> dict[str, tuple[Path | None, list[str]]]:
    """name -> (model file, extra compare arguments) of each model variant."""
    import mujoco

    from mjxcpg.model import constants as C

    vdir = RUNS / "variant_models"
    vdir.mkdir(parents=True, exist_ok=True)
    out: dict[str, tuple[Path | None, list[str]]] = {"NAO model (default)": (None, [])}
    v1 = mujoco.MjModel.from_xml_path(str(V1))
    spec = mujoco.MjSpec.from_file(str(C.MODEL_XML))
    for j in spec.joints:
        if j.name:
            jid = v1.joint(j.name).id
            j.damping = np.array([v1.dof_damping[v1.jnt_dofadr[jid]], 0.0, 0.0])
            j.armature = float(v1.dof_armature[v1.jnt_dofadr[jid]])
    for a in spec.actuators:
        aid = v1.actuator(a.name).id
        a.gainprm = list(v1.actuator_gainprm[aid])
        a.biasprm = list(v1.actuator_biasprm[aid])
        a.forcerange = list(v1.actuator_forcerange[aid])
    path = vdir / "nao_servos_v1.xml"
    path.write_text(spec.to_xml())
    out["servos as in 0.1"] = (path, [])
    for mu in (0.7, 1.3):
        spec = mujoco.MjSpec.from_file(str(C.MODEL_XML))
        for g in spec.geoms:
            if g.name == C.FLOOR_GEOM or C.is_sole_geom(g.name):
                g.friction = [mu, g.friction[1], g.friction[2]]
        path = vdir / f"nao_friction{mu}.xml"
        path.write_text(spec.to_xml())
        out[f"friction {mu}"] = (path, [])
    out["report's CPG start"] = (None, ["--cpg-start", "report"])
    return out


def stage_variants(fresh: bool) -> None:
    rows, data = [], {}
    for name, (path, extra) in _variant_models().items():
        slug = name.split(" (")[0].replace(" ", "_").replace("'", "")
        out = RUNS / "variants" / slug
        if fresh:
            shutil.rmtree(out, ignore_errors=True)
        if not (out / "timing.json").exists():
            args = ["--algos", ",".join(VARIANT_ALGOS), "--seeds", 1, "--backend", "native"]
            args += ["--out", out, *extra, *(["--model", path] if path else [])]
            mjxcpg("compare", *args, *(["--resume"] if out.exists() else []))
        from mjxcpg.search.history import History
        from mjxcpg.study.compare import run_outcomes

        counts = {}
        for algo in VARIANT_ALGOS:
            run = run_dir(out, algo, 0)
            c = _counts(run)
            rec = run_outcomes(History.load(run))[:1200]
            c["walking"] = int(((rec["reward"] >= 0.07) & rec["walking"]).sum())
            counts[algo] = c
        order = sorted(VARIANT_ALGOS, key=lambda a: -counts[a][">=0.07"])
        walk_order = sorted(VARIANT_ALGOS, key=lambda a: -counts[a]["walking"])
        ranking, walk_ranking = " > ".join(order), " > ".join(walk_order)
        data[name] = {"counts": counts, "ranking": ranking, "walking_ranking": walk_ranking}
        rows.append(
            [name]
            + [
                f"{counts[a]['>=0.07']} / {counts[a]['>=0.1']} ({counts[a]['walking']}w)"
                for a in VARIANT_ALGOS
            ]
            + [ranking, walk_ranking]
        )
    head = ["model", *VARIANT_ALGOS, "ranking at 0.07", "ranking by walking sets"]
    text = table(head, rows, "lrrrrll")
    text += (
        "\n\nSets ≥ 0.07 / ≥ 0.1 in the first 1200 evaluations, seed 0, native backend, and in "
        "brackets the walking sets (≥ 0.07 and walking, measured in the walk). `servos as in "
        "0.1`: this model's contacts and solver with the 0.1 servos (2.5-3.6x too slow); "
        "friction: sole and floor μ; the report's CPG start: the pacemaker kicked by a "
        "negative extensor potential instead of started on its cycle."
    )
    splice("variants", text)
    save("variants", data)


def stage_robustness(fresh: bool) -> None:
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


def stage_welded(fresh: bool) -> None:
    """The welded default model against nao_v2.xml (all 24 hinges): the same 1200 uniform sets
    and the README walkers on both, native backend, one process."""
    from mjxcpg.evaluator import Evaluator
    from mjxcpg.model import constants as C
    from mjxcpg.model.robot import joint_qpos_adr, load_model, stand_qpos
    from mjxcpg.walk import gait
    from mjxcpg.walk.reward import STANDARD_LINES
    from mjxcpg.walk.space import SearchSpace

    space = SearchSpace.default()
    x = space.sample(np.random.default_rng(0), 1200)  # `mjxcpg sweep -n 1200 --seed 0`'s sets
    walkers = np.array([w["params"] for w in json.loads(WALKERS.read_text())["walkers"]])
    paths = {"welded": C.MODEL_XML, "full": C.MODEL_V2_XML}
    res, wres, wall, traces = {}, {}, {}, {}
    for name, path in paths.items():
        model = load_model(path)
        ev = Evaluator(backend="native", model=model, model_path=path)
        ev(x[:50])  # warm: the CPG program compiled before the timed sweep
        t0 = time.perf_counter()
        res[name] = ev(x)
        wall[name] = time.perf_counter() - t0
        wres[name] = ev(walkers)
        traces[name] = [ev.trace(w).qpos for w in walkers]
    a, b = res["welded"], res["full"]
    agree = float(np.mean(a.fell == b.fell))
    qs = (0.5, 0.9, 0.99, 1.0)

    def quant(r):
        return " / ".join(f"{v:+.3f}" for v in np.quantile(r.reward, qs))

    def counts(r):
        low, *ups = STANDARD_LINES
        return [int((r.reward < low).sum()), *(int((r.reward >= u).sum()) for u in ups)]

    # gait verdicts of every set >= 0.07 on either model, each walked on both
    q = np.flatnonzero((a.reward >= 0.07) | (b.reward >= 0.07))
    verdict = {}
    for name, path in paths.items():
        model = load_model(path)
        ev = Evaluator(backend="native", model=model, model_path=path)
        verdict[name] = [gait.analyse(model, ev.trace(x[i]).qpos).walking for i in q]
    verdict = {k: np.array(v, bool) for k, v in verdict.items()}
    full = load_model(C.MODEL_V2_XML)
    idle = joint_qpos_adr(full, C.IDLE_JOINTS)
    dev = [float(np.abs(t[:, idle] - stand_qpos(full)[idle]).max()) for t in traces["full"]]
    wgait = {
        name: [gait.analyse(load_model(p), t).walking for t in traces[name]]
        for name, p in paths.items()
    }
    data = {
        "machine": machine(),
        "fall_agreement": agree,
        "wall_s": wall,
        "speedup_native": wall["full"] / wall["welded"],
        "reward_quantiles": {k: np.quantile(r.reward, qs).tolist() for k, r in res.items()},
        "counts": {k: counts(r) for k, r in res.items()},
        "qualified_either": len(q),
        "walking_verdicts": {k: v.tolist() for k, v in verdict.items()},
        "walkers": {k: {"reward": r.reward.tolist(), "walking": wgait[k]} for k, r in wres.items()},
        "idle_joint_max_deviation_rad": dev,
    }
    save("welded", data)
    rows = []
    for name, label in (("welded", "welded (`nao.xml`)"), ("full", "all hinges (`nao_v2.xml`)")):
        r = res[name]
        c = counts(r)
        rows.append(
            [
                label,
                f"{r.fell.mean():.1%}",
                quant(r),
                c[0],
                c[1],
                c[2],
                f"{int(verdict[name].sum())} of {len(q)}",
                f"{wall[name]:.1f} s",
            ]
        )
    head = ["model", "fell", "reward median / p90 / p99 / max", "< -0.1", "≥ 0.07", "≥ 0.1"]
    head += ["walking (sets ≥ 0.07 on either)", "1200 walks"]
    text = table(head, rows)
    both = int((verdict["welded"] == verdict["full"]).sum())
    text += (
        f"\n\nThe same 1200 uniform sets (`mjxcpg sweep -n 1200 --seed 0`'s), native backend, "
        f"{machine()}: fall verdicts agree on **{agree:.1%}** of them; of the {len(q)} sets "
        f">= 0.07 on either model, `gait.analyse` gives the same walking verdict on both for "
        f"{both}. Sweep wall time {wall['full'] / wall['welded']:.2f}x shorter on the welded "
        "model.\n\nThe README walkers (`tests/data/walkers.json`, found on the full model):\n\n"
    )
    wrows = []
    for i in range(len(walkers)):
        wrows.append(
            [
                i + 1,
                f"{wres['full'].reward[i]:+.3f}",
                f"{wres['welded'].reward[i]:+.3f}",
                "walks" if wgait["full"][i] else "does not walk",
                "walks" if wgait["welded"][i] else "does not walk",
                f"{1000 * dev[i]:.1f} mrad",
            ]
        )
    head = ["walker", "reward, all hinges", "reward, welded", "gait, all hinges", "gait, welded"]
    text += table(head + ["idle joints' largest excursion (all hinges)"], wrows)
    splice("welded", text)


# gains 0.01 except hip and ankle roll 0.1: the robot sways in place, soles down, for 6 s
SWAY = "0.01,0.01,0.01,0.1,0.1,0.01,-0.1,0.2,-0.1,0.5"


def contact_variants() -> dict:
    """name -> (what it changes, a function from the default MjModel to the variant)."""
    import mujoco

    def opt(**kw):
        def edit(m):
            for k, v in kw.items():
                setattr(m.opt, k, v)

        return edit

    def soles(condim, torsion=None):
        def edit(m):
            for g in range(m.ngeom):
                if m.geom_contype[g] or m.geom_conaffinity[g]:
                    m.geom_condim[g] = condim
                    if torsion is not None:
                        m.geom_friction[g, 1] = torsion

        return edit

    def both(*edits):
        def edit(m):
            for e in edits:
                e(m)

        return edit

    converged = opt(iterations=50, ls_iterations=50)
    return {
        "default": ("the model as shipped: Newton 4 iterations, 8 line-search steps", opt()),
        "noslip": ("no-slip post-solver, 20 iterations", opt(noslip_iterations=20)),
        "noslip, Newton converged": (
            "no-slip 20, Newton 50 iterations / 50 line-search steps",
            both(opt(noslip_iterations=20), converged),
        ),
        "noslip, line search 50": (
            "no-slip 20, Newton 4 iterations / 50 line-search steps",
            opt(noslip_iterations=20, ls_iterations=50),
        ),
        "noslip, Newton 50": (
            "no-slip 20, Newton 50 iterations / 8 line-search steps",
            opt(noslip_iterations=20, iterations=50),
        ),
        "noslip, pyramidal": (
            "no-slip 20, pyramidal cone",
            opt(noslip_iterations=20, cone=mujoco.mjtCone.mjCONE_PYRAMIDAL),
        ),
        "noslip, impratio 1": ("no-slip 20, impratio 1", opt(noslip_iterations=20, impratio=1.0)),
        "Newton converged": ("Newton 50 iterations / 50 line-search steps", converged),
        "torsional 0.005": ("condim 4: torsional friction 0.005 m (the XML's)", soles(4)),
        "torsional 0.02": ("condim 4: torsional friction 0.02 m", soles(4, 0.02)),
    }


def stage_contact(fresh: bool) -> None:
    """The contact decision: the no-slip solver, solver convergence and torsional friction, on
    an in-place sway, the README walkers and BO's distinct walking gaits (default search, seed
    0); and whether the walkers' stance slide is Coulomb sliding or creep below the cone."""
    from mjxcpg.evaluator import Evaluator
    from mjxcpg.model.robot import load_model
    from mjxcpg.search import counts as metrics
    from mjxcpg.search.history import History
    from mjxcpg.study import fidelity
    from mjxcpg.study.compare import run_outcomes
    from mjxcpg.walk.space import SearchSpace

    run = RUNS / "contact_bo"
    if fresh:
        shutil.rmtree(run, ignore_errors=True)
    if not _finished(run, 1200):
        shutil.rmtree(run, ignore_errors=True)
        mjxcpg("search", "--algo", "bo", "--budget", "1200", "--seed", "0", "--out", run)
    h = History.load(run)
    rec = run_outcomes(h)
    walking = (rec["reward"] >= metrics.WALKING_REWARD) & rec["walking"]
    bo_idx = metrics.distinct_indices(h["U"], rec["reward"], walking)
    walkers = np.array([w["params"] for w in json.loads(WALKERS.read_text())["walkers"]])
    sway = np.array([float(v) for v in SWAY.split(",")])
    x = np.concatenate([sway[None], walkers, np.asarray(h["params"])[bo_idx]])
    nw, nb = len(walkers), len(bo_idx)
    SearchSpace.default().validate(x)
    results, rows = {}, []
    for name, (what, edit) in contact_variants().items():
        m = load_model()
        edit(m)
        r = Evaluator(backend="native", model=m)(x)
        walks = (r.reward >= metrics.WALKING_REWARD) & np.asarray(r.walking, bool)
        bo = slice(1 + nw, None)
        results[name] = {
            "what": what,
            "reward": r.reward.tolist(),
            "fell": r.fell.tolist(),
            "steps": r.steps.tolist(),
            "walking": walks.tolist(),
            "slip": r.slip.tolist(),
        }
        sway_text = f"falls at step {r.steps[0]}" if r.fell[0] else "stands 6 s"
        rows.append(
            [
                f"{name}: {what}",
                sway_text,
                "".join(
                    "W" if w else ("F" if f else "-")
                    for w, f in zip(walks[1 : 1 + nw], r.fell[1 : 1 + nw], strict=True)
                ),
                f"{int(walks[bo].sum())} of {nb}",
                int(r.fell[bo].sum()),
                f"{np.median(r.slip[bo][walks[bo]]) / 6 * 1000:.1f}" if walks[bo].any() else "-",
            ]
        )
    # the walkers' stance slide: at the friction cone (Coulomb sliding) or below it (creep)
    base = load_model()
    ev = Evaluator(backend="native", model=base)
    slides = []
    for i in np.flatnonzero(results["default"]["walking"][1 : 1 + nw]):
        st = fidelity.contact_stats(base, ev.trace(walkers[i]).targets)
        slides.append(
            {
                "walker": int(i) + 1,
                "cone_slip_m": st.cone_slip,
                "creep_slip_m": st.creep_slip,
                "cone_share": st.cone_share,
                "cone_time_s": st.cone_time,
                "loaded_time_s": st.loaded_time,
            }
        )
    save(
        "contact",
        {
            "machine": machine(),
            "sway": SWAY,
            "bo_run": str(run.relative_to(ROOT)),
            "bo_distinct_walking": nb,
            "variants": results,
            "slides": slides,
        },
    )
    head = [
        "variant",
        "in-place sway",
        "README walkers (W walks, F falls)",
        "BO's distinct walkers still walking",
        "of which fell",
        "median slip mm/s",
    ]
    text = table(head, rows, "lllrrr")
    share = ", ".join(
        f"walker {s['walker']}: {s['cone_share']:.0%} of "
        f"{1000 * (s['cone_slip_m'] + s['creep_slip_m']):.0f} mm"
        for s in slides
    )
    text += (
        f"\n\nNative backend, {machine()}. The sway: `--params {SWAY}`. BO's distinct walkers: the "
        f"{nb} distinct walking gaits (`metrics.distinct_indices`) of `mjxcpg search --algo bo "
        "--budget 1200 --seed 0`. Where the walkers' loaded contact points slide, summed over "
        "points and control steps, the share made at the friction cone (|F_t| >= 0.8 mu F_z, "
        f"Coulomb sliding) rather than below it (creep): {share} "
        "(`fidelity.contact_stats`, `cone_share`)."
    )
    splice("contact", text)


def _finished(run: Path, budget: int) -> bool:
    """Whether a search run directory holds `budget` evaluations."""
    from mjxcpg.search.history import History

    try:
        return History.load(run).n >= budget
    except (OSError, ValueError):
        return False


STAGES = {
    "welded": stage_welded,
    "contact": stage_contact,
    "sweep": stage_sweep,
    "fidelity": stage_fidelity,
    "default": stage_default,
    "compare": stage_compare,
    "walk": stage_walk,
    "bo_repeats": stage_bo_repeats,
    "variants": stage_variants,
    "robustness": stage_robustness,
}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("stages", nargs="*", choices=[*STAGES, []], help="default: all, in order")
    p.add_argument("--fresh", action="store_true", help="rerun the stages' runs from scratch")
    args = p.parse_args(argv)
    os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count()}")
    for name in args.stages or STAGES:
        t0 = time.perf_counter()
        print(f"== {name}", flush=True)
        STAGES[name](args.fresh)
        print(f"== {name}: {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
