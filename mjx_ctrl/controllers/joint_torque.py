"""JOINT_TORQUE: robosuite's ``JointTorqueController``.

``τ = clip(scale_action(a), torque_limits) + qfrc_bias`` (N·m; the robot then clips to ctrlrange).
robosuite's default output range is ±0.05 N·m (its json: ±0.1), which is tiny (issue #240): set
``output_max``/``output_min`` for real use.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple, Optional

import jax.numpy as jnp

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import base, compat, interpolators
from mjx_ctrl.controllers import _joint_common as jc


class JointTorqueState(NamedTuple):
    """JOINT_TORQUE's state: the goal torque and its interpolator."""

    goal_torque: jnp.ndarray  # (n,) N·m, before compensation
    interp: interpolators.InterpState


@dataclasses.dataclass(frozen=True)
class JointTorque(base.Controller):
    """Joint torque controller. Build with :func:`mjx_ctrl.make` (``"JOINT_TORQUE"``).

    ``torque_limits``: ``(min (n,), max (n,))`` N·m applied to the scaled action (default: the ctrlrange).
    """

    torque_limits: tuple[tuple[float, ...], tuple[float, ...]] = ((), ())
    interpolation: Optional[str] = None
    ramp_ratio: float = 0.2
    policy_freq: float = 20.0
    quirks: compat.Quirks = compat.ROBOSUITE

    name = "JOINT_TORQUE"

    def init(self, m, d) -> JointTorqueState:
        """State with goal torque 0."""
        z = jnp.zeros(self.arm.n, d.qvel.dtype)
        return self.reset_goal(JointTorqueState(goal_torque=z, interp=interpolators.init(z)))

    def reset_goal(self, s: JointTorqueState, m=None, d=None) -> JointTorqueState:
        """Goal torque 0."""
        z = jnp.zeros_like(s.goal_torque)
        return s._replace(goal_torque=z, interp=jc.interp_reset(self, s.interp, z))

    def set_goal(self, s: JointTorqueState, m, d, action) -> JointTorqueState:
        """``action`` (n,) -> goal torque: scaled onto ``output_min/max``, clipped to ``torque_limits`` (N·m).
        A non-finite action is ignored."""
        action = self._check(action)
        ok = base.all_finite(action)
        action = jnp.where(jnp.isfinite(action), action, 0.0).astype(s.goal_torque.dtype)
        lo, hi = self.torque_limits
        goal = jnp.clip(self.scale_action(action), jnp.asarray(lo), jnp.asarray(hi))
        s1 = s._replace(goal_torque=goal, interp=jc.interp_set(self, s.interp, goal))
        return base.select(ok, s1, s)

    def torque(self, s: JointTorqueState, m, d):
        """Joint torques (n,) N·m: the (interpolated) goal plus ``qfrc_bias``, before the ctrlrange clip;
        and the advanced state."""
        bias = self._compensation(arm_lib.read(self.arm, m, d))
        t, interp = jc.interp_next(self, s.interp, s.goal_torque)
        return base.finite_torque(t + bias, bias), s._replace(interp=interp)


def make(arm: arm_lib.Arm, **kw):
    """JOINT_TORQUE from robosuite's keyword arguments; returns ``(controller, unused kwargs)``."""
    n = arm.n
    rng = jc.io_ranges(kw, n, 0.05)
    tl = kw.pop("torque_limits", None)
    if tl is None:
        tl = (arm.ctrl_min, arm.ctrl_max)
    ctrl = JointTorque(
        arm=arm,
        **rng,
        use_torque_compensation=bool(kw.pop("use_torque_compensation", True)),
        torque_limits=base.optional_box(tl, n, "torque_limits"),
        **jc.interpolation(kw),
    )
    return ctrl, kw
