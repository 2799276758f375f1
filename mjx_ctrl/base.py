"""What every controller shares: robosuite's ``Controller`` base class as pure functions.

A controller is a frozen (hashable) dataclass holding static configuration only. Everything that
changes (goals, gains, nullspace target, interpolator and PID buffers) lives in the state pytree that
its methods take and return::

    state = ctrl.init(m, d)                       # m: mjx.Model, d: mjx.Data after fwd_position+fwd_velocity
    state = ctrl.set_goal(state, m, d, action)    # once per policy step (robosuite: substep 0)
    tau, state = ctrl.torque(state, m, d)         # every physics substep; tau (n,) N·m, NOT clipped

All methods jit and vmap (over arms: batch ``state`` and ``d``, keep ``m`` unbatched or batch it too).
"""

from __future__ import annotations

import dataclasses
import numbers
from typing import Any, Optional, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from mjx_ctrl import arm as arm_lib

GOAL_UPDATE_MODES = ("achieved", "desired")
IMPEDANCE_MODES = ("fixed", "variable", "variable_kp")
INPUT_TYPES = ("delta", "absolute")


def nums2array(nums: Any, dim: int, field: str = "value") -> np.ndarray:
    """robosuite's ``nums2array``: a scalar becomes ``dim`` copies; a sequence must have length ``dim``.

    Unlike robosuite (which silently accepts any length), a wrong length raises.

    Raises:
      ValueError: naming ``field`` for a string, a wrong length, or a non-finite entry.
    """
    if isinstance(nums, (str, bytes)):
        raise ValueError(f"{field}: expected a number or a sequence of {dim} numbers, got a string {nums!r}")
    if isinstance(nums, numbers.Number) or np.ndim(nums) == 0:
        try:
            out = np.full(dim, float(nums))
        except (TypeError, ValueError) as e:
            raise ValueError(f"{field}: expected a number or a sequence of {dim} numbers, got {nums!r}") from e
    else:
        try:
            out = np.asarray(nums, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{field}: expected a number or a sequence of {dim} numbers, got {nums!r}") from e
        if out.shape != (dim,):
            raise ValueError(f"{field}: expected {dim} values, got {np.shape(nums)}")
    if np.any(np.isnan(out)):
        raise ValueError(f"{field}: NaN in {nums!r}")
    return out


def as_tuple(x: np.ndarray) -> tuple[float, ...]:
    """``x`` flattened into a tuple of Python floats (hashable controller fields)."""
    return tuple(float(v) for v in np.asarray(x).reshape(-1))


def check_range(lo: np.ndarray, hi: np.ndarray, field: str) -> None:
    """ValueError naming ``field`` unless ``lo <= hi`` elementwise."""
    if np.any(lo > hi):
        raise ValueError(f"{field}: min must be <= max, got min={lo.tolist()} max={hi.tolist()}")


def check_nonneg(x: np.ndarray, field: str) -> None:
    """ValueError naming ``field`` unless every entry of ``x`` is finite and >= 0."""
    if np.any(~np.isfinite(x)) or np.any(x < 0):
        raise ValueError(f"{field}: must be finite and >= 0, got {np.asarray(x).tolist()}")


def check_choice(value: Any, choices: Sequence[Any], field: str) -> None:
    """ValueError naming ``field`` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{field}: expected one of {list(choices)}, got {value!r}")


def goal_mode_id(mode: str) -> int:
    """``"achieved"`` -> 0, ``"desired"`` -> 1 (stored as an int32 in controller states)."""
    check_choice(mode, GOAL_UPDATE_MODES, "goal_update_mode")
    return GOAL_UPDATE_MODES.index(mode)


def scale_action(action, input_min, input_max, output_min, output_max):
    """robosuite's ``scale_action``: clip to the input range, then map it affinely onto the output range.

    Elementwise; the limits broadcast against ``action`` (e.g. all ``(6,)`` for an OSC_POSE pose action).
    """
    imin, imax = jnp.asarray(input_min), jnp.asarray(input_max)
    omin, omax = jnp.asarray(output_min), jnp.asarray(output_max)
    scale = jnp.abs(omax - omin) / jnp.abs(imax - imin)
    out_tr = (omax + omin) / 2.0
    in_tr = (imax + imin) / 2.0
    a = jnp.clip(action, imin, imax)
    return (a - in_tr) * scale + out_tr


def check_action(action: jnp.ndarray, dim: int, who: str) -> jnp.ndarray:
    """Trace-time shape check: ``action`` must be ``(dim,)`` (vmap away any batch axis first)."""
    action = jnp.asarray(action)
    if action.shape != (dim,):
        raise ValueError(f"{who}: action must have shape ({dim},), got {action.shape}")
    return action


def all_finite(x: jnp.ndarray) -> jnp.ndarray:
    """Scalar bool: every entry of ``x`` is finite."""
    return jnp.all(jnp.isfinite(x))


def select(pred: jnp.ndarray, on_true: Any, on_false: Any) -> Any:
    """``where`` over two pytrees of the same structure (``pred`` a scalar bool)."""
    return jax.tree.map(lambda a, b: jnp.where(pred, a, b), on_true, on_false)


def critical_damping(kp: jnp.ndarray, ratio=1.0) -> jnp.ndarray:
    """``2 √kp · ratio`` (robosuite's kd), with a finite derivative at ``kp = 0`` (0 there, not ∞): a gain
    clipped to 0 (zero derivative) times √'s derivative would otherwise make every gradient NaN."""
    pos = kp > 0
    return jnp.where(pos, 2.0 * jnp.sqrt(jnp.where(pos, kp, 1.0)), 0.0) * ratio


def finite_torque(tau: jnp.ndarray, fallback: jnp.ndarray) -> jnp.ndarray:
    """Replaces non-finite entries of ``tau`` by ``fallback`` (itself made finite): NaN never reaches physics."""
    fallback = jnp.where(jnp.isfinite(fallback), fallback, 0.0)
    return jnp.where(jnp.isfinite(tau), tau, fallback)


@dataclasses.dataclass(frozen=True)
class Controller:
    """Fields and methods common to all arm controllers (robosuite's ``Controller`` base class).

    ``input_min/max``: the range the pose / joint part of an action is clipped to; ``output_min/max``: what
    that range is scaled onto (m and rad for OSC deltas, rad for JOINT_POSITION, rad/s for JOINT_VELOCITY,
    N·m for JOINT_TORQUE). Each is a tuple with one entry per action component of that part.
    """

    arm: arm_lib.Arm
    input_min: tuple[float, ...]
    input_max: tuple[float, ...]
    output_min: tuple[float, ...]
    output_max: tuple[float, ...]
    use_torque_compensation: bool = True

    name = "CONTROLLER"

    # -- limits --------------------------------------------------------------------------------
    @property
    def actuator_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(min, max)`` torque limits of the arm actuators, each (n,): their ``ctrlrange`` (N·m)."""
        return np.asarray(self.arm.ctrl_min), np.asarray(self.arm.ctrl_max)

    @property
    def control_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` of the action, each (action_dim,) (robosuite's ``control_limits``)."""
        return np.asarray(self.input_min), np.asarray(self.input_max)

    @property
    def action_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Alias of :attr:`control_limits`."""
        return self.control_limits

    @property
    def action_dim(self) -> int:
        """Length of the action vector (gain entries included for variable impedance)."""
        return len(self.control_limits[0])

    # -- helpers -------------------------------------------------------------------------------
    def scale_action(self, action: jnp.ndarray) -> jnp.ndarray:
        """Clips ``action`` (the pose / joint part, shaped like ``input_min``) to the input range and maps it
        onto the output range (units: see the class docstring)."""
        return scale_action(action, self.input_min, self.input_max, self.output_min, self.output_max)

    def clip_torques(self, tau: jnp.ndarray) -> jnp.ndarray:
        """Clips torques ``tau`` (n,) N·m to :attr:`actuator_limits`."""
        lo, hi = self.actuator_limits
        return jnp.clip(tau, lo, hi)

    def torque_compensation(self, m, d) -> jnp.ndarray:
        """``qfrc_bias`` of the arm dofs (gravity + Coriolis), read live: (n,) N·m."""
        return arm_lib.pick(d.qfrc_bias, self.arm.dof_idx)

    def _compensation(self, a: arm_lib.ArmState) -> jnp.ndarray:
        return a.bias if self.use_torque_compensation else jnp.zeros_like(a.bias)

    def _check(self, action) -> jnp.ndarray:
        return check_action(action, self.action_dim, self.name)

    def torque_to_ctrl(self, tau: jnp.ndarray) -> jnp.ndarray:
        """What robosuite's ``Robot.control`` writes into ``data.ctrl`` for the arm actuators: (n,), clipped."""
        return self.clip_torques(tau)


def gains(kp: Any, damping_ratio: Any, dim: int, kp_field: str = "kp") -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(kp, damping_ratio)`` arrays of length ``dim``."""
    kp = nums2array(kp, dim, kp_field)
    dr = nums2array(damping_ratio, dim, "damping_ratio")
    check_nonneg(kp, kp_field)
    check_nonneg(dr, "damping_ratio")
    return kp, dr


def limits(value: Any, dim: int, field: str) -> tuple[np.ndarray, np.ndarray]:
    """A robosuite ``(min, max)`` limits pair, each a scalar or a ``dim`` sequence."""
    if value is None or isinstance(value, (str, bytes)) or np.ndim(value) == 0 or len(value) != 2:
        raise ValueError(f"{field}: expected a (min, max) pair, got {value!r}")
    lo = nums2array(value[0], dim, f"{field}[0]")
    hi = nums2array(value[1], dim, f"{field}[1]")
    check_range(lo, hi, field)
    return lo, hi


def optional_box(value: Any, dim: int, field: str) -> Optional[tuple[tuple[float, ...], tuple[float, ...]]]:
    """An optional ``(2, dim)`` box (e.g. ``qpos_limits``), as a pair of tuples, or ``None``."""
    if value is None:
        return None
    lo, hi = limits(value, dim, field)
    return as_tuple(lo), as_tuple(hi)
