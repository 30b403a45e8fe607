"""Stage welded: the welded default model against `assets/nao/nao_v2.xml` (all 24 hinges) on the
same 1200 uniform sets and the README walkers: fall agreement, reward quantiles, counts, gaits."""

from __future__ import annotations

import json
import time

import numpy as np

from docs_stages.common import WALKERS, machine, save, splice, table

QS = (0.5, 0.9, 0.99, 1.0)


def quant(r) -> str:
    """A result's reward quantiles QS, as the table shows them."""
    return " / ".join(f"{v:+.3f}" for v in np.quantile(r.reward, QS))


def counts(r) -> list[int]:
    """Falls below the lowest standard line and sets at or above each of the others."""
    from mjxcpg.walk.reward import STANDARD_LINES

    low, *ups = STANDARD_LINES
    return [int((r.reward < low).sum()), *(int((r.reward >= u).sum()) for u in ups)]


def run(fresh: bool) -> None:
    """The welded default model against nao_v2.xml (all 24 hinges): the same 1200 uniform sets
    and the README walkers on both, native backend, one process."""
    from mjxcpg.evaluator import Evaluator
    from mjxcpg.model import constants as C
    from mjxcpg.model.robot import joint_qpos_adr, load_model, stand_qpos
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
    qs = QS

    # gait verdicts of every set >= 0.07 on either model, each walked on both
    q = np.flatnonzero((a.reward >= 0.07) | (b.reward >= 0.07))
    verdict = {}
    for name, path in paths.items():
        model = load_model(path)
        ev = Evaluator(backend="native", model=model, model_path=path)
        verdict[name] = np.asarray(ev(x[q]).walking, bool)  # the walks' own verdicts
    full = load_model(C.MODEL_V2_XML)
    idle = joint_qpos_adr(full, C.IDLE_JOINTS)
    dev = [float(np.abs(t[:, idle] - stand_qpos(full)[idle]).max()) for t in traces["full"]]
    wgait = {name: np.asarray(r.walking, bool).tolist() for name, r in wres.items()}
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
    splice("welded", welded_text(res, wres, verdict, wgait, dev, wall, agree, len(q)))


def welded_text(res, wres, verdict, wgait, dev, wall, agree, n_q) -> str:
    """The welded block: both models' sweep rows, the agreement, and the walkers on each."""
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
                f"{int(verdict[name].sum())} of {n_q}",
                f"{wall[name]:.1f} s",
            ]
        )
    head = ["model", "fell", "reward median / p90 / p99 / max", "< -0.1", "≥ 0.07", "≥ 0.1"]
    head += ["walking (sets ≥ 0.07 on either)", "1200 walks"]
    text = table(head, rows)
    both = int((verdict["welded"] == verdict["full"]).sum())
    text += (
        f"\n\nThe same 1200 uniform sets (`mjxcpg sweep -n 1200 --seed 0`'s), native backend, "
        f"{machine()}: fall verdicts agree on **{agree:.1%}** of them; of the {n_q} sets "
        f">= 0.07 on either model, the walks give the same walking verdict on both for "
        f"{both}. Sweep wall time {wall['full'] / wall['welded']:.2f}x shorter on the welded "
        "model.\n\nThe README walkers (`tests/data/walkers.json`, found on the full model):\n\n"
    )
    wrows = []
    for i in range(len(dev)):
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
    return text
