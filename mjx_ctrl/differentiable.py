"""Differentiable controlled rollouts: ``sim``'s loop with rematerialisation, and the model parameters to
differentiate.

Every piece of the loop differentiates by default (the controllers branch-free, MJX's constraint solve by
its implicit derivative, :mod:`mjx_ctrl.constraint_solve`; MJX's sweeps over the body tree by dense
adjoints, :mod:`mjx_ctrl.adjoint`), so ``jax.grad`` of any loss of
``sim.policy_step`` / ``sim.rollout`` works as it is. What this module adds is memory: reverse mode keeps
every substep's intermediates, ~100 kB per Panda arm and substep in float32, so 2,500 substeps of 1,024
arms would need ~250 GB. :func:`rollout` recomputes them instead (``jax.checkpoint``)::

    checkpoint="substep"       keep each substep's state; recompute one substep at a time (the default)
    checkpoint="nested"        keep policy-step states, and while recomputing a policy step substep ones
    checkpoint="policy_step"   keep policy-step states; recompute a policy step's substeps
    checkpoint=None            keep everything (sim.rollout)

A substep's state is what mj_step2 leaves and the next substep needs: the fields the controllers' torques
and the step write (qpos, qvel, act, time, ctrl, qacc_warmstart, qacc, the constraint forces, ...;
:func:`state_fields` finds them from the traced substep), not the ~12 kB of kinematics, inertia and
Jacobians per Panda that ``prepare`` derives from them again. The other fields of ``mjx.Data`` stay those
of the rollout's initial data. A checkpointed substep also keeps the constraint solve's solution
(:data:`SUBSTEP_POLICY`), so the backward pass does not run the solver's Newton loop again.

Gradients w.r.t. model parameters: pass an ``mjx.Model`` made by :func:`with_params` (it is a pytree;
``jax.grad`` / ``jax.vmap`` over the arrays given). Gradients cannot pass MJX-Warp's FFI: impl="jax".
"""

from __future__ import annotations

from typing import Any, Optional

import jax
import jax.numpy as jnp
from jax.extend.core import Literal
from mujoco import mjx

from mjx_ctrl import constraint_solve, sim

CHECKPOINTS = ("substep", "nested", "policy_step", None)
# What a checkpointed substep keeps besides its inputs: the constraint solve's solution (nv + nefc + nv
# numbers per world), so that the backward pass does not run the solver's Newton iterations again.
SUBSTEP_POLICY = jax.checkpoint_policies.save_only_these_names(constraint_solve.SOLUTION)
PARAMS = ("body_mass", "body_inertia", "dof_damping", "dof_armature", "dof_frictionloss")


def policy_step(m: mjx.Model, d: mjx.Data, stack: sim.Stack, states: tuple, action: jnp.ndarray,
                substeps: int = 25, sensors: bool = False, checkpoint: Optional[str] = "substep"):
    """:func:`mjx_ctrl.sim.policy_step` (same values) with :func:`rollout`'s rematerialisation: ``action``
    (stack.action_dim,), ``d`` prepared; returns the prepared ``(d, states)``."""
    d, states, _ = rollout(m, d, stack, states, jnp.asarray(action)[None], substeps, sensors,
                           checkpoint=checkpoint)
    return d, states


def _abstract(tree):
    """``tree`` with its jax arrays (tracers included) as ShapeDtypeStructs; numpy and Python leaves kept."""
    def one(x):
        if not isinstance(x, jax.Array):
            return x
        aval = jax.typeof(x)
        return jax.ShapeDtypeStruct(aval.shape, aval.dtype, weak_type=aval.weak_type)

    return jax.tree.map(one, tree)


def _copied_from(jaxpr, v, producers: dict):
    """The variable of ``jaxpr`` that ``v`` is an unchanged copy of (through nested jit / custom_jvp calls), or
    ``v`` itself. ``producers`` caches each jaxpr's map from a variable to the equation that makes it."""
    if id(jaxpr) not in producers:
        producers[id(jaxpr)] = {o: (e, i) for e in jaxpr.eqns for i, o in enumerate(e.outvars)}
    producer = producers[id(jaxpr)]
    while not isinstance(v, Literal) and v in producer:
        e, i = producer[v]
        sub = e.params.get("jaxpr", e.params.get("call_jaxpr"))
        inner = getattr(sub, "jaxpr", sub)
        if inner is None or not hasattr(inner, "outvars"):
            return v
        w = _copied_from(inner, inner.outvars[i], producers)
        if isinstance(w, Literal) or w not in inner.invars:
            return v
        v = e.invars[inner.invars.index(w)]
    return v


def state_fields(m: mjx.Model, d: mjx.Data, stack: sim.Stack, states: tuple, sensors: bool = False
                 ) -> tuple[int, ...]:
    """Indices into ``jax.tree.leaves(d)`` of the fields a substep writes after ``prepare``: the controllers'
    torques (``ctrl``) and ``sim.finish`` (actuation, acceleration, constraint solve, integration). Found from
    the traced substep (a leaf that comes out as its own input is not written), for one world's ``d``."""
    leaves, tree = jax.tree.flatten(d)

    def written(m_, s_, *lv):
        d_, _ = sim.apply_torques(m_, tree.unflatten(lv), stack, s_)
        return tuple(jax.tree.leaves(sim.finish(m_, d_, sensors)))

    jaxpr = jax.make_jaxpr(written)(_abstract(m), _abstract(states), *_abstract(leaves)).jaxpr
    ins = jaxpr.invars[len(jaxpr.invars) - len(leaves):]
    producers: dict = {}
    outs = [_copied_from(jaxpr, v, producers) for v in jaxpr.outvars]
    return tuple(i for i, (a, b) in enumerate(zip(ins, outs)) if a is not b)


def rollout(m: mjx.Model, d: mjx.Data, stack: sim.Stack, states: tuple, actions: jnp.ndarray,
            substeps: int = 25, sensors: bool = False, observe=None,
            checkpoint: Optional[str] = "substep") -> tuple[mjx.Data, tuple, Any]:
    """:func:`mjx_ctrl.sim.rollout` (same values and trace) with rematerialisation for reverse mode.

    ``actions`` (T, action_dim); ``d`` prepared; ``checkpoint`` one of :data:`CHECKPOINTS` (module
    docstring). Memory of ``jax.grad`` for ``B`` arms: "substep" ≈ B · T · substeps · (state + controller
    states + solve solution) (~0.5 kB per Panda substep in float32) plus one substep's internals; "nested"
    ≈ B · (T + substeps) · that.
    """
    if checkpoint not in CHECKPOINTS:
        raise ValueError(f"checkpoint: expected one of {list(CHECKPOINTS)}, got {checkpoint!r}")
    if checkpoint is None:
        return sim.rollout(m, d, stack, states, actions, substeps, sensors, observe)
    if substeps < 1:
        raise ValueError(f"substeps: expected at least 1, got {substeps}")
    p = sim.physics(m)
    template, tree = jax.tree.flatten(d)
    idx = state_fields(m, d, stack, states, sensors)

    def full(x):  # the Data whose changing fields are x, the others the rollout's initial ones
        leaves = list(template)
        for i, v in zip(idx, x):
            leaves[i] = v
        return tree.unflatten(leaves)

    def pick(d_):
        leaves = jax.tree.leaves(d_)
        return tuple(leaves[i] for i in idx)

    def substep_(x, s_, a, i):  # [goals on the first substep] -> torques -> ctrl -> mj_step2
        d_ = p.prepare(m, full(x), sensors)
        s_ = jax.lax.cond(i == 0, lambda s: sim.set_goals(m, d_, stack, s, a), lambda s: s, s_)
        d_, s_ = sim.apply_torques(m, d_, stack, s_)
        return pick(p.finish(m, d_, sensors)), s_

    if checkpoint in ("substep", "nested"):
        substep_ = jax.checkpoint(substep_, policy=SUBSTEP_POLICY)

    def policy_step_(x, s_, a):
        def body(c, i):
            return sim._same_dtypes(substep_(*c, a, i), c), None

        carry, _ = jax.lax.scan(body, (x, s_), jnp.arange(substeps))
        return carry

    if checkpoint in ("policy_step", "nested"):
        policy_step_ = jax.checkpoint(policy_step_)
    look = None if observe is None else jax.checkpoint(lambda x: observe(m, p.prepare(m, full(x), sensors)))

    def body(carry, a):
        x, s_ = policy_step_(*carry, a)
        return (x, s_), (None if look is None else look(x))

    (x, states), trace = jax.lax.scan(body, (pick(d), states), jnp.asarray(actions))
    return p.prepare(m, full(x), sensors), states, trace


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
