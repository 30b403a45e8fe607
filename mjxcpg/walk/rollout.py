"""One CPG-driven walk of one candidate, in MJX (report §II.B, §III.B).

A rollout starts from the `stand` keyframe and runs at most `horizon` control steps of 10 ms:
CPG step (hip-pitch feedback from the simulated LHipPitch / RHipPitch) → joint position targets →
physics substeps → fall check. A fallen robot freezes: its state stops changing and its reward is
final. A simulation whose state turns non-finite (or implausibly large: `reward.is_sane`) keeps
its last good state, is flagged
`diverged` and counts as a fall, so the reward is always finite.

Entering the gait. The keyframe is NAO's bent-knee stand; the CPG's targets start near
bias + gain·o, which may be far from it. Jumping there in one step throws the robot over, so for
the first `ramp_steps` control steps (0.5 s by default, counted in the 600) the targets blend
smoothly from the stand pose to the CPG's: target = stand + s(t)·(cpg − stand), s the smoothstep
from 0 to 1. The CPG itself runs from step 0, so the gait is already in phase when the blend ends.

Everything here handles one candidate; the backends (`mjxcpg/backends/`) add batching (vmap),
bucketing and sharding. The model is an argument, so a batch of perturbed models vmaps too.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from mjxcpg.model import constants as C
from mjxcpg.model.robot import (
    RobotIndex,
    sole_sensor_adr,
    stand_ctrl,
    stand_mjdata,
    stand_qpos,
    weight,
)
from mjxcpg.walk import cpg, gait, reward


@dataclass(frozen=True)
class WalkConfig:
    """Static settings of a walk: sizes are Python ints, so they never become traced.

    Args:
        horizon: the most control steps a walk runs.
        control_dt: seconds per control step.
        ramp_steps: control steps blending the stand pose into the CPG's targets.
        cpg_start: how the network starts, one of `cpg.CPG_STARTS`.

    Raises:
        ValueError: horizon < 1, ramp_steps < 0, control_dt not positive, or an unknown
            cpg_start.
    """

    horizon: int = 600  # control steps (6 s), the report's cap
    control_dt: float = 0.01  # the report's V-REP step
    ramp_steps: int = 50  # blend from the stand pose into the CPG's targets (see module doc)
    cpg_start: str = "limit-cycle"  # how the network starts: cpg.CPG_STARTS

    def __post_init__(self):
        if self.horizon < 1:
            raise ValueError(f"horizon must be at least 1 control step, got {self.horizon}")
        if self.ramp_steps < 0:
            raise ValueError(f"ramp_steps must be >= 0, got {self.ramp_steps}")
        if not (self.control_dt > 0):
            raise ValueError(f"control_dt must be positive, got {self.control_dt}")
        if self.cpg_start not in cpg.CPG_STARTS:
            raise ValueError(
                f"unknown cpg_start {self.cpg_start!r}; choose one of {cpg.CPG_STARTS}"
            )


def substeps(model: mujoco.MjModel, cfg: WalkConfig) -> int:
    """Physics steps per control step; the control step must be a whole number of them."""
    n = cfg.control_dt / model.opt.timestep
    if abs(n - round(n)) > 1e-6 or round(n) < 1:
        raise ValueError(
            f"control_dt {cfg.control_dt} is not a whole number of physics steps "
            f"(timestep {model.opt.timestep})"
        )
    return int(round(n))


@struct.dataclass
class Controls:
    """Constant arrays the controller reads, resolved from the model once."""

    stand_ctrl: jax.Array  # (nu,) targets holding the stand pose
    cpg_act: jax.Array  # (12,) actuator index of each CPG output
    cpg_low: jax.Array  # (12,) joint limits the targets are clipped to, as NAO's firmware does
    cpg_high: jax.Array
    hip_pitch_qpos: jax.Array  # (2,) qpos addresses of LHipPitch, RHipPitch
    sole_sites: jax.Array  # (2,) site ids of the soles
    sole_geoms: jax.Array  # (2,) geom ids of the sole boxes (left, right): the gait's samples
    sole_half: jax.Array  # (2, 3) their half-sizes
    # (2, K * 7) sensordata columns of the soles' contact sensors; None: the model has none
    sole_sensors: jax.Array | None
    weight: jax.Array  # N, the robot's weight (stance is a share of it: gait.STANCE_LOAD)

    @classmethod
    def build(cls, model: mujoco.MjModel) -> Controls:
        """Resolve the CPG's joints on this model."""
        idx = RobotIndex.build(model, cpg.CPG_JOINTS)
        jnt = model.actuator_trnid[idx.cpg_act, 0]
        cols = sole_sensor_columns(model)
        return cls(
            stand_ctrl=jnp.asarray(stand_ctrl(model), jnp.float32),
            cpg_act=jnp.asarray(idx.cpg_act),
            cpg_low=jnp.asarray(model.jnt_range[jnt, 0], jnp.float32),
            cpg_high=jnp.asarray(model.jnt_range[jnt, 1], jnp.float32),
            hip_pitch_qpos=jnp.asarray(idx.hip_pitch_qpos),
            sole_sites=jnp.asarray(idx.sole_sites),
            sole_geoms=jnp.asarray(sole_geoms(model)),
            sole_half=jnp.asarray(model.geom_size[sole_geoms(model)], jnp.float32),
            sole_sensors=None if cols is None else jnp.asarray(cols),
            weight=jnp.asarray(weight(model), jnp.float32),
        )


def sole_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Geom ids of the left and right sole boxes."""
    return np.array([model.geom(C.LEFT_SOLE_GEOM).id, model.geom(C.RIGHT_SOLE_GEOM).id], np.int32)


def sole_sensor_columns(model: mujoco.MjModel) -> np.ndarray | None:
    """sensordata columns (2, K * 7) of the left and right soles' contact sensors, or None
    when the model has no such sensors (`model.robot.add_sole_sensors`)."""
    adr = sole_sensor_adr(model)
    if adr is None:
        return None
    return adr[:, None] + np.arange(C.SOLE_CONTACT_SLOTS * C.SOLE_CONTACT_SLOT_SIZE)


def sole_load(data, ctl: Controls, xp=jnp) -> gait.SoleLoad | None:
    """What the soles carry in `data` (MJX or host arrays; None without the sensors)."""
    if ctl.sole_sensors is None:
        return None
    xpos = data.geom_xpos[..., ctl.sole_geoms, :]
    rot = data.geom_xmat[..., ctl.sole_geoms, :, :]
    slots = data.sensordata[..., ctl.sole_sensors]
    return gait.sole_load(xpos, rot, slots, ctl.weight, xp)


def sole_corners(data, ctl: Controls, xp=jnp):
    """The soles' bottom corners (..., 2, 4, 3) from geom poses in `data` (MJX or host arrays)."""
    xpos = data.geom_xpos[..., ctl.sole_geoms, :]
    xmat = data.geom_xmat[..., ctl.sole_geoms, :, :]
    return gait.sole_corners_from_pose(
        xpos, xmat.reshape(xmat.shape[:-2] + (9,)), ctl.sole_half, xp
    )


def blend(step, ramp_steps: int):
    """Smoothstep weight of the CPG's targets at a control step: 0 at step 0, 1 from ramp_steps."""
    if ramp_steps == 0:
        return jnp.ones_like(jnp.asarray(step, jnp.float32))
    s = jnp.clip(jnp.asarray(step, jnp.float32) / ramp_steps, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def control(
    params: cpg.CPGParams,
    cpg_state: cpg.CPGState,
    hip_pitch: jax.Array,
    step: jax.Array,
    ctl: Controls,
    cfg: WalkConfig,
) -> tuple[cpg.CPGState, jax.Array]:
    """One control step: advance the CPG, return the full actuator target vector (nu,).

    Shared by both backends: MJX traces it inside the rollout, the native backend calls it
    jitted and vmapped between `mujoco.batch` steps.
    """
    cpg_state, out = cpg.step(cpg_state, params, hip_pitch, cfg.control_dt)
    target = cpg.joint_targets(params, out)
    stand = ctl.stand_ctrl[ctl.cpg_act]
    target = stand + blend(step, cfg.ramp_steps) * (target - stand)
    target = jnp.clip(target, ctl.cpg_low, ctl.cpg_high)
    return cpg_state, ctl.stand_ctrl.at[ctl.cpg_act].set(target)


@struct.dataclass
class WalkState:
    """A walk in progress. `steps` counts control steps taken while alive."""

    data: mjx.Data
    cpg: cpg.CPGState
    steps: jax.Array  # int32
    alive: jax.Array  # bool
    diverged: jax.Array  # bool
    gait: gait.GaitAccum  # the gait so far, one sample per control step taken


@struct.dataclass
class WalkResult:
    """What walks score: scalars for one walk inside JAX, (N,) NumPy arrays for a batch."""

    reward: jax.Array
    fell: jax.Array
    diverged: jax.Array
    steps: jax.Array
    dx: jax.Array
    dy: jax.Array
    # the gait, measured in the walk (gait.GAIT_FIELDS; gait.summary says what each is)
    lifts_l: jax.Array
    lifts_r: jax.Array
    air_time_l: jax.Array
    air_time_r: jax.Array
    slip_l: jax.Array
    slip_r: jax.Array
    air_dx_l: jax.Array
    air_dx_r: jax.Array
    stance_dx_l: jax.Array
    stance_dx_r: jax.Array
    both_air: jax.Array
    alternation: jax.Array
    slip: jax.Array
    walking: jax.Array
    stance_slide_l: jax.Array
    stance_slide_r: jax.Array
    stance_slide: jax.Array
    scuff_l: jax.Array
    scuff_r: jax.Array
    scuff: jax.Array
    stance_time_l: jax.Array
    stance_time_r: jax.Array
    swing_l: jax.Array
    swing_r: jax.Array
    stance_slide_rate: jax.Array
    scuff_share: jax.Array

    def as_dict(self) -> dict:
        """Fields by name (the search loop records every one)."""
        return {f: getattr(self, f) for f in FIELDS}

    def __len__(self) -> int:
        return len(self.reward)

    @classmethod
    def empty(cls, n: int) -> WalkResult:
        """Host results with every field allocated and zeroed (filled in as walks finish)."""
        kind = {"walking": bool, "lifts_l": np.int32, "lifts_r": np.int32}
        return cls(
            reward=np.zeros(n, np.float64),
            fell=np.zeros(n, bool),
            diverged=np.zeros(n, bool),
            steps=np.zeros(n, np.int32),
            dx=np.zeros(n, np.float64),
            dy=np.zeros(n, np.float64),
            **{f: np.zeros(n, kind.get(f, np.float64)) for f in gait.GAIT_FIELDS},
        )

    def put(self, rows, res: WalkResult, sel=...) -> None:
        """Write rows `sel` of a batched result into rows `rows` of these host results."""
        for f in FIELDS:
            getattr(self, f)[rows] = np.asarray(getattr(res, f))[sel]


FIELDS = ("reward", "fell", "diverged", "steps", "dx", "dy", *gait.GAIT_FIELDS)


def result(xy, xy0, fell, diverged, steps, g: gait.GaitAccum, dt: float, xp=jnp) -> WalkResult:
    """Score walks from their final feet midpoint and their gait: the one scoring helper of
    both backends."""
    dx, dy = xy[..., 0] - xy0[..., 0], xy[..., 1] - xy0[..., 1]
    return WalkResult(
        reward=reward.reward(dx, dy, fell.astype(dx.dtype)),
        fell=fell,
        diverged=diverged,
        steps=steps,
        dx=dx,
        dy=dy,
        **gait.summary(g, steps, dt, xp),
    )


def stand_data(model: mujoco.MjModel) -> mjx.Data:
    """MJX data at the stand keyframe, forward-computed, on this process's first device.

    (MJX's own default is `jax.devices()[0]`, which over several processes is process 0's.)
    """
    return mjx.put_data(model, stand_mjdata(model), device=jax.local_devices()[0])


def init(data0: mjx.Data, cfg: WalkConfig, ctl: Controls) -> WalkState:
    """A walk at the stand pose, with the CPG at the configured start."""
    return WalkState(
        data=data0,
        cpg=cpg.init_state(cfg.cpg_start),
        steps=jnp.zeros((), jnp.int32),
        alive=jnp.ones((), bool),
        diverged=jnp.zeros((), bool),
        gait=gait.start(sole_corners(data0, ctl), jnp, ctl.sole_sensors is not None),
    )


_STATE_FIELDS = ("qpos", "qvel", "act", "ctrl", "time", "qacc_warmstart")


def advance(
    model: mjx.Model,
    params: cpg.CPGParams,
    state: WalkState,
    ctl: Controls,
    cfg: WalkConfig,
    n_sub: int,
    horizon: jax.Array | int | None = None,
) -> WalkState:
    """One control step of one walk; a fallen walk, or one at the horizon, does not change.

    `horizon` (default cfg.horizon) may be traced, so one compiled program serves every horizon.
    """
    live = state.alive & (state.steps < (cfg.horizon if horizon is None else horizon))
    data = state.data
    hip = data.qpos[ctl.hip_pitch_qpos]
    cpg_state, ctrl = control(params, state.cpg, hip, state.steps, ctl, cfg)
    data = data.replace(ctrl=ctrl)

    def physics(d, _):
        return mjx.step(model, d), None

    data, _ = jax.lax.scan(physics, data, None, length=n_sub)
    finite = reward.is_sane(data.qpos, data.qvel)
    take = live & finite
    keep = lambda new, old: jnp.where(take, new, old)  # noqa: E731
    fallen = reward.is_fallen(data.qpos[0:3], data.qpos[3:7])
    # Freeze only the fields the next step starts from; the rest of Data is derived from them in
    # every step and is recomputed where it is read (`score` runs kinematics). A frozen walk
    # re-steps the same state each time, so it cannot drift or blow up.
    old = state.data
    # the gait's sample: the soles' pose of the last substep's kinematics (gait.py)
    g = gait.update(state.gait, sole_corners(data, ctl), jnp, sole_load(data, ctl))
    data = data.replace(**{f: keep(getattr(data, f), getattr(old, f)) for f in _STATE_FIELDS})
    return WalkState(
        data=data,
        cpg=jax.tree.map(keep, cpg_state, state.cpg),
        gait=jax.tree.map(keep, g, state.gait),
        steps=state.steps + take.astype(jnp.int32),
        alive=jnp.where(live, take & ~fallen, state.alive),
        diverged=state.diverged | (live & ~finite),
    )


def run(
    model: mjx.Model,
    params: cpg.CPGParams,
    state: WalkState,
    ctl: Controls,
    cfg: WalkConfig,
    n_sub: int,
    n_steps: int,
    horizon: jax.Array | int | None = None,
) -> WalkState:
    """`n_steps` control steps of one walk (a chunk of the horizon)."""

    def body(s, _):
        return advance(model, params, s, ctl, cfg, n_sub, horizon), None

    state, _ = jax.lax.scan(body, state, None, length=n_steps)
    return state


def score(
    model: mjx.Model, state: WalkState, xy0: jax.Array, ctl: Controls, dt: float
) -> WalkResult:
    """The report's reward and the gait of a walk as it stands now (final once it is frozen or
    done); `dt` the control period."""
    # mjx.step leaves site positions of the state before its last substep; recompute them.
    data = mjx.kinematics(model, state.data)
    xy = reward.feet_midpoint(data.site_xpos, ctl.sole_sites)
    return result(xy, xy0, ~state.alive, state.diverged, state.steps, state.gait, dt)


def start_xy(model: mujoco.MjModel) -> np.ndarray:
    """Feet midpoint (x, y) at the stand keyframe: x_0, y_0 of the reward."""
    d = mujoco.MjData(model)
    d.qpos[:] = stand_qpos(model)
    mujoco.mj_kinematics(model, d)
    idx = RobotIndex.build(model, cpg.CPG_JOINTS)
    return reward.feet_midpoint(d.site_xpos, np.asarray(idx.sole_sites))


def rollout(
    model: mjx.Model,
    params: cpg.CPGParams,
    data0: mjx.Data,
    xy0: jax.Array,
    ctl: Controls,
    cfg: WalkConfig,
    n_sub: int,
) -> WalkResult:
    """A whole walk of one candidate, in one scan (the reference the chunked evaluator matches)."""
    state = run(model, params, init(data0, cfg, ctl), ctl, cfg, n_sub, cfg.horizon)
    return score(model, state, xy0, ctl, cfg.control_dt)


def trajectory(
    model: mjx.Model,
    params: cpg.CPGParams,
    data0: mjx.Data,
    ctl: Controls,
    cfg: WalkConfig,
    n_sub: int,
    xy0: jax.Array,
) -> tuple[WalkResult, jax.Array, jax.Array]:
    """A whole walk's result, with qpos (horizon, nq) after each control step and the CPG
    targets (horizon, 12) sent: `rollout` that also keeps the trajectory."""

    def body(s, _):
        s = advance(model, params, s, ctl, cfg, n_sub)
        return s, (s.data.qpos, s.data.ctrl[ctl.cpg_act])

    state, (qpos, target) = jax.lax.scan(body, init(data0, cfg, ctl), None, length=cfg.horizon)
    return score(model, state, xy0, ctl, cfg.control_dt), qpos, target
