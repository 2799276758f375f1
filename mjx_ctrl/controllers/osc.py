"""OSC_POSE / OSC_POSITION: robosuite's ``OperationalSpaceController`` as pure functions.

Torque law (every substep, world frame)::

    x_d, R_d  = goal (base frame goals mapped through the base pose p_o, R_o)
    F  = kp[:3] (x_d - x) - kd[:3] (v - v_base)          T = kp[3:] e_o - kd[3:] (ω - ω_base)
    e_o = orientation_error(R_d, R)                       (sin θ · axis)
    W  = [Λ_pos F, Λ_ori T]  (uncouple_pos_ori)  or  Λ_full [F, T]
    τ  = Jᵀ W + qfrc_bias + Nᵀ M (10 (q0 - q) - 2√10 q̇)

Actions (robosuite's layouts): ``[dpos(3), drot(3)]`` (POSE) or ``[dpos(3)]`` (POSITION) for fixed
impedance, prefixed by ``kp(6)`` for ``variable_kp`` and ``damping_ratio(6), kp(6)`` for ``variable``.
Delta actions are clipped to ``input_min/max`` and scaled to ``output_min/max`` (m, rad); absolute
actions are a position (m) and an axis-angle (rad) in the controller frame (base or world).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple, Optional

import jax.numpy as jnp
import numpy as np

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import base, compat, interpolators, rotations
from mjx_ctrl.controllers import opspace
from mjx_ctrl.linalg import mm, mv


class OSCState(NamedTuple):
    """OSC's state: goal pose, gains in force, nullspace posture, base pose and interpolators."""

    goal_pos: jnp.ndarray  # (3,) goal position, controller frame (m)
    goal_ori: jnp.ndarray  # (3, 3) goal orientation, controller frame
    kp: jnp.ndarray  # (6,) stiffness [N/m]*3 + [N·m/rad]*3 (before Λ scaling: really 1/s²)
    kd: jnp.ndarray  # (6,) damping
    q0: jnp.ndarray  # (n,) nullspace posture target (rad)
    origin_pos: jnp.ndarray  # (3,) base frame origin in world (m)
    origin_ori: jnp.ndarray  # (3, 3) base frame rotation (base -> world)
    goal_update_mode: jnp.ndarray  # int32: 0 achieved, 1 desired
    interp_pos: interpolators.InterpState
    interp_ori: interpolators.InterpState
    ori_ref: jnp.ndarray  # (3, 3) world EE rotation at the last set_goal (robosuite's ori_ref)
    nullspace_kp: jnp.ndarray  # () nullspace posture stiffness (1/s²; damping 2√kp)


@dataclasses.dataclass(frozen=True)
class OSC(base.Controller):
    """Operational-space controller. Build with :func:`mjx_ctrl.make` (``"OSC_POSE"``/``"OSC_POSITION"``)."""

    control_ori: bool = True
    kp: tuple[float, ...] = (150.0,) * 6
    damping_ratio: tuple[float, ...] = (1.0,) * 6
    impedance_mode: str = "fixed"
    kp_min: tuple[float, ...] = (0.0,) * 6
    kp_max: tuple[float, ...] = (300.0,) * 6
    damping_ratio_min: tuple[float, ...] = (0.0,) * 6
    damping_ratio_max: tuple[float, ...] = (100.0,) * 6
    policy_freq: float = 20.0
    position_limits: Optional[tuple[tuple[float, ...], tuple[float, ...]]] = None
    orientation_limits: Optional[tuple[tuple[float, ...], tuple[float, ...]]] = None
    interpolation: Optional[str] = None
    ramp_ratio: float = 0.2
    input_type: str = "delta"
    input_ref_frame: str = "base"
    uncouple_pos_ori: bool = True
    nullspace_kp: float = 10.0
    pinv_rtol: Optional[float] = None
    pinv_method: str = "qr"
    quirks: compat.Quirks = compat.ROBOSUITE

    @property
    def name(self) -> str:
        """``"OSC_POSE"`` or ``"OSC_POSITION"``."""
        return "OSC_POSE" if self.control_ori else "OSC_POSITION"

    @property
    def _pose_dim(self) -> int:
        return 6 if self.control_ori else 3

    @property
    def control_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)``, each (action_dim,): the gain limits first (``[damping_ratio(6), kp(6)]`` for
        variable, ``kp(6)`` for variable_kp: raw values, not normalised), then the pose input range (6 or 3)."""
        lo, hi = np.asarray(self.input_min), np.asarray(self.input_max)
        if self.impedance_mode == "variable":
            return (
                np.concatenate([self.damping_ratio_min, self.kp_min, lo]),
                np.concatenate([self.damping_ratio_max, self.kp_max, hi]),
            )
        if self.impedance_mode == "variable_kp":
            return np.concatenate([self.kp_min, lo]), np.concatenate([self.kp_max, hi])
        return lo, hi

    @property
    def total_steps(self) -> float:
        """Interpolation ramp length in substeps (robosuite's ``ceil(ramp_ratio * controller_freq / policy_freq)``)."""
        return interpolators.total_steps(self.ramp_ratio, 1.0 / self.arm.timestep, self.policy_freq)

    # -- frames -----------------------------------------------------------------------------------
    def _refresh_origin(self, s: OSCState, d) -> OSCState:
        pose = arm_lib.base_pose(self.arm, d)
        if pose is None:
            return s
        return s._replace(origin_pos=pose[0], origin_ori=pose[1])

    @property
    def _base(self) -> bool:
        return self.input_ref_frame == "base"

    def world_to_origin_frame(self, s: OSCState, vec: jnp.ndarray) -> jnp.ndarray:
        """World point (3,) -> base frame: ``R_oᵀ v - R_oᵀ p_o`` (m)."""
        rt = s.origin_ori.T
        return mv(rt, vec) + (-mv(rt, s.origin_pos))

    def goal_origin_to_eef_pose(self, s: OSCState, a: arm_lib.ArmState) -> jnp.ndarray:
        """(4, 4) end-effector pose in the base frame."""
        rt = s.origin_ori.T
        top = jnp.concatenate([mm(rt, a.rot), (mv(rt, a.pos) + (-mv(rt, s.origin_pos)))[:, None]], axis=1)
        return jnp.concatenate([top, jnp.array([[0.0, 0.0, 0.0, 1.0]], top.dtype)], axis=0)

    def _current(self, s: OSCState, a: arm_lib.ArmState) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Current EE pose in the controller frame."""
        if self._base:
            return self.world_to_origin_frame(s, a.pos), mm(s.origin_ori.T, a.rot)
        return a.pos, a.rot

    def _to_world(self, s: OSCState, pos=None, ori=None):
        if not self._base:
            return pos, ori
        wp = None if pos is None else s.origin_pos + mv(s.origin_ori, pos)
        wo = None if ori is None else mm(s.origin_ori, ori)
        return wp, wo

    # -- goals ------------------------------------------------------------------------------------
    def compute_goal_pos(self, s: OSCState, a: arm_lib.ArmState, delta: jnp.ndarray, mode=None) -> jnp.ndarray:
        """New goal position (3,) (controller frame, m) from a scaled delta (3,) m, clipped to ``position_limits``."""
        mode = s.goal_update_mode if mode is None else mode
        cur, _ = self._current(s, a)
        goal = jnp.where(mode == 1, s.goal_pos + delta, cur + delta)
        return self._limit_pos(goal)

    def compute_goal_ori(self, s: OSCState, a: arm_lib.ArmState, delta: jnp.ndarray, mode=None) -> jnp.ndarray:
        """New goal orientation (3, 3) (controller frame): ``Rot(delta) @ R_prev``, ``delta`` (3,) axis-angle rad
        about the controller axes."""
        if mode is None or self.quirks.delta_to_abs_ignores_mode:
            mode = s.goal_update_mode
        _, cur = self._current(s, a)
        r_err = compat.delta_rotation(delta, self.quirks)
        goal = mm(r_err, jnp.where(mode == 1, s.goal_ori, cur))
        return self._limit_ori(goal)

    def _limit_pos(self, goal):
        if self.position_limits is None:
            return goal
        return jnp.clip(goal, jnp.asarray(self.position_limits[0]), jnp.asarray(self.position_limits[1]))

    def _limit_ori(self, goal):
        if self.orientation_limits is None:
            return goal
        e = rotations.mat_to_euler(goal)
        lo, hi = jnp.asarray(self.orientation_limits[0]), jnp.asarray(self.orientation_limits[1])
        ec = jnp.clip(e, lo, hi)
        # Rebuild the extrinsic x-y-z rotation Rz(c) Ry(b) Rx(a) only where a clip happened.
        r = mm(mm(rotations._rz(ec[2]), rotations._ry(ec[1])), rotations._rx(ec[0]))
        return jnp.where(jnp.any(ec != e), r, goal)

    def _interp_targets(self, s: OSCState, a: arm_lib.ArmState, goal_pos, goal_ori) -> OSCState:
        if self.interpolation is None:
            return s
        mode = self.quirks.interpolator
        ip = interpolators.set_goal(s.interp_pos, goal_pos, mode)
        if mode == "robosuite":
            _, wo = self._to_world(s, ori=goal_ori)  # bug E fix: compare world with world
            io = interpolators.set_goal(s.interp_ori, rotations.orientation_error(wo, a.rot), mode)
        else:
            io = interpolators.set_goal(s.interp_ori, rotations.mat_to_quat(goal_ori), mode)
        return s._replace(interp_pos=ip, interp_ori=io, ori_ref=a.rot)

    def reset_goal(self, s: OSCState, m, d, goal_update_mode: str = "achieved") -> OSCState:
        """Goal := current EE pose (robosuite quirk B: the world pose, also in the base frame)."""
        s = self._refresh_origin(s, d)
        a = arm_lib.read(self.arm, m, d)
        if self.quirks.reset_goal_world_in_base:
            gp, go = a.pos, a.rot
        else:
            gp, go = self._current(s, a)
        s = s._replace(goal_pos=gp, goal_ori=go, goal_update_mode=jnp.asarray(base.goal_mode_id(goal_update_mode), jnp.int32))
        if self.interpolation is not None:
            # Interpolated values live in the controller frame (bug E fixed), whatever quirk B does.
            cp, co = self._current(s, a)
            mode = self.quirks.interpolator
            ip = interpolators.reset(s.interp_pos, cp, mode)
            if mode == "robosuite":
                io = interpolators.reset(s.interp_ori, jnp.zeros(3, cp.dtype), mode)  # error(R, R) = 0
            else:
                io = interpolators.reset(s.interp_ori, rotations.mat_to_quat(co), mode)
            s = s._replace(interp_pos=ip, interp_ori=io, ori_ref=a.rot)
        return s

    def set_goal_update_mode(self, s: OSCState, goal_update_mode: str) -> OSCState:
        """``"achieved"``: deltas apply to the current pose; ``"desired"``: to the previous goal."""
        return s._replace(goal_update_mode=jnp.asarray(base.goal_mode_id(goal_update_mode), jnp.int32))

    def update_origin(self, s: OSCState, origin_pos, origin_ori) -> OSCState:
        """Sets the base frame pose in the world: ``origin_pos`` (3,) m, ``origin_ori`` (3, 3) base -> world.
        Arms built with a ``base_site`` refresh it on every call."""
        return s._replace(origin_pos=jnp.asarray(origin_pos), origin_ori=jnp.asarray(origin_ori).reshape(3, 3))

    def update_initial_joints(self, s: OSCState, m, d, q0) -> OSCState:
        """New nullspace posture target ``q0`` (rad); like robosuite, also resets the goal."""
        s = s._replace(q0=jnp.asarray(q0, s.q0.dtype))
        return self.reset_goal(s, m, d, "achieved")

    # -- the three core functions -------------------------------------------------------------
    def init(self, m, d, kp=None, damping_ratio=None, q0=None, goal_update_mode: str = "achieved",
             nullspace_kp=None) -> OSCState:
        """Controller state at the current arm configuration (robosuite: construction + ``reset_goal``).

        ``kp`` (6,) / ``damping_ratio`` (6,) / ``nullspace_kp`` () override the configured gains (may be
        traced: per-arm gains under vmap, differentiable); ``q0`` (n,) overrides the nullspace target
        (default: the current joint positions).
        """
        a = arm_lib.read(self.arm, m, d)
        dt = d.qpos.dtype
        kp = jnp.broadcast_to(jnp.asarray(self.kp if kp is None else kp, dt), (6,))
        dr = jnp.broadcast_to(jnp.asarray(self.damping_ratio if damping_ratio is None else damping_ratio, dt), (6,))
        ori_dim = 3 if self.quirks.interpolator == "robosuite" else 4
        z3 = jnp.zeros(3, dt)
        ident_q = jnp.zeros(4, dt).at[0].set(1.0)
        s = OSCState(
            goal_pos=z3,
            goal_ori=jnp.eye(3, dtype=dt),
            kp=kp,
            kd=base.critical_damping(kp, dr),
            q0=a.q if q0 is None else jnp.asarray(q0, dt),
            origin_pos=z3,
            origin_ori=jnp.eye(3, dtype=dt),
            goal_update_mode=jnp.zeros((), jnp.int32),
            interp_pos=interpolators.init(z3),
            interp_ori=interpolators.init(z3 if ori_dim == 3 else ident_q),
            ori_ref=a.rot,
            nullspace_kp=jnp.asarray(self.nullspace_kp if nullspace_kp is None else nullspace_kp, dt),
        )
        return self.reset_goal(s, m, d, goal_update_mode)

    def set_goal(self, s: OSCState, m, d, action) -> OSCState:
        """Applies one policy action (action_dim,). A non-finite action is ignored (the previous goal and gains
        stay)."""
        action = self._check(action)
        ok = base.all_finite(action)
        action = jnp.where(jnp.isfinite(action), action, 0.0).astype(s.goal_pos.dtype)
        s0 = s = self._refresh_origin(s, d)
        a = arm_lib.read(self.arm, m, d)
        if self.impedance_mode == "variable":
            dr, kp, pose = action[:6], action[6:12], action[12:]
            kp = jnp.clip(kp, jnp.asarray(self.kp_min), jnp.asarray(self.kp_max))
            kd = base.critical_damping(kp, jnp.clip(dr, jnp.asarray(self.damping_ratio_min), jnp.asarray(self.damping_ratio_max)))
            s = s._replace(kp=kp, kd=kd)
        elif self.impedance_mode == "variable_kp":
            kp, pose = action[:6], action[6:]
            kp = jnp.clip(kp, jnp.asarray(self.kp_min), jnp.asarray(self.kp_max))
            s = s._replace(kp=kp, kd=base.critical_damping(kp))
        else:
            pose = action
        if self.input_type == "delta":
            scaled = self.scale_action(pose)
            goal_pos = self.compute_goal_pos(s, a, scaled[:3])
            drot = scaled[3:6] if self.control_ori else jnp.zeros(3, scaled.dtype)
            goal_ori = self.compute_goal_ori(s, a, drot)
        else:  # absolute (robosuite bug C fixed: the pose follows the gain entries)
            goal_pos = self._limit_pos(pose[:3])
            if self.control_ori:
                goal_ori = self._limit_ori(rotations.axis_angle_to_mat(pose[3:6]))
            else:
                goal_ori = self.compute_goal_ori(s, a, jnp.zeros(3, pose.dtype))
        s = s._replace(goal_pos=goal_pos, goal_ori=goal_ori)
        s = self._interp_targets(s, a, goal_pos, goal_ori)
        return base.select(ok, s, s0)

    def torque(self, s: OSCState, m, d) -> tuple[jnp.ndarray, OSCState]:
        """Joint torques (n,) N·m, before the ctrlrange clip, and the advanced state."""
        s = self._refresh_origin(s, d)
        a = arm_lib.read(self.arm, m, d)
        mode = self.quirks.interpolator
        total = self.total_steps
        if self.interpolation is not None:
            p, ip = interpolators.linear(s.interp_pos, total, mode)
            x_d, _ = self._to_world(s, pos=p)  # bug E fix (identity in the world frame)
            s = s._replace(interp_pos=ip)
        else:
            x_d, _ = self._to_world(s, pos=s.goal_pos)
        if self.interpolation is not None and self.control_ori:
            if mode == "robosuite":
                # Open loop: the interpolated orientation-error vector is used as e_o directly.
                io = s.interp_ori
                e_o = compat.euler_ramp(io.start, io.goal, interpolators.fraction(io, total),
                                           exact=self.quirks.euler_ramp_exact)
                s = s._replace(interp_ori=io._replace(step=interpolators._advance(io, total), last=e_o))
            else:
                qd_, io = interpolators.slerp(s.interp_ori, total)
                _, r_d = self._to_world(s, ori=rotations.quat_to_mat(qd_))
                e_o = rotations.orientation_error(r_d, a.rot)
                s = s._replace(interp_ori=io)
        else:
            _, r_d = self._to_world(s, ori=s.goal_ori)
            e_o = rotations.orientation_error(r_d, a.rot)
        v_b, w_b = arm_lib.base_velocity(self.arm, m, d)
        force = s.kp[:3] * (x_d - a.pos) + s.kd[:3] * (-(a.vel - v_b))
        moment = s.kp[3:] * e_o + s.kd[3:] * (-(a.omega - w_b))
        ts = opspace.factor(a.M, a.J_full, self.rtol(a.M.dtype), self.pinv_method)
        tau = opspace.osc_torque(ts, a.M, force, moment, self.uncouple_pos_ori, s.q0, a.q, a.qd, s.nullspace_kp)
        tau = tau + self._compensation(a)
        return base.finite_torque(tau, self._compensation(a)), s

    def rtol(self, dtype) -> float:
        """The pseudo-inverse tolerance used for ``dtype``: ``pinv_rtol`` or :func:`opspace.default_rtol`."""
        return self.pinv_rtol if self.pinv_rtol is not None else opspace.default_rtol(dtype, self.pinv_method)

    # -- teleoperation / datasets ----------------------------------------------------------------
    def delta_to_abs_action(self, s: OSCState, m, d, delta, goal_update_mode: str) -> jnp.ndarray:
        """robosuite's ``delta_to_abs_action``: a delta (6,) in m and rad (used as is, no ``scale_action``) ->
        the absolute action ``[pos(3) m, axis-angle(3) rad]`` in the controller frame."""
        s = self._refresh_origin(s, d)
        a = arm_lib.read(self.arm, m, d)
        mode = jnp.asarray(base.goal_mode_id(goal_update_mode), jnp.int32)
        pos = self.compute_goal_pos(s, a, delta[:3], mode)
        ori = self.compute_goal_ori(s, a, delta[3:6], mode)
        return jnp.concatenate([pos, rotations.mat_to_axis_angle(ori)])


def interpolation_fields(kw: dict) -> tuple[Optional[str], float, float]:
    """Pops and validates robosuite's goal-interpolation keywords: ``(interpolation, ramp_ratio,
    policy_freq)``, i.e. None or "linear", a ramp fraction in (0, 1] of the policy period, and the policy
    frequency (Hz, finite and > 0); ValueError naming the field."""
    interpolation = kw.pop("interpolation", None)
    base.check_choice(interpolation, (None, "linear"), "interpolation")
    ramp_ratio = float(kw.pop("ramp_ratio", 0.2))
    if not 0 < ramp_ratio <= 1:
        raise ValueError(f"ramp_ratio: must be in (0, 1], got {ramp_ratio}")
    policy_freq = float(kw.pop("policy_freq", 20))
    if not (np.isfinite(policy_freq) and policy_freq > 0):
        raise ValueError(f"policy_freq: must be a finite frequency > 0 (Hz), got {policy_freq}")
    return interpolation, ramp_ratio, policy_freq


def pose_command_fields(kw: dict, pose_dim: int, impedance_mode: str) -> dict:
    """Pops and validates the keyword arguments OSC_POSE and OSC_HYBRID share (robosuite's names and
    defaults): input/output ranges of delta actions, kp / damping ratio and their limits, position and
    orientation limits, torque compensation and the pseudo-inverse settings. Returns them as controller
    fields (tuples); ValueError naming the field."""
    in_max = base.nums2array(kw.pop("input_max", 1), pose_dim, "input_max")
    in_min = base.nums2array(kw.pop("input_min", -1), pose_dim, "input_min")
    base.check_range(in_min, in_max, "input_min/input_max")
    if np.any(in_max == in_min):
        raise ValueError("input_min/input_max: the input range must not be empty")
    out_max = base.nums2array(kw.pop("output_max", (0.05, 0.05, 0.05, 0.5, 0.5, 0.5)[:pose_dim]), pose_dim, "output_max")
    out_min = base.nums2array(kw.pop("output_min", (-0.05, -0.05, -0.05, -0.5, -0.5, -0.5)[:pose_dim]), pose_dim, "output_min")
    kp, dr = base.gains(kw.pop("kp", 150), kw.pop("damping_ratio", 1), 6)
    kp_lo, kp_hi = base.limits(kw.pop("kp_limits", (0, 300)), 6, "kp_limits")
    dr_lo, dr_hi = base.limits(kw.pop("damping_ratio_limits", (0, 100)), 6, "damping_ratio_limits")
    base.check_nonneg(kp_lo, "kp_limits")
    base.check_nonneg(dr_lo, "damping_ratio_limits")
    if impedance_mode == "fixed" and (np.any(kp < kp_lo) or np.any(kp > kp_hi)):
        # robosuite does not check this; a kp outside its own limits is almost always a config error.
        raise ValueError(f"kp: {kp.tolist()} outside kp_limits [{kp_lo.tolist()}, {kp_hi.tolist()}]")
    orientation_limits = kw.pop("orientation_limits", None)
    if orientation_limits is not None and not np.any(np.asarray(orientation_limits, dtype=float)):
        orientation_limits = None  # robosuite treats an all-zero/falsy value as "no limits"
    pinv_method = kw.pop("pinv_method", "qr")
    base.check_choice(pinv_method, opspace.METHODS, "pinv_method")
    pinv_rtol = kw.pop("pinv_rtol", None)
    if pinv_rtol is not None:
        pinv_rtol = float(pinv_rtol)
        base.check_nonneg(np.asarray([pinv_rtol]), "pinv_rtol")
    t = base.as_tuple
    return dict(
        input_min=t(in_min), input_max=t(in_max), output_min=t(out_min), output_max=t(out_max),
        use_torque_compensation=bool(kw.pop("use_torque_compensation", True)),
        kp=t(kp), damping_ratio=t(dr), impedance_mode=impedance_mode,
        kp_min=t(kp_lo), kp_max=t(kp_hi), damping_ratio_min=t(dr_lo), damping_ratio_max=t(dr_hi),
        position_limits=base.optional_box(kw.pop("position_limits", None), 3, "position_limits"),
        orientation_limits=base.optional_box(orientation_limits, 3, "orientation_limits"),
        pinv_rtol=pinv_rtol, pinv_method=pinv_method,
    )


def make(arm: arm_lib.Arm, control_ori: bool = True, **kw) -> OSC:
    """Builds an OSC from robosuite's keyword arguments (validated; see :func:`mjx_ctrl.make`); returns
    ``(controller, unused kwargs)``."""
    pose_dim = 6 if control_ori else 3
    impedance_mode = kw.pop("impedance_mode", "fixed")
    base.check_choice(impedance_mode, base.IMPEDANCE_MODES, "impedance_mode")
    input_type = kw.pop("input_type", "delta")
    base.check_choice(input_type, base.INPUT_TYPES, "input_type")
    frame = kw.pop("input_ref_frame", "base")
    base.check_choice(frame, ("base", "world"), "input_ref_frame")
    fields = pose_command_fields(kw, pose_dim, impedance_mode)
    interpolation, ramp_ratio, policy_freq = interpolation_fields(kw)
    quirks = compat.resolve(kw.pop("quirks", "robosuite"))
    if arm.site_id < 0:
        raise ValueError(f"site: {'OSC_POSE' if control_ori else 'OSC_POSITION'} needs an end-effector site")
    nullspace_kp = float(kw.pop("nullspace_kp", 10.0))
    base.check_nonneg(np.asarray([nullspace_kp]), "nullspace_kp")
    ctrl = OSC(
        arm=arm,
        **fields,
        control_ori=control_ori,
        policy_freq=policy_freq,
        interpolation=interpolation,
        ramp_ratio=ramp_ratio,
        input_type=input_type,
        input_ref_frame=frame,
        uncouple_pos_ori=bool(kw.pop("uncouple_pos_ori", True)),
        nullspace_kp=nullspace_kp,
        quirks=quirks,
    )
    return ctrl, kw
