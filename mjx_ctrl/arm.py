"""Which part of an MJX model is "the arm", and reading its state from ``mjx.Data``.

:class:`Arm` holds static, hashable indices (qpos / dof / actuator / site ids) resolved once from an
``mujoco.MjModel``; it can be closed over by jitted functions and used as a static argument.

:func:`read` returns an :class:`ArmState`: everything robosuite's ``Controller.update()`` reads, taken from
``mjx.Data`` right after ``mjx.fwd_position`` + ``mjx.fwd_velocity`` (robosuite's "after ``mj_step1``").
All quantities are in the world frame, SI units (m, rad, m/s, rad/s, kg·m², N·m).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple, Optional, Sequence

import jax.numpy as jnp
import mujoco
import numpy as np
from jax import lax
from mujoco import mjx

from mjx_ctrl import linalg, mjwarp

_HINGE_OR_SLIDE = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


@dataclasses.dataclass(frozen=True)
class Arm:
    """Static description of one controlled arm inside a (possibly larger) MuJoCo model.

    Build it with :meth:`Arm.from_model`. Every field is a Python scalar or tuple, so an ``Arm`` is
    hashable and may be closed over by ``jax.jit``.
    """

    joints: tuple[str, ...]
    qpos_idx: tuple[int, ...]
    dof_idx: tuple[int, ...]
    actuator_idx: tuple[int, ...]
    ctrl_min: tuple[float, ...]  # actuator ctrlrange (N·m for gear-1 motors): robosuite's torque limits
    ctrl_max: tuple[float, ...]
    joint_min: tuple[float, ...]  # joint ranges (rad or m); -inf/+inf where unlimited
    joint_max: tuple[float, ...]
    site: Optional[str]
    site_id: int  # -1 if no site
    site_body: int
    base_site: Optional[str]
    base_site_id: int  # -1 if none: the controller "base" frame is then the world (or state.origin_*)
    base_body: int
    base_moves: bool  # False if the base site is welded to the world: its velocity is exactly zero
    nv: int
    timestep: float  # model timestep (s): robosuite's controller_freq = 1 / timestep
    site_dofs: tuple[int, ...] = ()  # dofs that move the site (its body's and its ancestors'), ascending
    site_root: int = 0  # the site body's root body (mjx.jac's subtree_com reference)
    base_dofs: tuple[int, ...] = ()  # the same for the base site
    base_root: int = 0

    @property
    def n(self) -> int:
        """Number of arm joints (= dofs = actuators)."""
        return len(self.dof_idx)

    @classmethod
    def from_model(
        cls,
        mj_model: mujoco.MjModel,
        site: Optional[str],
        joints: Sequence[str],
        base_site: Optional[str] = None,
        actuators: Optional[Sequence[str]] = None,
    ) -> "Arm":
        """Resolves names into indices.

        Args:
          mj_model: the ``mujoco.MjModel`` (not ``mjx.Model``).
          site: end-effector site name (robosuite's ``ref_name``); ``None`` for joint-space control only.
          joints: names of the arm's hinge/slide joints, in control order.
          base_site: site whose pose is robosuite's ``origin`` (the "base" frame of the controller, e.g.
            ``robot0_right_center``); ``None`` means the world frame (or a pose set by ``update_origin``).
          actuators: actuator names, one per joint, in the same order. By default the actuator acting
            directly on each joint (transmission type joint) is used.

        Raises:
          ValueError: naming the missing or ill-typed site, joint or actuator.
        """
        if not isinstance(mj_model, mujoco.MjModel):
            raise ValueError(f"mj_model: expected mujoco.MjModel, got {type(mj_model).__name__}")
        if isinstance(joints, str) or len(joints) == 0:
            raise ValueError("joints: expected a non-empty sequence of joint names")
        if len(set(joints)) != len(joints):
            raise ValueError(f"joints: duplicate names in {list(joints)}")

        def lookup(kind, obj, name, field):
            i = mujoco.mj_name2id(mj_model, obj, name)
            if i < 0:
                raise ValueError(f"{field}: no {kind} named {name!r} in the model")
            return i

        jids = [lookup("joint", mujoco.mjtObj.mjOBJ_JOINT, j, "joints") for j in joints]
        for j, jid in zip(joints, jids):
            if int(mj_model.jnt_type[jid]) not in _HINGE_OR_SLIDE:
                raise ValueError(f"joints: {j!r} is not a hinge or slide joint")
        qpos_idx = tuple(int(mj_model.jnt_qposadr[j]) for j in jids)
        dof_idx = tuple(int(mj_model.jnt_dofadr[j]) for j in jids)
        limited = [bool(mj_model.jnt_limited[j]) for j in jids]
        jmin = tuple(float(mj_model.jnt_range[j, 0]) if lim else -np.inf for j, lim in zip(jids, limited))
        jmax = tuple(float(mj_model.jnt_range[j, 1]) if lim else np.inf for j, lim in zip(jids, limited))

        if actuators is None:
            act = []
            for j, jid in zip(joints, jids):
                hits = [
                    a
                    for a in range(mj_model.nu)
                    if int(mj_model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
                    and int(mj_model.actuator_trnid[a, 0]) == jid
                ]
                if not hits:
                    raise ValueError(f"actuators: no actuator drives joint {j!r}")
                act.append(hits[0])
        else:
            if len(actuators) != len(joints):
                raise ValueError(f"actuators: expected {len(joints)} names (one per joint), got {len(actuators)}")
            act = [lookup("actuator", mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuators") for a in actuators]
        lo, hi = [], []
        for a in act:
            if mj_model.actuator_ctrllimited[a]:
                lo.append(float(mj_model.actuator_ctrlrange[a, 0]))
                hi.append(float(mj_model.actuator_ctrlrange[a, 1]))
            else:
                lo.append(-np.inf)
                hi.append(np.inf)

        site_id, site_body = -1, -1
        if site is not None:
            site_id = lookup("site", mujoco.mjtObj.mjOBJ_SITE, site, "site")
            site_body = int(mj_model.site_bodyid[site_id])
        base_id, base_body, base_moves = -1, -1, False
        if base_site is not None:
            base_id = lookup("site", mujoco.mjtObj.mjOBJ_SITE, base_site, "base_site")
            base_body = b = int(mj_model.site_bodyid[base_id])
            while b > 0:  # any dof (or mocap) between the base site and the world?
                if mj_model.body_dofnum[b] > 0 or mj_model.body_mocapid[b] >= 0:
                    base_moves = True
                b = int(mj_model.body_parentid[b])
        return cls(
            site_dofs=_chain_dofs(mj_model, site_body),
            site_root=int(mj_model.body_rootid[site_body]) if site_body >= 0 else 0,
            base_dofs=_chain_dofs(mj_model, base_body),
            base_root=int(mj_model.body_rootid[base_body]) if base_body >= 0 else 0,
            joints=tuple(joints),
            qpos_idx=qpos_idx,
            dof_idx=dof_idx,
            actuator_idx=tuple(int(a) for a in act),
            ctrl_min=tuple(lo),
            ctrl_max=tuple(hi),
            joint_min=jmin,
            joint_max=jmax,
            site=site,
            site_id=site_id,
            site_body=site_body,
            base_site=base_site,
            base_site_id=base_id,
            base_body=base_body,
            base_moves=base_moves,
            nv=int(mj_model.nv),
            timestep=float(mj_model.opt.timestep),
        )


def _chain_dofs(mj_model: mujoco.MjModel, body: int) -> tuple[int, ...]:
    """The dofs of ``body`` and of its ancestors, ascending (the columns where its Jacobian can be non-zero)."""
    chain, b = set(), body
    while b > 0:
        chain.add(b)
        b = int(mj_model.body_parentid[b])
    return tuple(i for i in range(mj_model.nv) if int(mj_model.dof_bodyid[i]) in chain)


class ArmState(NamedTuple):
    """The arm as robosuite's ``Controller.update()`` sees it (world frame)."""

    q: jnp.ndarray  # (n,) joint positions (rad; m for slide joints)
    qd: jnp.ndarray  # (n,) joint velocities (rad/s; m/s)
    pos: jnp.ndarray  # (3,) site position
    rot: jnp.ndarray  # (3, 3) site rotation (site frame -> world)
    vel: jnp.ndarray  # (3,) site linear velocity = J_pos_full @ qvel (all dofs)
    omega: jnp.ndarray  # (3,) site angular velocity = J_ori_full @ qvel
    J_pos: jnp.ndarray  # (3, n) positional Jacobian, arm columns (mj_jacSite layout)
    J_ori: jnp.ndarray  # (3, n) rotational Jacobian, arm columns
    M: jnp.ndarray  # (n, n) joint-space inertia of the arm dofs (includes armature)
    bias: jnp.ndarray  # (n,) qfrc_bias: gravity + Coriolis/centrifugal (N·m)

    @property
    def J_full(self) -> jnp.ndarray:
        """(6, n) ``[J_pos; J_ori]``."""
        return jnp.concatenate([self.J_pos, self.J_ori], axis=0)


def _dense_m(m: mjx.Model, d: mjx.Data) -> jnp.ndarray:
    """(nv, nv) mass matrix; MJX-Warp's compressed M (a dense-Jacobian Warp model) is expanded."""
    return mjwarp.dense_mass_matrix(m, mjx.full_m(m, d))


def pick(x: jnp.ndarray, idx: tuple[int, ...], axis: int = 0) -> jnp.ndarray:
    """``x`` at the static indices ``idx`` along ``axis``: a slice when they are consecutive (the usual
    case: an arm's dofs are contiguous), else a gather (slower on CPU under vmap)."""
    i0 = idx[0]
    if tuple(idx) == tuple(range(i0, i0 + len(idx))):
        return lax.slice_in_dim(x, i0, i0 + len(idx), axis=axis)
    return jnp.take(x, np.asarray(idx), axis=axis)


def chain_jacobian(d: mjx.Data, point: jnp.ndarray, dofs: tuple[int, ...], root: int
                   ) -> tuple[jnp.ndarray, jnp.ndarray]:
    """World-frame ``(jacp, jacr)`` (3, len(dofs)) of a ``point`` (3,) m moving with a body whose chain of
    dofs is ``dofs`` (static; :func:`_chain_dofs`) and whose root body is ``root``: ``mjx.jac``'s formula
    (``cdof`` about the root's subtree centre of mass) on those columns only (the other columns of
    ``mj_jacSite`` are zero). With the chain known before tracing, the compiled program has no gather or
    scatter (``mjx.jac`` finds the chain from the body id at run time: 3 more GPU kernels per read)."""
    cd = pick(d.cdof, dofs)  # (k, 6): [angular, linear] motion of each dof
    offset = point - d.subtree_com[root]
    w, v = cd[:, :3].T, cd[:, 3:].T  # (3, k)
    cross = jnp.stack([w[1] * offset[2] - w[2] * offset[1], w[2] * offset[0] - w[0] * offset[2],
                       w[0] * offset[1] - w[1] * offset[0]])
    return v + cross, w


def _columns(x: jnp.ndarray, have: tuple[int, ...], want: tuple[int, ...]) -> jnp.ndarray:
    """Columns ``want`` of a (3, nv) matrix held as its columns ``have`` (the others zero)."""
    if tuple(have) == tuple(want):
        return x
    pos = {c: i for i, c in enumerate(have)}
    xz = jnp.concatenate([x, jnp.zeros((x.shape[0], 1), x.dtype)], axis=1)
    return jnp.take(xz, np.asarray([pos.get(c, len(have)) for c in want], dtype=np.int32), axis=1)


def read(arm: Arm, m: mjx.Model, d: mjx.Data) -> ArmState:
    """Reads the arm state from ``d`` (after ``fwd_position`` + ``fwd_velocity``): world frame, shapes as in
    :class:`ArmState`. Without a site, the pose is the identity and the Jacobians are zeros.

    Under ``jit``, quantities a controller does not use are removed by XLA, so joint-space controllers
    do not pay for Jacobians.
    """
    dof = arm.dof_idx
    q = pick(d.qpos, arm.qpos_idx)
    qd = pick(d.qvel, dof)
    M = pick(pick(_dense_m(m, d), dof, 0), dof, 1)
    bias = pick(d.qfrc_bias, dof)
    z3, zj = jnp.zeros(3, d.qpos.dtype), jnp.zeros((3, arm.n), d.qpos.dtype)
    pos, rot, vel, omega, J_pos, J_ori = z3, jnp.eye(3, dtype=d.qpos.dtype), z3, z3, zj, zj
    if arm.site_id >= 0:
        pos, rot = d.site_xpos[arm.site_id], d.site_xmat[arm.site_id].reshape(3, 3)
    if arm.site_id >= 0 and arm.site_dofs:  # (a site welded to the world keeps the zero velocity and J)
        jp, jr = chain_jacobian(d, pos, arm.site_dofs, arm.site_root)
        v = pick(d.qvel, arm.site_dofs)
        vel, omega = linalg.mv(jp, v), linalg.mv(jr, v)
        J_pos, J_ori = _columns(jp, arm.site_dofs, dof), _columns(jr, arm.site_dofs, dof)
    return ArmState(q=q, qd=qd, pos=pos, rot=rot, vel=vel, omega=omega, J_pos=J_pos, J_ori=J_ori, M=M, bias=bias)


def base_pose(arm: Arm, d: mjx.Data) -> Optional[tuple[jnp.ndarray, jnp.ndarray]]:
    """World pose ``(pos (3,), rot (3, 3))`` of the base site, or ``None`` if the arm has none."""
    if arm.base_site_id < 0:
        return None
    return d.site_xpos[arm.base_site_id], d.site_xmat[arm.base_site_id].reshape(3, 3)


def base_velocity(arm: Arm, m: mjx.Model, d: mjx.Data) -> tuple[jnp.ndarray, jnp.ndarray]:
    """World linear (3,) m/s and angular (3,) rad/s velocity of the base site (exact zeros for a base welded
    to the world or no base site)."""
    if arm.base_site_id < 0 or not arm.base_moves or not arm.base_dofs:
        z = jnp.zeros(3, d.qvel.dtype)
        return z, z
    jp, jr = chain_jacobian(d, d.site_xpos[arm.base_site_id], arm.base_dofs, arm.base_root)
    v = pick(d.qvel, arm.base_dofs)
    return linalg.mv(jp, v), linalg.mv(jr, v)
