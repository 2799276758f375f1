"""Operational-space matrices (robosuite's ``control_utils.opspace_matrices`` / ``nullspace_torques``).

Every inverse of a task-space matrix is a pseudo-inverse of a symmetric PSD matrix with robosuite's
semantics (``np.linalg.pinv(a, rcond=1e-15)``: eigenvalues with ``|λ| <= rtol * max|λ|`` dropped). At an
exact singularity the torques stay finite, per arm, so a singular arm never affects others in a batch.

Speed: an eigen-decomposition is a LAPACK call per matrix on CPU (≈4 µs for 6x6, most of the
controller's time). :func:`psd_pinv` therefore inverts through an unrolled Cholesky factorisation
(elementwise ops that vectorise across the batch) and falls back to the eigen-decomposition only for
the matrices whose Cholesky pivots are tiny (relative pivot below ``FALLBACK_PIVOT``: far above the
truncation threshold, so the two paths agree wherever the fast one is taken). Under ``jax.vmap`` the
fallback runs only on the flagged arms (gathered, up to 1/16 of the batch; beyond that on all of
them), through ``jax.custom_batching.custom_vmap``. ``M`` (SPD, with armature) is always solved by
the unrolled Cholesky. ``method="eigh"`` keeps the plain eigen-decomposition everywhere (use it to
differentiate through the controller: custom_vmap has no derivative rule).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax import lax

FALLBACK_PIVOT = {"float64": 1e-9, "float32": 1e-3}
"""Relative Cholesky pivot (``pivot / max diag``) under which the eigen-decomposition is used."""


def default_rtol(dtype) -> float:
    """robosuite's 1e-15 in float64; ``10 * 6 * eps`` (numpy's pinv default for 6x6) in float32."""
    return 1e-15 if jnp.dtype(dtype) == jnp.float64 else 60 * float(jnp.finfo(dtype).eps)


def eigh_pinv(a: jnp.ndarray, rtol: float) -> jnp.ndarray:
    """Pseudo-inverse of symmetric ``a`` (..., n, n) from its eigen-decomposition (= numpy's pinv)."""
    a = 0.5 * (a + jnp.swapaxes(a, -1, -2))
    w, v = jnp.linalg.eigh(a)
    keep = jnp.abs(w) > rtol * jnp.max(jnp.abs(w), axis=-1, keepdims=True)
    inv = jnp.where(keep, 1.0 / jnp.where(keep, w, 1.0), 0.0)
    return (v * inv[..., None, :]) @ jnp.swapaxes(v, -1, -2)


def _cholesky(a: jnp.ndarray):
    """Unrolled Cholesky of SPD ``a`` (..., n, n): rows of L as dict entries, and the pivots (..., n)."""
    n = a.shape[-1]
    L, piv = {}, []
    for j in range(n):
        s = a[..., j, j]
        for k in range(j):
            s = s - L[j, k] * L[j, k]
        piv.append(s)
        d = jnp.sqrt(jnp.maximum(s, jnp.finfo(a.dtype).tiny))
        L[j, j] = d
        inv_d = 1.0 / d
        for i in range(j + 1, n):
            t = a[..., i, j]
            for k in range(j):
                t = t - L[i, k] * L[j, k]
            L[i, j] = t * inv_d
    return L, jnp.stack(piv, axis=-1)


def _cho_solve(L: dict, n: int, b: jnp.ndarray) -> jnp.ndarray:
    """Solves ``L Lᵀ x = b`` for ``b`` (..., n, k), forward then back substitution, row by row."""
    y = []
    for i in range(n):
        t = b[..., i, :]
        for k in range(i):
            t = t - L[i, k][..., None] * y[k]
        y.append(t / L[i, i][..., None])
    x = [None] * n
    for i in reversed(range(n)):
        t = y[i]
        for k in range(i + 1, n):
            t = t - L[k, i][..., None] * x[k]
        x[i] = t / L[i, i][..., None]
    return jnp.stack(x, axis=-2)


def spd_solve(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """``a⁻¹ b`` for SPD ``a`` (..., n, n) and ``b`` (..., n, k) by an unrolled Cholesky factorisation."""
    L, _ = _cholesky(a)
    return _cho_solve(L, a.shape[-1], b)


def _fast_inverse(a: jnp.ndarray, dtype_name: str):
    """(inverse through Cholesky, ok) for symmetric ``a`` (..., n, n); ok False where a pivot is tiny."""
    n = a.shape[-1]
    a = 0.5 * (a + jnp.swapaxes(a, -1, -2))
    L, piv = _cholesky(a)
    scale = jnp.max(jnp.abs(jnp.diagonal(a, axis1=-2, axis2=-1)), axis=-1)
    eye = jnp.broadcast_to(jnp.eye(n, dtype=a.dtype), a.shape)
    inv = _cho_solve(L, n, eye)
    ok = (jnp.min(piv, axis=-1) > FALLBACK_PIVOT[dtype_name] * scale) & jnp.all(jnp.isfinite(inv), axis=(-2, -1))
    return inv, ok


@functools.lru_cache(maxsize=None)
def _pinv_fn(rtol: float, dtype_name: str):
    @jax.custom_batching.custom_vmap
    def pinv(a):
        inv, ok = _fast_inverse(a, dtype_name)
        return lax.cond(ok, lambda: inv, lambda: eigh_pinv(a, rtol))

    @pinv.def_vmap
    def _batched(axis_size, in_batched, a):
        if not in_batched[0]:
            return pinv(a), False
        inv, ok = _fast_inverse(a, dtype_name)
        bad = ~ok
        n_bad = jnp.sum(bad)
        k = min(axis_size, max(8, axis_size // 16))

        def few():
            idx = jnp.nonzero(bad, size=k, fill_value=0)[0]
            fix = eigh_pinv(a[idx], rtol)
            return inv.at[idx].set(jnp.where(bad[idx][:, None, None], fix, inv[idx]))

        def every():
            return jnp.where(bad[:, None, None], eigh_pinv(a, rtol), inv)

        branch = jnp.where(n_bad == 0, 0, jnp.where(n_bad <= k, 1, 2))
        return lax.switch(branch, [lambda: inv, few, every]), True

    return pinv


def psd_pinv(a: jnp.ndarray, rtol: float, method: str = "auto") -> jnp.ndarray:
    """Pseudo-inverse of a symmetric PSD matrix ``a`` (n, n) (= ``np.linalg.pinv(a, rtol)``); see the module doc."""
    if method == "eigh":
        return eigh_pinv(a, rtol)
    if method != "auto":
        raise ValueError(f"pinv_method: expected 'auto' or 'eigh', got {method!r}")
    return _pinv_fn(float(rtol), jnp.dtype(a.dtype).name)(a)


class OpSpace(NamedTuple):
    """Operational-space matrices of one arm (world-frame task space: 3 position rows, then 3 rotation)."""

    lambda_full: jnp.ndarray  # (6, 6)
    lambda_pos: jnp.ndarray  # (3, 3)
    lambda_ori: jnp.ndarray  # (3, 3)
    minv_jt: jnp.ndarray  # (n, 6): M^-1 J^T
    J: jnp.ndarray  # (6, n)


def opspace(M: jnp.ndarray, J: jnp.ndarray, rtol: float, method: str = "auto") -> OpSpace:
    """Λ_full = pinv(J M⁻¹ Jᵀ), Λ_pos / Λ_ori = pinv of its diagonal 3x3 blocks; ``M`` (n, n), ``J`` (6, n)."""
    minv_jt = spd_solve(M, J.T)
    a = J @ minv_jt
    return OpSpace(
        lambda_full=psd_pinv(a, rtol, method),
        lambda_pos=psd_pinv(a[:3, :3], rtol, method),
        lambda_ori=psd_pinv(a[3:, 3:], rtol, method),
        minv_jt=minv_jt,
        J=J,
    )


def nullspace_torque(os: OpSpace, M, q0, q, qd, kp: float = 10.0) -> jnp.ndarray:
    """``Nᵀ M (kp (q0 - q) - 2√kp q̇)`` with ``N = I - M⁻¹ Jᵀ Λ_full J`` (robosuite's nullspace_torques).

    ``M`` (n, n); ``q0``, ``q`` (n,) rad; ``qd`` (n,) rad/s; ``kp`` 1/s². Returns (n,) N·m.
    """
    a = M @ (kp * (q0 - q) - 2.0 * jnp.sqrt(kp) * qd)
    # Nᵀ a = a - Jᵀ Λ_fullᵀ (M⁻¹Jᵀ)ᵀ a, without forming N.
    return a - os.J.T @ (os.lambda_full.T @ (os.minv_jt.T @ a))
