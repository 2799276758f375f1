"""IK_POSE: damped-least-squares differential IK feeding a joint impedance law.

robosuite 1.5.1's ``InverseKinematicsController`` computes a DLS joint target and then feeds that
*absolute* target into a *delta* joint-position controller, so with a zero action the goal is about
``2 q`` and the arm drifts to a singularity (bug F, issue #793). This controller keeps robosuite's
parameters and fixes that:

On ``set_goal`` (once per policy step), with the action ``[dpos(3) m, drot(3) rad axis-angle]`` in the
controller frame, ``dpos`` clipped to norm ``ik_pos_limit`` and ``drot`` to angle ``ik_ori_limit``:

* target pose = (current pose, or the previous target in "desired" mode) moved by ``dpos`` / rotated by
  ``drot`` about the controller axes;
* ``twist = [Kpos (p_t - p) / dt, Kori log(R_t Rᵀ) / dt]`` with ``dt = ik_integration_dt`` (0.1 s);
* ``dq = Jᵀ (J Jᵀ + λ² I)⁻¹ twist + (I - J⁺ J) Kn (q0 - q)``, scaled so that ``max|dq| <= ik_max_dq``;
* ``q_goal = clip(q + dq dt, joint range)``.

Every substep: ``τ = M (kp (q_goal - q) - kd q̇) + qfrc_bias`` (kp 100, kd = 2√kp = 20).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import base, rotations
from mjx_ctrl.controllers import opspace
from mjx_ctrl.linalg import mm, mv, tmv


class IKState(NamedTuple):
    """IK_POSE's state: the pose target, the joint goal it produced, gains and the base pose."""

    target_pos: jnp.ndarray  # (3,) controller frame (m)
    target_ori: jnp.ndarray  # (3, 3) controller frame
    goal_qpos: jnp.ndarray  # (n,) rad
    q0: jnp.ndarray  # (n,) nullspace posture (rad)
    kp: jnp.ndarray  # (n,) 1/s² (multiplied by M)
    kd: jnp.ndarray  # (n,) 1/s
    origin_pos: jnp.ndarray  # (3,) base frame origin in world (m)
    origin_ori: jnp.ndarray  # (3, 3) base frame rotation (base -> world)
    goal_update_mode: jnp.ndarray  # int32: 0 achieved, 1 desired


@dataclasses.dataclass(frozen=True)
class IK(base.Controller):
    """Differential-IK pose controller (see the module docstring). Build with :func:`mjx_ctrl.make` (``"IK_POSE"``).

    ``ik_pos_limit`` (m) / ``ik_ori_limit`` (rad) bound each delta, ``damping`` is the DLS λ,
    ``integration_dt`` s, ``max_dq`` rad/s, ``nullspace_gains`` (n,) 1/s.
    """

    kp: tuple[float, ...] = ()
    kd: tuple[float, ...] = ()
    ik_pos_limit: float = 0.02
    ik_ori_limit: float = 0.05
    damping: float = 0.05
    k_pos: float = 0.95
    k_ori: float = 0.95
    integration_dt: float = 0.1
    max_dq: float = 1.0
    nullspace_gains: tuple[float, ...] = ()
    input_ref_frame: str = "base"

    name = "IK_POSE"

    @property
    def control_limits(self):
        """``(low, high)``, each (6,): ±``ik_pos_limit`` (m) for the position delta, ±``ik_ori_limit`` (rad)."""
        lo = np.array([-self.ik_pos_limit] * 3 + [-self.ik_ori_limit] * 3)
        return lo, -lo

    def _origin(self, s: IKState, d) -> IKState:
        pose = arm_lib.base_pose(self.arm, d)
        return s if pose is None else s._replace(origin_pos=pose[0], origin_ori=pose[1])

    def _current(self, s: IKState, a: arm_lib.ArmState):
        if self.input_ref_frame == "base":
            rt = s.origin_ori.T
            return mv(rt, a.pos - s.origin_pos), mm(rt, a.rot)
        return a.pos, a.rot

    def init(self, m, d, goal_update_mode: str = "achieved") -> IKState:
        """State at the current configuration: target = current EE pose, joint goal and ``q0`` = current q."""
        a = arm_lib.read(self.arm, m, d)
        dt = a.q.dtype
        n = self.arm.n
        s = IKState(
            target_pos=a.pos,
            target_ori=a.rot,
            goal_qpos=a.q,
            q0=a.q,
            kp=jnp.asarray(self.kp, dt),
            kd=jnp.asarray(self.kd, dt),
            origin_pos=jnp.zeros(3, dt),
            origin_ori=jnp.eye(3, dtype=dt),
            goal_update_mode=jnp.asarray(base.goal_mode_id(goal_update_mode), jnp.int32),
        )
        del n
        return self.reset_goal(s, m, d, goal_update_mode)

    def reset_goal(self, s: IKState, m, d, goal_update_mode: str = "achieved") -> IKState:
        """Target := current EE pose (controller frame), joint goal := current q."""
        s = self._origin(s, d)
        a = arm_lib.read(self.arm, m, d)
        p, r = self._current(s, a)
        return s._replace(
            target_pos=p, target_ori=r, goal_qpos=a.q,
            goal_update_mode=jnp.asarray(base.goal_mode_id(goal_update_mode), jnp.int32),
        )

    def update_initial_joints(self, s: IKState, m, d, q0) -> IKState:
        """New nullspace posture ``q0`` (n,) rad; also resets the goal."""
        return self.reset_goal(s._replace(q0=jnp.asarray(q0, s.q0.dtype)), m, d)

    def set_goal(self, s: IKState, m, d, action) -> IKState:
        """``action`` (6,) ``[dpos (m), drot (rad, axis-angle)]`` in the controller frame -> new joint goal
        (see the module docstring). A non-finite action, or a non-finite IK solution, is ignored."""
        action = self._check(action)
        ok = base.all_finite(action)
        action = jnp.where(jnp.isfinite(action), action, 0.0).astype(s.kp.dtype)
        s0 = s = self._origin(s, d)
        a = arm_lib.read(self.arm, m, d)
        dpos = _clip_norm(action[:3], self.ik_pos_limit)
        drot = _clip_norm(action[3:6], self.ik_ori_limit)
        cur_p, cur_r = self._current(s, a)
        desired = s.goal_update_mode == 1
        tp = jnp.where(desired, s.target_pos, cur_p) + dpos
        tr = mm(rotations.axis_angle_to_mat(drot), jnp.where(desired, s.target_ori, cur_r))
        if self.input_ref_frame == "base":
            tp_w, tr_w = s.origin_pos + mv(s.origin_ori, tp), mm(s.origin_ori, tr)
        else:
            tp_w, tr_w = tp, tr
        twist = jnp.concatenate(
            [
                self.k_pos * (tp_w - a.pos) / self.integration_dt,
                self.k_ori * rotations.mat_to_axis_angle(mm(tr_w, a.rot.T)) / self.integration_dt,
            ]
        )
        J = a.J_full
        dq = tmv(J, opspace.damped_solve(J, self.damping, twist))
        v = jnp.asarray(self.nullspace_gains, J.dtype) * (s.q0 - a.q)
        dq = dq + v - opspace.row_space_projection(J, v, opspace.default_rtol(J.dtype))  # (I - J⁺J) v
        mx = jnp.max(jnp.abs(dq))
        dq = dq * jnp.where(mx > self.max_dq, self.max_dq / jnp.where(mx > 0, mx, 1.0), 1.0)
        goal = jnp.clip(a.q + dq * self.integration_dt, jnp.asarray(self.arm.joint_min), jnp.asarray(self.arm.joint_max))
        s = s._replace(target_pos=tp, target_ori=tr, goal_qpos=goal)
        return base.select(ok & base.all_finite(goal), s, s0)

    def torque(self, s: IKState, m, d):
        """Joint torques (n,) N·m towards ``goal_qpos`` (plus ``qfrc_bias``), before the ctrlrange clip."""
        a = arm_lib.read(self.arm, m, d)
        tau = mv(a.M, s.kp * (s.goal_qpos - a.q) + s.kd * (-a.qd)) + self._compensation(a)
        return base.finite_torque(tau, self._compensation(a)), s


def _clip_norm(v, limit):
    n, _ = rotations._safe_norm(v)
    return v * jnp.where(n > limit, limit / jnp.where(n > 0, n, 1.0), 1.0)


def make(arm: arm_lib.Arm, **kw):
    """IK_POSE from robosuite's keyword arguments; returns ``(controller, unused kwargs)``."""
    if arm.site_id < 0:
        raise ValueError("site: IK_POSE needs an end-effector site")
    n = arm.n
    kp = base.nums2array(kw.pop("kp", 100), n, "kp")
    base.check_nonneg(kp, "kp")
    kd = kw.pop("kd", None)
    kd = 2 * np.sqrt(kp) if kd is None else base.nums2array(kd, n, "kd")
    base.check_nonneg(kd, "kd")
    kw.pop("kv", None)  # robosuite accepts and ignores it
    vals = {}
    for key, default in (
        ("ik_pos_limit", 0.02), ("ik_ori_limit", 0.05), ("ik_pseudo_inverse_damping", 0.05),
        ("ik_integration_dt", 0.1), ("ik_max_dq", 1.0),
    ):
        v = kw.pop(key, default)
        v = default if v is None else float(v)
        if not v > 0:
            raise ValueError(f"{key}: must be > 0, got {v}")
        vals[key] = v
    gains_default = [10.0] * min(4, n) + [5.0] * max(0, n - 4)
    kn = base.nums2array(kw.pop("nullspace_gains", gains_default), n, "nullspace_gains")
    base.check_nonneg(kn, "nullspace_gains")
    frame = kw.pop("input_ref_frame", "base")
    base.check_choice(frame, ("base", "world"), "input_ref_frame")
    for ignored in ("input_max", "input_min", "output_max", "output_min", "interpolation", "ramp_ratio",
                    "policy_freq", "converge_steps", "robot_name", "bullet_server_id", "load_urdf",
                    "eef_rot_offset", "control_delta", "input_type"):
        kw.pop(ignored, None)
    lim = np.array([vals["ik_pos_limit"]] * 3 + [vals["ik_ori_limit"]] * 3)
    ctrl = IK(
        arm=arm,
        input_min=base.as_tuple(-lim),
        input_max=base.as_tuple(lim),
        output_min=base.as_tuple(-lim),
        output_max=base.as_tuple(lim),
        use_torque_compensation=bool(kw.pop("use_torque_compensation", True)),
        kp=base.as_tuple(kp),
        kd=base.as_tuple(kd),
        ik_pos_limit=vals["ik_pos_limit"],
        ik_ori_limit=vals["ik_ori_limit"],
        damping=vals["ik_pseudo_inverse_damping"],
        integration_dt=vals["ik_integration_dt"],
        max_dq=vals["ik_max_dq"],
        nullspace_gains=base.as_tuple(kn),
        input_ref_frame=frame,
    )
    return ctrl, kw
