"""Foot traces of two gaits BO found (default `mjxcpg compare`, seed 0, on the welded model):
its best set by reward, which steps but slides its stance soles, and the walking set with the
least slip. Each sole's centre in the floor plane over the 6 s walk, dots where the sole is down
(`gait.LIFT_HEIGHT`): a planted sole is a tight cluster, a sliding one a streak.

    python experiments/foot_traces.py [--out docs/foot_traces.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

SETS = {
    "BO's best, +0.430: steps, but its soles slide 0.029 m/s (not walking)": (
        "0.792452,0.505676,0.010000,0.649214,0.010000,1.000000,-0.287306,0.500000,-0.207633,1.000000"
    ),
    "BO's walker with the least slip, +0.106: 0.009 m/s (walking)": (
        "0.292922,0.126810,0.010000,1.000000,0.010000,0.883793,-0.143079,0.500000,-0.264602,1.000000"
    ),
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("docs/foot_traces.png"))
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mjxcpg.evaluator import Evaluator
    from mjxcpg.walk import gait

    ev = Evaluator(backend="native")
    fig, axes = plt.subplots(len(SETS), 1, figsize=(9, 6.5))
    for ax, (name, text) in zip(axes, SETS.items(), strict=True):
        tr = ev.trace(np.array([float(v) for v in text.split(",")]))
        corners = gait.sole_corners(ev.model, tr.qpos)  # (T, 2, 4, 3)
        down = corners[..., 2].min(axis=-1) <= gait.LIFT_HEIGHT
        for k, (foot, colour) in enumerate((("left", "tab:blue"), ("right", "tab:red"))):
            xy = corners[:, k].mean(axis=1)[:, :2]
            ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=0.6, label=f"{foot} sole")
            ax.scatter(xy[down[:, k], 0], xy[down[:, k], 1], s=3, color=colour)
        ax.set_title(name, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
