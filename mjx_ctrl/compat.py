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
* ``euler_ramp_exact``: robosuite's "euler" orientation ramp runs in float32 numpy (numba
  ``mat2quat`` with a float32 LAPACK eigensolver, ``quat_slerp`` on float32 quaternions, float32
  ``mat2euler``). With ``True`` (robosuite preset) :func:`euler_ramp` reproduces it bit for bit through a
  host callback (``jax.pure_callback``: numpy + LAPACK ``ssyevd``, as robosuite's numba code calls it);
  ``False`` computes the same formulas in JAX at full precision, without the host round trip, ~1e-7 rad
  from robosuite (5e-5..8e-4 N·m with default gains). Only used with ``interpolator="robosuite"``.
* ``delta_to_abs_ignores_mode`` (quirk D): ``compute_goal_ori`` branches on the controller's own goal
  update mode, ignoring the ``goal_update_mode`` argument of ``delta_to_abs_action``.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from mjx_ctrl import rotations


@dataclasses.dataclass(frozen=True)
class Quirks:
    """Which robosuite 1.5.1 behaviours to reproduce; the fields are described in the module docstring."""

    reset_goal_world_in_base: bool = True
    goal_ori_float32: bool = True
    interpolator: str = "robosuite"
    delta_to_abs_ignores_mode: bool = True
    euler_ramp_exact: bool = True


ROBOSUITE = Quirks()
CORRECTED = Quirks(
    reset_goal_world_in_base=False, goal_ori_float32=False, interpolator="corrected", delta_to_abs_ignores_mode=False,
    euler_ramp_exact=False,
)
PRESETS = {"robosuite": ROBOSUITE, "corrected": CORRECTED}


def resolve(quirks) -> Quirks:
    """``Quirks`` from a preset name or a ``Quirks``."""
    if isinstance(quirks, Quirks):
        return quirks
    if quirks in PRESETS:
        return PRESETS[quirks]
    raise ValueError(f"quirks: expected one of {list(PRESETS)} or a compat.Quirks, got {quirks!r}")


@jax.custom_jvp
def _f32(x: jnp.ndarray) -> jnp.ndarray:
    """Rounds to the nearest float32 while keeping the dtype (immune to XLA's FMA contraction). Its
    derivative is the identity (the rounding's own is zero almost everywhere): gradients see the float64
    formula that the rounding approximates."""
    return lax.reduce_precision(x, exponent_bits=8, mantissa_bits=23)


@_f32.defjvp
def _f32_jvp(primals, tangents):
    return _f32(primals[0]), tangents[0]


def axisangle2quat(v: jnp.ndarray) -> jnp.ndarray:
    """robosuite's ``axisangle2quat`` in its operation order: (3,) rad -> MuJoCo ``(w, x, y, z)`` (4,)."""
    sq = jnp.sum(v * v)
    zero = sq == 0
    angle = jnp.sqrt(jnp.where(zero, 1.0, sq)) * ~zero  # finite gradient at 0
    axis = v / jnp.where(zero, 1.0, angle)
    q = jnp.concatenate([jnp.cos(angle / 2.0)[None], axis * jnp.sin(angle / 2.0)])
    return jnp.where(zero, jnp.array([1.0, 0.0, 0.0, 0.0], v.dtype), q)


def quat2mat_f32(q_wxyz: jnp.ndarray) -> jnp.ndarray:
    """robosuite's numba ``quat2mat`` (float32 arithmetic, float64 output), bit for bit on XLA:CPU:
    ``(w, x, y, z)`` (4,) -> (3, 3)."""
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
    """``quat2mat(axisangle2quat(delta))``, robosuite's rotation (3, 3) for an axis-angle delta (3,) rad."""
    if quirks.goal_ori_float32:
        return quat2mat_f32(axisangle2quat(delta))
    return rotations.axis_angle_to_mat(delta)


def euler_ramp(start: jnp.ndarray, goal: jnp.ndarray, fraction: jnp.ndarray, exact: bool = True) -> jnp.ndarray:
    """robosuite's "euler" orientation interpolation of two 3-vectors (rad), at ``fraction`` in [0, 1].

    ``mat2euler(quat2mat(slerp(mat2quat(euler2mat(start)), mat2quat(euler2mat(goal)), f)))``, robosuite's
    ``LinearInterpolator`` with ``ori_interpolate="euler"`` (note ``euler2mat`` is intrinsic XYZ and
    ``mat2euler`` extrinsic xyz: they are not inverses). ``exact=True``: robosuite's float32 arithmetic bit
    for bit, computed on the host (:func:`euler_ramp_host` via ``jax.pure_callback``; vmaps; the result
    is float32-valued, in the input dtype). ``exact=False``: the same formulas in JAX at the input precision.
    """
    if exact:
        dtype = jnp.result_type(start, goal)
        shape = jnp.broadcast_shapes(start.shape, goal.shape)
        out = jax.ShapeDtypeStruct(shape, dtype)
        f = jnp.asarray(fraction, dtype)
        return jax.pure_callback(
            lambda a, b, c: euler_ramp_host(a, b, c).astype(dtype), out, start, goal, f, vmap_method="broadcast_all"
        )
    q0 = rotations.mat_to_quat(rotations.euler_to_mat(start))
    q1 = rotations.mat_to_quat(rotations.euler_to_mat(goal))
    q = rotations.quat_slerp(q0, q1, fraction)
    return rotations.mat_to_euler(rotations.quat_to_mat(q))


# -- robosuite's float32 orientation helpers on the host (numpy), bit for bit ------------------------------
# Their operation order and roundings follow robosuite 1.5.1's utils/transform_utils.py: numba mat2quat
# (float32 K, LAPACK ssyevd through scipy, as numba calls it) and quat2mat (float32 products, dot products
# with float64 accumulation), plain-numpy quat_slerp/unit_vector (float32 arrays scaled by Python floats,
# which NumPy 2 rounds to float32 first) and mat2euler (float32 matrix, libm atan2, float32 output).
# Checked bit-exact against robosuite on 20,000 random ramps (tests/test_parity.py replays the fixtures).

_EPS = float(np.finfo(float).eps * 4.0)
_atan2 = np.frompyfunc(math.atan2, 2, 1)
_acos = np.frompyfunc(math.acos, 1, 1)
_sin = np.frompyfunc(math.sin, 1, 1)


def _dot32(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """float32 ``np.dot`` of 4-vectors as robosuite sees it: float32 products, float64 sum, float32 result."""
    return (a.astype(np.float32) * b.astype(np.float32)).astype(np.float64).sum(-1).astype(np.float32)


def _euler2mat_np(e: np.ndarray) -> np.ndarray:
    ai, aj, ak = -e[..., 2], -e[..., 1], -e[..., 0]
    si, sj, sk = np.sin(ai), np.sin(aj), np.sin(ak)
    ci, cj, ck = np.cos(ai), np.cos(aj), np.cos(ak)
    cc, cs, sc, ss = ci * ck, ci * sk, si * ck, si * sk
    return np.stack([
        np.stack([cj * ci, cj * si, -sj], -1),
        np.stack([sj * cs - sc, sj * ss + cc, cj * sk], -1),
        np.stack([sj * cc + ss, sj * sc - cs, cj * ck], -1),
    ], -2)


def _mat2quat_np(r: np.ndarray) -> np.ndarray:
    """(N, 3, 3) float64 -> (N, 4) float32 xyzw (robosuite's numba mat2quat)."""
    from scipy.linalg import lapack

    m = r.astype(np.float32)
    g = lambda i, j: m[:, i, j]  # noqa: E731
    z = np.zeros_like(g(0, 0))
    k = np.stack([
        np.stack([g(0, 0) - g(1, 1) - g(2, 2), z, z, z], -1),
        np.stack([g(0, 1) + g(1, 0), g(1, 1) - g(0, 0) - g(2, 2), z, z], -1),
        np.stack([g(0, 2) + g(2, 0), g(1, 2) + g(2, 1), g(2, 2) - g(0, 0) - g(1, 1), z], -1),
        np.stack([g(2, 1) - g(1, 2), g(0, 2) - g(2, 0), g(1, 0) - g(0, 1), g(0, 0) + g(1, 1) + g(2, 2)], -1),
    ], -2)
    k /= np.float32(3.0)
    out = np.empty((k.shape[0], 4), np.float32)
    for n in range(k.shape[0]):
        w, v, _ = lapack.ssyevd(k[n], compute_v=1, lower=1)
        q = v[[3, 0, 1, 2], np.argmax(w)]
        out[n] = (-q if q[0] < 0.0 else q)[[1, 2, 3, 0]]
    return out


def _unit_np(q: np.ndarray) -> np.ndarray:
    q = q.astype(np.float32)
    return q / np.sqrt(_dot32(q, q).astype(np.float64)).astype(np.float32)[:, None]


def _slerp_np(q0: np.ndarray, q1: np.ndarray, f: np.ndarray) -> np.ndarray:
    q0, q1 = _unit_np(q0), _unit_np(q1)
    d = _dot32(q0, q1)
    parallel = np.abs(np.abs(d.astype(np.float64)) - 1.0) < _EPS
    flip = d < 0.0
    q1f = np.where(flip[:, None], q1 * np.float32(-1.0), q1)
    angle = _acos(np.clip(np.abs(d), -1, 1).astype(np.float64)).astype(np.float64)
    tiny = np.abs(angle) < _EPS
    safe = np.where(tiny, 1.0, angle)
    isin = 1.0 / _sin(safe).astype(np.float64)
    c0 = (_sin((1.0 - f) * safe).astype(np.float64) * isin).astype(np.float32)
    c1 = (_sin(f * safe).astype(np.float64) * isin).astype(np.float32)
    out = q0 * c0[:, None] + q1f * c1[:, None]
    out = np.where((parallel | tiny)[:, None], q0, out)
    out = np.where((f == 1.0)[:, None], q1, out)
    return np.where((f == 0.0)[:, None], q0, out).astype(np.float32)


def _quat2mat_np(qx: np.ndarray) -> np.ndarray:
    q = qx.astype(np.float32)[:, [3, 0, 1, 2]]
    n = _dot32(q, q)
    q = (q.astype(np.float64) * np.sqrt(2.0 / np.where(n < _EPS, 1.0, n).astype(np.float64))[:, None]).astype(np.float32)
    q2 = q[:, :, None] * q[:, None, :]
    Q = lambda i, j: q2[:, i, j]  # noqa: E731
    w = lambda x: x.astype(np.float64)  # noqa: E731
    r = np.stack([
        np.stack([1.0 - w(Q(2, 2)) - Q(3, 3), w(Q(1, 2) - Q(3, 0)), w(Q(1, 3) + Q(2, 0))], -1),
        np.stack([w(Q(1, 2) + Q(3, 0)), 1.0 - w(Q(1, 1)) - Q(3, 3), w(Q(2, 3) - Q(1, 0))], -1),
        np.stack([w(Q(1, 3) - Q(2, 0)), w(Q(2, 3) + Q(1, 0)), 1.0 - w(Q(1, 1)) - Q(2, 2)], -1),
    ], -2)
    return np.where((n < _EPS)[:, None, None], np.eye(3), r)


def _mat2euler_np(r: np.ndarray) -> np.ndarray:
    m = r.astype(np.float32)
    w = lambda x: x.astype(np.float64)  # noqa: E731
    cy = np.sqrt(w(m[:, 0, 0] * m[:, 0, 0] + m[:, 1, 0] * m[:, 1, 0]))
    big = cy > _EPS
    ax = np.where(big, _atan2(w(m[:, 2, 1]), w(m[:, 2, 2])), _atan2(w(-m[:, 1, 2]), w(m[:, 1, 1]))).astype(np.float64)
    ay = _atan2(w(-m[:, 2, 0]), cy).astype(np.float64)
    az = np.where(big, _atan2(w(m[:, 1, 0]), w(m[:, 0, 0])), 0.0).astype(np.float64)
    return np.stack([ax, ay, az], -1).astype(np.float32)


def euler_ramp_host(start, goal, fraction) -> np.ndarray:
    """robosuite's float32 Euler ramp in numpy, bit for bit: (..., 3) start and goal (rad), (...) fraction."""
    start, goal, fraction = np.broadcast_arrays(np.asarray(start, np.float64), np.asarray(goal, np.float64),
                                                np.asarray(fraction, np.float64)[..., None])
    shape = start.shape
    s, g, f = start.reshape(-1, 3), goal.reshape(-1, 3), fraction.reshape(-1, 3)[:, 0]
    q = _slerp_np(_mat2quat_np(_euler2mat_np(s)), _mat2quat_np(_euler2mat_np(g)), f)
    return _mat2euler_np(_quat2mat_np(q)).reshape(shape)
