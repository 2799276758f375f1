"""GRIP: robosuite's ``SimpleGripController`` driven through the Panda gripper's ``format_action``.

The action is one number per policy step; its sign moves an internal command by ``speed`` (0.2):
``current = clip(current + [-1, 1] · speed · sign(a), -1, 1)`` (opening for a < 0, closing for a > 0).
The finger position actuators then get ``ctrl = mid + half_range ∘ current`` (m, inside ctrlrange).
``torque`` returns these actuator *controls* (targets for position actuators), not joint torques.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import base


class GripperState(NamedTuple):
    """GRIP's state: the accumulated finger command."""

    current: jnp.ndarray  # (n_act,) accumulated command in [-1, 1]


@dataclasses.dataclass(frozen=True)
class Gripper(base.Controller):
    """``arm`` here is the gripper's joints/actuators (``Arm.from_model(m, None, finger_joints)``)."""

    speed: float = 0.2
    directions: tuple[float, ...] = (-1.0, 1.0)

    name = "GRIP"

    @property
    def control_limits(self):
        """``([-1], [1])``: one action number."""
        return np.array([-1.0]), np.array([1.0])

    def init(self, m=None, d=None, dtype=jnp.float32) -> GripperState:
        """Command 0 (fingers at mid-range); the dtype follows ``d.qpos`` if given, else ``dtype``."""
        dt = d.qpos.dtype if d is not None else dtype
        return GripperState(current=jnp.zeros(self.arm.n, dt))

    def reset_goal(self, s: GripperState, m=None, d=None) -> GripperState:
        """Command back to 0."""
        return GripperState(current=jnp.zeros_like(s.current))

    def set_goal(self, s: GripperState, m, d, action) -> GripperState:
        """Moves the command by ``speed`` per finger in the direction ``sign(action[0])``; ``action`` (1,).
        A non-finite action is ignored."""
        action = self._check(action)
        ok = base.all_finite(action)
        step = jnp.asarray(self.directions, s.current.dtype) * self.speed * jnp.sign(action[0])
        new = GripperState(current=jnp.clip(s.current + step, -1.0, 1.0))
        return base.select(ok, new, s)

    def torque(self, s: GripperState, m=None, d=None):
        """Actuator controls ``(n_act,)`` for the finger actuators (already inside ctrlrange)."""
        lo, hi = self.actuator_limits
        goal = self.scale_action(s.current)
        ctrl = 0.5 * (hi + lo) + 0.5 * (hi - lo) * goal
        return jnp.clip(ctrl, lo, hi), s

    def torque_to_ctrl(self, tau):
        """Identity: :meth:`torque` already returns actuator controls inside ctrlrange."""
        return tau


def make(arm: arm_lib.Arm, **kw):
    """GRIP for the 2 Panda finger actuators (keyword ``speed``); returns ``(controller, unused kwargs)``."""
    if arm.n != 2:
        raise ValueError(f"joints: the Panda gripper (GRIP) has 2 finger actuators, got {arm.n}")
    lo, hi = np.asarray(arm.ctrl_min), np.asarray(arm.ctrl_max)
    if not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)):
        raise ValueError("actuators: the gripper actuators must have a ctrlrange")
    speed = float(kw.pop("speed", 0.2))
    if not speed > 0:
        raise ValueError(f"speed: must be > 0, got {speed}")
    ctrl = Gripper(
        arm=arm,
        input_min=(-1.0,) * 2,
        input_max=(1.0,) * 2,
        output_min=(-1.0,) * 2,
        output_max=(1.0,) * 2,
        use_torque_compensation=False,
        speed=speed,
    )
    return ctrl, kw
