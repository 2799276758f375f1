"""JOINT_VELOCITY: robosuite's ``JointVelocityController``, a PID on joint velocity with its state.

Every substep::

    err = v_goal - q̇;   derr = err - last_err;   push derr into a 5-deep ring buffer
    summed_err += err   (only if the previous output was not saturated: anti-windup)
    raw = kp err + ki summed_err + kd mean(buffer) + qfrc_bias
    τ = clip(raw, actuator limits);   saturated = any(τ != raw)

The action ``[v(n)]`` is clipped/scaled to ``output_min/max`` (rad/s) and then to ``velocity_limits``.
A scalar ``kp`` is multiplied by each actuator's ctrlrange width (robosuite: 3.0 -> 480 N·m·s/rad on the
Panda's ±80 joints); ``ki = 0.005 kp``, ``kd = 0.001 kp``. The output is already clipped.
"""

from __future__ import annotations

import dataclasses
import numbers
from typing import NamedTuple, Optional

import jax.numpy as jnp
import numpy as np

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import base, compat, interpolators
from mjx_ctrl.controllers import _joint_common as jc

BUFFER_LEN = 5


class JointVelocityState(NamedTuple):
    """JOINT_VELOCITY's state: goal, PID gains and buffers, and the goal interpolator."""

    goal_vel: jnp.ndarray  # (n,) rad/s
    kp: jnp.ndarray  # (n,) N·m·s/rad
    ki: jnp.ndarray  # (n,) N·m·s/rad, on the error summed over substeps (no dt)
    kd: jnp.ndarray  # (n,) N·m·s/rad, on the mean per-substep change of the error (no dt)
    last_err: jnp.ndarray  # (n,) rad/s
    derr_buf: jnp.ndarray  # (5, n) ring buffer of velocity-error differences
    buf_ptr: jnp.ndarray  # int32: row written last
    buf_size: jnp.ndarray  # int32: rows filled (<= 5)
    summed_err: jnp.ndarray  # (n,)
    saturated: jnp.ndarray  # bool: the last output was clipped
    interp: interpolators.InterpState


@dataclasses.dataclass(frozen=True)
class JointVelocity(base.Controller):
    """Joint velocity PID controller. Build with :func:`mjx_ctrl.make` (``"JOINT_VELOCITY"``).

    ``kp`` (n,) N·m·s/rad, already scaled by the ctrlrange for a scalar config value; ``velocity_limits``:
    ``(min (n,), max (n,))`` rad/s or None.
    """

    kp: tuple[float, ...] = ()
    velocity_limits: Optional[tuple[tuple[float, ...], tuple[float, ...]]] = None
    interpolation: Optional[str] = None
    ramp_ratio: float = 0.2
    policy_freq: float = 20.0
    quirks: compat.Quirks = compat.ROBOSUITE

    name = "JOINT_VELOCITY"

    def init(self, m, d, kp=None) -> JointVelocityState:
        """Fresh PID state (robosuite: a new controller). ``kp`` (n,) overrides the (scaled) gains."""
        dt = d.qvel.dtype
        n = self.arm.n
        kp = jnp.broadcast_to(jnp.asarray(self.kp if kp is None else kp, dt), (n,))
        z = jnp.zeros(n, dt)
        s = JointVelocityState(
            goal_vel=z,
            kp=kp,
            ki=kp * 0.005,
            kd=kp * 0.001,
            last_err=z,
            derr_buf=jnp.zeros((BUFFER_LEN, n), dt),
            buf_ptr=jnp.asarray(BUFFER_LEN - 1, jnp.int32),
            buf_size=jnp.zeros((), jnp.int32),
            summed_err=z,
            saturated=jnp.zeros((), bool),
            interp=interpolators.init(z),
        )
        return self.reset_goal(s, m, d)

    def reset_goal(self, s: JointVelocityState, m=None, d=None) -> JointVelocityState:
        """Goal velocity 0. Like robosuite, the PID buffers are kept."""
        z = jnp.zeros_like(s.goal_vel)
        return s._replace(goal_vel=z, interp=jc.interp_reset(self, s.interp, z))

    def set_goal(self, s: JointVelocityState, m, d, action) -> JointVelocityState:
        """``action`` (n,) -> goal velocity: scaled onto ``output_min/max`` (rad/s), clipped to
        ``velocity_limits``. A non-finite action is ignored."""
        action = self._check(action)
        ok = base.all_finite(action)
        action = jnp.where(jnp.isfinite(action), action, 0.0).astype(s.kp.dtype)
        goal = self.scale_action(action)
        if self.velocity_limits is not None:
            goal = jnp.clip(goal, jnp.asarray(self.velocity_limits[0]), jnp.asarray(self.velocity_limits[1]))
        s1 = s._replace(goal_vel=goal, interp=jc.interp_set(self, s.interp, goal))
        return base.select(ok, s1, s)

    def torque(self, s: JointVelocityState, m, d):
        """PID torques (n,) N·m, already clipped to the actuator limits, and the updated PID state."""
        a = arm_lib.read(self.arm, m, d)
        v_d, interp = jc.interp_next(self, s.interp, s.goal_vel)
        err = v_d - a.qd
        derr = err - s.last_err
        ptr = (s.buf_ptr + 1) % BUFFER_LEN
        buf = s.derr_buf.at[ptr].set(derr)
        size = jnp.minimum(s.buf_size + 1, BUFFER_LEN)
        rows = jnp.arange(BUFFER_LEN)[:, None] < size
        mean = jnp.sum(jnp.where(rows, buf, 0.0), axis=0) / size.astype(buf.dtype)
        summed = jnp.where(s.saturated, s.summed_err, s.summed_err + err)
        raw = s.kp * err + s.ki * summed + s.kd * mean + self._compensation(a)
        raw = base.finite_torque(raw, self._compensation(a))
        tau = self.clip_torques(raw)
        saturated = jnp.sum(jnp.abs(tau - raw)) != 0
        s = s._replace(
            last_err=err, derr_buf=buf, buf_ptr=ptr, buf_size=size, summed_err=summed, saturated=saturated, interp=interp
        )
        return tau, s


def make(arm: arm_lib.Arm, **kw):
    """JOINT_VELOCITY from robosuite's keyword arguments; returns ``(controller, unused kwargs)``."""
    n = arm.n
    rng = jc.io_ranges(kw, n, 1.0)
    kp_raw = kw.pop("kp", 0.25)
    kp = base.nums2array(kp_raw, n, "kp")
    if isinstance(kp_raw, numbers.Real) and not isinstance(kp_raw, bool):
        lo, hi = np.asarray(arm.ctrl_min), np.asarray(arm.ctrl_max)
        if not np.all(np.isfinite(hi - lo)):
            raise ValueError("kp: a scalar kp is scaled by the actuator ctrlrange, but an arm actuator is unlimited")
        kp = kp * (hi - lo)
    base.check_nonneg(kp, "kp")
    vl = kw.pop("velocity_limits", None)
    ctrl = JointVelocity(
        arm=arm,
        **rng,
        use_torque_compensation=bool(kw.pop("use_torque_compensation", True)),
        kp=base.as_tuple(kp),
        velocity_limits=base.optional_box(vl, n, "velocity_limits"),
        **jc.interpolation(kw),
    )
    return ctrl, kw
