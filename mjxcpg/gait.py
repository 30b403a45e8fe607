"""What a walk looks like: foot clearance, stepping, slip, and the check that it is a real walk.

A reward of 0.1 can come from walking, or from sliding, shuffling or hopping forward. `analyse`
tells them apart from the trajectory: a foot is in the air when the lowest corner of its sole is
more than `LIFT_HEIGHT` above the floor; a walk has several lifts of each foot, alternating, with
both feet rarely airborne at once, and each foot moving forward mostly while lifted.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from mjxcpg import constants as C

# A sole corner 3 mm above the floor is clear of it: a loaded sole sinks ≈1-2 mm into MuJoCo's
# soft contact, and the CPG gaits that step lift their feet 1-2 cm at most.
LIFT_HEIGHT = 0.003
MIN_LIFT_STEPS = 3  # control steps (30 ms) for a lift to count, so contact chatter does not
MIN_LIFTS = 3  # lifts of each foot for a walk (a 6 s walk at ~1 Hz has about 5)
MIN_ALTERNATION = 0.75  # L R L R …, allowing for an occasional missed or double step
MAX_BOTH_AIR = 0.05  # fraction of the walk with both feet up: more is hopping
MIN_AIR_TRAVEL = 0.5  # a walking foot moves forward mostly while lifted; a shuffling one slides


def _sole_corners(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    half = model.geom_size[geom]
    signs = np.array([[sx, sy, -1.0] for sx in (-1, 1) for sy in (-1, 1)])
    return data.geom_xpos[geom] + (signs * half) @ data.geom_xmat[geom].reshape(3, 3).T


def sole_corners(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """World positions of the 4 bottom corners of each sole: (T, 2 feet, 4, 3)."""
    data = mujoco.MjData(model)
    geoms = [model.geom(C.LEFT_SOLE_GEOM).id, model.geom(C.RIGHT_SOLE_GEOM).id]
    out = np.zeros((len(qpos), 2, 4, 3))
    for t, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        for k, g in enumerate(geoms):
            out[t, k] = _sole_corners(model, data, g)
    return out


def _runs(mask: np.ndarray, min_len: int) -> list[tuple[int, int]]:
    """(start, end) of the runs of True at least min_len long."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(s, e) for s, e in zip(starts, ends, strict=True) if e - s >= min_len]


@dataclass(frozen=True)
class GaitStats:
    """Stepping statistics of one walk."""

    lifts: tuple[int, int]  # lifts of the left and right foot
    alternation: float  # fraction of consecutive lifts (by start time) made by the other foot
    both_air: float  # fraction of control steps with both feet up
    air_travel: tuple[float, float]  # share of each foot's forward travel made in the air
    slip: tuple[float, float]  # m each sole's lowest point slid along the floor while down
    max_clearance: tuple[float, float]  # m, highest lowest-corner of each sole
    walking: bool  # stepping (see `analyse`)

    def as_dict(self) -> dict:
        """Plain types, for JSON."""
        return asdict(self)


def analyse(model: mujoco.MjModel, qpos: np.ndarray) -> GaitStats:
    """Gait statistics of a qpos trajectory (T, nq) at the control rate.

    Walking means: each foot lifts at least MIN_LIFTS times, the lifts alternate between the feet
    (MIN_ALTERNATION), both feet are rarely up together (MAX_BOTH_AIR: not hopping), and each
    foot makes most of its forward travel in the air (MIN_AIR_TRAVEL: not sliding or shuffling).
    """
    corners = sole_corners(model, qpos)
    heights = corners[..., 2].min(axis=2)  # (T, 2)
    air = heights > LIFT_HEIGHT
    lifts = [_runs(air[:, k], MIN_LIFT_STEPS) for k in range(2)]
    order = [k for _, k in sorted((s, k) for k in range(2) for s, _ in lifts[k])]
    switches = [a != b for a, b in zip(order[:-1], order[1:], strict=True)]
    alternation = float(np.mean(switches)) if switches else 0.0
    t = np.arange(len(qpos) - 1)
    slip, air_travel = [], []
    for k in range(2):
        down = ~air[1:, k] & ~air[:-1, k]
        # the sole's lowest material point: rolling over a heel or toe edge moves the contact
        # point, not the material, so only real sliding counts
        c = corners[:-1, k, :, 2].argmin(axis=1)
        step = np.linalg.norm(corners[t + 1, k, c, :2] - corners[t, k, c, :2], axis=1)
        slip.append(float(step[down].sum()))
        dx = np.abs(np.diff(corners[:, k, :, 0].mean(axis=1)))
        up = air[1:, k] | air[:-1, k]
        air_travel.append(float(dx[up].sum() / dx.sum()) if dx.sum() > 0 else 0.0)
    both = float((air[:, 0] & air[:, 1]).mean()) if len(air) else 0.0
    n = (len(lifts[0]), len(lifts[1]))
    walking = (
        min(n) >= MIN_LIFTS
        and alternation >= MIN_ALTERNATION
        and both <= MAX_BOTH_AIR
        and min(air_travel) >= MIN_AIR_TRAVEL
    )
    return GaitStats(
        lifts=n,
        alternation=alternation,
        both_air=both,
        air_travel=(air_travel[0], air_travel[1]),
        slip=(slip[0], slip[1]),
        max_clearance=(float(heights[:, 0].max()), float(heights[:, 1].max())),
        walking=bool(walking),
    )
