"""Cheaper reverse mode through MJX's position stage: ``fwd_position`` with a dense adjoint of its
composite-inertia stages.

MJX computes the subtree centres of mass, the body inertias about them (``com_pos``) and the composite
inertias (``crb``) by sweeps over the body tree, one group of bodies per depth. Their forward pass is
cheap, but the transposed program (reverse mode) is a long chain of pads, scatter-adds and transposes
that XLA:CPU does not fuse: on a 2-core CPU (B = 256 Panda arms, float32) the vjp of ``sim.prepare``
w.r.t. q, q̇ took 23 ms against a 3.9 ms forward, two thirds of it in these two stages.

:func:`fwd_position` returns exactly MJX's values (it runs MJX's own stages, in an order with the same
data dependencies) and differentiates ``com_pos`` + ``crb`` through the same quantities written densely
for the whole tree at once::

    S = A (m ⊙ x_i)                 subtree first moments, A[b, c] = 1 if b is c or an ancestor of c
    c_b = S_b / (A m)_b             subtree CoM (x_i itself where the subtree is massless)
    I_b = R_b diag(I) R_bᵀ + m_b (|o_b|² E - o_b o_bᵀ),   o_b = x_i,b - c_root(b)
    crb = A · cinert,   cdof_j = [a_j, a_j × (c_root - anchor_j)] (hinge) or [0, a_j] (slide)

a ``jax.custom_jvp`` (forward and reverse mode, ``vmap``) whose transpose is small matrix products.
Gradients w.r.t. ``body_mass`` and ``body_inertia`` (the model pytree,
:func:`mjx_ctrl.differentiable.with_params`) pass the same way. Models with ball or free
joints use MJX's ``fwd_position`` unchanged (:func:`supported`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import collision_driver, constraint, math, smooth, support

_HI = jax.lax.Precision.HIGHEST


def supported(m: mjx.Model) -> bool:
    """Whether :func:`fwd_position` uses the dense adjoint for ``m``: every joint a hinge or a slide."""
    t = np.asarray(m.jnt_type)
    return bool(t.size) and bool(np.all((t == int(mjx.JointType.HINGE)) | (t == int(mjx.JointType.SLIDE))))


def _structure(m: mjx.Model):
    """Constant matrices of the tree: ancestor-or-self (nbody, nbody), one-hot roots (nbody, nbody), one-hot
    joint bodies (njnt, nbody), hinge mask (njnt, 1)."""
    parent = np.asarray(m.body_parentid)
    nb = parent.shape[0]
    anc = np.zeros((nb, nb))
    for c in range(nb):
        b = c
        while True:
            anc[b, c] = 1.0
            if b == 0:
                break
            b = parent[b]
    roots = np.eye(nb)[np.asarray(m.body_rootid)]
    jnt_body = np.eye(nb)[np.asarray(m.jnt_bodyid)]
    hinge = (np.asarray(m.jnt_type) == int(mjx.JointType.HINGE)).astype(float)[:, None]
    return anc, roots, jnt_body, hinge


def _dense(m, body_mass, body_inertia, xipos, ximat, xanchor, xaxis):
    """``com_pos`` + ``crb``'s outputs (subtree_com, cinert, cdof, crb) for one world, in dense products."""
    anc, roots, jnt_body, hinge = (jnp.asarray(a, xipos.dtype) for a in _structure(m))
    nb = anc.shape[0]
    mm = lambda a, b: jnp.matmul(a, b, precision=_HI)  # noqa: E731
    first = mm(anc, body_mass[:, None] * xipos)
    mass = mm(anc, body_mass)
    com = first / jnp.maximum(mass, mujoco.mjMINVAL)[:, None]
    com = jnp.where((mass < mujoco.mjMINVAL)[:, None], xipos, com)
    off = xipos - mm(roots, com)
    inert = jnp.einsum("bij,bj,bkj->bik", ximat, body_inertia, ximat, precision=_HI)
    oo = jnp.sum(off * off, -1)
    inert = inert + body_mass[:, None, None] * (oo[:, None, None] * jnp.eye(3, dtype=xipos.dtype)
                                                 - off[:, :, None] * off[:, None, :])
    tri = jnp.stack([inert[:, 0, 0], inert[:, 1, 1], inert[:, 2, 2],
                     inert[:, 0, 1], inert[:, 0, 2], inert[:, 1, 2]], -1)
    cinert = jnp.concatenate([tri, off * body_mass[:, None], body_mass[:, None]], -1)
    crb = mm(anc, cinert) * (jnp.arange(nb) > 0).astype(xipos.dtype)[:, None]
    offj = mm(jnt_body, mm(roots, com)) - xanchor
    cdof = jnp.concatenate([hinge * xaxis, hinge * jnp.cross(xaxis, offj) + (1.0 - hinge) * xaxis], -1)
    return com, cinert, cdof, crb


@jax.custom_jvp
def _com_crb(m: mjx.Model, d: mjx.Data):
    d = smooth.crb(m, smooth.com_pos(m, d))
    return d.subtree_com, d._impl.cinert, d.cdof, d._impl.crb


@_com_crb.defjvp
def _com_crb_jvp(primals, tangents):
    """MJX's values; tangents from the dense form (linear in them, so reverse mode transposes small matrix
    products instead of MJX's per-depth sweeps)."""
    (m, d), (dm, dd) = primals, tangents
    out = _com_crb(m, d)
    _, dout = jax.jvp(lambda bm, bi, *x: _dense(m, bm, bi, *x),
                      (m.body_mass, m.body_inertia, d.xipos, d.ximat, d.xanchor, d.xaxis),
                      (dm.body_mass, dm.body_inertia, dd.xipos, dd.ximat, dd.xanchor, dd.xaxis))
    return out, dout


def fwd_position(m: mjx.Model, d: mjx.Data) -> mjx.Data:
    """``mjx.fwd_position(m, d)`` (same values) whose ``com_pos`` + ``crb`` differentiate by the dense adjoint
    (module docstring); MJX's own where :func:`supported` is False. impl="jax" only."""
    if not supported(m):
        return mjx.fwd_position(m, d)
    d = smooth.kinematics(m, d)
    com, cinert, cdof, crb = _com_crb(m, d)
    d = d.tree_replace({"subtree_com": com, "_impl.cinert": cinert, "cdof": cdof, "_impl.crb": crb})
    crb_cdof = jax.vmap(math.inert_mul)(jnp.take(crb, jnp.asarray(m.dof_bodyid), axis=0), cdof)
    d = d.tree_replace({"_impl.M": support.make_m(m, crb_cdof, cdof, m.dof_armature)})
    d = smooth.camlight(m, d)
    d = smooth.tendon(m, d)
    d = smooth.tendon_armature(m, d)
    d = smooth.factor_m(m, d)
    d = collision_driver.collision(m, d)
    d = constraint.make_constraint(m, d)
    return smooth.transmission(m, d)
