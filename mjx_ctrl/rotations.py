"""Rotation helpers in jnp.

Conventions (the whole package uses them):

* Quaternions are MuJoCo's ``(w, x, y, z)``, unit norm. robosuite's ``(x, y, z, w)`` appears only in
  :mod:`mjx_ctrl.compat`.
* Rotation matrices are ``(3, 3)`` and map a vector from the rotated frame into the reference frame
  (MuJoCo's ``xmat``: ``v_world = R @ v_body``).
* An axis-angle vector ``v`` is ``angle * axis`` with ``angle = |v|`` in radians.
* Euler angles: ``euler_to_mat`` is robosuite's ``euler2mat`` (intrinsic X-Y-Z, ``Rx(e0) Ry(e1) Rz(e2)``);
  ``mat_to_euler`` is robosuite's ``mat2euler(R, "sxyz")`` (extrinsic x-y-z, ``R = Rz(e2) Ry(e1) Rx(e0)``).
  The two are *not* inverses of each other (robosuite's convention, kept on purpose).

Every function is NaN-free for every finite input, including the zero rotation, and works under
``jit``/``vmap`` and in float32 and float64 (the dtype follows the input).
"""

from __future__ import annotations

import jax.numpy as jnp

from mjx_ctrl.linalg import mm


def _safe_norm(v: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Returns ``(|v|, is_zero)``; the norm's gradient is finite at 0."""
    sq = jnp.sum(v * v, axis=-1)
    is_zero = sq == 0
    return jnp.sqrt(jnp.where(is_zero, 1.0, sq)) * (~is_zero), is_zero


def skew(v: jnp.ndarray) -> jnp.ndarray:
    """The cross-product matrix, (..., 3) -> (..., 3, 3): ``skew(a) @ b == cross(a, b)``."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = jnp.zeros_like(x)
    return jnp.stack([jnp.stack([o, -z, y], -1), jnp.stack([z, o, -x], -1), jnp.stack([-y, x, o], -1)], -2)


def quat_to_mat(q: jnp.ndarray) -> jnp.ndarray:
    """Unit quaternion ``(w, x, y, z)`` (..., 4) -> rotation matrix (..., 3, 3). The input is normalised first
    (the zero quaternion gives the identity)."""
    n = jnp.sum(q * q, axis=-1, keepdims=True)
    q = q * jnp.where(n > 0, 1.0 / jnp.sqrt(jnp.where(n > 0, n, 1.0)), 0.0)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    is_zero = n[..., 0] == 0
    w = jnp.where(is_zero, 1.0, w)
    return jnp.stack(
        [
            jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            jnp.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            jnp.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def mat_to_quat(r: jnp.ndarray) -> jnp.ndarray:
    """Rotation matrix (..., 3, 3) -> unit quaternion ``(w, x, y, z)`` (..., 4) with ``w >= 0`` (Shepperd's method)."""
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    tr = m00 + m11 + m22
    # Four candidate (unnormalised) quaternions; pick the one with the largest pivot.
    cands = jnp.stack(
        [
            jnp.stack([1 + tr, r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], -1),
            jnp.stack([r[..., 2, 1] - r[..., 1, 2], 1 + m00 - m11 - m22, r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0]], -1),
            jnp.stack([r[..., 0, 2] - r[..., 2, 0], r[..., 0, 1] + r[..., 1, 0], 1 - m00 + m11 - m22, r[..., 1, 2] + r[..., 2, 1]], -1),
            jnp.stack([r[..., 1, 0] - r[..., 0, 1], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1], 1 - m00 - m11 + m22], -1),
        ],
        -2,
    )
    pivots = jnp.stack([1 + tr, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    idx = jnp.argmax(pivots, axis=-1)
    q = sum(jnp.where((idx == k)[..., None], cands[..., k, :], 0.0) for k in range(4))  # a select, no gather
    q = q / jnp.linalg.norm(q, axis=-1, keepdims=True)
    return jnp.where(q[..., :1] < 0, -q, q)


def quat_mul(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """Hamilton product ``a ⊗ b`` of ``(w, x, y, z)`` quaternions (..., 4) (rotation ``b`` first, then ``a``)."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return jnp.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def axis_angle_to_quat(v: jnp.ndarray) -> jnp.ndarray:
    """Axis-angle ``angle * axis`` (..., 3) rad -> quaternion ``(w, x, y, z)`` (..., 4); zero gives identity."""
    angle, is_zero = _safe_norm(v)
    half = 0.5 * angle
    # sin(half)/angle, with its limit 1/2 at 0.
    k = jnp.where(is_zero, 0.5, jnp.sin(half) / jnp.where(is_zero, 1.0, angle))
    return jnp.concatenate([jnp.cos(half)[..., None], v * k[..., None]], -1)


def quat_to_axis_angle(q: jnp.ndarray) -> jnp.ndarray:
    """Quaternion ``(w, x, y, z)`` (..., 4) -> axis-angle (..., 3), angle in [0, 2π) rad (robosuite's
    ``quat2axisangle``; the quaternion is assumed unit)."""
    w = jnp.clip(q[..., 0], -1.0, 1.0)
    den2 = 1.0 - w * w
    is_zero = den2 <= 0
    # 2 acos(w) / sqrt(1 - w²) -> 2 as w -> 1 (the identity); both where()s keep the gradient finite there.
    w_safe = jnp.where(is_zero, 0.0, w)
    k = jnp.where(is_zero, 2.0, 2.0 * jnp.arccos(w_safe) / jnp.sqrt(jnp.where(is_zero, 1.0, den2)))
    return q[..., 1:] * k[..., None]


def axis_angle_to_mat(v: jnp.ndarray) -> jnp.ndarray:
    """Axis-angle (..., 3) rad -> rotation matrix (..., 3, 3)."""
    return quat_to_mat(axis_angle_to_quat(v))


def mat_to_axis_angle(r: jnp.ndarray) -> jnp.ndarray:
    """Rotation matrix (..., 3, 3) -> axis-angle (..., 3) with angle in [0, π] rad."""
    return quat_to_axis_angle(mat_to_quat(r))


def orientation_error(desired: jnp.ndarray, current: jnp.ndarray) -> jnp.ndarray:
    """robosuite's ``orientation_error``: ``0.5 * Σ_i current[:, i] × desired[:, i]``.

    ``desired``, ``current``: rotation matrices (..., 3, 3) in the same frame (world for OSC); returns (..., 3)
    in that frame. Equals ``sin(θ) k`` where ``desired @ current.T = Rot(k, θ)``: its norm peaks at 90°.
    """
    return 0.5 * (
        jnp.cross(current[..., :, 0], desired[..., :, 0])
        + jnp.cross(current[..., :, 1], desired[..., :, 1])
        + jnp.cross(current[..., :, 2], desired[..., :, 2])
    )


def quat_slerp(q0: jnp.ndarray, q1: jnp.ndarray, fraction: jnp.ndarray) -> jnp.ndarray:
    """Shortest-path spherical interpolation between unit quaternions (..., 4) (any convention);
    ``fraction`` in [0, 1], a scalar or (...,). Returns a unit quaternion (..., 4)."""
    q0 = q0 / jnp.linalg.norm(q0, axis=-1, keepdims=True)
    q1 = q1 / jnp.linalg.norm(q1, axis=-1, keepdims=True)
    d = jnp.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = jnp.where(d < 0, -q1, q1)
    d = jnp.abs(d)
    angle = jnp.arccos(jnp.clip(d, -1.0, 1.0))
    small = angle < 1e-6
    s = jnp.sin(jnp.where(small, 1.0, angle))
    f = jnp.asarray(fraction)[..., None] if jnp.ndim(fraction) else fraction
    w0 = jnp.where(small, 1.0 - f, jnp.sin((1.0 - f) * angle) / s)
    w1 = jnp.where(small, f, jnp.sin(f * angle) / s)
    q = w0 * q0 + w1 * q1
    return q / jnp.linalg.norm(q, axis=-1, keepdims=True)


def euler_to_mat(e: jnp.ndarray) -> jnp.ndarray:
    """robosuite's ``euler2mat``: angles (..., 3) rad -> (..., 3, 3), intrinsic X-Y-Z, ``Rx(e0) @ Ry(e1) @ Rz(e2)``."""
    return mm(mm(_rx(e[..., 0]), _ry(e[..., 1])), _rz(e[..., 2]))


def mat_to_euler(r: jnp.ndarray) -> jnp.ndarray:
    """robosuite's ``mat2euler(R, "sxyz")``: (..., 3, 3) -> extrinsic x-y-z angles ``(a, b, c)`` (..., 3) rad
    with ``R = Rz(c) Ry(b) Rx(a)``."""
    cy = jnp.sqrt(r[..., 0, 0] ** 2 + r[..., 1, 0] ** 2)
    eps = 4 * jnp.finfo(jnp.float64).eps
    regular = cy > eps
    ax = jnp.where(regular, jnp.arctan2(r[..., 2, 1], r[..., 2, 2]), jnp.arctan2(-r[..., 1, 2], r[..., 1, 1]))
    ay = jnp.arctan2(-r[..., 2, 0], cy)
    az = jnp.where(regular, jnp.arctan2(r[..., 1, 0], r[..., 0, 0]), 0.0)
    return jnp.stack([ax, ay, az], -1)


def _rx(a):
    c, s, o, i = jnp.cos(a), jnp.sin(a), jnp.zeros_like(a), jnp.ones_like(a)
    return jnp.stack([jnp.stack([i, o, o], -1), jnp.stack([o, c, -s], -1), jnp.stack([o, s, c], -1)], -2)


def _ry(a):
    c, s, o, i = jnp.cos(a), jnp.sin(a), jnp.zeros_like(a), jnp.ones_like(a)
    return jnp.stack([jnp.stack([c, o, s], -1), jnp.stack([o, i, o], -1), jnp.stack([-s, o, c], -1)], -2)


def _rz(a):
    c, s, o, i = jnp.cos(a), jnp.sin(a), jnp.zeros_like(a), jnp.ones_like(a)
    return jnp.stack([jnp.stack([c, -s, o], -1), jnp.stack([s, c, o], -1), jnp.stack([o, o, i], -1)], -2)
