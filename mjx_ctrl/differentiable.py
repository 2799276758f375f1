"""Differentiable controlled rollouts: ``sim``'s loop with rematerialisation, and the model parameters to
differentiate.

Every piece of the loop differentiates by default (the controllers branch-free, MJX's constraint solve by
its implicit derivative, :mod:`mjx_ctrl.constraint_solve`; MJX's sweeps over the body tree by dense
adjoints, :mod:`mjx_ctrl.adjoint`), so ``jax.grad`` of any loss of
``sim.policy_step`` / ``sim.rollout`` works as it is. What this module adds is memory: reverse mode keeps
every substep's intermediates, ~100 kB per Panda arm and substep in float32, so 2,500 substeps of 1,024
arms would need ~250 GB. :func:`rollout` recomputes them instead (``jax.checkpoint``)::

    checkpoint="policy_step"   keep (d, states) at each policy step; recompute a policy step's substeps
    checkpoint="substep"       keep (d, states) at each substep; recompute one substep at a time
    checkpoint="nested"        both: keep policy-step boundaries, and inside the recompute substep ones
    checkpoint=None            keep everything (sim.rollout)

A checkpointed substep also keeps the constraint solve's solution (:data:`SUBSTEP_POLICY`), so the
backward pass does not run the solver's Newton loop again.

Gradients w.r.t. model parameters: pass an ``mjx.Model`` made by :func:`with_params` (it is a pytree;
``jax.grad`` / ``jax.vmap`` over the arrays given). Gradients cannot pass MJX-Warp's FFI: impl="jax".
"""

from __future__ import annotations

from typing import Any, Optional

import jax
import jax.numpy as jnp
from mujoco import mjx

from mjx_ctrl import constraint_solve, sim

CHECKPOINTS = (None, "policy_step", "substep", "nested")
# What a checkpointed substep keeps besides its inputs: the constraint solve's solution (nv + nefc + nv
# numbers per world), so that the backward pass does not run the solver's Newton iterations again.
SUBSTEP_POLICY = jax.checkpoint_policies.save_only_these_names(constraint_solve.SOLUTION)
PARAMS = ("body_mass", "body_inertia", "dof_damping", "dof_armature", "dof_frictionloss")


def policy_step(m: mjx.Model, d: mjx.Data, stack: sim.Stack, states: tuple, action: jnp.ndarray,
                substeps: int = 25, sensors: bool = False, checkpoint_substeps: bool = True):
    """:func:`mjx_ctrl.sim.policy_step` (same values), each substep under ``jax.checkpoint`` when
    ``checkpoint_substeps``: reverse mode keeps one (d, states) per substep, not the substep's internals."""
    states = sim.set_goals(m, d, stack, states, action)
    step = lambda d_, s_: sim.substep(m, d_, stack, s_, sensors)  # noqa: E731
    if checkpoint_substeps:
        step = jax.checkpoint(step, policy=SUBSTEP_POLICY)

    def body(carry, _):
        return sim._same_dtypes(step(*carry), carry), None

    (d, states), _ = jax.lax.scan(body, (d, states), None, length=substeps)
    return d, states


def rollout(m: mjx.Model, d: mjx.Data, stack: sim.Stack, states: tuple, actions: jnp.ndarray,
            substeps: int = 25, sensors: bool = False, observe=None,
            checkpoint: Optional[str] = "nested") -> tuple[mjx.Data, tuple, Any]:
    """:func:`mjx_ctrl.sim.rollout` (same values and trace) with rematerialisation for reverse mode.

    ``actions`` (T, action_dim); ``checkpoint`` one of :data:`CHECKPOINTS` (module docstring). Memory of
    ``jax.grad`` for ``B`` arms: "nested" ≈ B · (T + substeps) · |d| plus one substep's internals.
    """
    if checkpoint not in CHECKPOINTS:
        raise ValueError(f"checkpoint: expected one of {list(CHECKPOINTS)}, got {checkpoint!r}")
    inner = checkpoint in ("substep", "nested")

    def step(d_, s_, a):
        return policy_step(m, d_, stack, s_, a, substeps, sensors, checkpoint_substeps=inner)

    if checkpoint in ("policy_step", "nested"):
        step = jax.checkpoint(step)

    def body(carry, a):
        d_, s_ = step(*carry, a)
        return (d_, s_), (None if observe is None else observe(m, d_))

    (d, states), trace = jax.lax.scan(body, (d, states), jnp.asarray(actions))
    return d, states, trace


def with_params(m: mjx.Model, **params) -> mjx.Model:
    """``m`` with some of its physical parameters replaced (arrays, may be traced):

    ``body_mass`` (nbody,) kg, ``body_inertia`` (nbody, 3) kg·m² (principal, body inertial frame),
    ``dof_damping`` (nv,) N·m·s/rad, ``dof_armature`` (nv,) kg·m², ``dof_frictionloss`` (nv,) N·m.

    MJX's derived constants (``body_invweight0``, ``dof_invweight0``: the constraint regularisation scale)
    keep the values of ``m``, as MuJoCo's would until ``mj_setConst``. ``dof_frictionloss`` acts only on dofs
    that had friction loss in ``m`` (MJX fixes the friction rows at ``put_model``). ValueError for an
    unknown name or a wrong shape.
    """
    for k, v in params.items():
        if k not in PARAMS:
            raise ValueError(f"{k}: not a differentiable model parameter; expected one of {list(PARAMS)}")
        want = getattr(m, k).shape
        if jnp.shape(v) != want:
            raise ValueError(f"{k}: expected shape {want}, got {jnp.shape(v)}")
    return m.replace(**{k: jnp.asarray(v, getattr(m, k).dtype) for k, v in params.items()})
