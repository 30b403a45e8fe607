"""Export a walk for a real NAO: the joint trajectory NAOqi's motion interpolation takes.

`ALMotion.angleInterpolation(names, angleLists, timeLists, isAbsolute)` moves each named joint
through its list of angles (rad) at its list of times (s). The CPG's joint targets of a
simulated walk are exactly such lists, one sample per control period. Every angle is checked
before anything is written: finite, and within NAO's joint limits. A walk that fell (or
diverged) still exports, up to the fall, and the file and `fall_note` say so: replaying a fall on
a real robot is the user's decision, never a silent one.

A gait whose controller hears the robot (the phase reset on foot contact, or hip-pitch feedback
k != 0) exports as what it sent in one simulated walk: an open-loop replay, in which a real NAO's
own touch-downs reset nothing. The file says so (`controller`, `replay`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mjxcpg.model import constants as C
from mjxcpg.runtime.files import write_text
from mjxcpg.walk.cpg import CPG_JOINTS


class LimitError(ValueError):
    """A joint angle outside NAO's limits."""


def check_limits(names, angles: np.ndarray, tol: float = 1e-6) -> None:
    """Raise LimitError naming the first joint, sample and angle non-finite or out of range."""
    bad = np.argwhere(~np.isfinite(angles))
    if len(bad):
        t, j = bad[0]
        raise LimitError(f"{names[j]} sample {t}: {angles[t, j]} rad is not a finite angle")
    for j, name in enumerate(names):
        lo, hi = C.JOINT_LIMITS[name]
        bad = np.flatnonzero((angles[:, j] < lo - tol) | (angles[:, j] > hi + tol))
        if len(bad):
            t = bad[0]
            raise LimitError(
                f"{name} sample {t}: {angles[t, j]:.4f} rad is outside NAO's [{lo}, {hi}]"
            )


def fall_note(trace) -> str | None:
    """A sentence saying when the walk fell or diverged; None for a walk that stood to the end."""
    r = trace.result
    if not (r.get("fell") or r.get("diverged")):
        return None
    what = "diverged" if r.get("diverged") else "fell"
    t = r["steps"] * float(trace.control_dt)
    return (
        f"the simulated walk {what} after {t:.2f} s ({r['steps']} control steps); "
        "the trajectory ends there"
    )


def replay_note(trace, space=None) -> str | None:
    """For a gait whose controller feeds back (phase reset on contact, k != 0), the sentence
    that the export replays one simulated walk open loop; None for an open-loop controller."""
    names = list(space.names) if space is not None else []
    k = float(trace.params[names.index("k")]) if "k" in names else 0.0
    heard = [what for what, on in (("the phase reset on foot contact", trace.resets is not None),
                                   (f"hip-pitch feedback k = {k:g}", k != 0.0)) if on]  # fmt: skip
    if not heard:
        return None
    return (
        "an open-loop replay of one simulated walk: the controller feeds back "
        f"({', '.join(heard)}), but these are the targets it sent in simulation; on a real NAO "
        "they are replayed without that feedback, so its own touch-downs and hip angles change "
        "nothing"
    )


def naoqi_trajectory(trace, space=None) -> dict:
    """The walk's joint targets as NAOqi angleInterpolation arguments, plus provenance."""
    angles = np.asarray(trace.targets, dtype=np.float64)
    if angles.ndim != 2 or angles.shape[1] != len(CPG_JOINTS) or len(angles) == 0:
        raise ValueError(f"expected targets (T, {len(CPG_JOINTS)}), got {angles.shape}")
    check_limits(CPG_JOINTS, angles)
    dt = float(trace.control_dt)
    times = [round((t + 1) * dt, 6) for t in range(len(angles))]
    names = space.names if space is not None else [f"p{i}" for i in range(len(trace.params))]
    return {
        "format": "naoqi-angleInterpolation/1",
        "control_period_s": dt,
        "isAbsolute": True,
        "names": list(CPG_JOINTS),
        "angleLists": [[float(a) for a in angles[:, j]] for j in range(len(CPG_JOINTS))],
        "timeLists": [times for _ in CPG_JOINTS],
        "joint_limits": {n: list(C.JOINT_LIMITS[n]) for n in CPG_JOINTS},
        "params": dict(zip(names, map(float, trace.params), strict=True)),
        "simulated": trace.result,
        "note": "start from NAO's stand pose (knees bent); the first 0.5 s blend into the gait",
        "fell": fall_note(trace),
        "controller": "feedback" if replay_note(trace, space) else "open loop",
        "replay": replay_note(trace, space),
    }


def write_naoqi(trace, path: str | Path, space=None) -> Path:
    """Write the NAOqi trajectory JSON."""
    path = Path(path)
    write_text(path, json.dumps(naoqi_trajectory(trace, space), indent=1))
    return path
