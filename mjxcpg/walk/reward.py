"""The report's reward and the fall check (report §II.B, §III.B).

r = k_x·(x_T − x_0) + k_y·|y_T − y_0| + k_p·isFall, with (x, y) the midpoint of both feet in
world coordinates, T the last control step before termination, k_x = 1, k_y = −0.2, k_p = −0.5.

Every function here uses only arithmetic, comparisons and indexing, so the MJX backend calls them
on traced JAX arrays and the native backend on NumPy arrays: one definition serves both.
"""

from __future__ import annotations

K_X = 1.0
K_Y = -0.2
K_P = -0.5

# Fall check. NAO stands with its torso origin 0.327 m above the floor in the `stand` keyframe
# (0.333 m with straight legs). Below 0.20 m the hips are lower than a deep squat leaves them, and
# a torso tilted more than 50° from upright has its centre of mass outside any support the
# 16 × 8 cm feet can give: both mean the robot is going down, and the rollout stops there.
FALL_HEIGHT = 0.20
FALL_TILT_COS = 0.6428  # cos(50°)

# The report's standard lines (§III.C): < −0.1 fell, ≥ 0.07 walks steadily, ≥ 0.1 walks well.
STANDARD_LINES = (-0.1, 0.07, 0.1)


def torso_up_z(quat):
    """z-component of the torso's up axis, from its (w, x, y, z) quaternion (…, 4)."""
    x, y = quat[..., 1], quat[..., 2]
    return 1.0 - 2.0 * (x * x + y * y)


def is_fallen(torso_pos, torso_quat):
    """True where the torso is too low or too tilted: (…, 3), (…, 4) -> (…)."""
    return (torso_pos[..., 2] < FALL_HEIGHT) | (torso_up_z(torso_quat) < FALL_TILT_COS)


# A state beyond these is a simulation blowing up, not a robot: NAO's joints are limited to
# 8.3 rad/s and a 5.3 kg robot falling from 0.57 m moves at a few m/s. NaN and inf fail the
# comparisons too, so one test catches every way a state goes bad.
MAX_ABS_QPOS = 50.0  # m or rad
MAX_ABS_QVEL = 200.0  # m/s or rad/s


def is_sane(qpos, qvel):
    """True where the state is finite and physically plausible: (…, nq), (…, nv) -> (…)."""
    return (abs(qpos) < MAX_ABS_QPOS).all(axis=-1) & (abs(qvel) < MAX_ABS_QVEL).all(axis=-1)


def reward(dx, dy, fell):
    """The report's reward from the feet-midpoint displacement and the fall flag."""
    return K_X * dx + K_Y * abs(dy) + K_P * fell


def feet_midpoint(site_xpos, sole_sites):
    """(x, y) midpoint of the two soles from site positions (…, nsite, 3) -> (…, 2)."""
    return site_xpos[..., sole_sites, :2].mean(axis=-2)
