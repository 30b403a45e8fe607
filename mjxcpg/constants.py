"""NAO H25 V5 constants: asset path, joint names and order, and the names the reward needs.

Everything that names a part of the model lives here, so no other module retypes a string
that must match `assets/nao/nao.xml`. Numbers come from the public Aldebaran documentation
and the BSD `nao_description` URDF (see the README, "The NAO model").
"""

from __future__ import annotations

from pathlib import Path

ASSET_DIR = Path(__file__).resolve().parent.parent / "assets" / "nao"
MODEL_XML = ASSET_DIR / "nao.xml"

# Every hinge, in the order they appear in the model (qpos[7:] follows this order).
HEAD_JOINTS = ("HeadYaw", "HeadPitch")
LEFT_LEG_JOINTS = (
    "LHipYawPitch",
    "LHipRoll",
    "LHipPitch",
    "LKneePitch",
    "LAnklePitch",
    "LAnkleRoll",
)
RIGHT_LEG_JOINTS = tuple("R" + j[1:] for j in LEFT_LEG_JOINTS)
LEFT_ARM_JOINTS = (
    "LShoulderPitch",
    "LShoulderRoll",
    "LElbowYaw",
    "LElbowRoll",
    "LWristYaw",
)
RIGHT_ARM_JOINTS = tuple("R" + j[1:] for j in LEFT_ARM_JOINTS)
JOINTS = HEAD_JOINTS + LEFT_LEG_JOINTS + RIGHT_LEG_JOINTS + LEFT_ARM_JOINTS + RIGHT_ARM_JOINTS

# RHipYawPitch has no motor of its own on NAO: one motor drives both hip yaw-pitch joints.
# The model couples them with a joint equality and puts the single actuator on the left one.
ACTUATED_JOINTS = tuple(j for j in JOINTS if j != "RHipYawPitch")

# Joint limits (rad) and effort (N·m) / velocity (rad/s) limits, from the NAO H25 V5 docs.
JOINT_LIMITS: dict[str, tuple[float, float]] = {
    "HeadYaw": (-2.08567, 2.08567),
    "HeadPitch": (-0.671952, 0.514872),
    "LHipYawPitch": (-1.14529, 0.740718),
    "RHipYawPitch": (-1.14529, 0.740718),
    "LHipRoll": (-0.379435, 0.79046),
    "RHipRoll": (-0.79046, 0.379435),
    "LHipPitch": (-1.53589, 0.48398),
    "RHipPitch": (-1.53589, 0.48398),
    "LKneePitch": (-0.0923279, 2.11255),
    "RKneePitch": (-0.0923279, 2.11255),
    "LAnklePitch": (-1.18944, 0.922581),
    "RAnklePitch": (-1.1863, 0.932006),
    "LAnkleRoll": (-0.397761, 0.768992),
    "RAnkleRoll": (-0.768992, 0.397761),
    "LShoulderPitch": (-2.08567, 2.08567),
    "RShoulderPitch": (-2.08567, 2.08567),
    "LShoulderRoll": (-0.314159, 1.32645),
    "RShoulderRoll": (-1.32645, 0.314159),
    "LElbowYaw": (-2.08567, 2.08567),
    "RElbowYaw": (-2.08567, 2.08567),
    "LElbowRoll": (-1.54462, -0.0349066),
    "RElbowRoll": (0.0349066, 1.54462),
    "LWristYaw": (-1.82387, 1.82387),
    "RWristYaw": (-1.82387, 1.82387),
}

_EFFORT_VELOCITY = {
    "HeadYaw": (1.547, 8.27),
    "HeadPitch": (1.532, 7.19),
    "HipYawPitch": (3.348, 4.16),
    "HipRoll": (3.348, 4.16),
    "HipPitch": (3.023, 6.40),
    "KneePitch": (3.023, 6.40),
    "AnklePitch": (3.023, 6.40),
    "AnkleRoll": (3.348, 4.16),
    "ShoulderPitch": (1.329, 8.27),
    "ShoulderRoll": (1.7835, 7.19),
    "ElbowYaw": (1.547, 8.27),
    "ElbowRoll": (1.532, 7.19),
    "WristYaw": (0.4075, 24.6),
}


def _base(joint: str) -> str:
    return joint if joint.startswith("Head") else joint[1:]


JOINT_EFFORT: dict[str, float] = {j: _EFFORT_VELOCITY[_base(j)][0] for j in JOINTS}
JOINT_VELOCITY: dict[str, float] = {j: _EFFORT_VELOCITY[_base(j)][1] for j in JOINTS}

# Link masses (kg), one MuJoCo body each; the right side mirrors the left.
LINK_MASS: dict[str, float] = {
    "torso": 1.04956,
    "neck": 0.07842,
    "head": 0.60533,
    "pelvis": 0.06981,
    "hip": 0.14053,
    "thigh": 0.38968,
    "tibia": 0.30142,
    "ankle": 0.13416,
    "foot": 0.17184,
    "shoulder": 0.09304,
    "bicep": 0.15777,
    "elbow": 0.06483,
    "forearm": 0.07761,
    "hand": 0.18533,
}
TOTAL_MASS = 5.305
SIDED_LINKS = (
    "pelvis",
    "hip",
    "thigh",
    "tibia",
    "ankle",
    "foot",
    "shoulder",
    "bicep",
    "elbow",
    "forearm",
    "hand",
)


def body_name(link: str, side: str = "") -> str:
    """The MuJoCo body name of a link: `l_thigh`, `r_foot`, `torso`."""
    return f"{side.lower()}_{link}" if side else link


# Names the reward, the fall check and the renderer read.
LEFT_SOLE_SITE = "l_sole"
RIGHT_SOLE_SITE = "r_sole"
LEFT_SOLE_GEOM = "l_sole"
RIGHT_SOLE_GEOM = "r_sole"
FLOOR_GEOM = "floor"
STAND_KEYFRAME = "stand"
TRACKING_CAMERA = "track"
