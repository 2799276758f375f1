"""Operational-space matrices (robosuite's ``control_utils.opspace_matrices`` / ``nullspace_torques``).

Every inverse of a task-space matrix is a pseudo-inverse of a symmetric PSD matrix with robosuite's
semantics (``np.linalg.pinv(a, rcond=1e-15)``: eigenvalues with ``|λ| <= rtol * max|λ|`` dropped). At an
exact singularity the torques stay finite, per arm, so a singular arm never affects others in a batch.

Speed: an eigen-decomposition is a LAPACK call per matrix on CPU (≈4 µs for 6x6, most of the
controller's time). :func:`psd_pinv` therefore inverts through an unrolled Cholesky factorisation and
the inverse of its factor (elementwise ops that vectorise across the batch, then small products), and
falls back to the eigen-decomposition only for the matrices that could be near the truncation: a
relative Cholesky pivot below ``FALLBACK_PIVOT``, or a condition estimate ``trace(a⁻¹) max(diag a)`` (at
least cond / n) above ``min(MAX_COND, 0.5 / (n rtol))``, so that wherever the fast path is taken no
eigenvalue is within 2x of the truncation and the two paths agree. (The pivot test alone misses some
exactly rank-deficient matrices, whose rounded pivots can stay near 1e-9 in float64.) Under ``jax.vmap``
the fallback runs only on the flagged arms (gathered into the smaller of 1/128 and 1/16 of the batch
that holds them; beyond that on all of them), through ``jax.custom_batching.custom_vmap``. ``M`` (SPD,
with armature) is always inverted through its Cholesky factor. ``method="eigh"`` keeps the plain
eigen-decomposition everywhere (use it to differentiate through the controller: custom_vmap has no
derivative rule).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax import lax

from mjx_ctrl.linalg import mm, mv, tmv

FALLBACK_PIVOT = {"float64": 1e-9, "float32": 1e-3}
"""Relative Cholesky pivot (``pivot / max diag``) under which the eigen-decomposition is used."""
MAX_COND = {"float64": 1e12, "float32": 1e4}
"""Condition estimate above which the eigen-decomposition is used (capped by ``0.5 / (n rtol)``)."""


def default_rtol(dtype) -> float:
    """robosuite's 1e-15 in float64; ``10 * 6 * eps`` (numpy's pinv default for 6x6) in float32."""
    return 1e-15 if jnp.dtype(dtype) == jnp.float64 else 60 * float(jnp.finfo(dtype).eps)


def eigh_pinv(a: jnp.ndarray, rtol: float) -> jnp.ndarray:
    """Pseudo-inverse of symmetric ``a`` (..., n, n) from its eigen-decomposition (= numpy's pinv)."""
    a = 0.5 * (a + jnp.swapaxes(a, -1, -2))
    w, v = jnp.linalg.eigh(a)
    keep = jnp.abs(w) > rtol * jnp.max(jnp.abs(w), axis=-1, keepdims=True)
    inv = jnp.where(keep, 1.0 / jnp.where(keep, w, 1.0), 0.0)
    return mm(v * inv[..., None, :], jnp.swapaxes(v, -1, -2))


def _cholesky(a: jnp.ndarray):
    """Unrolled Cholesky of SPD ``a`` (..., n, n): entries of L as a dict ``{(i, j): (...,)}``, and the
    pivots (..., n)."""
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


def cholesky_inverse_factor(a: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """``(L⁻¹, pivots)`` for SPD ``a`` (..., n, n) = L Lᵀ: ``L⁻¹`` (..., n, n) lower triangular, so that
    ``a⁻¹ = L⁻ᵀ L⁻¹``; the squared Cholesky pivots (..., n) tell how close ``a`` is to singular.

    Written as unrolled scalar operations over the batch, then small products (:mod:`mjx_ctrl.linalg`):
    on CPU this is several times faster than a factorisation followed by substitution for each
    right-hand side, and it has no LAPACK call."""
    n = a.shape[-1]
    L, piv = _cholesky(a)
    Li = {}
    for i in range(n):
        Li[i, i] = 1.0 / L[i, i]
        for j in range(i):
            t = L[i, j] * Li[j, j]
            for k in range(j + 1, i):
                t = t + L[i, k] * Li[k, j]
            Li[i, j] = -t * Li[i, i]
    z = jnp.zeros_like(L[0, 0])
    rows = [jnp.stack([Li[i, j] if j <= i else z for j in range(n)], axis=-1) for i in range(n)]
    return jnp.stack(rows, axis=-2), piv


def spd_solve(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """``a⁻¹ b`` for SPD ``a`` (..., n, n) and ``b`` (..., n, k), through :func:`cholesky_inverse_factor`."""
    li, _ = cholesky_inverse_factor(a)
    return mm(jnp.swapaxes(li, -1, -2), mm(li, b))


def _fast_inverse(a: jnp.ndarray, rtol: float, dtype_name: str):
    """(inverse through Cholesky, ok) for symmetric ``a`` (..., n, n); ok False where a pivot is tiny or
    the condition estimate is large (see the module doc)."""
    a = 0.5 * (a + jnp.swapaxes(a, -1, -2))
    n = a.shape[-1]
    li, piv = cholesky_inverse_factor(a)
    scale = jnp.max(jnp.abs(jnp.diagonal(a, axis1=-2, axis2=-1)), axis=-1)
    inv = mm(jnp.swapaxes(li, -1, -2), li)
    cond = jnp.trace(inv, axis1=-2, axis2=-1) * scale
    ok = ((jnp.min(piv, axis=-1) > FALLBACK_PIVOT[dtype_name] * scale)
          & (cond < (min(MAX_COND[dtype_name], 0.5 / (n * rtol)) if rtol > 0 else MAX_COND[dtype_name]))
          & jnp.all(jnp.isfinite(inv), axis=(-2, -1)))
    return inv, ok


def gather_sizes(batch: int) -> list[int]:
    """How many flagged matrices the batched fallback gathers for its eigen-decomposition: ``cap // 8``
    if they fit, else ``cap = batch // 16`` (at least 8), beyond that the whole batch. The fallback's cost
    is the gathered count; two sizes, not more, because each adds an eigen-decomposition to compile."""
    cap = min(batch, max(8, batch // 16))
    return [cap // 8, cap] if cap // 8 >= 8 else [cap]


@functools.lru_cache(maxsize=None)
def _pinv_fn(rtol: float, dtype_name: str):
    @jax.custom_batching.custom_vmap
    def pinv(a):
        inv, ok = _fast_inverse(a, rtol, dtype_name)
        return lax.cond(ok, lambda: inv, lambda: eigh_pinv(a, rtol))

    @pinv.def_vmap
    def _batched(axis_size, in_batched, a):
        if not in_batched[0]:
            return pinv(a), False
        inv, ok = _fast_inverse(a, rtol, dtype_name)
        bad = ~ok
        n_bad = jnp.sum(bad)
        sizes = gather_sizes(axis_size)

        def few(k):
            idx = jnp.nonzero(bad, size=k, fill_value=0)[0]
            fix = eigh_pinv(a[idx], rtol)
            return inv.at[idx].set(jnp.where(bad[idx][:, None, None], fix, inv[idx]))

        def every():
            return jnp.where(bad[:, None, None], eigh_pinv(a, rtol), inv)

        # 0: none flagged; i + 1: the smallest gather size >= n_bad; len(sizes) + 1: all of them
        branch = jnp.where(n_bad == 0, 0, 1 + jnp.sum(n_bad > jnp.asarray(sizes)))
        return lax.switch(branch, [lambda: inv] + [functools.partial(few, k) for k in sizes] + [every]), True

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
    # M = L Lᵀ, W = L⁻¹ Jᵀ: J M⁻¹ Jᵀ = Wᵀ W (symmetric PSD by construction), M⁻¹ Jᵀ = L⁻ᵀ W.
    li, _ = cholesky_inverse_factor(M)
    w = mm(li, J.T)
    minv_jt = mm(jnp.swapaxes(li, -1, -2), w)
    a = mm(w.T, w)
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
    a = mv(M, kp * (q0 - q) - 2.0 * jnp.sqrt(kp) * qd)
    # Nᵀ a = a - Jᵀ Λ_fullᵀ (M⁻¹Jᵀ)ᵀ a, without forming N.
    return a - tmv(os.J, tmv(os.lambda_full, tmv(os.minv_jt, a)))
