"""Mesh-free MJCF robot models for mjx_ctrl.

This module deliberately imports only ``os``, ``numpy`` and ``mujoco``
(never jax): it is also used from the robosuite reference virtualenv.

Models
------
``panda.xml``
    robosuite 1.5.1's Panda with its Panda gripper, as assembled in
    ``robosuite.make("Lift", robots="Panda")``: identical names, body frames,
    inertials, joint damping/armature/frictionloss and actuators (the compiled
    values are bit-identical to robosuite's); primitive collision geometry; base
    body ``robot0_base`` at the world origin.  Only the friction cone differs
    (pyramidal instead of elliptic, see the comment in the XML).
``ur5e.xml``
    a UR5e-like 6-DoF arm built from the public UR5e DH parameters and link
    masses.

Conventions: lengths in metres, angles in radians, quaternions in MuJoCo
``(w, x, y, z)`` order, torques in N*m, finger positions in metres.
"""

import os

import mujoco
import numpy as np

_HERE = os.path.dirname(os.path.abspath(__file__))

PANDA_XML = os.path.join(_HERE, "panda.xml")
"""Absolute path of the Panda (+ Panda gripper) MJCF file."""

UR5E_XML = os.path.join(_HERE, "ur5e.xml")
"""Absolute path of the UR5e MJCF file."""


def _const(values):
    a = np.array(values, dtype=np.float64)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------- #
# Panda                                                                        #
# --------------------------------------------------------------------------- #

PANDA_BASE_BODY = "robot0_base"
"""Root body of the Panda; ``panda(base_pos, base_quat)`` places this body."""

PANDA_ARM_JOINTS = tuple(f"robot0_joint{i}" for i in range(1, 8))
"""The 7 arm hinge joints, base to wrist (qpos/dof addresses 0..6)."""

PANDA_ARM_ACTUATORS = tuple(f"robot0_torq_j{i}" for i in range(1, 8))
"""The 7 arm torque motors (gear 1, ctrlrange +-80 N*m for j1-j5, +-12 N*m for j6-j7)."""

PANDA_TORQUE_LIMITS = _const([80.0, 80.0, 80.0, 80.0, 80.0, 12.0, 12.0])
"""Symmetric torque limits [N*m] of ``PANDA_ARM_ACTUATORS`` (actuator ctrlrange)."""

PANDA_GRIPPER_JOINTS = ("gripper0_right_finger_joint1", "gripper0_right_finger_joint2")
"""The 2 finger slide joints (qpos/dof addresses 7, 8); ranges [0, 0.04] and [-0.04, 0] m."""

PANDA_GRIPPER_ACTUATORS = (
    "gripper0_right_gripper_finger_joint1",
    "gripper0_right_gripper_finger_joint2",
)
"""The 2 finger position servos (kp 1000 N/m, forcerange +-20 N, ctrl = target finger position in m)."""

PANDA_SITE = "gripper0_right_grip_site"
"""End-effector (grip) site on body ``gripper0_right_eef``; robosuite's controller reference frame."""

PANDA_BASE_SITE = "robot0_right_center"
"""Site at the origin of ``robot0_link0`` (robosuite's robot base frame for controllers)."""

PANDA_INIT_QPOS = _const(
    [0.0, np.pi / 16.0, 0.0, -np.pi / 2.0 - np.pi / 3.0, 0.0, np.pi - 0.2, np.pi / 4.0]
)
"""robosuite's Panda ``init_qpos`` [rad] (7 arm joints); keyframe ``home``."""

PANDA_GRIPPER_INIT_QPOS = _const([0.020833, -0.020833])
"""robosuite's Panda-gripper ``init_qpos`` [m] (finger_joint1, finger_joint2)."""

PANDA_STRETCHED_QPOS = _const([0.0] * 7)
"""All-zero arm joints: the arm points straight up and joints 1, 3 and 5 are
coaxial (identical Jacobian columns), so the 6x7 grip-site Jacobian has rank 5:
its smallest singular value is ~1e-16 (J_pos alone stays rank 3).
Note: q4 = 0 lies just outside joint 4's range [-3.0718, -0.0698]; MuJoCo
evaluates kinematics there without complaint."""


# --------------------------------------------------------------------------- #
# UR5e                                                                         #
# --------------------------------------------------------------------------- #

UR5E_DH = {"d1": 0.1625, "a2": -0.425, "a3": -0.3922, "d4": 0.1333, "d5": 0.0997, "d6": 0.0996}
"""Public UR5e DH parameters [m] used to build ``ur5e.xml``."""

UR5E_BASE_BODY = "ur5e_base"
"""Root body of the UR5e; ``ur5e(base_pos, base_quat)`` places this body."""

UR5E_ARM_JOINTS = tuple(f"ur5e_joint{i}" for i in range(1, 7))
"""The 6 hinge joints (qpos/dof addresses 0..5); ranges +-2*pi, elbow (joint3) +-pi."""

UR5E_ARM_ACTUATORS = tuple(f"ur5e_torq_j{i}" for i in range(1, 7))
"""The 6 torque motors (gear 1, ctrlrange +-150 N*m for j1-j3, +-28 N*m for j4-j6)."""

UR5E_TORQUE_LIMITS = _const([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])
"""Symmetric torque limits [N*m] of ``UR5E_ARM_ACTUATORS`` (actuator ctrlrange)."""

UR5E_SITE = "ur5e_tool_site"
"""Tool site, 0.05 m beyond the flange along the flange z axis (body ``ur5e_link6``)."""

UR5E_FLANGE_SITE = "ur5e_flange_site"
"""Site at the tool flange (DH frame 6)."""

UR5E_BASE_SITE = "ur5e_base_site"
"""Site at the origin of ``ur5e_base`` (the robot base frame)."""

UR5E_INIT_QPOS = _const([0.0, -1.7, 2.0, -np.pi / 2.0 + 1.7 - 2.0, -np.pi / 2.0, 0.0])
"""Well-conditioned home pose [rad] (keyframe ``home``): tool pointing down,
condition number of the 6x6 tool-site Jacobian ~7.4."""


def _ur5e_shoulder_singular_qpos():
    # det(J) of the UR arm is proportional to s3 * s5 * (a2*c2 + a3*c23 - d5*s234).
    # Choose q2, then q3 with a2*c2 + a3*c23 = 0 and q4 = -(q2 + q3) (s234 = 0):
    # the wrist point lies in the plane spanned by the j1 and j2 axes (the UR
    # analogue of "wrist centre on the j1 axis", given the d4 shoulder offset).
    a2, a3 = UR5E_DH["a2"], UR5E_DH["a3"]
    q2 = -1.2
    q23 = -np.arccos(-a2 * np.cos(q2) / a3)
    return [0.3, q2, q23 - q2, -q23, 1.0, 0.5]


UR5E_SINGULAR_QPOS = {
    # wrist singularity: q5 = 0 makes the j4 and j6 axes parallel.
    "wrist": _const([0.0, -np.pi / 2.0, np.pi / 2.0, -np.pi / 2.0, 0.0, 0.0]),
    # elbow singularity: q3 = 0, upper arm and forearm aligned (arm stretched).
    # (q2 = -pi/2 with q3 = 0 would also be shoulder-singular, hence q2 = -1.2.)
    "elbow": _const([0.0, -1.2, 0.0, -1.0, 1.0, 0.0]),
    # shoulder singularity, see _ur5e_shoulder_singular_qpos.
    "shoulder": _const(_ur5e_shoulder_singular_qpos()),
}
"""Exactly singular UR5e configurations [rad]; the smallest singular value of
the 6x6 ``UR5E_SITE`` Jacobian is < 1e-15 (float64) at each."""


# --------------------------------------------------------------------------- #
# Loading with a base placement                                                #
# --------------------------------------------------------------------------- #


def _fmt(values, n):
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.shape != (n,):
        raise ValueError(f"expected {n} values, got shape {np.shape(values)}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"non-finite values: {values!r}")
    return " ".join(repr(float(x)) for x in v)


def _set_attr(tag, attr, value):
    """Sets ``attr="value"`` in an XML opening tag (text), adding it if absent."""
    key = f' {attr}="'
    i = tag.find(key)
    if i >= 0:
        j = tag.index('"', i + len(key))
        return tag[: i + len(key)] + value + tag[j:]
    end = len(tag) - 2 if tag.endswith("/>") else len(tag) - 1
    return tag[:end].rstrip() + f"{key}{value}\"" + tag[end:]


def _place_body(xml, body_name, base_pos, base_quat):
    """Sets pos/quat of the opening tag ``<body name="body_name" ...>``."""
    start = xml.find(f'<body name="{body_name}"')
    if start < 0:
        raise ValueError(f"body {body_name!r} not found in the XML")
    end = xml.index(">", start) + 1
    tag = xml[start:end]
    if base_pos is not None:
        tag = _set_attr(tag, "pos", _fmt(base_pos, 3))
    if base_quat is not None:
        if not np.linalg.norm(np.asarray(base_quat, dtype=np.float64)) > 0:
            raise ValueError("base_quat must be nonzero")
        tag = _set_attr(tag, "quat", _fmt(base_quat, 4))
    return xml[:start] + tag + xml[end:]


def _read(path):
    with open(path, "r", encoding="utf-8") as f:
        return f.read()


def panda_xml_string(base_pos=None, base_quat=None):
    """Returns the text of ``panda.xml`` with the base body placed.

    Args:
      base_pos: (3,) position [m] of ``robot0_base`` in the world frame, or
        None for the origin.
      base_quat: (4,) orientation (w, x, y, z) of ``robot0_base`` in the world
        frame (normalized by MuJoCo), or None for identity.
    """
    return _place_body(_read(PANDA_XML), PANDA_BASE_BODY, base_pos, base_quat)


def panda(base_pos=None, base_quat=None):
    """Returns the Panda + Panda gripper ``mujoco.MjModel``.

    nq = nv = 9 (7 arm hinges, then 2 finger slides), nu = 9 (7 torque motors,
    then 2 finger position servos). See ``panda_xml_string`` for the arguments.
    """
    return mujoco.MjModel.from_xml_string(panda_xml_string(base_pos, base_quat))


def ur5e_xml_string(base_pos=None, base_quat=None):
    """Returns the text of ``ur5e.xml`` with the base body ``ur5e_base`` placed.

    Args: as ``panda_xml_string`` (position [m], quaternion (w, x, y, z) in the
    world frame; None keeps the origin / identity).
    """
    return _place_body(_read(UR5E_XML), UR5E_BASE_BODY, base_pos, base_quat)


def ur5e(base_pos=None, base_quat=None):
    """Returns the UR5e ``mujoco.MjModel`` (nq = nv = nu = 6, torque motors)."""
    return mujoco.MjModel.from_xml_string(ur5e_xml_string(base_pos, base_quat))


__all__ = [
    "PANDA_XML",
    "UR5E_XML",
    "panda",
    "panda_xml_string",
    "ur5e",
    "ur5e_xml_string",
    "PANDA_BASE_BODY",
    "PANDA_ARM_JOINTS",
    "PANDA_ARM_ACTUATORS",
    "PANDA_TORQUE_LIMITS",
    "PANDA_GRIPPER_JOINTS",
    "PANDA_GRIPPER_ACTUATORS",
    "PANDA_SITE",
    "PANDA_BASE_SITE",
    "PANDA_INIT_QPOS",
    "PANDA_GRIPPER_INIT_QPOS",
    "PANDA_STRETCHED_QPOS",
    "UR5E_DH",
    "UR5E_BASE_BODY",
    "UR5E_ARM_JOINTS",
    "UR5E_ARM_ACTUATORS",
    "UR5E_TORQUE_LIMITS",
    "UR5E_SITE",
    "UR5E_FLANGE_SITE",
    "UR5E_BASE_SITE",
    "UR5E_INIT_QPOS",
    "UR5E_SINGULAR_QPOS",
]
