"""robosuite 1.5.1 behaviour kept for parity, in one place.

Every deviation of robosuite from "the obvious correct thing" that mjx_ctrl reproduces is a field of
:class:`Quirks`. Controllers take ``quirks=ROBOSUITE`` (the default: torque-for-torque parity with
robosuite) or ``quirks=CORRECTED``; ``from_config`` accepts ``"quirks": "robosuite" | "corrected"``.

Bugs that make a robosuite feature unusable are fixed unconditionally and are not listed here
(docs/quirks.md lists both):

* C: absolute input + variable impedance reads the pose from the gain entries (fixed: the pose is
  the part of the action after the gains, as in robosuite 1.5.2).
* E: with ``input_ref_frame="base"`` and interpolation, the interpolated base-frame goal is used as a
  world position (fixed: it is mapped through the base pose first).
* F: IK_POSE feeds absolute joint targets into a delta joint controller and drifts (fixed: see ik.py).

The kept quirks (``Quirks`` fields):

* ``reset_goal_world_in_base`` (quirk B): ``reset_goal`` stores the *world* end-effector pose in the
  goal even in the base frame. Harmless with the default "achieved" goal update; in "desired" mode the
  first delta is added to that world pose read as a base-frame one.
* ``goal_ori_float32``: robosuite turns the delta rotation into a matrix with a float32 ``quat2mat``
  (numba); the goal orientation carries its rounding (~1e-7). :func:`quat2mat_f32` reproduces it
  bit for bit; without it torques differ by up to ~4e-6 N·m.
* ``interpolator``: ``"robosuite"`` ramps (start from the previous goal, fractions 1/5, 1/4, ...; the
  OSC orientation ramp interpolates the orientation-error vector as Euler angles and uses it open loop)
  or ``"corrected"`` ones (start from the value reached, equal fractions; orientation slerped and the
  error closed around the measured orientation), see interpolators.py.
* ``delta_to_abs_ignores_mode`` (quirk D): ``compute_goal_ori`` branches on the controller's own goal
  update mode, ignoring the ``goal_update_mode`` argument of ``delta_to_abs_action``.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
from jax import lax

from mjx_ctrl import rotations


@dataclasses.dataclass(frozen=True)
class Quirks:
    reset_goal_world_in_base: bool = True
    goal_ori_float32: bool = True
    interpolator: str = "robosuite"
    delta_to_abs_ignores_mode: bool = True


ROBOSUITE = Quirks()
CORRECTED = Quirks(
    reset_goal_world_in_base=False, goal_ori_float32=False, interpolator="corrected", delta_to_abs_ignores_mode=False
)
PRESETS = {"robosuite": ROBOSUITE, "corrected": CORRECTED}


def resolve(quirks) -> Quirks:
    """``Quirks`` from a preset name or a ``Quirks``."""
    if isinstance(quirks, Quirks):
        return quirks
    if quirks in PRESETS:
        return PRESETS[quirks]
    raise ValueError(f"quirks: expected one of {list(PRESETS)} or a compat.Quirks, got {quirks!r}")


def _f32(x: jnp.ndarray) -> jnp.ndarray:
    """Rounds to the nearest float32 while keeping the dtype (immune to XLA's FMA contraction)."""
    return lax.reduce_precision(x, exponent_bits=8, mantissa_bits=23)


def axisangle2quat(v: jnp.ndarray) -> jnp.ndarray:
    """robosuite's ``axisangle2quat`` in its operation order; returns MuJoCo ``(w, x, y, z)``."""
    angle = jnp.sqrt(jnp.sum(v * v))
    zero = angle == 0
    axis = v / jnp.where(zero, 1.0, angle)
    q = jnp.concatenate([jnp.cos(angle / 2.0)[None], axis * jnp.sin(angle / 2.0)])
    return jnp.where(zero, jnp.array([1.0, 0.0, 0.0, 0.0], v.dtype), q)


def quat2mat_f32(q_wxyz: jnp.ndarray) -> jnp.ndarray:
    """robosuite's numba ``quat2mat`` (float32 arithmetic, float64 output), bit for bit on XLA:CPU."""
    q = _f32(q_wxyz)
    sq = _f32(q * q)
    n = _f32(((sq[0] + sq[1]) + sq[2]) + sq[3])
    eps = 4 * jnp.finfo(jnp.float64).eps
    q = _f32(q * jnp.sqrt(2.0 / jnp.where(n < eps, 1.0, n)))
    q2 = _f32(q[:, None] * q[None, :])
    w, x, y, z = 0, 1, 2, 3

    def off(a, b, sign):
        return _f32(q2[a] + sign * q2[b])

    r = jnp.stack(
        [
            jnp.stack([1.0 - q2[y, y] - q2[z, z], off((x, y), (z, w), -1), off((x, z), (y, w), 1)]),
            jnp.stack([off((x, y), (z, w), 1), 1.0 - q2[x, x] - q2[z, z], off((y, z), (x, w), -1)]),
            jnp.stack([off((x, z), (y, w), -1), off((y, z), (x, w), 1), 1.0 - q2[x, x] - q2[y, y]]),
        ]
    )
    return jnp.where(n < eps, jnp.eye(3, dtype=q_wxyz.dtype), r)


def delta_rotation(delta: jnp.ndarray, quirks: Quirks) -> jnp.ndarray:
    """``quat2mat(axisangle2quat(delta))``, robosuite's rotation for an axis-angle delta (rad)."""
    if quirks.goal_ori_float32:
        return quat2mat_f32(axisangle2quat(delta))
    return rotations.axis_angle_to_mat(delta)


def euler_ramp(start: jnp.ndarray, goal: jnp.ndarray, fraction: jnp.ndarray) -> jnp.ndarray:
    """robosuite's "euler" orientation interpolation of two 3-vectors (float64 arithmetic).

    ``mat2euler(quat2mat(slerp(mat2quat(euler2mat(start)), mat2quat(euler2mat(goal)), f)))``.
    robosuite's float32 ``mat2quat`` (a float32 LAPACK eigensolver) and ``mat2euler`` are not
    reproduced bit for bit: expect ~1e-7 rad differences in the result.
    """
    q0 = rotations.mat_to_quat(rotations.euler_to_mat(start))
    q1 = rotations.mat_to_quat(rotations.euler_to_mat(goal))
    q = rotations.quat_slerp(q0, q1, fraction)
    return rotations.mat_to_euler(rotations.quat_to_mat(q))
