"""Plots of one walk: joint targets against measured angles, and the path of the feet midpoint."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from mjxcpg.model import constants as C
from mjxcpg.model.robot import joint_qpos_adr
from mjxcpg.walk.cpg import CPG_JOINTS
from mjxcpg.walk.reward import feet_midpoint


def feet_path(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """(x, y) of the midpoint of the soles for each qpos row: (T, 2)."""
    data = mujoco.MjData(model)
    sites = np.array([model.site(C.LEFT_SOLE_SITE).id, model.site(C.RIGHT_SOLE_SITE).id])
    out = np.zeros((len(qpos), 2))
    for t, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[t] = feet_midpoint(data.site_xpos, sites)  # the reward's own definition
    return out


def plot_walk(model: mujoco.MjModel, trace, path: str | Path) -> Path:
    """Targets (dashed) and measured angles of the left-side joints, and the feet path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = trace.time
    measured = trace.qpos[:, joint_qpos_adr(model, CPG_JOINTS)]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8), gridspec_kw={"width_ratios": [2, 1]})
    for j, name in enumerate(CPG_JOINTS):
        if name[0] != "L":
            continue
        (h,) = a.plot(t, measured[:, j], label=name)
        a.plot(t[1:], trace.targets[:, j], "--", color=h.get_color(), lw=0.8)
    a.set_xlabel("time (s)")
    a.set_ylabel("angle (rad)")
    a.set_title("left joints: measured (solid), CPG target (dashed)")
    a.legend(fontsize=7, ncol=2)
    xy = feet_path(model, trace.qpos)
    b.plot(xy[:, 0], xy[:, 1])
    b.plot(*xy[0], "go", label="start")
    b.plot(*xy[-1], "rx", label="end")
    b.set_aspect("equal", adjustable="datalim")
    b.set_xlabel("x (m)")
    b.set_ylabel("y (m)")
    b.set_title(f"feet midpoint, reward {trace.result['reward']:+.3f}")
    b.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
