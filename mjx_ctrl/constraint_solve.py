"""MJX's constraint solve with implicit derivatives: the same forward solve, gradients by default.

``mjx.solve`` minimises the Gauss-principle cost (pyramidal cone, Newton or CG)::

    qacc* = argmin_a  ½ (a - qacc_smooth)ᵀ M (a - qacc_smooth) + s(J a - aref)

in a ``lax.while_loop`` (any ``opt.iterations > 1``), which reverse mode cannot pass, and whose unrolled
derivative (``opt.iterations == 1``) goes through the line search's norms. :func:`solve` runs MJX's solve
unchanged and gives it the derivative of the exact minimiser instead (the implicit function theorem on
its optimality condition)::

    r(a, θ) = M a - qfrc_smooth - Jᵀ f(J a - aref) = 0,      f: the constraint force of each row
    dqacc   = -H⁻¹ ∂r/∂θ · dθ,                                H = ∂r/∂a = M + Jᵀ diag(D · quadratic) J

with θ everything the solve reads from ``d`` (M, qfrc_smooth, efc_J, efc_D, efc_aref, efc_frictionloss),
themselves differentiable functions of the state and of the model upstream. ``H`` is the Newton
solver's own Hessian at the solution; the row zones (active / inactive, friction-loss quadratic / linear)
are those of the solution, so the derivative is exact wherever no row sits on a zone boundary. It is a
``jax.custom_jvp``: forward and reverse mode and ``vmap`` of both. Its accuracy is that of the forward
solve's convergence (``opt.tolerance``); the warm start does not enter (it moves the start, not the
minimiser).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
from jax.ad_checkpoint import checkpoint_name
from mujoco import mjx
from mujoco.mjx._src import support
from mujoco.mjx._src.types import ConeType, DisableBit


SOLUTION = "constraint_solve.solution"  # checkpoint name of the solve's outputs (qacc, efc_force, qfrc_constraint)


def _has_frictionloss(m) -> bool:
    impl = m._impl
    on = bool(impl.dof_hasfrictionloss.any() or impl.tendon_hasfrictionloss.any())
    return on and not (int(m.opt.disableflags) & int(DisableBit.FRICTIONLOSS))


def _efc_force(m, d, jar: jnp.ndarray, zones=None):
    """Per-row constraint force (nefc,) at ``jar = J a - aref``, and the row zones it was computed in.

    ``zones = (quadratic, lin_neg, lin_pos)`` (bool arrays, nefc): taken from ``jar`` unless given (the
    derivative holds them at the solution's)."""
    impl = d._impl
    D, f = impl.efc_D, impl.efc_frictionloss
    if zones is None:
        quad = (jar < 0).at[: impl.ne + impl.nf].set(True)
        lin_neg = jnp.zeros_like(quad)
        lin_pos = jnp.zeros_like(quad)
        if _has_frictionloss(m):
            r = 1.0 / (D + (D == 0.0) * mujoco.mjMINVAL)
            lin_neg = (jar <= -r * f) & (f > 0)
            lin_pos = (jar >= r * f) & (f > 0)
            quad = quad & ~lin_neg & ~lin_pos
        zones = (quad, lin_neg, lin_pos)
    quad, lin_neg, lin_pos = zones
    force = -D * jar * quad + f * lin_neg - f * lin_pos
    return force, zones


def _check(m) -> None:
    if int(m.opt.cone) != int(ConeType.PYRAMIDAL):
        raise NotImplementedError(
            "opt.cone: derivatives of the constraint solve are implemented for the pyramidal cone "
            "(the shipped models' setting); set m.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL")


@jax.custom_jvp
def _solve(m: mjx.Model, d: mjx.Data):
    out = mjx.solve(m, d)
    return out.qacc, out._impl.efc_force, out.qfrc_constraint


@_solve.defjvp
def _solve_jvp(primals, tangents):
    m, d = primals
    _, dd = tangents
    _check(m)
    # Named so that rematerialisation can keep the solution instead of re-running the solver's loop
    # (mjx_ctrl.differentiable checkpoints substeps with save_only_these_names(SOLUTION)).
    qacc, efc_force, qfrc_constraint = (checkpoint_name(x, SOLUTION) for x in _solve(m, d))
    qacc = jax.lax.stop_gradient(qacc)
    _, zones = _efc_force(m, d, d._impl.efc_J @ qacc - d._impl.efc_aref)

    def outputs(a, d_):
        force, _ = _efc_force(m, d_, d_._impl.efc_J @ a - d_._impl.efc_aref, zones)
        return force, d_._impl.efc_J.T @ force

    def residual(d_):
        _, qfrc = outputs(qacc, d_)
        return support.mul_m(m, d_, qacc) - d_.qfrc_smooth - qfrc

    _, r_dot = jax.jvp(residual, (d,), (dd,))
    J, D = d._impl.efc_J, d._impl.efc_D
    h = support.full_m(m, d) + (J.T * (D * zones[0])) @ J
    h = 0.5 * (h + h.T)
    dqacc = -jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(h), r_dot)
    (_, _), (dforce, dqfrc) = jax.jvp(outputs, (qacc, d), (dqacc, dd))
    return (qacc, efc_force, qfrc_constraint), (dqacc, dforce, dqfrc)


def solve(m: mjx.Model, d: mjx.Data) -> mjx.Data:
    """``mjx.solve(m, d)`` (same values) whose ``qacc``, ``efc_force`` and ``qfrc_constraint`` have the
    implicit derivative of the exact constrained minimiser (module docstring). impl="jax" only."""
    qacc, efc_force, qfrc_constraint = _solve(m, d)
    return d.tree_replace({"qacc": qacc, "_impl.efc_force": efc_force, "qfrc_constraint": qfrc_constraint})
