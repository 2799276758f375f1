"""Wrappers: controller actions for an existing torque-actuated MJX Brax env, and training wrappers.

:class:`ControllerWrapper` turns a Brax env whose ``pipeline_state`` is an ``mjx.Data`` (a ``PipelineEnv``
with ``backend="mjx"``, whose pipeline state ``brax.mjx.base.State`` subclasses ``mjx.Data``, or any env
with the same shape) and whose action is ``ctrl`` (torque motors) into an env whose action is a
controller action in ``[-1, 1]`` (mapped onto the controllers' ``action_limits`` as in
:class:`~mjx_ctrl.envs.base.ControlledEnv`).

How a step runs: the wrapper runs :func:`mjx_ctrl.sim.policy_step` itself (goal on substep 0, torques on
every substep) with the inner env's ``sys`` (read at trace time, so domain randomization still works),
then calls the inner env's ``step`` with its ``pipeline_step`` method temporarily replaced by one that
returns the already-simulated state. The inner env therefore computes its observation, reward, done and
metrics exactly as usual, from the state before (``state.pipeline_state``) and after the step. The action
it sees is the ``ctrl`` of the last substep (the applied torques), so torque-cost terms stay meaningful.
The inner env must step its physics through ``self.pipeline_step(pipeline_state, action)`` (every
``PipelineEnv`` does); otherwise the wrapper raises.

The wrapper's ``pipeline_state`` is a :class:`~mjx_ctrl.envs.base.PipelineState` (the inner pipeline
state, the controller states), so Brax's ``AutoResetWrapper`` resets the controllers together with the
physics. ``q``/``qd``/``x``/``xd`` of a ``brax.mjx.base.State`` are recomputed after the controlled
substeps; its Brax-format ``contact`` field is left as the inner env's reset made it.

:func:`wrap_for_training` is Brax's ``envs.training.wrap`` with :class:`FreshAutoResetWrapper` instead of
``AutoResetWrapper``: Brax's wrapper replays the env's *first* state on every reset (one target per env
for the whole run); this one calls ``env.reset`` with a fresh key for the envs that are done.
Pass it to ``ppo.train(..., wrap_env_fn=wrap_for_training)``.
"""

from __future__ import annotations

import contextlib
from typing import Any, Callable, Optional, Sequence, Tuple, Union

import jax
import jax.numpy as jnp
from brax.envs import base as brax_base
from brax.envs.wrappers import training as brax_training
from mujoco import mjx

from mjx_ctrl import mjwarp, sim
from mjx_ctrl.envs.base import PipelineState, observation_size_of, policy_to_controller_action


def _refresh_brax_fields(sys: Any, d: Any) -> Any:
    """Recomputes the Brax-only fields of a ``brax.mjx.base.State`` from its (prepared) MJX fields."""
    try:
        from brax import base as bb
        from brax.mjx.base import State as BraxMjxState
    except ImportError:  # pragma: no cover
        return d
    if not isinstance(d, BraxMjxState):
        return d
    x = bb.Transform(pos=d.xpos[1:], rot=d.xquat[1:])
    # cvel is about the subtree com of each root body; shift it to the body origins (world frame).
    com_offset = d.xpos[1:] - d.subtree_com[jnp.asarray(sys.body_rootid)[1:]]
    cvel = bb.Motion(vel=d.cvel[1:, 3:], ang=d.cvel[1:, :3])
    xd = bb.Transform.create(pos=com_offset).vmap().do(cvel)
    return d.replace(q=d.qpos, qd=d.qvel, x=x, xd=xd)


@contextlib.contextmanager
def _pipeline_step_returning(env: Any, result: Any):
    if not hasattr(env, "pipeline_step"):
        raise TypeError(
            f"ControllerWrapper: {type(env).__name__} has no pipeline_step(pipeline_state, action); the wrapper "
            "needs an env that steps its physics through it (e.g. a brax PipelineEnv with backend='mjx')")
    had_own = "pipeline_step" in vars(env)
    old = vars(env).get("pipeline_step")
    env.pipeline_step = lambda pipeline_state, action: result
    try:
        yield
    finally:
        if had_own:
            env.pipeline_step = old
        else:
            del env.pipeline_step


class ControllerWrapper(brax_base.Wrapper):
    """Controller-action view of a torque-actuated MJX Brax env (see the module docstring).

    Args:
      env: the inner env (unbatched: apply Brax's training wrappers *outside* this one).
      stack: the controllers (a ``sim.Stack`` or a sequence of controllers) acting on ``env``'s model.
      substeps: physics substeps per step; default the inner env's ``n_frames`` (``_n_frames``) if it has
        one (its ``dt`` and dt-scaled rewards stay right), else 25.
    """

    def __init__(self, env: brax_base.Env, stack: Union[sim.Stack, Sequence[Any]], substeps: Optional[int] = None):
        super().__init__(env)
        self.stack = stack if isinstance(stack, sim.Stack) else sim.Stack.of(*stack)
        if substeps is None:
            substeps = int(getattr(env.unwrapped, "_n_frames", 25))
        if int(substeps) < 1:
            raise ValueError(f"substeps: must be >= 1, got {substeps}")
        self.substeps = int(substeps)

    @property
    def action_size(self) -> int:
        """The stack's ``action_dim`` (each entry in [-1, 1])."""
        return self.stack.action_dim

    @property
    def observation_size(self):
        """The inner env's observation length, read off this reset traced with ``jax.eval_shape`` (Brax's own
        property runs the inner reset op by op)."""
        return observation_size_of(self.reset)

    @property
    def _model(self) -> mjx.Model:
        return self.env.unwrapped.sys

    def reset(self, rng: jax.Array) -> brax_base.State:
        """The inner env's reset, prepared, with fresh controller states in a :class:`PipelineState`."""
        state = self.env.reset(rng)
        m = self._model
        d = _refresh_brax_fields(m, sim.prepare(m, state.pipeline_state))
        states = tuple(c.init(m, d) for c in self.stack.controllers)
        return state.replace(pipeline_state=PipelineState(data=d, ctrl=states, task={}))

    def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
        """``action`` (action_size,) in [-1, 1]: controlled substeps here, then the inner env's ``step`` for
        observation, reward, done and metrics (see the module docstring)."""
        m = self._model
        ps = state.pipeline_state
        ctrl_action = policy_to_controller_action(self.stack, action)
        d, states = sim.policy_step(m, ps.data, self.stack, ps.ctrl, ctrl_action, self.substeps)
        d = _refresh_brax_fields(m, d)
        inner = state.replace(pipeline_state=ps.data)
        with _pipeline_step_returning(self.env.unwrapped, d):
            out = self.env.step(inner, d.ctrl)
        return out.replace(pipeline_state=PipelineState(data=out.pipeline_state, ctrl=states, task=ps.task))


class FreshAutoResetWrapper(brax_base.Wrapper):
    """Auto-reset by calling ``env.reset`` with a new key where ``done`` (batched envs).

    Replaces ``pipeline_state`` and ``obs`` of the done envs (like Brax's ``AutoResetWrapper``) but with
    a freshly sampled episode: new targets, initial noise, and (through the inner domain-randomization
    wrapper, if any) the env's own randomized model. The reset runs only in steps where some env is done.
    The per-env keys live in ``info["reset_rng"]``.
    """

    def reset(self, rng: jax.Array) -> brax_base.State:
        """The inner (batched) reset; ``rng`` (B, 2) keys, one per env, also seed the later resets."""
        state = self.env.reset(rng)
        state.info["reset_rng"] = jax.vmap(lambda k: jax.random.fold_in(k, 0x5EED))(rng)
        return state

    def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
        """The inner step, then a fresh reset of the envs that are done (``done`` stays 1 on that step)."""
        if "steps" in state.info:
            steps = state.info["steps"]
            state.info.update(steps=jnp.where(state.done, jnp.zeros_like(steps), steps))
        state = state.replace(done=jnp.zeros_like(state.done))
        state = self.env.step(state, action)
        keys = jax.vmap(jax.random.split)(state.info["reset_rng"])
        next_rng, reset_keys = keys[:, 0], keys[:, 1]
        done = state.done

        def fresh(_):
            r = self.env.reset(reset_keys)
            return r.pipeline_state, r.obs

        def keep(_):
            return state.pipeline_state, state.obs

        ps_r, obs_r = jax.lax.cond(jnp.any(done > 0), fresh, keep, None)

        # per env where done; MJX-Warp's all-worlds buffers (contacts) stay the stepped state's
        pipeline_state = mjwarp.tree_where(done, ps_r, state.pipeline_state)
        obs = mjwarp.tree_where(done, obs_r, state.obs)
        state.info["reset_rng"] = next_rng
        return state.replace(pipeline_state=pipeline_state, obs=obs)


def wrap_for_training(
    env: brax_base.Env,
    episode_length: int = 1000,
    action_repeat: int = 1,
    randomization_fn: Optional[Callable[[Any], Tuple[Any, Any]]] = None,
    fresh_reset: bool = True,
) -> brax_base.Wrapper:
    """Brax's training wrapper stack (vmap or domain-randomization vmap, episode, auto-reset).

    ``fresh_reset=True`` uses :class:`FreshAutoResetWrapper` (new episode per reset); False is exactly
    ``brax.envs.training.wrap``. Signature compatible with ``ppo.train(wrap_env_fn=...)``.
    """
    if randomization_fn is None:
        env = brax_training.VmapWrapper(env)
    else:
        env = brax_training.DomainRandomizationVmapWrapper(env, randomization_fn)
    env = brax_training.EpisodeWrapper(env, episode_length, action_repeat)
    if fresh_reset:
        return FreshAutoResetWrapper(env)
    return brax_training.AutoResetWrapper(env)
