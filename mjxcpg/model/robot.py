"""The NAO model: loading it, and the indices the controller, reward and fall check read.

`load_model` is the one place the MJCF is read. `RobotIndex` turns the names in `constants`
into the integer addresses (qpos, actuator, site, body) used inside jitted code, resolved once
per model so no string lookups happen in a hot path.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mjxcpg.model import constants as C


class ModelError(RuntimeError):
    """The model file is missing, unreadable or not the NAO model this package expects."""


def load_model(path: str | Path | None = None) -> mujoco.MjModel:
    """Load the NAO MJCF; a missing or broken file raises ModelError naming the path."""
    path = model_path(path)
    if not path.is_file():
        raise ModelError(f"NAO model file not found: {path}")
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except Exception as err:  # mujoco raises ValueError with the parser's message
        raise ModelError(f"could not load NAO model {path}: {err}") from err
    missing = [
        j for j in C.DRIVEN_JOINTS if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) < 0
    ]
    if missing:
        raise ModelError(f"{path} is not the NAO model: joints {missing} are missing")
    unmoved = [j for j in C.DRIVEN_JOINTS if j != "RHipYawPitch" and _actuator_of(model, j) < 0]
    if unmoved:
        raise ModelError(f"{path} is not the NAO model: joints {unmoved} have no actuator")
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, C.STAND_KEYFRAME) < 0:
        raise ModelError(f"{path} has no {C.STAND_KEYFRAME!r} keyframe for the walks to start from")
    return model


def _actuator_of(model: mujoco.MjModel, joint: str) -> int:
    """Index of the actuator named after `joint` that drives it, or -1."""
    a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, joint)
    if a < 0 or model.actuator_trnid[a, 0] != model.joint(joint).id:
        return -1
    return a


def hinges(model: mujoco.MjModel) -> tuple[str, ...]:
    """The model's hinge joints in qpos order (the default model lacks the welded ones)."""
    return tuple(model.joint(i).name for i in range(model.njnt) if model.jnt_type[i] == 3)


def welded_joints(model: mujoco.MjModel) -> tuple[str, ...]:
    """NAO's joints this model welds (constants.IDLE_JOINTS it has no hinge for)."""
    have = set(hinges(model))
    return tuple(j for j in C.IDLE_JOINTS if j not in have)


def model_path(path: str | Path | None = None) -> Path:
    """The model file a walk uses: `path`, or the packaged NAO model when None."""
    return Path(path) if path is not None else C.MODEL_XML


def model_identity(path: str | Path | None = None) -> dict[str, str]:
    """Name and SHA-256 of a model file: what a run records so walks of two models never mix."""
    path = model_path(path)
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as err:
        raise ModelError(f"cannot read NAO model file {path}: {err.strerror}") from err
    return {"file": path.name, "sha256": digest}


def stand_qpos(model: mujoco.MjModel) -> np.ndarray:
    """qpos of the standing keyframe."""
    return model.key(C.STAND_KEYFRAME).qpos.copy()


def stand_ctrl(model: mujoco.MjModel) -> np.ndarray:
    """Actuator targets that hold the standing keyframe."""
    return model.key(C.STAND_KEYFRAME).ctrl.copy()


def stand_mjdata(model: mujoco.MjModel) -> mujoco.MjData:
    """MuJoCo data at the standing keyframe, its servos holding it, forward-computed."""
    d = mujoco.MjData(model)
    d.qpos[:] = stand_qpos(model)
    d.ctrl[:] = stand_ctrl(model)
    mujoco.mj_forward(model, d)
    return d


def joint_qpos_adr(model: mujoco.MjModel, joints: tuple[str, ...]) -> np.ndarray:
    """qpos addresses of the named hinges."""
    return np.array([model.jnt_qposadr[model.joint(j).id] for j in joints], dtype=np.int32)


def actuator_ids(model: mujoco.MjModel, joints: tuple[str, ...]) -> np.ndarray:
    """Indices of the position actuators driving the named joints (named after them)."""
    return np.array([model.actuator(j).id for j in joints], dtype=np.int32)


@dataclass(frozen=True)
class RobotIndex:
    """Integer addresses of everything the rollout reads or writes, for one model."""

    cpg_act: np.ndarray  # (12,) actuator indices of the same joints
    hip_pitch_qpos: np.ndarray  # (2,) LHipPitch, RHipPitch: the CPG's feedback
    sole_sites: np.ndarray  # (2,) left, right

    @classmethod
    def build(cls, model: mujoco.MjModel, cpg_joints: tuple[str, ...]) -> RobotIndex:
        """Resolve names to addresses once."""
        return cls(
            cpg_act=actuator_ids(model, cpg_joints),
            hip_pitch_qpos=joint_qpos_adr(model, ("LHipPitch", "RHipPitch")),
            sole_sites=np.array(
                [model.site(C.LEFT_SOLE_SITE).id, model.site(C.RIGHT_SOLE_SITE).id],
                dtype=np.int32,
            ),
        )
