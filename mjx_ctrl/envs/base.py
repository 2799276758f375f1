"""``ControlledEnv``: a Brax ``Env`` whose action is a robosuite controller action, not a torque.

One env step is one policy step of :func:`mjx_ctrl.sim.policy_step`: the controllers' goals are set from
the action on substep 0, and torques are recomputed on every one of ``substeps`` physics substeps
(robosuite: 25 substeps of 2 ms, a 20 Hz policy). Brax's ``action_repeat`` stays 1.

Actions. The policy acts in ``[-1, 1]^action_size``; entry ``i`` is mapped affinely onto the controller
stack's ``action_limits`` ``[lo_i, hi_i]`` (``lo + (a + 1) / 2 (hi - lo)``, after clipping to ``[-1, 1]``).
For a fixed-impedance ``OSC_POSE`` that is the identity (its limits are ``[-1, 1]``); with
``impedance_mode="variable_kp"`` (``"variable"``) the first 6 (12) entries become stiffness ``kp`` in
``kp_limits`` (and damping ratios), so the policy chooses its impedance every step.

State. ``State.pipeline_state`` is a :class:`PipelineState`: the prepared ``mjx.Data``, the controller
states and the task's per-episode variables (targets, ...). Keeping all three in ``pipeline_state`` is what
makes Brax's ``AutoResetWrapper`` (which swaps ``pipeline_state`` and ``obs`` where ``done`` and leaves
``info`` alone) reset the controllers and the task together with the physics. ``info`` holds nothing the
env needs.

Model. ``env.sys`` is the ``mjx.Model`` (a :class:`CtrlModel`: an ``mjx.Model`` plus a per-world
controller-gain scale ``ctrl_kp_scale``). It is read at trace time, never passed as a jit argument, so
Brax's ``DomainRandomizationVmapWrapper`` can swap in a batched model (see ``randomization.py``).

Physics backend. ``impl="jax"`` (default) runs MJX-JAX; ``impl="warp"`` runs MJX-Warp (NVIDIA GPUs; also
a CPU device, slowly): ``sys`` is ``mjwarp.put_model``'s model and every episode's data comes from
``mjwarp.make_data`` sized for ``worlds`` batched envs (``worlds`` x ``contacts_per_world`` contacts in one
buffer shared by all worlds, ``constraints_per_world`` constraint rows per world). ``worlds`` must be at
least the number of envs one call steps (Brax's ``num_envs`` per device, the eval batch); contacts past the
capacity are dropped with a warning. Gradients do not pass Warp: differentiate on ``impl="jax"``.

Metrics. If the task's metrics contain ``"success"`` (0/1 per step), the env adds ``"solved"``: 1 on the
first successful step of an episode, else 0. Summed over an episode (Brax's eval and episode wrappers
sum metrics) it is 1 for a solved episode, so ``eval/episode_solved`` is the success rate.

Subclasses implement :meth:`ControlledEnv.sample_init` (initial ``qpos``/``qvel`` and task variables),
:meth:`ControlledEnv.observe` and :meth:`ControlledEnv.evaluate` (reward, done, metrics).
"""

# No ``from __future__ import annotations`` here: MJX's dataclasses decide from the *evaluated* field
# annotation (``jax.Array``) that ``CtrlModel.ctrl_kp_scale`` is a pytree leaf, not static metadata.
import dataclasses
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import jax
import jax.numpy as jnp
import mujoco
from brax.envs import base as brax_base
from flax import struct
from mujoco import mjx

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import factory, mjwarp, sim


def observation_size_of(reset) -> Union[int, Any]:
    """Observation length of an env whose ``reset(rng)`` returns a Brax State: ``reset`` traced once with
    ``jax.eval_shape``, never run (Brax's ``PipelineEnv.observation_size`` runs its reset op by op: ~900
    one-op compiles for the Panda). A pytree of shapes for dict observations."""
    shape = jax.eval_shape(reset, jax.random.PRNGKey(0)).obs
    if isinstance(shape, jax.ShapeDtypeStruct):
        return shape.shape[-1]
    return jax.tree.map(lambda x: x.shape, shape)


IMPLS = ("jax", "warp")


SOLVED = "solved"  # task key: 1 once the episode has had a successful step (set by ControlledEnv)


@struct.dataclass
class PipelineState:
    """What ``State.pipeline_state`` holds in controller-action envs."""

    data: mjx.Data  # prepared (fwd_position + fwd_velocity done) physics state
    ctrl: tuple  # one state per controller of the stack
    task: Any = struct.field(default_factory=dict)  # per-episode task variables (dict of arrays)


class CtrlModel(mjx.Model):
    """An ``mjx.Model`` with a per-world multiplicative scale of the controllers' stiffness.

    ``ctrl_kp_scale`` has one entry per stiffness gain of every gain-carrying controller in the stack,
    concatenated in stack order (OSC: 6, JOINT_POSITION: n). ``1`` everywhere means the configured gains.
    Being a field of the model, it is batched and swapped by Brax's domain-randomization wrapper like any
    other model field. It is an ordinary ``mjx.Model`` to every MJX function.
    """

    ctrl_kp_scale: jax.Array


def ctrl_model(m: mjx.Model, n_gains: int) -> CtrlModel:
    """``m`` as a :class:`CtrlModel` with unit gain scales (``m`` itself if it already is one)."""
    if isinstance(m, CtrlModel):
        return m
    fields = {f.name: getattr(m, f.name) for f in dataclasses.fields(m)}
    return CtrlModel(**fields, ctrl_kp_scale=jnp.ones(max(n_gains, 1), jnp.float32))


def gain_slots(stack: sim.Stack) -> list[Optional[Tuple[int, int]]]:
    """Per controller: ``(offset, n)`` into ``ctrl_kp_scale`` for controllers with impedance gains, else None.

    Gain-carrying controllers are those with an ``impedance_mode`` and ``kp_min`` (OSC, JOINT_POSITION).
    """
    out, off = [], 0
    for c in stack.controllers:
        if hasattr(c, "impedance_mode") and hasattr(c, "kp_min"):
            n = len(c.kp_min)
            out.append((off, n))
            off += n
        else:
            out.append(None)
    return out


def policy_to_controller_action(stack: sim.Stack, action: jnp.ndarray) -> jnp.ndarray:
    """``[-1, 1]`` policy action -> controller action: affine onto the stack's ``action_limits``."""
    lo, hi = stack.action_limits
    a = jnp.clip(action, -1.0, 1.0)
    lo = jnp.asarray(lo, a.dtype)
    hi = jnp.asarray(hi, a.dtype)
    return lo + 0.5 * (a + 1.0) * (hi - lo)


def controller_to_policy_action(stack: sim.Stack, ctrl_action: jnp.ndarray) -> jnp.ndarray:
    """Inverse of :func:`policy_to_controller_action` (for scripted policies written in controller units)."""
    lo, hi = stack.action_limits
    lo = jnp.asarray(lo, ctrl_action.dtype)
    hi = jnp.asarray(hi, ctrl_action.dtype)
    return jnp.clip(2.0 * (ctrl_action - lo) / jnp.where(hi > lo, hi - lo, 1.0) - 1.0, -1.0, 1.0)


def _kp_action_slice(ctrl, n: int) -> Optional[slice]:
    mode = getattr(ctrl, "impedance_mode", "fixed")
    if mode == "variable":
        return slice(n, 2 * n)  # [damping_ratio(n), kp(n), pose]
    if mode == "variable_kp":
        return slice(0, n)  # [kp(n), pose]
    return None


def scale_gains_in_state(stack: sim.Stack, states: tuple, scale: Optional[jnp.ndarray]) -> tuple:
    """Multiplies ``kp`` by ``scale`` and ``kd`` by ``sqrt(scale)`` (same damping ratio) in each gain state."""
    if scale is None:
        return states
    out = []
    for c, s, slot in zip(stack.controllers, states, gain_slots(stack)):
        if slot is not None:
            k = scale[slot[0] : slot[0] + slot[1]].astype(s.kp.dtype)
            s = s._replace(kp=s.kp * k, kd=s.kd * jnp.sqrt(k))
        out.append(s)
    return tuple(out)


def scale_gains_in_action(stack: sim.Stack, ctrl_action: jnp.ndarray, scale: Optional[jnp.ndarray]) -> jnp.ndarray:
    """Variable-impedance controllers: multiplies the commanded ``kp`` entries by ``scale`` (the controller
    then clips them to ``kp_limits``): the realised stiffness differs from the commanded one."""
    if scale is None:
        return ctrl_action
    i = 0
    for c, slot in zip(stack.controllers, gain_slots(stack)):
        if slot is not None:
            sl = _kp_action_slice(c, slot[1])
            if sl is not None:
                k = scale[slot[0] : slot[0] + slot[1]].astype(ctrl_action.dtype)
                ctrl_action = ctrl_action.at[i + sl.start : i + sl.stop].multiply(k)
        i += c.action_dim
    return ctrl_action


def _gain_scale(m: Any) -> Optional[jnp.ndarray]:
    return getattr(m, "ctrl_kp_scale", None)


def build_stack(
    mj_model: mujoco.MjModel,
    arm: arm_lib.Arm,
    controller: Union[str, Any] = "OSC_POSE",
    controller_kwargs: Optional[Mapping[str, Any]] = None,
    gripper: Union[None, arm_lib.Arm, Any] = None,
    gripper_kwargs: Optional[Mapping[str, Any]] = None,
) -> sim.Stack:
    """A stack ``(arm controller[, gripper])`` from names or ready controllers."""
    if isinstance(controller, str):
        controller = factory.make(controller, arm, **dict(controller_kwargs or {}))
    ctrls = [controller]
    if gripper is not None:
        if isinstance(gripper, arm_lib.Arm):
            gripper = factory.make("GRIP", gripper, **dict(gripper_kwargs or {}))
        ctrls.append(gripper)
    return sim.Stack.of(*ctrls)


class ControlledEnv(brax_base.Env):
    """Brax env driven through mjx_ctrl controllers. See the module docstring.

    Args:
      mj_model: the scene's ``mujoco.MjModel`` (kept as ``self.mj_model``; ``self.sys`` is its MJX copy).
      stack: the controllers (``sim.Stack`` or a sequence of controllers; arm first, then gripper), or None
        to build one from ``arm``/``controller``/``gripper``.
      arm: the controlled arm (used when ``stack`` is None).
      controller: a controller name (``mjx_ctrl.NAMES``; default ``"OSC_POSE"``) or a built controller.
      controller_kwargs: robosuite keyword arguments for a named controller (e.g.
        ``{"impedance_mode": "variable_kp"}``).
      gripper: an ``Arm`` of the finger joints (-> ``GRIP``) or a built gripper controller, or None.
      substeps: physics substeps per env step (default 25: robosuite's 20 Hz at 2 ms).
      sensors: also compute position/velocity sensors every substep (always computed on Warp).
      impl: physics backend, ``"jax"`` (MJX-JAX) or ``"warp"`` (MJX-Warp; see the module docstring).
      worlds: Warp only: the most envs one call steps together (contact buffer capacity; default 4096).
      contacts_per_world, constraints_per_world: Warp only: capacities per world (default:
        :func:`mjx_ctrl.mjwarp.make_data`'s, from the scene's collision pairs and joint limits).
      graph_mode: Warp only: CUDA graph capture of the Warp calls (:func:`mjx_ctrl.mjwarp.put_model`).
      box_box: Warp only: how box-box contacts are found (``mjx_ctrl.mjwarp.BOX_BOX``; None: ``"primitive"``,
        MuJoCo C's algorithm; ``"ccd"``: MuJoCo Warp's convex collider; :func:`mjx_ctrl.mjwarp.with_box_box`).
    """

    def __init__(
        self,
        mj_model: mujoco.MjModel,
        stack: Union[None, sim.Stack, Sequence[Any]] = None,
        *,
        arm: Optional[arm_lib.Arm] = None,
        controller: Union[str, Any] = "OSC_POSE",
        controller_kwargs: Optional[Mapping[str, Any]] = None,
        gripper: Union[None, arm_lib.Arm, Any] = None,
        substeps: int = 25,
        sensors: bool = False,
        impl: str = "jax",
        worlds: Optional[int] = None,
        contacts_per_world: Optional[int] = None,
        constraints_per_world: Optional[int] = None,
        graph_mode: Optional[str] = None,
        box_box: Optional[str] = None,
    ):
        if impl not in IMPLS:
            raise ValueError(f"impl: must be one of {IMPLS}, got {impl!r}")
        if stack is None:
            if arm is None:
                raise ValueError("arm: needed when no controller stack is given")
            stack = build_stack(mj_model, arm, controller, controller_kwargs, gripper)
        elif not isinstance(stack, sim.Stack):
            stack = sim.Stack.of(*stack)
        if int(substeps) < 1:
            raise ValueError(f"substeps: must be >= 1, got {substeps}")
        self.mj_model = mj_model
        self.stack = stack
        self.substeps = int(substeps)
        self.sensors = bool(sensors)
        n_gains = sum(s[1] for s in gain_slots(stack) if s is not None)
        self.impl = impl
        self._data0 = None
        if impl == "warp":
            worlds = 4096 if worlds is None else int(worlds)
            if worlds < 1:
                raise ValueError(f"worlds: must be >= 1, got {worlds}")
            self.worlds = worlds
            box_box = "primitive" if box_box is None else box_box
            self.sys = ctrl_model(mjwarp.put_model(mj_model, graph_mode=graph_mode, box_box=box_box), n_gains)
            self._data0 = mjwarp.make_data(mj_model, worlds, contacts_per_world, constraints_per_world,
                                           box_box=box_box)
        else:
            for name, v in (("worlds", worlds), ("contacts_per_world", contacts_per_world),
                            ("constraints_per_world", constraints_per_world), ("graph_mode", graph_mode),
                            ("box_box", box_box)):
                if v is not None:
                    raise ValueError(f"{name}: an option of impl='warp' only (impl is {impl!r})")
            self.worlds = None
            self.sys = ctrl_model(mjx.put_model(mj_model), n_gains)

    # -- Brax Env interface -------------------------------------------------------------------
    @property
    def action_size(self) -> int:
        """Policy action length: the stack's ``action_dim`` (each entry in [-1, 1])."""
        return self.stack.action_dim

    @property
    def observation_size(self):
        """Observation length, or a pytree of shapes for dict observations (:func:`observation_size_of`)."""
        return observation_size_of(self.reset)

    @property
    def backend(self) -> str:
        """``"mjx"`` (either implementation; ``impl`` says which)."""
        return "mjx"

    @property
    def dt(self) -> float:
        """Seconds per env step."""
        return float(self.mj_model.opt.timestep) * self.substeps

    @property
    def arm_controller(self):
        """The stack's first controller (the arm's)."""
        return self.stack.controllers[0]

    @property
    def warp_data(self):
        """``impl="warp"``: the one-world ``mjx.Data`` every episode starts from (``mjwarp.make_data``'s
        capacities for ``worlds`` envs); None on MJX-JAX."""
        return self._data0

    def reset(self, rng: jax.Array) -> brax_base.State:
        """A new episode from ``rng`` (a PRNG key): :meth:`sample_init`, :meth:`init_data`, the prepared
        ``mjx.Data`` and fresh controller states (stiffness scaled by ``sys.ctrl_kp_scale``); reward, done and
        metrics 0."""
        m = self.sys
        qpos, qvel, task = self.sample_init(rng)
        d = mjx.make_data(m) if self._data0 is None else self._data0
        d = d.replace(qpos=jnp.asarray(qpos, d.qpos.dtype), qvel=jnp.asarray(qvel, d.qvel.dtype))
        d = self.init_data(d, task)
        d, states = sim.init(m, d, self.stack, self.sensors)
        states = scale_gains_in_state(self.stack, states, _gain_scale(m))
        task = dict(task)
        task[SOLVED] = jnp.zeros((), d.qpos.dtype)
        ps = PipelineState(data=d, ctrl=states, task=task)
        obs = self.observe(ps)
        zero_a = jnp.zeros(self.action_size, d.qpos.dtype)
        _, _, metrics = self.evaluate(ps, ps, zero_a)
        metrics = dict(metrics)
        if "success" in metrics:
            metrics["solved"] = metrics["success"]
        metrics = jax.tree.map(jnp.zeros_like, metrics)
        zero = jnp.zeros((), d.qpos.dtype)
        return brax_base.State(pipeline_state=ps, obs=obs, reward=zero, done=zero, metrics=metrics, info={})

    def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
        """One policy step: ``action`` (action_size,) in [-1, 1] -> controller action, ``substeps`` controlled
        physics substeps, then :meth:`observe` and :meth:`evaluate`. A non-finite state ends the episode
        (done 1, observation and reward 0)."""
        m = self.sys
        ps = state.pipeline_state
        ctrl_action = policy_to_controller_action(self.stack, action)
        ctrl_action = scale_gains_in_action(self.stack, ctrl_action, _gain_scale(m))
        d, states = sim.policy_step(m, ps.data, self.stack, ps.ctrl, ctrl_action, self.substeps, self.sensors)
        new = ps.replace(data=d, ctrl=states)
        new = self.after_step(ps, new)
        reward, done, metrics = self.evaluate(ps, new, action)
        ok = jnp.all(jnp.isfinite(new.data.qpos)) & jnp.all(jnp.isfinite(new.data.qvel))
        obs = self.observe(new)
        obs = jax.tree.map(lambda o: jnp.where(ok, o, 0.0), obs)
        reward = jnp.where(ok & jnp.isfinite(reward), reward, 0.0).astype(state.reward.dtype)
        done = jnp.where(ok, jnp.asarray(done, state.done.dtype), 1.0).astype(state.done.dtype)
        metrics = dict(metrics)
        if "success" in metrics:  # latch: "solved" is 1 on the first successful step of the episode only
            was = ps.task[SOLVED]
            now = jnp.maximum(was, jnp.where(ok, metrics["success"], 0.0).astype(was.dtype))
            metrics["solved"] = now - was
            new = new.replace(task={**new.task, SOLVED: now})
        metrics = {k: jnp.where(ok, v, 0.0).astype(state.metrics[k].dtype) if k in state.metrics else v
                   for k, v in metrics.items()}
        metrics = {**state.metrics, **metrics}  # keep keys wrappers added (EvalWrapper's "reward")
        return state.replace(pipeline_state=new, obs=obs, reward=reward, done=done, metrics=metrics)

    # -- subclass hooks -----------------------------------------------------------------------
    def sample_init(self, rng: jax.Array) -> Tuple[jnp.ndarray, jnp.ndarray, Dict[str, jnp.ndarray]]:
        """``(qpos (nq,), qvel (nv,), task)`` of a new episode. Default: the model's ``qpos0`` at rest, no task."""
        return jnp.asarray(self.mj_model.qpos0), jnp.zeros(self.mj_model.nv), {}

    def init_data(self, d: mjx.Data, task: Dict[str, jnp.ndarray]) -> mjx.Data:
        """Edits a fresh ``mjx.Data`` (``qpos``/``qvel`` set, not yet prepared): e.g. actuator ``ctrl`` of
        actuators no controller drives, or mocap poses. Default: unchanged."""
        return d

    def after_step(self, prev: PipelineState, new: PipelineState) -> PipelineState:
        """Updates task variables after the physics of a step (e.g. latched flags). Default: unchanged."""
        return new

    def observe(self, ps: PipelineState) -> jnp.ndarray:
        """The observation of ``ps`` (a float vector, or a dict of them)."""
        raise NotImplementedError

    def evaluate(self, prev: PipelineState, new: PipelineState, action: jnp.ndarray):
        """``(reward, done, metrics)`` for the transition ``prev -> new`` under the policy ``action``."""
        raise NotImplementedError

    # -- helpers --------------------------------------------------------------------------------
    def site_pose(self, d: mjx.Data, site_id: int) -> Tuple[jnp.ndarray, jnp.ndarray]:
        """World pose of a site: ``(pos (3,) m, rot (3, 3) site -> world)``."""
        return d.site_xpos[site_id], d.site_xmat[site_id].reshape(3, 3)
