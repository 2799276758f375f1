"""Reach: move the end-effector to a random target position (optionally also a target orientation).

Robots: ``"panda"`` (7-DoF, fingers held at robosuite's initial opening) and ``"ur5e"`` (6-DoF).

Episode: the arm starts at its home pose plus uniform joint noise (``init_noise`` rad); the target is
uniform in the box ``home_ee + [target_low, target_high]`` (m, world frame; reachable from home) and, with
``orientation=True``, the target rotation is the home EE rotation turned by a uniformly random angle in
``[0, ori_range]`` (rad) about a uniformly random axis. Episodes end on the time limit only (Brax's
``EpisodeWrapper``; :data:`EPISODE_LENGTH` = 100 policy steps = 5 s at 20 Hz), or on a non-finite state.

Observation (float vector): arm joint positions (n) and velocities (n), EE position (3), target position
(3), target - EE (3), and with ``orientation=True`` the orientation error (3: axis-angle of
``R_target R_ee^T``, world frame).

Reward per step::

    r = -dist - ori_weight * angle + success_bonus * success
    success = dist < success_threshold (2 cm)  [and angle < ori_threshold (10 deg) with orientation]

Metrics: ``success`` (0/1 this step), ``distance`` (m), ``angle`` (rad; 0 without orientation).
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence, Union

import jax
import jax.numpy as jnp
import numpy as np

from mjx_ctrl import rotations
from mjx_ctrl.envs import base, robots

EPISODE_LENGTH = 100

_TARGET_BOX = {
    "panda": ((-0.15, -0.2, -0.05), (0.15, 0.2, 0.25)),
    "ur5e": ((-0.15, -0.15, -0.15), (0.15, 0.15, 0.15)),
}


class Reach(base.ControlledEnv):
    """Reach task (see the module docstring).

    Args:
      robot: ``"panda"`` or ``"ur5e"``.
      controller: arm controller name (default ``"OSC_POSE"``) or a built controller for this robot's arm.
      controller_kwargs: robosuite keyword arguments of a named controller.
      impedance: shortcut for ``controller_kwargs["impedance_mode"]`` (``"fixed"``, ``"variable"``,
        ``"variable_kp"``).
      orientation: also sample and reward a target orientation.
      target_low, target_high: target box (m) relative to the home EE position.
      ori_range: largest target rotation from the home orientation (rad).
      init_noise: uniform joint noise at reset (rad).
      success_threshold: m; ori_threshold: rad.
      substeps: physics substeps (2 ms) per env step (default 25: 20 Hz).
      impl, worlds, contacts_per_world, constraints_per_world, graph_mode, box_box: the physics backend and
        its options (:class:`~mjx_ctrl.envs.base.ControlledEnv`).
    """

    def __init__(
        self,
        robot: str = "panda",
        controller: Union[str, Any] = "OSC_POSE",
        controller_kwargs: Optional[Mapping[str, Any]] = None,
        impedance: Optional[str] = None,
        orientation: bool = False,
        target_low: Optional[Sequence[float]] = None,
        target_high: Optional[Sequence[float]] = None,
        ori_range: float = 0.5,
        init_noise: float = 0.05,
        success_threshold: float = 0.02,
        ori_threshold: float = float(np.deg2rad(10.0)),
        success_bonus: float = 1.0,
        ori_weight: float = 0.1,
        substeps: int = 25,
        impl: str = "jax",
        worlds: Optional[int] = None,
        contacts_per_world: Optional[int] = None,
        constraints_per_world: Optional[int] = None,
        graph_mode: Optional[str] = None,
        box_box: Optional[str] = None,
    ):
        self.robot = robots.get(robot)
        mj = self.robot.load()
        kw = dict(controller_kwargs or {})
        if impedance is not None:
            kw["impedance_mode"] = impedance
        arm = self.robot.arm(mj)
        super().__init__(mj, arm=arm, controller=controller, controller_kwargs=kw, substeps=substeps, impl=impl,
                         worlds=worlds, contacts_per_world=contacts_per_world,
                         constraints_per_world=constraints_per_world, graph_mode=graph_mode, box_box=box_box)
        self.arm = arm
        self.orientation = bool(orientation)
        lo, hi = _TARGET_BOX[robot]
        self.target_low = np.asarray(lo if target_low is None else target_low, np.float64)
        self.target_high = np.asarray(hi if target_high is None else target_high, np.float64)
        if self.target_low.shape != (3,) or self.target_high.shape != (3,) or np.any(self.target_low > self.target_high):
            raise ValueError("target_low/target_high: expected two 3-vectors with low <= high")
        self.ori_range = float(ori_range)
        self.init_noise = float(init_noise)
        self.success_threshold = float(success_threshold)
        self.ori_threshold = float(ori_threshold)
        self.success_bonus = float(success_bonus)
        self.ori_weight = float(ori_weight)
        self.home_qpos = robots.home_qpos(mj, self.robot)
        self.home_pos, self.home_rot = robots.site_pose_at(mj, self.home_qpos, self.robot.site)
        self._grip = self.robot.gripper(mj)

    # -- episode --------------------------------------------------------------------------------
    def sample_init(self, rng):
        """Home pose plus joint noise, and the task: ``target_pos`` (3,) world m[, ``target_rot`` (3, 3)]."""
        k_q, k_t, k_ax, k_ang = jax.random.split(rng, 4)
        n = self.arm.n
        q = jnp.asarray(self.home_qpos, jnp.float32)
        noise = jax.random.uniform(k_q, (n,), minval=-self.init_noise, maxval=self.init_noise)
        q = q.at[np.asarray(self.arm.qpos_idx)].add(noise)
        target = jnp.asarray(self.home_pos, jnp.float32) + jax.random.uniform(
            k_t, (3,), minval=jnp.asarray(self.target_low, jnp.float32), maxval=jnp.asarray(self.target_high, jnp.float32))
        task = {"target_pos": target}
        if self.orientation:
            axis = jax.random.normal(k_ax, (3,))
            axis = axis / jnp.maximum(jnp.linalg.norm(axis), 1e-6)
            ang = jax.random.uniform(k_ang, (), minval=0.0, maxval=self.ori_range)
            task["target_rot"] = rotations.axis_angle_to_mat(axis * ang) @ jnp.asarray(self.home_rot, jnp.float32)
        return q, jnp.zeros(self.mj_model.nv), task

    def init_data(self, d, task):
        """Panda: the finger servos hold the fingers at their initial opening."""
        if self._grip is not None:  # hold the fingers where they start (no gripper controller here)
            d = d.replace(ctrl=d.ctrl.at[np.asarray(self._grip.actuator_idx)].set(
                jnp.asarray(self.robot.gripper_init_qpos, d.ctrl.dtype)))
        return d

    # -- observation / reward -------------------------------------------------------------------
    def _errors(self, ps):
        d = ps.data
        p, r = self.site_pose(d, self.arm.site_id)
        dist = jnp.linalg.norm(ps.task["target_pos"] - p)
        if self.orientation:
            err = rotations.mat_to_axis_angle(ps.task["target_rot"] @ r.T)
            ang = jnp.linalg.norm(err)
        else:
            err, ang = None, jnp.zeros((), dist.dtype)
        return p, dist, err, ang

    def observe(self, ps):
        """(2n + 9,), or (2n + 12,) with ``orientation``: the layout in the module docstring."""
        d = ps.data
        p, _, err, _ = self._errors(ps)
        parts = [d.qpos[np.asarray(self.arm.qpos_idx)], d.qvel[np.asarray(self.arm.dof_idx)], p,
                 ps.task["target_pos"], ps.task["target_pos"] - p]
        if self.orientation:
            parts.append(err)
        return jnp.concatenate(parts)

    def evaluate(self, prev, new, action):
        """Reward, done (0: the time limit ends episodes) and metrics, as in the module docstring."""
        _, dist, _, ang = self._errors(new)
        success = dist < self.success_threshold
        if self.orientation:
            success = success & (ang < self.ori_threshold)
        success = success.astype(dist.dtype)
        reward = -dist - self.ori_weight * ang + self.success_bonus * success
        done = jnp.zeros((), dist.dtype)
        return reward, done, {"success": success, "distance": dist, "angle": ang}
