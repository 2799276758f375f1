"""Operational-space matrices (robosuite's ``control_utils.opspace_matrices`` / ``nullspace_torques``).

Every inverse of a task-space matrix is a pseudo-inverse of a symmetric PSD matrix computed from its
eigen-decomposition: eigenvalues with ``|λ| <= rtol * max|λ|`` are dropped (robosuite: ``np.linalg.pinv``
with ``rcond=1e-15``). At an exact singularity the torques stay finite; per arm, so a singular arm never
affects others in a batch. ``M`` is inverted through its Cholesky factor (it is SPD with armature).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import jax.scipy.linalg as jsl


def default_rtol(dtype) -> float:
    """robosuite's 1e-15 in float64; ``10 * 6 * eps`` (numpy's pinv default for 6x6) in float32."""
    return 1e-15 if jnp.dtype(dtype) == jnp.float64 else 60 * float(jnp.finfo(dtype).eps)


def psd_pinv(a: jnp.ndarray, rtol: float) -> jnp.ndarray:
    """Pseudo-inverse of a symmetric matrix (equals ``np.linalg.pinv(a, rtol)`` for symmetric ``a``)."""
    a = 0.5 * (a + a.T)
    w, v = jnp.linalg.eigh(a)
    keep = jnp.abs(w) > rtol * jnp.max(jnp.abs(w))
    inv = jnp.where(keep, 1.0 / jnp.where(keep, w, 1.0), 0.0)
    return (v * inv) @ v.T


class OpSpace(NamedTuple):
    lambda_full: jnp.ndarray  # (6, 6)
    lambda_pos: jnp.ndarray  # (3, 3)
    lambda_ori: jnp.ndarray  # (3, 3)
    minv_jt: jnp.ndarray  # (n, 6): M^-1 J^T
    J: jnp.ndarray  # (6, n)


def opspace(M: jnp.ndarray, J: jnp.ndarray, rtol: float) -> OpSpace:
    """Λ_full = pinv(J M⁻¹ Jᵀ), Λ_pos / Λ_ori = pinv of its diagonal 3x3 blocks."""
    cho = jsl.cho_factor(M, lower=True)
    minv_jt = jsl.cho_solve(cho, J.T)
    a = J @ minv_jt
    return OpSpace(
        lambda_full=psd_pinv(a, rtol),
        lambda_pos=psd_pinv(a[:3, :3], rtol),
        lambda_ori=psd_pinv(a[3:, 3:], rtol),
        minv_jt=minv_jt,
        J=J,
    )


def nullspace_torque(os: OpSpace, M, q0, q, qd, kp: float = 10.0) -> jnp.ndarray:
    """``Nᵀ M (kp (q0 - q) - 2√kp q̇)`` with ``N = I - M⁻¹ Jᵀ Λ_full J`` (robosuite's nullspace_torques)."""
    a = M @ (kp * (q0 - q) - 2.0 * jnp.sqrt(kp) * qd)
    # Nᵀ a = a - Jᵀ Λ_fullᵀ (M⁻¹Jᵀ)ᵀ a, without forming N.
    return a - os.J.T @ (os.lambda_full.T @ (os.minv_jt.T @ a))
