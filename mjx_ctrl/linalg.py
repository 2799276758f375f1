"""Small dense products written as broadcast-multiply-and-sum.

Under ``jax.vmap`` a ``(6, 7) @ (7, 6)`` becomes a batched ``dot_general``, which XLA:CPU lowers to one
library matmul per matrix: at B=4096 on a 2-core CPU it took 2.8 ms, where the same product written as
an elementwise multiply and a reduction (fused, vectorised across the batch) took 0.16 ms. The
controllers' matrices are at most 9 x 9, so the products below are used throughout the controller laws.
On GPU the form fuses as well and is computed in full float32 (no TF32 rounding of ``@``).
"""

from __future__ import annotations

import jax.numpy as jnp


def mm(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """``a @ b`` for ``a`` (..., n, k) and ``b`` (..., k, m)."""
    return jnp.sum(a[..., :, :, None] * b[..., None, :, :], axis=-2)


def mv(a: jnp.ndarray, x: jnp.ndarray) -> jnp.ndarray:
    """``a @ x`` for ``a`` (..., n, k) and ``x`` (..., k)."""
    return jnp.sum(a * x[..., None, :], axis=-1)


def tmv(a: jnp.ndarray, x: jnp.ndarray) -> jnp.ndarray:
    """``aᵀ @ x`` for ``a`` (..., k, n) and ``x`` (..., k)."""
    return jnp.sum(a * x[..., :, None], axis=-2)
