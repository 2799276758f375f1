"""Small dense linear algebra for the controllers, written for ``jax.vmap`` over thousands of arms.

Two rules shape everything here:

* **Products** are broadcast-multiply-and-sum (:func:`mm`, :func:`mv`, :func:`tmv`). Under ``jax.vmap`` a
  ``(6, 7) @ (7, 6)`` becomes a batched ``dot_general``, which XLA:CPU lowers to one library matmul per
  matrix (2.8 ms at B=4096 on a 2-core CPU, against 0.16 ms for the same product as a fused multiply and
  reduction). On GPU the form fuses as well and runs in full float32 (no TF32 rounding of ``@``).
* **Factorisations** (:func:`cholesky`, :func:`qr_r`) are unrolled over the columns, with no
  data-dependent control flow: every arm of a batch runs the same instructions whatever its state, nothing
  waits on the host, and ``jax.grad`` / ``jax.jacfwd`` pass through. Each step works on whole columns
  (and, in :func:`qr_r`, on the block of remaining columns at once) rather than on scalar entries: on
  XLA:CPU the scalar form ran at the same speed but its reverse-mode derivative (the controller's torque
  w.r.t. M and J at B=256) took 46 s to compile against 5 s, because XLA recomputes the long scalar chains
  in every fused loop that needs them.

Shapes are per arm (n <= 9 joints, 6 task rows); leading batch dimensions are carried along.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import lax


def mm(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """``a @ b`` for ``a`` (..., n, k) and ``b`` (..., k, m)."""
    return jnp.sum(a[..., :, :, None] * b[..., None, :, :], axis=-2)


def mv(a: jnp.ndarray, x: jnp.ndarray) -> jnp.ndarray:
    """``a @ x`` for ``a`` (..., n, k) and ``x`` (..., k)."""
    return jnp.sum(a * x[..., None, :], axis=-1)


def tmv(a: jnp.ndarray, x: jnp.ndarray) -> jnp.ndarray:
    """``aᵀ @ x`` for ``a`` (..., k, n) and ``x`` (..., k)."""
    return jnp.sum(a * x[..., :, None], axis=-2)


def rsqrt(x: jnp.ndarray) -> jnp.ndarray:
    """``1/√x`` for ``x >= 0``, finite at 0 (``x`` is floored at the dtype's smallest normal number)."""
    return lax.rsqrt(jnp.maximum(x, jnp.finfo(x.dtype).tiny))


def cholesky(a: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """``(L, 1/diag(L))`` of symmetric positive definite ``a`` (..., n, n) = L Lᵀ, L lower triangular (only
    the lower triangle of ``a`` is read). A non-positive pivot (``a`` not SPD) is floored at the smallest
    normal number, so the result stays finite."""
    n = a.shape[-1]
    below = jnp.arange(n)
    cols, r = [], []
    for j in range(n):
        c = a[..., :, j]
        for k in range(j):
            c = c - cols[k] * cols[k][..., j:j + 1]
        rj = rsqrt(c[..., j])
        r.append(rj)
        cols.append(jnp.where(below >= j, c * rj[..., None], 0.0))
    return jnp.stack(cols, -1), jnp.stack(r, -1)


def solve_lower(L: jnp.ndarray, r: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """``L⁻¹ b`` (forward substitution) for lower-triangular ``L`` (..., n, n) with ``r = 1/diag(L)``;
    ``b`` (..., n, m)."""
    rows = []
    for i in range(L.shape[-1]):
        t = b[..., i, :]
        for k in range(i):
            t = t - L[..., i, k, None] * rows[k]
        rows.append(t * r[..., i, None])
    return jnp.stack(rows, -2)


def upper_inverse(R: jnp.ndarray, r: jnp.ndarray) -> jnp.ndarray:
    """``R⁻¹`` (..., k, k), upper triangular, of upper-triangular ``R`` with ``r = 1/diag(R)`` (column by
    column). Applying it as ``R⁻¹ (R⁻ᵀ x)`` (two products) was as accurate as two triangular solves in the
    controllers' float32 checks and faster on CPU and GPU: the solves' scalar recurrences ended up repeated
    inside XLA's fused loops."""
    k = R.shape[-1]
    e = jnp.eye(k, dtype=R.dtype)
    cols = []
    for j in range(k):
        c = e[j]
        for i in range(j):
            c = c - R[..., i, j, None] * cols[i]
        cols.append(c * r[..., j, None])
    return jnp.stack(cols, -1)


def qr_r(w: jnp.ndarray, d: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """``(R, 1/diag(R))`` of the QR factorisation of the stacked matrix ``[w; diag(√d)]``.

    ``w`` (..., m, k), ``d`` (..., k) >= 0. ``R`` (..., k, k) is upper triangular with
    ``RᵀR = wᵀw + diag(d)`` and is computed without forming ``wᵀw`` (modified Gram-Schmidt), so its
    accuracy follows the condition number of ``w``, not its square: in float32 it resolves eigenvalues of
    ``wᵀw`` down to ~1e-13 of the largest, where the formed ``wᵀw`` has lost them below ~1e-7. Q is not
    kept. With ``d > 0`` every ``R_jj >= √d_j``: finite and smooth in ``w`` also where ``w`` loses rank.
    """
    k = w.shape[-1]
    # The stacked matrix is held transposed, (k, m + k): each Gram-Schmidt column is then a contiguous row
    # and its norms and dot products reduce along the minor axis: qr_r + upper_inverse of a (7, 6) at
    # B = 4096, float32, took 0.57 ms on XLA:CPU against 0.90 ms with the matrix held as (m + k, k).
    s = jnp.concatenate([jnp.swapaxes(w, -1, -2), jnp.sqrt(d)[..., :, None] * jnp.eye(k, dtype=w.dtype)], -1)
    # One reduction per column: the products of column j with itself and with every column right of it,
    # ``g = s v`` (its first entry is |v|²), then the projection ``rest - (g_i / |v|²) v``. Textbook MGS
    # normalises v first, which puts a second reduction, |v|², in front of the dot products; on a GPU
    # each reduction ends a kernel: OSC_POSE at B = 4096 on an H100 took 34 kernels and 52.3 µs per
    # evaluation that way, 26 kernels and 43 µs this way (same speed on XLA:CPU, same accuracy).
    rows, r = [], []
    for j in range(k):
        v = s[..., 0, :]
        g = jnp.sum(s * v[..., None, :], -1)  # (..., k - j)
        rj = rsqrt(g[..., 0])
        r.append(rj)
        rows.append(jnp.concatenate([jnp.zeros(rj.shape + (j,), w.dtype), g * rj[..., None]], -1))
        s = s[..., 1:, :] - (g[..., 1:] * (rj * rj)[..., None])[..., :, None] * v[..., None, :]
    return jnp.stack(rows, -2), jnp.stack(r, -1)
