"""The controlled substep loop: robosuite's ``env.step`` ordering in MJX, one smooth-dynamics pass per substep.

robosuite, per policy step (20 Hz) and 25 physics substeps (2 ms)::

    for i in range(25):
        mj_step1                      # fwd_position + fwd_velocity
        if i == 0: set_goal(action)   # goals held for the whole policy step
        ctrl = clip(torque(), ctrlrange)
        mj_step2                      # actuation, acceleration, constraint solve, integration

Here the ``mjx.Data`` carried between calls is always *prepared*: ``fwd_position`` + ``fwd_velocity``
have run for its current ``qpos``/``qvel`` (call :func:`prepare` after writing them, e.g. on reset).
Each substep then computes torques from it, runs the rest of the step, and prepares the next state,
so the smooth dynamics run exactly once per substep (``mjx.forward`` + ``mjx.step`` would run twice).

The two halves of a substep come from the model's MJX implementation (:func:`physics`): MJX-JAX's split
stages above, or on MJX-Warp MuJoCo Warp's own ``step1`` / ``step2`` (:mod:`mjx_ctrl.mjwarp`; MJX 3.17
exposes only ``mjx.forward`` / ``mjx.step`` there, which ``mjwarp.step_mode("forward")`` uses instead).
Everything below is the same for both.

A :class:`Stack` is the tuple of controllers acting in one world (an arm, its gripper, a second arm, ...);
its action is their actions concatenated in order (robosuite's composite layout: arm, then gripper).
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from mjx_ctrl import adjoint, constraint_solve, mjwarp


class Stack(NamedTuple):
    """Controllers acting in one world, with their action slices (static)."""

    controllers: tuple

    @classmethod
    def of(cls, *controllers) -> "Stack":
        """A stack of ``controllers`` in action order; ValueError if none, or if two drive one actuator."""
        if not controllers:
            raise ValueError("controllers: need at least one controller")
        acts = [a for c in controllers for a in c.arm.actuator_idx]
        if len(set(acts)) != len(acts):
            raise ValueError("controllers: two controllers drive the same actuator")
        return cls(tuple(controllers))

    @property
    def action_dim(self) -> int:
        """Length of the stack's action: the controllers' ``action_dim`` summed."""
        return sum(c.action_dim for c in self.controllers)

    @property
    def action_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)``, each (action_dim,): the controllers' ``action_limits`` concatenated."""
        lo = np.concatenate([c.action_limits[0] for c in self.controllers])
        hi = np.concatenate([c.action_limits[1] for c in self.controllers])
        return lo, hi

    def split(self, action: jnp.ndarray) -> list[jnp.ndarray]:
        """``action`` (action_dim,) -> one slice per controller; ValueError for another shape."""
        action = jnp.asarray(action)
        if action.shape != (self.action_dim,):
            raise ValueError(f"action: expected shape ({self.action_dim},), got {action.shape}")
        out, i = [], 0
        for c in self.controllers:
            out.append(action[i : i + c.action_dim])
            i += c.action_dim
        return out


def matmul_precision() -> str:
    """The float32 matmul precision :func:`prepare` traces MJX under: the one chosen with
    ``jax.default_matmul_precision(...)`` or the ``jax_default_matmul_precision`` flag, else ``"highest"``.

    On NVIDIA GPUs jax's default runs float32 ``dot``s as TF32 (10-bit mantissa); MJX's kinematics, mass
    matrix and Jacobians then move OSC torques by up to ~1e-2 (1 + |τ|) against float64 (H200, jax 0.11.2,
    2026-12-21, ``benchmarks/accuracy.py``, Panda joints about home and uniform over their ranges), full
    float32 keeps them within 5e-5 (OSC_POSE). CPUs compute float32 in full either
    way. Choose ``"tensorfloat32"`` explicitly to trade that accuracy for speed.
    """
    chosen = jax.config.jax_default_matmul_precision
    return "highest" if chosen is None else chosen


class Physics(NamedTuple):
    """One MJX implementation's halves of a substep, pure functions ``(m, d, sensors) -> d``."""

    prepare: Callable  # everything the controllers read, at d's qpos / qvel
    finish: Callable  # the step from d with its ctrl to the next qpos / qvel (not prepared)
    prepare_stepped: Callable  # prepare for the state finish just produced (may reuse what finish computed)


def physics(m: mjx.Model) -> Physics:
    """:data:`JAX_PHYSICS` for an MJX-JAX model; for ``impl="warp"``, :mod:`mjx_ctrl.mjwarp`'s."""
    return WARP_PHYSICS if mjwarp.is_warp(m) else JAX_PHYSICS


def prepare(m: mjx.Model, d: mjx.Data, sensors: bool = False) -> mjx.Data:
    """Everything the controllers read at ``d``'s ``qpos`` / ``qvel`` (robosuite's ``mj_step1``), by the model's
    implementation (:func:`physics`)."""
    return physics(m).prepare(m, d, sensors)


def finish(m: mjx.Model, d: mjx.Data, sensors: bool = False) -> mjx.Data:
    """The rest of ``mj_step`` after ``ctrl`` is set (robosuite's ``mj_step2``), by the model's implementation."""
    return physics(m).finish(m, d, sensors)


def _prepare_jax(m: mjx.Model, d: mjx.Data, sensors: bool = False) -> mjx.Data:
    """``fwd_position`` + ``fwd_velocity`` (robosuite's ``mj_step1``), plus position/velocity sensors: everything
    the controllers read. Both are :mod:`mjx_ctrl.adjoint`'s (MJX's values, a cheaper reverse mode). Traced at
    :func:`matmul_precision` (full float32 products unless chosen otherwise)."""
    with jax.default_matmul_precision(matmul_precision()):
        d = adjoint.fwd_position(m, d)
        if sensors:
            d = mjx.sensor_pos(m, d)
        d = adjoint.fwd_velocity(m, d)
        if sensors:
            d = mjx.sensor_vel(m, d)
    return d


def _has_constraints(d: mjx.Data) -> bool:
    efc = getattr(getattr(d, "_impl", None), "efc_J", None)
    return efc is None or efc.size > 0


def _finish_jax(m: mjx.Model, d: mjx.Data, sensors: bool = False) -> mjx.Data:
    """The rest of ``mj_step`` after ``ctrl`` is set (robosuite's ``mj_step2``): actuation, acceleration,
    constraint solve, integration. Euler and implicitfast integrators are supported. The solve is MJX's,
    with implicit derivatives (:mod:`mjx_ctrl.constraint_solve`): reverse mode passes it at any
    ``opt.iterations``."""
    d = mjx.fwd_actuation(m, d)
    d = mjx.fwd_acceleration(m, d)
    if _has_constraints(d):
        d = constraint_solve.solve(m, d)
        if sensors:
            d = mjx.sensor_acc(m, d)
    else:
        d = d.replace(qacc=d.qacc_smooth)
    integrator = int(m.opt.integrator)
    if integrator == int(mjx.IntegratorType.EULER):
        return mjx.euler(m, d)
    if integrator == int(mjx.IntegratorType.IMPLICITFAST):
        return mjx.implicit(m, d)
    raise ValueError("integrator: the controlled loop supports Euler and implicitfast (RK4 re-runs forward)")


# Jitted, with the model an argument: jax caches a jitted function's trace by its arguments' shapes, dtypes and
# static model fields, so MJX is traced (and batched under vmap) once per model structure and process, not
# once per program (reset, policy step, rollout, evaluation, each test). XLA inlines the call: same program,
# same run time. A cold policy step after its reset traces in 2.6 s instead of 4.6 s (Panda, 2-core CPU).
_prepare_jit = jax.jit(_prepare_jax, static_argnames=("sensors",))
_finish_jit = jax.jit(_finish_jax, static_argnames=("sensors",))
JAX_PHYSICS = Physics(_prepare_jit, _finish_jit, _prepare_jit)
WARP_PHYSICS = Physics(mjwarp.prepare, mjwarp.finish, mjwarp.prepare_stepped)


def init(m: mjx.Model, d: mjx.Data, stack: Stack, sensors: bool = False) -> tuple[mjx.Data, tuple]:
    """Prepares ``d`` and builds every controller's state at it (robosuite: controllers built at reset)."""
    d = prepare(m, d, sensors)
    return d, tuple(c.init(m, d) for c in stack.controllers)


def apply_torques(m: mjx.Model, d: mjx.Data, stack: Stack, states: tuple) -> tuple[mjx.Data, tuple]:
    """Every controller's torque, clipped to ctrlrange and written into ``d.ctrl``."""
    ctrl = d.ctrl
    new_states = []
    for c, s in zip(stack.controllers, states):
        tau, s = c.torque(s, m, d)
        ctrl = ctrl.at[np.asarray(c.arm.actuator_idx)].set(c.torque_to_ctrl(tau).astype(ctrl.dtype))
        new_states.append(s)
    return d.replace(ctrl=ctrl), tuple(new_states)


def substep(m: mjx.Model, d: mjx.Data, stack: Stack, states: tuple, sensors: bool = False):
    """One physics substep of a prepared ``d``: torques -> ctrl -> step -> prepare."""
    d, states = apply_torques(m, d, stack, states)
    p = physics(m)
    return p.prepare_stepped(m, p.finish(m, d, sensors), sensors), states


def set_goals(m: mjx.Model, d: mjx.Data, stack: Stack, states: tuple, action: jnp.ndarray) -> tuple:
    """Every controller's ``set_goal`` with its slice of ``action`` (stack.action_dim,), on the prepared ``d``;
    states come back in the dtypes they came in."""
    goals = tuple(c.set_goal(s, m, d, a) for c, s, a in zip(stack.controllers, states, stack.split(action)))
    return _same_dtypes(goals, states)


def policy_step(
    m: mjx.Model, d: mjx.Data, stack: Stack, states: tuple, action: jnp.ndarray, substeps: int = 25,
    sensors: bool = False,
) -> tuple[mjx.Data, tuple]:
    """One policy step: ``set_goal`` on the prepared state, then ``substeps`` controlled substeps.

    ``action`` (stack.action_dim,) in controller units; one world (``jax.vmap`` for many). Advances the
    simulation by ``substeps * m.opt.timestep`` s and returns the prepared ``(d, states)``.
    """
    states = set_goals(m, d, stack, states, action)

    def body(carry, _):
        d_, s_ = carry
        return _same_dtypes(substep(m, d_, stack, s_, sensors), carry), None

    (d, states), _ = jax.lax.scan(body, (d, states), None, length=substeps)
    return d, states


def _same_dtypes(new, old):
    """``new`` with every leaf cast to the dtype of the matching leaf of ``old``: a policy step returns data
    and controller states in the precision it was given (e.g. float32 data stepped with a float64 model under
    ``jax_enable_x64``, as a Brax ``System`` built from numpy arrays is, would otherwise come back float64
    and break the scan carry)."""
    return jax.tree.map(lambda n, o: n.astype(o.dtype) if hasattr(o, "dtype") and n.dtype != o.dtype else n,
                        new, old)


def rollout(
    m: mjx.Model, d: mjx.Data, stack: Stack, states: tuple, actions: jnp.ndarray, substeps: int = 25,
    sensors: bool = False, observe=None,
) -> tuple[mjx.Data, tuple, Any]:
    """``T`` policy steps of one world in a ``lax.scan``: ``actions`` (T, action_dim), ``d`` prepared.

    Returns ``(d, states, trace)``: the final data and controller states, and ``observe(m, d)`` after every
    policy step stacked on a leading (T,) axis (None without ``observe``). ``jax.vmap`` it over worlds;
    :mod:`mjx_ctrl.sharding` runs it over several devices.
    """

    def body(carry, a):
        d_, s_ = carry
        d_, s_ = policy_step(m, d_, stack, s_, a, substeps, sensors)
        return (d_, s_), (None if observe is None else observe(m, d_))

    (d, states), trace = jax.lax.scan(body, (d, states), jnp.asarray(actions))
    return d, states, trace


def substeps_per_policy_step(m: Any, policy_freq: float = 20.0) -> int:
    """robosuite's ``int(control_timestep / model_timestep)`` (truncating: pick a dividing frequency)."""
    dt = float(m.opt.timestep)
    n = int((1.0 / policy_freq) / dt + 1e-9)
    if n < 1:
        raise ValueError(f"policy_freq: {policy_freq} Hz is faster than the physics ({1 / dt} Hz)")
    return n
