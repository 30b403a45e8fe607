"""Stage sweep: `mjxcpg sweep -n 1200 --backend native --render-best` for seeds 0 and 1; the sweep
table, the best walker's GIF, and tests/data/walkers.json (every walking set >= 0.1 of the two
sweeps, which tests/study/test_fidelity.py holds to the contact limits)."""

from __future__ import annotations

import json
import shutil

import numpy as np

from docs_stages.common import DOCS, RUNS, WALKERS, machine, mjxcpg, save, splice, table

SWEEP_SEEDS = (0, 1)


def run(fresh: bool) -> None:
    """Two uniform sweeps: their table, their walkers (tests/data/walkers.json), the GIF."""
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
    text += walkers_table(walkers)
    splice("sweep", text)


def walkers_table(walkers: list[dict]) -> str:
    """The walkers >= 0.1: reward, lifts, sole sink, creep and their parameters."""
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
    text = table(["reward", "lifts L / R", "sole sink", "creep below cone", "params"], wrows)
    text += (
        "\n\nThe 4-decimal parameters above round the sets the sweep walked; walks are chaotic, so "
        "`mjxcpg evaluate --params` on them can end elsewhere. The full-precision sets are in "
        "`tests/data/walkers.json`."
    )
    return text
