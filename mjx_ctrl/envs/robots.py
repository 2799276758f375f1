"""Which robots the task envs know: model loader, names and home pose per robot."""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional

import mujoco
import numpy as np

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import models


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """A robot the task envs know: model loader, site / joint names, home pose (rad; fingers in m)."""

    name: str
    load: Callable[[], mujoco.MjModel]
    site: str
    joints: tuple
    base_site: str
    init_qpos: tuple
    gripper_joints: Optional[tuple] = None
    gripper_init_qpos: Optional[tuple] = None

    def arm(self, mj: mujoco.MjModel) -> arm_lib.Arm:
        """The arm's :class:`~mjx_ctrl.arm.Arm` in ``mj`` (site, joints, base site)."""
        return arm_lib.Arm.from_model(mj, site=self.site, joints=self.joints, base_site=self.base_site)

    def gripper(self, mj: mujoco.MjModel) -> Optional[arm_lib.Arm]:
        """The finger joints as an ``Arm`` (no site), or None for a robot without a gripper."""
        if self.gripper_joints is None:
            return None
        return arm_lib.Arm.from_model(mj, site=None, joints=self.gripper_joints)


PANDA = RobotSpec(
    name="panda",
    load=models.panda,
    site=models.PANDA_SITE,
    joints=tuple(models.PANDA_ARM_JOINTS),
    base_site=models.PANDA_BASE_SITE,
    init_qpos=tuple(float(x) for x in models.PANDA_INIT_QPOS),
    gripper_joints=tuple(models.PANDA_GRIPPER_JOINTS),
    gripper_init_qpos=tuple(float(x) for x in models.PANDA_GRIPPER_INIT_QPOS),
)

UR5E = RobotSpec(
    name="ur5e",
    load=models.ur5e,
    site=models.UR5E_SITE,
    joints=tuple(models.UR5E_ARM_JOINTS),
    base_site=models.UR5E_BASE_SITE,
    init_qpos=tuple(float(x) for x in models.UR5E_INIT_QPOS),
)

ROBOTS = {"panda": PANDA, "ur5e": UR5E}


def get(name: str) -> RobotSpec:
    """``ROBOTS[name]``; ValueError naming ``robot`` for an unknown name."""
    if name not in ROBOTS:
        raise ValueError(f"robot: unknown robot {name!r}; expected one of {sorted(ROBOTS)}")
    return ROBOTS[name]


def home_qpos(mj: mujoco.MjModel, spec: RobotSpec) -> np.ndarray:
    """Full ``qpos`` (nq,) with the robot at its home pose and everything else at ``qpos0``."""
    q = np.array(mj.qpos0, dtype=np.float64)
    arm = spec.arm(mj)
    q[list(arm.qpos_idx)] = spec.init_qpos
    if spec.gripper_joints is not None:
        g = spec.gripper(mj)
        q[list(g.qpos_idx)] = spec.gripper_init_qpos
    return q


def site_pose_at(mj: mujoco.MjModel, qpos: np.ndarray, site: str) -> tuple[np.ndarray, np.ndarray]:
    """World pose ``(pos (3,), rot (3, 3))`` of ``site`` at ``qpos`` (MuJoCo C kinematics)."""
    d = mujoco.MjData(mj)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(mj, d)
    sid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, site)
    return np.array(d.site_xpos[sid]), np.array(d.site_xmat[sid]).reshape(3, 3)
