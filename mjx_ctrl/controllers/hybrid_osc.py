"""OSC_HYBRID: hybrid force/motion operational-space control (Khatib's unified formulation) as pure functions.

Robosuite's OSC_POSE plus what Isaac Lab's OSC adds: a wrench target, per-axis motion/force selection, open-
or closed-loop force control on a measured contact wrench, a task frame, decoupling and nullspace choices
and a body offset. With the defaults (every axis in motion, zero wrench, block decoupling, nullspace to the
initial joints, no offset) the torques are OSC_POSE's (``input_ref_frame`` base or world, a base whose axes
are the world's; gains act on the task-frame axes, OSC_POSE's on the world axes).

Torque law (every substep). ``F`` = task frame (pose ``p_F, R_F`` in the world, moving with its body),
``R̄ = blockdiag(R_F, R_F)``, ``S_f = diag(force_axes)`` (1 = force, 0 = motion), ``S_m = I - S_f``, all
gains, targets and selections on the axes of ``F``::

    e   = R̄ᵀ [x_d - x, orientation_error(R_d, R)]          (pose error; x, R, v, ω at the control point)
    ė   = -R̄ᵀ [v - v_F(x), ω - ω_F]                           (velocity relative to the frame)
    a   = R̄ (S_m (kp e + kd ė) + S_f force_kd ė)              (task acceleration, m/s², rad/s²)
    F_c = R̄ S_f (w_d + force_kp (w_d - w_m) + force_ki ∫(w_d - w_m) dt)     (N, N·m)
    W   = Λ a + F_c      (Λ full, block = [Λ_pos, Λ_ori] (robosuite's uncouple_pos_ori), or I for "none")
    τ   = Jᵀ W + qfrc_bias + Nᵀ M (k_n (q_n - q) - d_n q̇),   Nᵀ M u = M u - Jᵀ Λ_full J u

Where the selection sits, and why: ``S_m`` acts on the *acceleration* command, before ``Λ``, and the force
command ``F_c`` is already a force, added after ``Λ``. Then, in free space, the arm's task acceleration is
``Λ⁻¹ W = S_m a + Λ⁻¹ F_c``: the motion command accelerates the motion axes only, and against a rigid
frictionless constraint along a force axis the contact force equals ``w_d`` whatever the motion command
(Khatib 1987: dynamic decoupling of force and motion; with block or no decoupling this holds only up to the
neglected coupling). Selecting after ``Λ`` (``S_m Λ a``) would let the motion command's coupling terms push
on the force axes, so the force would depend on the motion.

Force axes: ``w_d`` (the action's wrench, robot on environment) is fed forward (open loop); with
``force_control="closed_loop"`` the measured wrench ``w_m`` (:func:`mjx_ctrl.wrench.ee_wrench`: the wrench
the end-effector exerts on the environment, at the control point, task axes) closes a PI loop; the integral
(N·s) is clipped to ``±force_integral_limit``. ``force_kd`` (1/s, through ``Λ``) damps the motion along
force axes (approach and contact loss), 0 by default. Wrench entries on motion axes are unused.

Actions ``[gains, pose(6), wrench(6)]``: ``gains`` as OSC_POSE (none for ``fixed``, ``kp(6)`` for
``variable_kp``, ``damping_ratio(6), kp(6)`` for ``variable``); ``pose`` delta (clipped to
``input_min/max``, scaled to ``output_min/max``: m, rad axis-angle about the task axes) or absolute
(position m, axis-angle rad, in the task frame); ``wrench`` absolute, task axes, N and N·m about the
control point, clipped to ``wrench_limits``. A non-finite action is ignored (goal, gains and wrench stay).

``interpolation="linear"`` ramps the targets over ``total_steps = ceil(ramp_ratio · controller_freq /
policy_freq)`` substeps (robosuite's ramp length): position and wrench by equal fractions, orientation by
slerp, each from the value commanded last (robosuite's interpolator restarts from its previous goal, a quirk
kept only for OSC_POSE parity). Ramping the wrench softens the step of a new force target at contact.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple, Optional

import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import base, compat, interpolators, rotations, wrench
from mjx_ctrl.controllers import opspace, osc
from mjx_ctrl.linalg import mm, mv, tmv

NAME = "OSC_HYBRID"
DECOUPLINGS = ("full", "block", "none")
NULLSPACES = ("initial", "posture", "center", "none")
FORCE_CONTROLS = ("open_loop", "closed_loop")


class HybridOSCState(NamedTuple):
    """OSC_HYBRID's state (task-frame quantities unless said otherwise)."""

    goal_pos: jnp.ndarray  # (3,) goal position of the control point, task frame (m)
    goal_ori: jnp.ndarray  # (3, 3) goal orientation, task frame
    wrench: jnp.ndarray  # (6,) wrench target, robot on environment: N, N·m about the control point
    force_axes: jnp.ndarray  # (6,) diagonal of S_f: 1 force-controlled, 0 motion-controlled
    kp: jnp.ndarray  # (6,) motion stiffness (1/s² with decoupling; N/m, N·m/rad with "none")
    kd: jnp.ndarray  # (6,) motion damping (1/s; N·s/m, N·m·s/rad with "none")
    force_kp: jnp.ndarray  # (6,) proportional force gain (dimensionless)
    force_ki: jnp.ndarray  # (6,) integral force gain (1/s)
    force_kd: jnp.ndarray  # (6,) velocity damping on force axes (as kd)
    force_integral: jnp.ndarray  # (6,) ∫ S_f (w_d - w_m) dt (N·s, N·m·s)
    q0: jnp.ndarray  # (n,) nullspace posture target (rad)
    nullspace_kp: jnp.ndarray  # () 1/s²
    nullspace_kd: jnp.ndarray  # () 1/s
    frame_pos: jnp.ndarray  # (3,) task frame origin in the world (m), refreshed on every call
    frame_ori: jnp.ndarray  # (3, 3) task frame rotation (task -> world)
    goal_update_mode: jnp.ndarray  # int32: 0 achieved, 1 desired
    interp_pos: interpolators.InterpState  # (3,) goal position ramp, task frame (m)
    interp_ori: interpolators.InterpState  # (4,) goal orientation ramp, task frame quaternion (w, x, y, z)
    interp_wrench: interpolators.InterpState  # (6,) wrench target ramp, task axes (N, N·m)


@dataclasses.dataclass(frozen=True)
class TaskFrame:
    """Static task frame: ``kind`` "world", "base" (the arm's base site, or the state's pose without one),
    "site" or "body" (``obj_id``, on body ``body_id``; ``moves``: some dof or mocap between it and the world)."""

    kind: str = "base"
    obj_id: int = -1
    body_id: int = -1
    moves: bool = False


@dataclasses.dataclass(frozen=True)
class HybridOSC(base.Controller):
    """Hybrid force/motion OSC. Build with :func:`mjx_ctrl.make` (``"OSC_HYBRID"``); module doc for the law."""

    kp: tuple[float, ...] = (150.0,) * 6
    damping_ratio: tuple[float, ...] = (1.0,) * 6
    impedance_mode: str = "fixed"
    kp_min: tuple[float, ...] = (0.0,) * 6
    kp_max: tuple[float, ...] = (300.0,) * 6
    damping_ratio_min: tuple[float, ...] = (0.0,) * 6
    damping_ratio_max: tuple[float, ...] = (100.0,) * 6
    position_limits: Optional[tuple[tuple[float, ...], tuple[float, ...]]] = None
    orientation_limits: Optional[tuple[tuple[float, ...], tuple[float, ...]]] = None
    input_type: str = "delta"
    task_frame: TaskFrame = TaskFrame()
    force_axes: tuple[float, ...] = (0.0,) * 6
    wrench_min: tuple[float, ...] = (-50.0,) * 3 + (-5.0,) * 3
    wrench_max: tuple[float, ...] = (50.0,) * 3 + (5.0,) * 3
    force_control: str = "open_loop"
    force_kp: tuple[float, ...] = (0.0,) * 6
    force_ki: tuple[float, ...] = (0.0,) * 6
    force_kd: tuple[float, ...] = (0.0,) * 6
    force_integral_limit: tuple[float, ...] = (10.0,) * 3 + (1.0,) * 3
    force_source: Optional[wrench.WrenchSource] = None
    decoupling: str = "block"
    nullspace: str = "initial"
    nullspace_posture: Optional[tuple[float, ...]] = None
    nullspace_kp: float = 10.0
    nullspace_damping_ratio: float = 1.0
    body_offset: Optional[tuple[float, ...]] = None  # (7,) [pos (3) m, quat (w, x, y, z)] in the EE site frame
    interpolation: Optional[str] = None  # None or "linear" (position, slerp orientation, wrench)
    ramp_ratio: float = 0.2
    policy_freq: float = 20.0
    pinv_rtol: Optional[float] = None
    pinv_method: str = "qr"
    quirks: compat.Quirks = compat.ROBOSUITE

    name = NAME

    # OSC_POSE's goal clipping (the same fields): position box, then extrinsic-xyz Euler box.
    _limit_pos = osc.OSC._limit_pos
    _limit_ori = osc.OSC._limit_ori

    @property
    def control_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)``, each (action_dim,): gain limits (as OSC_POSE), pose input range (6), wrench limits (6)."""
        lo = [np.asarray(self.input_min), np.asarray(self.wrench_min)]
        hi = [np.asarray(self.input_max), np.asarray(self.wrench_max)]
        if self.impedance_mode == "variable":
            lo, hi = [np.asarray(self.damping_ratio_min), np.asarray(self.kp_min)] + lo, \
                     [np.asarray(self.damping_ratio_max), np.asarray(self.kp_max)] + hi
        elif self.impedance_mode == "variable_kp":
            lo, hi = [np.asarray(self.kp_min)] + lo, [np.asarray(self.kp_max)] + hi
        return np.concatenate(lo), np.concatenate(hi)

    @property
    def total_steps(self) -> float:
        """Substeps of a goal ramp: ``ceil(ramp_ratio * controller_freq / policy_freq)`` (as robosuite's)."""
        return interpolators.total_steps(self.ramp_ratio, 1.0 / self.arm.timestep, self.policy_freq)

    @property
    def _n_gains(self) -> int:
        return {"fixed": 0, "variable_kp": 6, "variable": 12}[self.impedance_mode]

    # -- frames and the control point -------------------------------------------------------------
    def frame_pose(self, s: HybridOSCState, d) -> tuple[jnp.ndarray, jnp.ndarray]:
        """World pose ``(p_F (3,), R_F (3, 3))`` of the task frame."""
        f = self.task_frame
        if f.kind == "site":
            return d.site_xpos[f.obj_id], d.site_xmat[f.obj_id].reshape(3, 3)
        if f.kind == "body":
            return d.xpos[f.obj_id], d.xmat[f.obj_id].reshape(3, 3)
        if f.kind == "base":
            pose = arm_lib.base_pose(self.arm, d)
            if pose is not None:
                return pose
        return s.frame_pos, s.frame_ori

    def _refresh(self, s: HybridOSCState, d) -> HybridOSCState:
        p, r = self.frame_pose(s, d)
        return s._replace(frame_pos=p, frame_ori=r)

    def _frame_velocity(self, m, d, point) -> tuple[jnp.ndarray, jnp.ndarray]:
        """World velocity of the frame-fixed point at ``point`` (3,) and the frame's angular velocity."""
        f = self.task_frame
        z = jnp.zeros(3, d.qvel.dtype)
        if f.kind == "base":
            if self.arm.base_site_id < 0 or not self.arm.base_moves:
                return z, z
            body = self.arm.base_body
        elif f.kind in ("site", "body") and f.moves:
            body = f.body_id
        else:
            return z, z
        jp, jr = mjx.jac(m, d, point, body)
        return mv(jp.T, d.qvel), mv(jr.T, d.qvel)

    def control_point(self, m, d) -> arm_lib.ArmState:
        """:func:`mjx_ctrl.arm.read` with the body offset applied: pose, velocity and Jacobians of the point
        ``r`` (and frame ``R_off``) fixed in the EE site frame (``x' = x + R r``, ``R' = R R_off``,
        ``v' = v + ω × R r``, ``J_pos' = J_pos - [R r]× J_ori``)."""
        a = arm_lib.read(self.arm, m, d)
        if self.body_offset is None:
            return a
        off = jnp.asarray(self.body_offset[:3], a.pos.dtype)
        r = mv(a.rot, off)
        rot = mm(a.rot, rotations.quat_to_mat(jnp.asarray(self.body_offset[3:], a.pos.dtype)))
        return a._replace(pos=a.pos + r, rot=rot, vel=a.vel + jnp.cross(a.omega, r),
                          J_pos=a.J_pos - mm(rotations.skew(r), a.J_ori))

    def _to_task(self, s: HybridOSCState, v: jnp.ndarray) -> jnp.ndarray:
        """(6,) world -> task axes."""
        if self.task_frame.kind == "world":
            return v
        rt = s.frame_ori.T
        return jnp.concatenate([mv(rt, v[:3]), mv(rt, v[3:])])

    def _to_world(self, s: HybridOSCState, v: jnp.ndarray) -> jnp.ndarray:
        """(6,) task -> world axes."""
        if self.task_frame.kind == "world":
            return v
        return jnp.concatenate([mv(s.frame_ori, v[:3]), mv(s.frame_ori, v[3:])])

    def current_pose(self, s: HybridOSCState, a: arm_lib.ArmState) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Control-point pose in the task frame: position (3,) m, rotation (3, 3)."""
        if self.task_frame.kind == "world":
            return a.pos, a.rot
        rt = s.frame_ori.T
        return mv(rt, a.pos) + (-mv(rt, s.frame_pos)), mm(rt, a.rot)

    def goal_world(self, s: HybridOSCState) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Goal pose in the world: position (3,) m, rotation (3, 3)."""
        if self.task_frame.kind == "world":
            return s.goal_pos, s.goal_ori
        return s.frame_pos + mv(s.frame_ori, s.goal_pos), mm(s.frame_ori, s.goal_ori)

    # -- state ------------------------------------------------------------------------------------
    def init(self, m, d, kp=None, damping_ratio=None, q0=None, goal_update_mode: str = "achieved",
             nullspace_kp=None, nullspace_damping_ratio=None, force_axes=None, force_kp=None, force_ki=None,
             force_kd=None, frame_pos=None, frame_ori=None) -> HybridOSCState:
        """State at the current arm configuration, goal = current control-point pose, zero wrench target.

        Every keyword overrides the configured value and may be traced (per-arm under vmap, differentiable):
        ``kp``, ``damping_ratio``, ``force_axes``, ``force_kp/ki/kd`` (6,); ``nullspace_kp``,
        ``nullspace_damping_ratio`` (); ``q0`` (n,) the nullspace target (default: the configured choice);
        ``frame_pos`` (3,) / ``frame_ori`` (3, 3): the task frame pose for ``task_frame="base"`` without a
        base site.
        """
        dt = d.qpos.dtype
        a = self.control_point(m, d)

        def vec(x, default, k=6):
            return jnp.broadcast_to(jnp.asarray(default if x is None else x, dt), (k,))

        kp = vec(kp, self.kp)
        dr = vec(damping_ratio, self.damping_ratio)
        nkp = jnp.asarray(self.nullspace_kp if nullspace_kp is None else nullspace_kp, dt)
        ndr = jnp.asarray(self.nullspace_damping_ratio if nullspace_damping_ratio is None else nullspace_damping_ratio, dt)
        if q0 is None:
            if self.nullspace == "posture":
                q0 = jnp.asarray(self.nullspace_posture, dt)
            elif self.nullspace == "center":
                q0 = jnp.asarray(0.5 * (np.asarray(self.arm.joint_min) + np.asarray(self.arm.joint_max)), dt)
            else:
                q0 = a.q
        s = HybridOSCState(
            goal_pos=jnp.zeros(3, dt), goal_ori=jnp.eye(3, dtype=dt), wrench=jnp.zeros(6, dt),
            force_axes=vec(force_axes, self.force_axes), kp=kp, kd=base.critical_damping(kp, dr),
            force_kp=vec(force_kp, self.force_kp), force_ki=vec(force_ki, self.force_ki),
            force_kd=vec(force_kd, self.force_kd), force_integral=jnp.zeros(6, dt),
            q0=jnp.asarray(q0, dt), nullspace_kp=nkp, nullspace_kd=base.critical_damping(nkp, ndr),
            frame_pos=jnp.zeros(3, dt) if frame_pos is None else jnp.asarray(frame_pos, dt),
            frame_ori=jnp.eye(3, dtype=dt) if frame_ori is None else jnp.asarray(frame_ori, dt).reshape(3, 3),
            goal_update_mode=jnp.asarray(base.goal_mode_id(goal_update_mode), jnp.int32),
            interp_pos=interpolators.init(jnp.zeros(3, dt)),
            interp_ori=interpolators.init(jnp.asarray([1.0, 0.0, 0.0, 0.0], dt)),
            interp_wrench=interpolators.init(jnp.zeros(6, dt)),
        )
        return self.reset_goal(s, m, d, goal_update_mode)

    def reset_goal(self, s: HybridOSCState, m, d, goal_update_mode: str = "achieved") -> HybridOSCState:
        """Goal := the current control-point pose (task frame), force integral := 0; the ramps (with
        ``interpolation``) stop there: pose at the goal, wrench at the current target."""
        s = self._refresh(s, d)
        gp, go = self.current_pose(s, self.control_point(m, d))
        return s._replace(goal_pos=gp, goal_ori=go, force_integral=jnp.zeros_like(s.force_integral),
                          goal_update_mode=jnp.asarray(base.goal_mode_id(goal_update_mode), jnp.int32),
                          interp_pos=interpolators.init(gp), interp_ori=interpolators.init(rotations.mat_to_quat(go)),
                          interp_wrench=interpolators.init(s.wrench))

    def set_force_axes(self, s: HybridOSCState, force_axes) -> HybridOSCState:
        """New selection (6,) (1 force, 0 motion, task axes); the force integral restarts on the axes that
        change (jit/vmap-safe: call it every policy step)."""
        fa = jnp.broadcast_to(jnp.asarray(force_axes, s.force_axes.dtype), (6,))
        return s._replace(force_axes=fa, force_integral=jnp.where(fa == s.force_axes, s.force_integral, 0.0))

    def update_frame(self, s: HybridOSCState, frame_pos, frame_ori) -> HybridOSCState:
        """Task frame pose for ``task_frame="base"`` on an arm without a base site (elsewhere refreshed)."""
        return s._replace(frame_pos=jnp.asarray(frame_pos), frame_ori=jnp.asarray(frame_ori).reshape(3, 3))

    def set_goal(self, s: HybridOSCState, m, d, action) -> HybridOSCState:
        """Applies one policy action (action_dim,) (layout: module doc); a non-finite action is ignored."""
        action = self._check(action)
        ok = base.all_finite(action)
        dt = s.goal_pos.dtype
        action = jnp.where(jnp.isfinite(action), action, 0.0).astype(dt)
        s0 = s = self._refresh(s, d)
        a = self.control_point(m, d)
        g = self._n_gains
        if self.impedance_mode == "variable":
            kp = jnp.clip(action[6:12], jnp.asarray(self.kp_min), jnp.asarray(self.kp_max))
            dr = jnp.clip(action[:6], jnp.asarray(self.damping_ratio_min), jnp.asarray(self.damping_ratio_max))
            s = s._replace(kp=kp, kd=base.critical_damping(kp, dr))
        elif self.impedance_mode == "variable_kp":
            kp = jnp.clip(action[:6], jnp.asarray(self.kp_min), jnp.asarray(self.kp_max))
            s = s._replace(kp=kp, kd=base.critical_damping(kp))
        pose, w = action[g:g + 6], action[g + 6:]
        if self.input_type == "delta":
            scaled = self.scale_action(pose)
            cur_p, cur_r = self.current_pose(s, a)
            desired = s.goal_update_mode == 1
            goal_pos = self._limit_pos(jnp.where(desired, s.goal_pos + scaled[:3], cur_p + scaled[:3]))
            r_err = compat.delta_rotation(scaled[3:], self.quirks)
            goal_ori = self._limit_ori(mm(r_err, jnp.where(desired, s.goal_ori, cur_r)))
        else:
            goal_pos = self._limit_pos(pose[:3])
            goal_ori = self._limit_ori(rotations.axis_angle_to_mat(pose[3:]))
        w = jnp.clip(w, jnp.asarray(self.wrench_min, dt), jnp.asarray(self.wrench_max, dt))
        s = s._replace(goal_pos=goal_pos, goal_ori=goal_ori, wrench=w)
        if self.interpolation is not None:  # each ramp starts from the value commanded last
            s = s._replace(interp_pos=interpolators.set_goal(s.interp_pos, goal_pos, "corrected"),
                           interp_ori=interpolators.set_goal(s.interp_ori, rotations.mat_to_quat(goal_ori), "corrected"),
                           interp_wrench=interpolators.set_goal(s.interp_wrench, w, "corrected"))
        return base.select(ok, s, s0)

    def _targets(self, s: HybridOSCState) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray, HybridOSCState]:
        """This substep's ``(goal position (3,), goal rotation (3, 3), wrench (6,))`` in the task frame: the
        goal itself, or with ``interpolation`` the ramps' next values (the state advanced)."""
        if self.interpolation is None:
            return s.goal_pos, s.goal_ori, s.wrench, s
        total = self.total_steps
        p, ip = interpolators.linear(s.interp_pos, total, "corrected")
        q, io = interpolators.slerp(s.interp_ori, total)
        w, iw = interpolators.linear(s.interp_wrench, total, "corrected")
        return p, rotations.quat_to_mat(q), w, s._replace(interp_pos=ip, interp_ori=io, interp_wrench=iw)

    # -- the torque ---------------------------------------------------------------------------------
    def measured_wrench(self, s: HybridOSCState, m, d, a: Optional[arm_lib.ArmState] = None) -> jnp.ndarray:
        """(6,) the wrench the end-effector exerts on the environment, task axes, about the control point
        (zeros without a force source)."""
        if self.force_source is None:
            return jnp.zeros(6, d.qpos.dtype)
        a = self.control_point(m, d) if a is None else a
        return self._to_task(s, wrench.ee_wrench(self.force_source, m, d, a.pos))

    def torque(self, s: HybridOSCState, m, d) -> tuple[jnp.ndarray, HybridOSCState]:
        """Joint torques (n,) N·m, before the ctrlrange clip, and the advanced state (force integral)."""
        s = self._refresh(s, d)
        a = self.control_point(m, d)
        goal_pos, goal_ori, w_d, s = self._targets(s)
        x_d, r_d = self.goal_world(s._replace(goal_pos=goal_pos, goal_ori=goal_ori))
        v_f, w_f = self._frame_velocity(m, d, a.pos)
        e = self._to_task(s, jnp.concatenate([x_d - a.pos, rotations.orientation_error(r_d, a.rot)]))
        edot = self._to_task(s, -jnp.concatenate([a.vel - v_f, a.omega - w_f]))
        sf = s.force_axes
        sm = 1.0 - sf
        acc = self._to_world(s, sm * (s.kp * e + s.kd * edot) + sf * (s.force_kd * edot))
        if self.force_control == "closed_loop":
            err = w_d - self.measured_wrench(s, m, d, a)
            lim = jnp.asarray(self.force_integral_limit, w_d.dtype)
            integral = jnp.clip(s.force_integral + sf * err * self.arm.timestep, -lim, lim)
            s = s._replace(force_integral=integral)
            f_cmd = sf * (w_d + s.force_kp * err + s.force_ki * integral)
        else:
            f_cmd = sf * w_d
        f_cmd = self._to_world(s, f_cmd)
        need_ts = self.decoupling != "none" or self.nullspace != "none"
        ts = opspace.factor(a.M, a.J_full, self.rtol(a.M.dtype), self.pinv_method) if need_ts else None
        if self.decoupling == "none":
            w = acc + f_cmd
        else:
            w = opspace.wrench(ts, acc[:3], acc[3:], self.decoupling == "block") + f_cmd
        if self.nullspace == "none":
            tau = tmv(a.J_full, w)
        else:
            u = s.nullspace_kp * (s.q0 - a.q) - s.nullspace_kd * a.qd
            tau = tmv(ts.J, w - ts.lam(mv(ts.J, u), "full")) + mv(a.M, u)
        comp = self._compensation(a)
        return base.finite_torque(tau + comp, comp), s

    def rtol(self, dtype) -> float:
        """The pseudo-inverse tolerance for ``dtype``: ``pinv_rtol`` or :func:`opspace.default_rtol`."""
        return self.pinv_rtol if self.pinv_rtol is not None else opspace.default_rtol(dtype, self.pinv_method)


# -- building -------------------------------------------------------------------------------------------
def _resolve_frame(value, arm: arm_lib.Arm, model) -> TaskFrame:
    if value in ("world", "base"):
        return TaskFrame(kind=value)
    if not isinstance(value, str) or ":" not in value or value.split(":", 1)[0] not in ("site", "body"):
        raise ValueError(f"task_frame: expected 'world', 'base', 'site:NAME' or 'body:NAME', got {value!r}")
    kind, name = value.split(":", 1)
    if not isinstance(model, mujoco.MjModel):
        raise ValueError(f"model: task_frame {value!r} needs the mujoco.MjModel (pass model=...)")
    obj = mujoco.mjtObj.mjOBJ_SITE if kind == "site" else mujoco.mjtObj.mjOBJ_BODY
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise ValueError(f"task_frame: no {kind} named {name!r} in the model")
    b = body = int(model.site_bodyid[i]) if kind == "site" else int(i)
    moves = False
    while b > 0:
        if model.body_dofnum[b] > 0 or model.body_mocapid[b] >= 0:
            moves = True
        b = int(model.body_parentid[b])
    return TaskFrame(kind=kind, obj_id=int(i), body_id=body, moves=moves)


def _selection(value) -> np.ndarray:
    v = base.nums2array(value, 6, "force_axes")
    if not np.all((v == 0) | (v == 1)):
        raise ValueError(f"force_axes: expected 6 values, each 0 (motion) or 1 (force), got {v.tolist()}")
    return v


def make(arm: arm_lib.Arm, model: Optional[mujoco.MjModel] = None, **kw):
    """Builds an OSC_HYBRID from robosuite-style keywords (OSC_POSE's, plus the options below); returns
    ``(controller, unused kwargs)``. ``model``: the ``mujoco.MjModel``, needed for named task frames and for
    closed-loop force control (the force source's site and sensors).

    New keywords (defaults in brackets; all off unless asked): ``task_frame`` [``input_ref_frame``, i.e.
    "base"]: "base" | "world" | "site:NAME" | "body:NAME"; ``force_axes`` [0]*6; ``wrench_limits``
    [(-50, -50, -50, -5, -5, -5), (50, 50, 50, 5, 5, 5)] (N, N·m); ``force_control`` ["open_loop"] |
    "closed_loop"; ``force_kp``, ``force_ki`` [0]; ``force_kd`` [0]; ``force_integral_limit``
    [(10,)*3 + (1,)*3] N·s; ``force_source`` ["contact"] | "sensor"; ``force_site``
    ["gripper0_right_ft_frame"], ``force_sensor`` / ``torque_sensor`` [the sensors on it];
    ``decoupling`` ["block" = robosuite's ``uncouple_pos_ori=True``] | "full" | "none";
    ``nullspace`` ["initial"] | "posture" | "center" | "none"; ``nullspace_posture`` (n,);
    ``nullspace_kp`` [10]; ``nullspace_damping_ratio`` [1]; ``body_offset`` [None]: 3 (m) or 7 values
    (pos, quat w x y z) in the EE site frame; ``interpolation`` [None] | "linear" with ``ramp_ratio`` [0.2]
    and ``policy_freq`` [20] Hz (module doc).

    Raises:
      ValueError: naming the field of an invalid value or combination.
    """
    if arm.site_id < 0:
        raise ValueError(f"site: {NAME} needs an end-effector site")
    interpolation, ramp_ratio, policy_freq = osc.interpolation_fields(kw)
    impedance_mode = kw.pop("impedance_mode", "fixed")
    base.check_choice(impedance_mode, base.IMPEDANCE_MODES, "impedance_mode")
    input_type = kw.pop("input_type", "delta")
    base.check_choice(input_type, base.INPUT_TYPES, "input_type")
    ref = kw.pop("input_ref_frame", None)
    if ref is not None:
        base.check_choice(ref, ("base", "world"), "input_ref_frame")
    frame_value = kw.pop("task_frame", None)
    if frame_value is None:
        frame_value = ref or "base"
    elif ref is not None and ref != frame_value:
        raise ValueError(f"input_ref_frame: {ref!r} contradicts task_frame {frame_value!r} (give one of them)")
    frame = _resolve_frame(frame_value, arm, model)
    fields = osc.pose_command_fields(kw, 6, impedance_mode)
    force_axes = _selection(kw.pop("force_axes", 0))
    w_lo, w_hi = base.limits(kw.pop("wrench_limits", ((-50.0,) * 3 + (-5.0,) * 3, (50.0,) * 3 + (5.0,) * 3)), 6,
                             "wrench_limits")
    if not (np.all(np.isfinite(w_lo)) and np.all(np.isfinite(w_hi))):
        raise ValueError("wrench_limits: must be finite")
    force_control = kw.pop("force_control", "open_loop")
    base.check_choice(force_control, FORCE_CONTROLS, "force_control")
    fkp = base.nums2array(kw.pop("force_kp", 0), 6, "force_kp")
    fki = base.nums2array(kw.pop("force_ki", 0), 6, "force_ki")
    fkd = base.nums2array(kw.pop("force_kd", 0), 6, "force_kd")
    flim = base.nums2array(kw.pop("force_integral_limit", (10.0,) * 3 + (1.0,) * 3), 6, "force_integral_limit")
    for v, f in ((fkp, "force_kp"), (fki, "force_ki"), (fkd, "force_kd"), (flim, "force_integral_limit")):
        base.check_nonneg(v, f)
    src_kind = kw.pop("force_source", "contact")
    base.check_choice(src_kind, wrench.SOURCES, "force_source")
    fsite = kw.pop("force_site", wrench.DEFAULT_SITE)
    fsens, tsens = kw.pop("force_sensor", None), kw.pop("torque_sensor", None)
    source = None
    if force_control == "closed_loop":
        if not (np.any(fkp > 0) or np.any(fki > 0)):
            raise ValueError("force_kp/force_ki: closed_loop force control needs a positive force_kp or force_ki")
        if not isinstance(model, mujoco.MjModel):
            raise ValueError("model: closed_loop force control needs the mujoco.MjModel (pass model=...)")
        source = wrench.WrenchSource.from_model(model, src_kind, fsite, fsens, tsens)
    elif np.any(fkp > 0) or np.any(fki > 0):
        raise ValueError("force_kp/force_ki: feedback gains need force_control='closed_loop'")
    decoupling = kw.pop("decoupling", None)
    uncouple = kw.pop("uncouple_pos_ori", None)
    if decoupling is None:
        decoupling = "full" if uncouple is False else "block"
    base.check_choice(decoupling, DECOUPLINGS, "decoupling")
    if uncouple is not None and decoupling != ("block" if uncouple else "full"):
        raise ValueError(f"uncouple_pos_ori: {uncouple} contradicts decoupling {decoupling!r} (give one of them)")
    nullspace = kw.pop("nullspace", "initial")
    base.check_choice(nullspace, NULLSPACES, "nullspace")
    posture = kw.pop("nullspace_posture", None)
    if nullspace == "posture":
        if posture is None:
            raise ValueError("nullspace_posture: nullspace='posture' needs a posture (one value per arm joint)")
        posture = base.as_tuple(base.nums2array(posture, arm.n, "nullspace_posture"))
    elif posture is not None:
        raise ValueError(f"nullspace_posture: only used with nullspace='posture' (got nullspace={nullspace!r})")
    if nullspace == "center" and not (np.all(np.isfinite(arm.joint_min)) and np.all(np.isfinite(arm.joint_max))):
        raise ValueError("nullspace: 'center' needs every arm joint limited")
    nkp = float(kw.pop("nullspace_kp", 10.0))
    base.check_nonneg(np.asarray([nkp]), "nullspace_kp")
    ndr = float(kw.pop("nullspace_damping_ratio", 1.0))
    base.check_nonneg(np.asarray([ndr]), "nullspace_damping_ratio")
    offset = kw.pop("body_offset", None)
    if offset is not None:
        o = np.asarray(offset, dtype=float).reshape(-1)
        if o.shape not in ((3,), (7,)) or not np.all(np.isfinite(o)):
            raise ValueError(f"body_offset: expected 3 (pos) or 7 (pos, quat w x y z) finite values, got {offset!r}")
        if o.shape == (3,):
            o = np.concatenate([o, [1.0, 0.0, 0.0, 0.0]])
        nq = np.linalg.norm(o[3:])
        if not nq > 0:
            raise ValueError("body_offset: the quaternion must be nonzero")
        o[3:] /= nq
        offset = base.as_tuple(o)
    ctrl = HybridOSC(
        arm=arm,
        **fields,
        input_type=input_type, task_frame=frame, force_axes=base.as_tuple(force_axes),
        wrench_min=base.as_tuple(w_lo), wrench_max=base.as_tuple(w_hi), force_control=force_control,
        force_kp=base.as_tuple(fkp), force_ki=base.as_tuple(fki), force_kd=base.as_tuple(fkd),
        force_integral_limit=base.as_tuple(flim), force_source=source, decoupling=decoupling,
        nullspace=nullspace, nullspace_posture=posture, nullspace_kp=nkp, nullspace_damping_ratio=ndr,
        body_offset=offset, interpolation=interpolation, ramp_ratio=ramp_ratio, policy_freq=policy_freq,
        quirks=compat.resolve(kw.pop("quirks", "robosuite")),
    )
    return ctrl, kw
