"""Operational-space matrices (robosuite's ``control_utils.opspace_matrices`` / ``nullspace_torques``).

robosuite inverts the task-space inertia ``a = J M⁻¹ Jᵀ`` with ``np.linalg.pinv(a, rcond=1e-15)``
(eigenvalues ``<= 1e-15 max`` dropped: an exact inverse everywhere but at exact singularities). The default
here, ``method="qr"``, computes the same quantity with one cost at every arm state and no data-dependent
control flow:

* ``M = L Lᵀ`` (unrolled Cholesky), ``W = L⁻¹ Jᵀ`` (n, 6), so ``a = Wᵀ W``;
* ``R``: the QR factor of ``[W; √D]``, ``RᵀR = a + D``, computed from ``W`` without forming ``a``
  (:func:`mjx_ctrl.linalg.qr_r`), so float32 keeps the accuracy that ``cond(W) = √cond(a)`` allows;
* ``Λ = G + G D G`` with ``G = (a + D)⁻¹ = R⁻¹R⁻ᵀ`` (twice-iterated Tikhonov), applied to vectors
  through ``R⁻¹`` (four triangular products), never formed.

``D = rtol · diag(tr(a_pos) I₃, tr(a_ori) I₃)`` (unit-consistent per block). On an eigenvalue ``λ`` of a
block, ``Λ`` acts as ``(λ + 2δ) / (λ + δ)²``, which is ``1/λ`` to a relative ``(δ/λ)²``: with the float64
default ``rtol = 1e-15`` that is robosuite's inverse to ~1e-16 wherever ``cond(a) < 1e7`` and below
robosuite's own rounding up to ``cond(a) ≈ 1e11``. Where an eigenvalue vanishes (an exact singularity) its
direction gets no task torque (``Jᵀ Λ`` acts on it as ``2σ/δ → 0``), which is what the truncation of the
pseudo-inverse does; in between the torque passes smoothly from one to the other instead of jumping, and it
is bounded (``|Jᵀ Λ|`` ≲ ``0.8 / √δ`` on each direction) at and near singular poses, so one singular arm
never produces an overflow for itself or a NaN for its batch. Everything is differentiable.

``Λ_pos`` / ``Λ_ori`` (robosuite's uncoupled ``pinv(J_pos M⁻¹ J_posᵀ)``, ``pinv(J_ori M⁻¹ J_oriᵀ)``) use the
same construction on their blocks; ``Λ_pos``'s factor is the leading 3x3 block of the full one.
``method="eigh"`` keeps robosuite's exact truncation (``np.linalg.pinv`` of the formed ``a``, one
eigen-decomposition per matrix: several times slower on CPU, and in float32 only as accurate as the formed
``a``; its gradient is undefined where eigenvalues repeat).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from mjx_ctrl import base, linalg
from mjx_ctrl.linalg import mm, mv, tmv

METHODS = ("qr", "eigh")


def default_rtol(dtype, method: str = "qr") -> float:
    """robosuite's 1e-15 in float64. float32: 1e-9 for ``"qr"`` (the filter then moves float32 torques by
    < 1e-4 relative up to ``cond(a) = 1e6``), ``10 · 6 · eps`` (numpy's pinv default for 6x6) for
    ``"eigh"``, whose formed ``a`` holds no eigenvalue below ~1e-7 of the largest."""
    if jnp.dtype(dtype) == jnp.float64:
        return 1e-15
    return 1e-9 if method == "qr" else 60 * float(jnp.finfo(dtype).eps)


def eigh_pinv(a: jnp.ndarray, rtol: float) -> jnp.ndarray:
    """Pseudo-inverse of symmetric ``a`` (..., n, n) from its eigen-decomposition (= numpy's pinv)."""
    a = 0.5 * (a + jnp.swapaxes(a, -1, -2))
    w, v = jnp.linalg.eigh(a)
    keep = jnp.abs(w) > rtol * jnp.max(jnp.abs(w), axis=-1, keepdims=True)
    inv = jnp.where(keep, 1.0 / jnp.where(keep, w, 1.0), 0.0)
    return mm(v * inv[..., None, :], jnp.swapaxes(v, -1, -2))


def _filtered(X: jnp.ndarray, d: jnp.ndarray, x: jnp.ndarray) -> jnp.ndarray:
    """``(G + G D G) x`` with ``G = X Xᵀ`` (``X = R⁻¹``), ``D = diag(d)``; ``x`` (..., k)."""
    def g(v):
        return mv(X, tmv(X, v))

    return g(x + d * g(x))


class TaskSpace(NamedTuple):
    """One arm's task space, factored once per torque evaluation (world frame: 3 position rows, then 3
    rotation rows). Build it with :func:`factor`; apply ``Λ`` with :meth:`lam`."""

    J: jnp.ndarray  # (6, n) task Jacobian [J_pos; J_ori]
    X: jnp.ndarray  # (6, 6) "qr": R⁻¹ (upper), RᵀR = J M⁻¹ Jᵀ + diag(d); "eigh": Λ_full
    d: jnp.ndarray  # (6,) "qr": regularisation [δ_pos] * 3 + [δ_ori] * 3; "eigh": zeros
    X_ori: jnp.ndarray  # (3, 3) "qr": R_ori⁻¹, R_oriᵀR_ori = J_ori M⁻¹ J_oriᵀ + δ_ori I; "eigh": Λ_ori
    lam_pos: jnp.ndarray  # "eigh": Λ_pos (3, 3); "qr": (0, 0) (its factor is the leading block of R)

    @property
    def method(self) -> str:
        """``"qr"`` or ``"eigh"`` (static: read from the shapes)."""
        return "qr" if self.lam_pos.shape[-1] == 0 else "eigh"

    def lam(self, x: jnp.ndarray, block: str = "full") -> jnp.ndarray:
        """``Λ x`` for ``x`` (6,) (``block="full"``) or (3,) (``"pos"``, ``"ori"``): task force per unit task
        acceleration (kg, kg·m²: N and N·m per m/s² and rad/s²)."""
        if block not in ("full", "pos", "ori"):
            raise ValueError(f"block: expected 'full', 'pos' or 'ori', got {block!r}")
        if self.method == "eigh":
            return mv({"full": self.X, "pos": self.lam_pos, "ori": self.X_ori}[block], x)
        if block == "full":
            return _filtered(self.X, self.d, x)
        if block == "pos":  # (R⁻¹)'s leading block is the leading block's inverse
            return _filtered(self.X[..., :3, :3], self.d[..., :3], x)
        return _filtered(self.X_ori, self.d[..., 3:], x)

    def matrices(self) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
        """Explicit ``(Λ_full (6, 6), Λ_pos (3, 3), Λ_ori (3, 3))``, for inspection (the controllers only
        apply them to vectors)."""
        def cols(block, k):
            e = jnp.eye(k, dtype=self.J.dtype)
            return jnp.stack([self.lam(e[i], block) for i in range(k)], -1)

        return cols("full", 6), cols("pos", 3), cols("ori", 3)


def factor(M: jnp.ndarray, J: jnp.ndarray, rtol: float, method: str = "qr") -> TaskSpace:
    """Factors the task space of ``M`` (n, n) (joint-space inertia, kg·m²) and ``J`` (6, n) (world-frame
    [J_pos; J_ori]); ``rtol`` >= 0 as in the module doc (0: plain inverse, no regularisation)."""
    if method not in METHODS:
        raise ValueError(f"pinv_method: expected one of {METHODS}, got {method!r}")
    L, rl = linalg.cholesky(M)
    w = linalg.solve_lower(L, rl, J.T)  # (n, 6): a = wᵀw = J M⁻¹ Jᵀ
    if method == "eigh":
        a = mm(w.T, w)
        return TaskSpace(J=J, X=eigh_pinv(a, rtol), d=jnp.zeros(6, M.dtype), X_ori=eigh_pinv(a[3:, 3:], rtol),
                         lam_pos=eigh_pinv(a[:3, :3], rtol))
    # (at J = 0, d = 0: qr_r's floored pivots keep R finite; no max() here, it costs 10 % of the torque on CPU)
    w2 = w * w
    d_pos, d_ori = rtol * jnp.sum(w2[:, :3]), rtol * jnp.sum(w2[:, 3:])
    d = jnp.stack([d_pos] * 3 + [d_ori] * 3)
    X = linalg.upper_inverse(*linalg.qr_r(w, d))
    X_ori = linalg.upper_inverse(*linalg.qr_r(w[:, 3:], d[3:]))
    return TaskSpace(J=J, X=X, d=d, X_ori=X_ori, lam_pos=jnp.zeros((0, 0), M.dtype))


def wrench(ts: TaskSpace, force: jnp.ndarray, moment: jnp.ndarray, uncoupled: bool) -> jnp.ndarray:
    """``[Λ_pos F, Λ_ori T]`` (``uncoupled``) or ``Λ_full [F, T]`` (6,): N, N·m from task accelerations
    ``force`` (3,) m/s² and ``moment`` (3,) rad/s²."""
    if uncoupled:
        return jnp.concatenate([ts.lam(force, "pos"), ts.lam(moment, "ori")])
    return ts.lam(jnp.concatenate([force, moment]), "full")


def task_torque(ts: TaskSpace, force: jnp.ndarray, moment: jnp.ndarray, uncoupled: bool) -> jnp.ndarray:
    """``Jᵀ W`` (n,) N·m with W = :func:`wrench`."""
    return tmv(ts.J, wrench(ts, force, moment, uncoupled))


def _posture_acceleration(q0, q, qd, kp):
    """``kp (q0 - q) - 2√kp q̇`` (n,) rad/s²: the critically damped pull to the nullspace posture."""
    return kp * (q0 - q) - base.critical_damping(kp) * qd


def nullspace_torque(ts: TaskSpace, M, q0, q, qd, kp: float = 10.0) -> jnp.ndarray:
    """``Nᵀ M (kp (q0 - q) - 2√kp q̇)`` with ``N = I - M⁻¹ Jᵀ Λ_full J`` (robosuite's nullspace_torques).

    ``M`` (n, n); ``q0``, ``q`` (n,) rad; ``qd`` (n,) rad/s; ``kp`` 1/s². Returns (n,) N·m. With
    ``u = kp (q0 - q) - 2√kp q̇``: ``Nᵀ M u = M u - Jᵀ Λ_full (J u)`` (``J M⁻¹ M u = J u``).
    """
    u = _posture_acceleration(q0, q, qd, kp)
    return mv(M, u) - tmv(ts.J, ts.lam(mv(ts.J, u), "full"))


def osc_torque(ts: TaskSpace, M, force, moment, uncoupled: bool, q0, q, qd, kp: float) -> jnp.ndarray:
    """:func:`task_torque` + :func:`nullspace_torque` in one pass: ``Jᵀ (W - Λ_full J u) + M u`` (n,) N·m."""
    u = _posture_acceleration(q0, q, qd, kp)
    w = wrench(ts, force, moment, uncoupled) - ts.lam(mv(ts.J, u), "full")
    return tmv(ts.J, w) + mv(M, u)


def damped_solve(J: jnp.ndarray, damping: float, b: jnp.ndarray) -> jnp.ndarray:
    """``(J Jᵀ + damping² I)⁻¹ b`` for ``J`` (k, n), ``b`` (k,): damped least squares, factored as the QR of
    ``[Jᵀ; damping I]`` (no ``J Jᵀ`` formed, no LAPACK call)."""
    X = linalg.upper_inverse(*linalg.qr_r(J.T, jnp.full(J.shape[0], damping**2, J.dtype)))
    return mv(X, tmv(X, b))


def row_space_projection(J: jnp.ndarray, v: jnp.ndarray, rtol: float) -> jnp.ndarray:
    """``J⁺ J v`` for ``J`` (k, n), ``v`` (n,): ``v`` projected on the row space of ``J``, with ``(J Jᵀ)⁺``
    taken as ``Λ`` of the module doc (``D = rtol · tr(J Jᵀ) I``; directions ``J`` loses drop out smoothly)."""
    d = jnp.full(J.shape[0], rtol * jnp.sum(J * J))
    X = linalg.upper_inverse(*linalg.qr_r(J.T, d))
    return tmv(J, _filtered(X, d, mv(J, v)))
