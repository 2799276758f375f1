"""JOINT_POSITION: robosuite's ``JointPositionController`` (mass-weighted joint impedance).

``τ = M (kp ∘ (q_goal - q) - kd ∘ q̇) + qfrc_bias`` every substep (N·m, not clipped).

Actions: ``[dq(n)]`` (fixed), ``[kp(n), dq(n)]`` (variable_kp), ``[damping_ratio(n), kp(n), dq(n)]``
(variable). Delta actions are clipped/scaled to ``output_min/max`` (rad) and added to the current ``q``,
then clipped to ``qpos_limits`` if given; absolute actions (fixed impedance only) are the target ``q``
itself (rad; like robosuite, ``qpos_limits`` do not apply to them).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple, Optional

import jax.numpy as jnp
import numpy as np

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import base, compat, interpolators
from mjx_ctrl.controllers import _joint_common as jc
from mjx_ctrl.linalg import mv


class JointPositionState(NamedTuple):
    """JOINT_POSITION's state: goal, gains in force and the goal interpolator."""

    goal_qpos: jnp.ndarray  # (n,) rad
    kp: jnp.ndarray  # (n,) 1/s²
    kd: jnp.ndarray  # (n,) 1/s
    interp: interpolators.InterpState


@dataclasses.dataclass(frozen=True)
class JointPosition(base.Controller):
    """Joint position controller. Build with :func:`mjx_ctrl.make` (``"JOINT_POSITION"``).

    Gains: ``kp`` (n,) 1/s², ``kd`` (n,) 1/s (both multiplied by ``M``); ``kp_min/max``,
    ``damping_ratio_min/max`` (n,) bound the gain entries of variable-impedance actions.
    """

    kp: tuple[float, ...] = ()
    kd: tuple[float, ...] = ()
    impedance_mode: str = "fixed"
    kp_min: tuple[float, ...] = ()
    kp_max: tuple[float, ...] = ()
    damping_ratio_min: tuple[float, ...] = ()
    damping_ratio_max: tuple[float, ...] = ()
    qpos_limits: Optional[tuple[tuple[float, ...], tuple[float, ...]]] = None
    input_type: str = "delta"
    interpolation: Optional[str] = None
    ramp_ratio: float = 0.2
    policy_freq: float = 20.0
    quirks: compat.Quirks = compat.ROBOSUITE

    name = "JOINT_POSITION"

    @property
    def control_limits(self):
        """``(low, high)``, each (action_dim,): the gain limits (``[damping_ratio(n), kp(n)]`` for variable,
        ``kp(n)`` for variable_kp), then the ``dq(n)`` input range."""
        lo, hi = np.asarray(self.input_min), np.asarray(self.input_max)
        if self.impedance_mode == "variable":
            return (
                np.concatenate([self.damping_ratio_min, self.kp_min, lo]),
                np.concatenate([self.damping_ratio_max, self.kp_max, hi]),
            )
        if self.impedance_mode == "variable_kp":
            return np.concatenate([self.kp_min, lo]), np.concatenate([self.kp_max, hi])
        return lo, hi

    def init(self, m, d, kp=None, kd=None) -> JointPositionState:
        """State at the current configuration (goal = current q). ``kp``/``kd`` (n,) override the gains."""
        a = arm_lib.read(self.arm, m, d)
        dt = a.q.dtype
        n = self.arm.n
        s = JointPositionState(
            goal_qpos=a.q,
            kp=jnp.broadcast_to(jnp.asarray(self.kp if kp is None else kp, dt), (n,)),
            kd=jnp.broadcast_to(jnp.asarray(self.kd if kd is None else kd, dt), (n,)),
            interp=interpolators.init(jnp.zeros(n, dt)),
        )
        return self.reset_goal(s, m, d)

    def reset_goal(self, s: JointPositionState, m, d) -> JointPositionState:
        """Goal := the current joint positions (rad)."""
        q = arm_lib.read(self.arm, m, d).q
        return s._replace(goal_qpos=q, interp=jc.interp_reset(self, s.interp, q))

    def set_goal(self, s: JointPositionState, m, d, action) -> JointPositionState:
        """Applies one action (action_dim,) (layouts in the module docstring). A non-finite action is ignored."""
        action = self._check(action)
        ok = base.all_finite(action)
        action = jnp.where(jnp.isfinite(action), action, 0.0).astype(s.kp.dtype)
        s0 = s
        n = self.arm.n
        q = arm_lib.read(self.arm, m, d).q
        if self.impedance_mode == "variable":
            dr, kp, delta = action[:n], action[n : 2 * n], action[2 * n :]
            kp = jnp.clip(kp, jnp.asarray(self.kp_min), jnp.asarray(self.kp_max))
            kd = base.critical_damping(kp, jnp.clip(dr, jnp.asarray(self.damping_ratio_min), jnp.asarray(self.damping_ratio_max)))
            s = s._replace(kp=kp, kd=kd)
        elif self.impedance_mode == "variable_kp":
            kp, delta = action[:n], action[n:]
            kp = jnp.clip(kp, jnp.asarray(self.kp_min), jnp.asarray(self.kp_max))
            s = s._replace(kp=kp, kd=base.critical_damping(kp))
        else:
            delta = action
        if self.input_type == "delta":
            goal = q + self.scale_action(delta)
            if self.qpos_limits is not None:
                goal = jnp.clip(goal, jnp.asarray(self.qpos_limits[0]), jnp.asarray(self.qpos_limits[1]))
        else:
            goal = delta
        s = s._replace(goal_qpos=goal, interp=jc.interp_set(self, s.interp, goal))
        return base.select(ok, s, s0)

    def torque(self, s: JointPositionState, m, d):
        """Joint torques (n,) N·m, before the ctrlrange clip, and the advanced state."""
        a = arm_lib.read(self.arm, m, d)
        q_d, interp = jc.interp_next(self, s.interp, s.goal_qpos)
        tau = mv(a.M, s.kp * (q_d - a.q) + s.kd * (-a.qd)) + self._compensation(a)
        return base.finite_torque(tau, self._compensation(a)), s._replace(interp=interp)


def make(arm: arm_lib.Arm, **kw):
    """JOINT_POSITION from robosuite's keyword arguments; returns ``(controller, unused kwargs)``."""
    n = arm.n
    rng = jc.io_ranges(kw, n, 0.05)
    impedance_mode = kw.pop("impedance_mode", "fixed")
    base.check_choice(impedance_mode, base.IMPEDANCE_MODES, "impedance_mode")
    input_type = kw.pop("input_type", "delta")
    base.check_choice(input_type, base.INPUT_TYPES, "input_type")
    if input_type == "absolute" and impedance_mode != "fixed":
        raise ValueError("input_type: 'absolute' is only supported with impedance_mode 'fixed'")
    kp, dr = base.gains(kw.pop("kp", 50), kw.pop("damping_ratio", 1), n)
    kd = kw.pop("kd", None)
    if kd is None:
        kd = 2 * np.sqrt(kp) * dr
    else:
        kd = base.nums2array(kd, n, "kd")
        base.check_nonneg(kd, "kd")
    kp_lo, kp_hi = base.limits(kw.pop("kp_limits", (0, 300)), n, "kp_limits")
    dr_lo, dr_hi = base.limits(kw.pop("damping_ratio_limits", (0, 100)), n, "damping_ratio_limits")
    base.check_nonneg(kp_lo, "kp_limits")
    base.check_nonneg(dr_lo, "damping_ratio_limits")
    if impedance_mode == "fixed" and (np.any(kp < kp_lo) or np.any(kp > kp_hi)):
        raise ValueError(f"kp: {kp.tolist()} outside kp_limits [{kp_lo.tolist()}, {kp_hi.tolist()}]")
    ctrl = JointPosition(
        arm=arm,
        **rng,
        use_torque_compensation=bool(kw.pop("use_torque_compensation", True)),
        kp=base.as_tuple(kp),
        kd=base.as_tuple(kd),
        impedance_mode=impedance_mode,
        kp_min=base.as_tuple(kp_lo),
        kp_max=base.as_tuple(kp_hi),
        damping_ratio_min=base.as_tuple(dr_lo),
        damping_ratio_max=base.as_tuple(dr_hi),
        qpos_limits=base.optional_box(kw.pop("qpos_limits", None), n, "qpos_limits"),
        input_type=input_type,
        **jc.interpolation(kw),
    )
    return ctrl, kw
