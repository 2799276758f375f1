"""Cheaper reverse mode through MJX's smooth dynamics: ``fwd_position`` and ``fwd_velocity`` with dense
adjoints of their sweeps over the body tree.

MJX computes the body poses (``kinematics``), the subtree centres of mass and inertias (``com_pos``), the
composite inertias (``crb``), the body velocities (``com_vel``) and the bias forces (``rne``) by sweeps over
the body tree, one group of bodies per depth. Their forward pass is cheap, but the transposed program
(reverse mode) is a long chain of gathers' transposes, pads and scatter-adds that XLA:CPU does not fuse:
in the reverse pass of a Panda substep about half of the ~2,300 kernels were ``kinematics``' quaternion
products alone.

:func:`fwd_position` and :func:`fwd_velocity` return exactly MJX's values (they run MJX's own stages, in
an order with the same data dependencies) and give these stages ``jax.custom_jvp`` tangents written for
the whole tree at once (forward and reverse mode, ``vmap``), whose transposes are small matrix products.
With ``A[b, c] = 1`` if body b is c or an ancestor of c and ``moves[j, b]`` if joint j moves body b::

    kinematics  ω_b = Σ_j moves[j, b] a_j q̇_j (hinges), v_b = Σ_j moves[j, b] (p_j × a_j q̇_j | a_j q̇_j);
                a point x on body b moves by ω_b × x + v_b, a frame R by [ω_b]× R, a quaternion by ½ ω_b ⊗ q
    com_pos     c_b = (A (m ⊙ x_i))_b / (A m)_b,   I_b = R_b diag(I) R_bᵀ + m_b (|o_b|² E - o_b o_bᵀ)
    crb         crb = A · cinert,   cdof_j = [a_j, a_j × (c_root - p_j)] (hinge) or [0, a_j] (slide)
    com_vel     cvel = movesᵀ (cdof ⊙ q̇),   cdof_dot_j = cvel(before j) ×ₘ cdof_j
    rne         cacc = [0, -g] + movesᵀ (cdof_dot ⊙ q̇),   qfrc_bias_j = cdof_j · (A f(cinert, cacc, cvel))_b(j)

(a_j, p_j: joint j's world axis and anchor.) Gradients w.r.t. ``body_mass`` and ``body_inertia``
(:func:`mjx_ctrl.differentiable.with_params`) and ``opt.gravity`` pass the dense forms; tangents of the
kinematic model fields (``body_pos``, ``jnt_axis``, ...) go through MJX's own ``kinematics``. Models with
ball or free joints or mocap bodies use MJX's stages unchanged (:func:`supported`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from jax.custom_derivatives import SymbolicZero
from mujoco import mjx
from mujoco.mjx._src import collision_driver, constraint, math, passive, smooth, support
from mujoco.mjx._src.types import DisableBit

_HI = jax.lax.Precision.HIGHEST


def supported(m: mjx.Model) -> bool:
    """Whether :func:`fwd_position` / :func:`fwd_velocity` use the dense adjoints for ``m``: every joint a hinge
    or a slide, no mocap bodies."""
    t = np.asarray(m.jnt_type)
    hinge_slide = np.all((t == int(mjx.JointType.HINGE)) | (t == int(mjx.JointType.SLIDE)))
    return not m.nmocap and bool(t.size) and bool(hinge_slide)


def _onehot(ids, n: int) -> np.ndarray:
    """Rows of the (n, n) identity picked by ``ids`` (len(ids), n); (0, n) for no ids."""
    return np.eye(n)[np.asarray(ids, int)].reshape(-1, n)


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
    roots = _onehot(m.body_rootid, nb)
    jnt_body = _onehot(m.jnt_bodyid, nb)
    hinge = (np.asarray(m.jnt_type) == int(mjx.JointType.HINGE)).astype(float)[:, None]
    return anc, roots, jnt_body, hinge


_KIN_OUT = ("xanchor", "xaxis", "xpos", "xquat", "xmat", "xipos", "ximat", "geom_xpos", "geom_xmat",
            "site_xpos", "site_xmat")
# Model fields ``smooth.kinematics`` reads (floating point): their tangents, where any, go through MJX's own
# kinematics; the joint positions' go through the dense form.
_KIN_MODEL = ("body_pos", "body_quat", "body_ipos", "body_iquat", "jnt_pos", "jnt_axis", "qpos0", "geom_pos",
              "geom_quat", "site_pos", "site_quat")


def _kin_structure(m: mjx.Model):
    """Constant matrices of the joint tree: joint → qpos one-hot (njnt, nq), joint moves body (njnt, nbody),
    joint moves joint's frame (njnt, njnt: a strict ancestor's joint, or an earlier joint of the same
    body), geom and site bodies one-hot (ngeom, nbody), (nsite, nbody)."""
    anc, _, _, hinge = _structure(m)
    nb = anc.shape[0]
    jb = np.asarray(m.jnt_bodyid)
    qj = _onehot(m.jnt_qposadr, int(m.nq))
    moves_body, moves_jnt = _moves(anc, jb)
    geom, site = _onehot(m.geom_bodyid, nb), _onehot(m.site_bodyid, nb)
    return qj, moves_body, moves_jnt, geom, site, hinge[:, 0]


def _kin_outputs(m, d):
    d = smooth.kinematics(m, d)
    return tuple(getattr(d, k) for k in _KIN_OUT)


@jax.custom_jvp
def _kinematics(m: mjx.Model, d: mjx.Data):
    return _kin_outputs(m, d)


def _rot_tangent(w, mat):
    """[w]× R for rotation matrices R (n, 3, 3), angular tangents w (n, 3)."""
    return jnp.swapaxes(jnp.cross(w[:, None, :], jnp.swapaxes(mat, -1, -2)), -1, -2)


def _kinematics_jvp(primals, tangents):
    """MJX's values; the tangent w.r.t. ``qpos`` as the tree's spatial velocities: every joint j adds
    ``ω = a_j q̇_j`` (hinge) about its anchor ``p_j`` or ``v = a_j q̇_j`` (slide) to the bodies it moves,
    ``ω_b = Σ_j moves[j, b] a_j q̇_j``, ``v_b = Σ_j moves[j, b] (p_j × a_j q̇_j | a_j q̇_j)``, and a point
    ``x`` or frame ``R`` fixed to body b moves by ``ω_b × x + v_b``, ``[ω_b]× R`` (``q̇ = ½ ω ⊗ q`` for
    quaternions). Tangents of the kinematic model fields, where given, go through MJX's kinematics."""
    (m, d), (dm, dd) = primals, tangents
    out = _kinematics(m, d)
    anchor, axis, xpos, xquat, xmat, xipos, ximat, gpos, gmat, spos, smat = out
    dtype = xpos.dtype
    dq = dd.qpos
    if isinstance(dq, SymbolicZero):
        dout = [jnp.zeros_like(o) for o in out]
    else:
        qj, moves_body, moves_jnt, geom, site, hinge = (jnp.asarray(a, dtype) for a in _kin_structure(m))
        mm = lambda a, b: jnp.matmul(a, b, precision=_HI)  # noqa: E731
        dqj = mm(qj, dq)
        ang = (hinge * dqj)[:, None] * axis
        lin = jnp.cross(anchor, ang) + ((1.0 - hinge) * dqj)[:, None] * axis
        wb, vb = mm(moves_body.T, ang), mm(moves_body.T, lin)
        wj, vj = mm(moves_jnt.T, ang), mm(moves_jnt.T, lin)
        wg, vg = mm(geom, wb), mm(geom, vb)
        ws, vs = mm(site, wb), mm(site, vb)
        s, u = xquat[:, :1], xquat[:, 1:]
        dquat = 0.5 * jnp.concatenate([-jnp.sum(wb * u, -1, keepdims=True), s * wb + jnp.cross(wb, u)], -1)
        dout = [jnp.cross(wj, anchor) + vj, jnp.cross(wj, axis), jnp.cross(wb, xpos) + vb, dquat,
                _rot_tangent(wb, xmat), jnp.cross(wb, xipos) + vb, _rot_tangent(wb, ximat),
                jnp.cross(wg, gpos) + vg, _rot_tangent(wg, gmat), jnp.cross(ws, spos) + vs, _rot_tangent(ws, smat)]
    given = [k for k in _KIN_MODEL if not isinstance(getattr(dm, k), SymbolicZero)]
    if given:
        _, dmodel = jax.jvp(lambda *v: _kin_outputs(m.replace(**dict(zip(given, v))), d),
                            tuple(getattr(m, k) for k in given), tuple(getattr(dm, k) for k in given))
        dout = [a + b for a, b in zip(dout, dmodel)]
    return out, tuple(dout)


_kinematics.defjvp(_kinematics_jvp, symbolic_zeros=True)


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


def _zero_if_symbolic(t, like):
    return jnp.zeros_like(like) if isinstance(t, SymbolicZero) else t


def _moves(anc, bodyid):
    """For dofs (or joints) on bodies ``bodyid`` (n,), each moving its own body as the tree's hinges and slides
    do: which bodies each moves (n, nbody), and which dofs' frames each moves (n, n: a strict ancestor's
    dof, or an earlier dof of the same body)."""
    nb = anc.shape[0]
    n = bodyid.size
    same = (bodyid[:, None] == bodyid[None, :]) * (np.arange(n)[:, None] < np.arange(n)[None, :])
    return anc[bodyid], (anc - np.eye(nb))[bodyid][:, bodyid] + same


def _dense_velocity(m, gravity, cdof, qvel, cinert):
    """``com_vel`` + ``rne``'s outputs (cvel, cdof_dot, qfrc_bias) for one world, in dense products."""
    anc = _structure(m)[0]
    db = np.asarray(m.dof_bodyid)
    moves_body, moves_dof = (jnp.asarray(a, cdof.dtype) for a in _moves(anc, db))
    anc = jnp.asarray(anc, cdof.dtype)
    on_body = jnp.asarray(_onehot(db, anc.shape[0]), cdof.dtype)
    mm = lambda a, b: jnp.matmul(a, b, precision=_HI)  # noqa: E731
    cq = cdof * qvel[:, None]
    cvel = mm(moves_body.T, cq)
    cdof_dot = jax.vmap(math.motion_cross)(mm(moves_dof.T, cq), cdof)
    g = jnp.zeros_like(gravity) if int(m.opt.disableflags) & int(DisableBit.GRAVITY) else gravity
    cacc = jnp.concatenate([jnp.zeros(3, cdof.dtype), -g]) + mm(moves_body.T, cdof_dot * qvel[:, None])

    def frc(i, a, v):
        return math.inert_mul(i, a) + math.motion_cross_force(v, math.inert_mul(i, v))

    cfrc = mm(anc, jax.vmap(frc)(cinert, cacc, cvel))
    return cvel, cdof_dot, jnp.sum(cdof * mm(on_body, cfrc), -1)


@jax.custom_jvp
def _velocity(m: mjx.Model, d: mjx.Data):
    d = smooth.rne(m, smooth.com_vel(m, d))
    return d.cvel, d.cdof_dot, d.qfrc_bias


def _velocity_jvp(primals, tangents):
    """MJX's values; tangents from the dense form (:func:`_dense_velocity`)."""
    (m, d), (dm, dd) = primals, tangents
    out = _velocity(m, d)
    x = (m.opt.gravity, d.cdof, d.qvel, d._impl.cinert)
    dx = tuple(_zero_if_symbolic(t, p) for t, p in zip(
        (dm.opt.gravity, dd.cdof, dd.qvel, dd._impl.cinert), x))
    _, dout = jax.jvp(lambda *a: _dense_velocity(m, *a), x, dx)
    return out, dout


_velocity.defjvp(_velocity_jvp, symbolic_zeros=True)


def fwd_velocity(m: mjx.Model, d: mjx.Data) -> mjx.Data:
    """``mjx.fwd_velocity(m, d)`` (same values) whose ``com_vel`` + ``rne`` differentiate by the dense adjoint
    (subtree force sums as products with the ancestor matrix); MJX's own where :func:`supported` is False.
    impl="jax" only."""
    if not supported(m):
        return mjx.fwd_velocity(m, d)
    d = d.tree_replace({"_impl.actuator_velocity": d._impl.actuator_moment @ d.qvel,
                        "_impl.ten_velocity": d._impl.ten_J @ d.qvel})
    cvel, cdof_dot, qfrc_bias = _velocity(m, d)
    d = passive.passive(m, d.replace(cvel=cvel, cdof_dot=cdof_dot))
    return smooth.tendon_bias(m, d.replace(qfrc_bias=qfrc_bias))


def fwd_position(m: mjx.Model, d: mjx.Data) -> mjx.Data:
    """``mjx.fwd_position(m, d)`` (same values) whose ``kinematics``, ``com_pos`` and ``crb`` differentiate by
    the dense adjoints (module docstring); MJX's own where :func:`supported` is False. impl="jax" only."""
    if not supported(m):
        return mjx.fwd_position(m, d)
    d = d.replace(**dict(zip(_KIN_OUT, _kinematics(m, d))))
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
