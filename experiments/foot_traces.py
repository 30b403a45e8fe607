"""Foot traces of gaits just inside and just outside each limit on the soles of the walking
verdict's default rung, on the nominal floor and on friction 0.6, native backend, each walk
replayed on MuJoCo C at every physics step (`mjxcpg.study.stance.replay_per_stance`, the in-walk
measure's reference).

The sets are picked from docs/results/verdict_margin.json (the default comparison's sets >= 0.07
with their recorded fields, `experiments/verdict_margin.py`): for the slide limit, the walking set
whose larger foot's largest slide per stance is nearest below it and the stepping set nearest
above it with its skid within the skid limit; for the skid limit, the same about the touch-down
skid per stance with the slide within; for the scuff limit, the walking set with the largest
scuff share and the tests' SCUFFER (no set of the comparison fails the scuff limit alone).

One row per gait. Left and middle: each sole's centre in the floor plane over the 6 s walk, on
the nominal floor and on friction 0.6, dots where the sole is in stance, black crosses where it is
out of stance but within `gait.LIFT_HEIGHT` of the floor (scuffing). Right: each stance's slide
(dots) and each touch-down's skid (crosses), per foot and floor, against the two limits.

    python experiments/foot_traces.py [--out docs/foot_traces.png]
    python experiments/foot_traces.py --leaders docs/results/study [--top 4] --out FILE.png

With `--leaders`, the gaits are the leaders' instead: for each of the `--top` algorithms of the
study's leaderboard on its first problem (docs/results/study.json, `make_docs.py study`), its
best walking set over the seeds' compact records (each record keeps its run's distinct walking
gaits with their exact parameters), walked on the problem it was found on.
"""

from __future__ import annotations

import argparse
import copy
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
MARGIN = ROOT / "docs" / "results" / "verdict_margin.json"
SCUFFER = (
    0.7029310983508795,
    0.325209184499104,
    0.5932714642493879,
    0.421485912413522,
    0.0896378996379228,
    0.0733057883421412,
    -0.051948033790622294,
    0.4342974995245307,
    -0.2709716358193559,
    0.2402191191679729,
)  # fmt: skip  (tests/walk/test_stance.py)
SLIPPERY = 0.6


def pick() -> list[tuple[str, np.ndarray]]:
    """(title, parameters) of the gaits on either side of each limit (module docstring)."""
    from mjxcpg.search.counts import on_walking_line
    from mjxcpg.walk import verdict

    data = json.loads(MARGIN.read_text())
    f = {k: np.asarray(v, float) for k, v in data["floors"]["nominal"].items()}
    x = np.asarray(data["params"])
    r = verdict.rung()
    steps = on_walking_line(f["reward"], verdict.is_walking(f, verdict.STEPPING))
    slide = verdict.larger_foot(f, "slide_max")
    skid = verdict.larger_foot(f, "skid")
    out = []
    for name, value, limit, other in (
        ("slide per stance", slide, r.max_slide, skid <= r.max_skid),
        ("touch-down skid per stance", skid, r.max_skid, slide <= r.max_slide),
    ):
        ok = steps & other & np.isfinite(value)
        inside = np.flatnonzero(ok & (value <= limit))
        outside = np.flatnonzero(ok & (value > limit))
        i = inside[np.argmax(value[inside])]
        j = outside[np.argmin(value[outside])]
        for k, where in ((i, "just inside"), (j, "just outside")):
            run = data["runs"][k]
            out.append((f"{run}: {name} {value[k] * 1e3:.2f} mm, {where}", x[k]))
    walking = on_walking_line(f["reward"], verdict.is_walking(f))
    scuff = np.where(walking, f["scuff_share"], -1.0)
    k = int(np.argmax(scuff))
    out.append(
        (f"{data['runs'][k]}: scuff share {scuff[k]:.0%}, the most of any walking set", x[k])
    )
    out.append(("SCUFFER: drags its feet through over half of each swing", np.array(SCUFFER)))
    return out


def pick_leaders(records: Path, top: int) -> tuple[str, list[tuple[str, np.ndarray]]]:
    """(problem, [(title, parameters)]) of the best walking set of each of the `top` leaders."""
    from mjxcpg.study.compare.config import all_runs, load_config, problem_dir, run_dir
    from mjxcpg.study.compare.records import RECORD_FILE, read_record

    board = json.loads((records.parent / f"{records.name}.json").read_text())["leaderboard"]
    cfg = load_config(records)
    problem = cfg.problems[0]
    part = cfg.of_problem(problem)
    out = []
    for entry in board[:top]:
        algo, best = entry["algorithm"], None
        for a, seed in all_runs(part):
            path = run_dir(problem_dir(records, cfg, problem), a, seed)
            if a != algo or not (path / RECORD_FILE).exists():
                continue
            rec, _, text = read_record(path, a, seed)
            g = text["gaits"]
            if len(g["index"]) and (best is None or rec["reward"][g["index"][0]] > best[0]):
                best = (float(rec["reward"][g["index"][0]]), seed, g["params"][0])
        if best is not None:
            title = f"{algo} (rank {entry['rank']}), seed {best[1]}: its best walking set"
            out.append((title, np.asarray(best[2])))
    return problem, out


def slippery(model, mu: float):
    """The model with the sole-floor sliding friction set to mu (the panel's friction 0.6)."""
    m = copy.deepcopy(model)
    contact = np.flatnonzero((m.geom_contype != 0) | (m.geom_conaffinity != 0))
    m.geom_friction[contact, 0] = mu
    return m


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "foot_traces.png")
    ap.add_argument("--leaders", type=Path, help="a study's records (docs/results/study)")
    ap.add_argument("--top", type=int, default=4, help="how many leaders (default 4)")
    args = ap.parse_args()
    if args.leaders is not None and not (args.leaders / "config.json").is_file():
        ap.error(f"--leaders {args.leaders} holds no records (config.json missing)")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mjxcpg.backends import analysis
    from mjxcpg.evaluator import Evaluator
    from mjxcpg.study import stance
    from mjxcpg.walk import gait, problems, verdict
    from mjxcpg.walk.rollout import WalkConfig

    name, sets = pick_leaders(args.leaders, args.top) if args.leaders else ("report", pick())
    prob = problems.get(name)
    space = prob.space()
    walk = dict(space=space, cfg=prob.walk(WalkConfig(), space), problem=name)
    nominal = Evaluator(backend="native", **walk)
    wet = Evaluator(backend="native", model=slippery(nominal.model, SLIPPERY), **walk)
    floors = (("nominal", nominal), (f"friction {SLIPPERY}", wet))
    r = verdict.rung()
    fig, axes = plt.subplots(
        len(sets), 3, figsize=(15, 2.7 * len(sets)), gridspec_kw={"width_ratios": [2, 2, 1.3]}
    )
    for row, (title, x) in zip(axes, sets, strict=True):
        said = []
        for col, (floor, ev) in enumerate(floors):
            tr = ev.trace(x)
            _, s = stance.replay(ev.model, tr.targets, ev.cfg, series=True)
            ref, lists = stance.replay_per_stance(ev.model, tr.targets, ev.cfg, per_stance=True)
            res = tr.result
            fields = {k: res[k] for k in verdict.VERDICT_FIELDS}
            walks = bool(verdict.is_walking(fields)) and res["reward"] >= 0.07
            ax = row[col]
            centre = analysis.sole_corners_of_qpos(ev.model, tr.qpos)[1:].mean(axis=2)
            down = s["low"][..., 2] <= gait.LIFT_HEIGHT
            for k, (foot, colour) in enumerate((("left", "tab:blue"), ("right", "tab:red"))):
                xy = centre[:, k, :2]
                ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=0.5, label=f"{foot} sole centre")
                st = s["stance"][:, k]
                ax.scatter(xy[st, 0], xy[st, 1], s=5, color=colour, label=f"{foot}: in stance")
                sc = down[:, k] & ~st
                ax.scatter(xy[sc, 0], xy[sc, 1], s=9, marker="x", lw=0.6, color="k", zorder=3)
                side = "lr"[k]
                mark = "o" if col == 0 else "s"
                sl = np.array(lists[f"slide_{side}"]) * 1e3
                sk = np.array(lists[f"skid_{side}"]) * 1e3
                row[2].scatter(np.arange(len(sl)), sl, s=14, marker=mark, color=colour,
                               facecolors="none" if col else colour,
                               label=f"{foot}, {floor}: slide")  # fmt: skip
                row[2].scatter(np.arange(len(sk)), sk, s=14, marker="x" if col == 0 else "+",
                               color=colour, alpha=0.6)  # fmt: skip
            ax.set_title(
                f"{floor}: reward {res['reward']:+.3f}, {'walking' if walks else 'not walking'}",
                fontsize=8,
            )
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
            said.append(
                f"{floor}: reward {res['reward']:+.3f}, walking {walks}, slide per stance max "
                f"{ref['slide_max_l'] * 1e3:.2f} / {ref['slide_max_r'] * 1e3:.2f} mm, skid per "
                f"stance {verdict.skid_per_stance(ref['skid_l'], ref['stances_l']) * 1e3:.2f} / "
                f"{verdict.skid_per_stance(ref['skid_r'], ref['stances_r']) * 1e3:.2f} mm, "
                f"scuff {res['scuff_share']:.0%}, stances {ref['stances_l']} / {ref['stances_r']}"
            )
        row[0].set_ylabel(title, fontsize=8)
        row[2].axhline(r.max_slide * 1e3, color="k", ls="--", lw=0.8, label="slide limit")
        row[2].axhline(r.max_skid * 1e3, color="k", ls=":", lw=0.8, label="skid limit (per stance)")
        row[2].set_yscale("symlog", linthresh=1.0)
        row[2].set_xlabel("stance / touch-down", fontsize=8)
        row[2].set_ylabel("mm", fontsize=8)
        row[2].grid(alpha=0.3)
        print(f"{title}\n  " + "\n  ".join(said))
    axes[0, 0].legend(fontsize=6, loc="lower right", ncol=2)
    axes[0, 2].legend(fontsize=5, loc="upper right")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
