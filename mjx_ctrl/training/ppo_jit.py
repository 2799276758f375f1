"""PPO on one device as jitted programs (init, rollout, learn) compiled side by side, for an early first update.

The algorithm, its settings and its random keys are those of ``brax.training.agents.ppo.train`` on one device
(Brax's networks, PPO loss with GAE, Welford observation statistics, Adam with global-norm clipping): the same
seed gives the same networks, resets and updates up to float rounding (``tests/test_ppo_jit.py``). What differs
is how it is compiled:

- the network, optimiser and normaliser init and the env reset are one jitted program (Brax runs the init
  outside ``jit``: ~115 one-op programs, each compiled for the device);
- one PPO update is two jitted programs, the rollout (``batch_size * num_minibatches`` env steps) and the
  learning (``num_updates_per_batch`` passes over the minibatches), each donating the state it replaces,
  called once per update from Python (Brax ``pmap``s a ``scan`` of whole updates between evals: on
  jax >= 0.10 a ``shard_map`` whose trace alone takes seconds);
- the rollout, init and learn are traced one after the other and each compiles in a thread as soon as it is
  traced (XLA releases the GIL), the rollout (the longest) first, the caller's evaluation
  (``eval_compile_fn``) beside them; the env first runs once all have compiled.

:func:`train` takes the subset of ``ppo.train``'s arguments listed in :data:`SUPPORTED` and returns what it
returns, ``(make_policy, (normalizer, policy, value) params, metrics)``; :func:`supports` says whether a
configuration can run here.
"""

from __future__ import annotations

import functools
import time
from typing import Any, Callable, Dict, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from mjx_ctrl import gc_thresholds
from mjx_ctrl.training import background

SUPPORTED = frozenset({
    "num_timesteps", "num_envs", "episode_length", "action_repeat", "learning_rate", "entropy_cost",
    "discounting", "unroll_length", "batch_size", "num_minibatches", "num_updates_per_batch",
    "normalize_observations", "reward_scaling", "clipping_epsilon", "gae_lambda", "max_grad_norm",
    "normalize_advantage", "vf_loss_coefficient", "seed", "num_evals",
})  # ppo.train keyword arguments honoured here (Brax's meaning and defaults)


class TrainingState(NamedTuple):
    """Learner state: optax state, ``PPONetworkParams``, ``RunningStatisticsState``."""

    optimizer_state: Any
    params: Any
    normalizer_params: Any


class Programs(NamedTuple):
    """The jitted parts of a run (see :func:`build`).

    ``init(key) -> (TrainingState, env_state, local_key)``: Brax's key derivation from the seed key, network,
    optimiser and normaliser init, env reset (the batch of ``num_envs``).
    One PPO update is ``rollout`` then ``learn`` (two programs, so that they compile in parallel):
    ``rollout(state, env_state, key) -> (env_state, data, key_sgd, next_key)``: ``batch_size *
    num_minibatches / num_envs`` unrolls of ``unroll_length`` steps of every env (donates ``env_state``);
    ``learn(state, data, key_sgd) -> (state, metrics)``: the observation statistics, then
    ``num_updates_per_batch`` passes of Adam over the shuffled minibatches (donates ``state``;
    ``data`` has no output of its shapes to be reused for).
    ``epoch_key(local_key) -> (local_key, key)``: the key an eval interval starts from.
    """

    init: Callable
    rollout: Callable
    learn: Callable
    epoch_key: Callable
    make_policy: Callable
    env_steps_per_update: int


def supports(ppo_kwargs: Dict[str, Any], n_devices: int = 1, randomized: bool = False) -> Optional[str]:
    """None if :func:`train` runs these ``ppo.train`` arguments, else why not (a sentence naming the field)."""
    if n_devices != 1:
        return f"devices: {n_devices} devices (this trainer runs on one; Brax's pmaps over several)"
    if randomized:
        return "randomize: domain randomization runs on Brax's trainer"
    extra = sorted(set(ppo_kwargs) - SUPPORTED)
    if extra:
        return f"{', '.join(extra)}: not a setting of this trainer (Brax's has it)"
    return None


def _strong(tree):
    """Leaves without weak types (inside jit), so the update compiles once for every call."""
    def strip(x):
        x = jnp.asarray(x)
        return x.astype(x.dtype)

    return jax.tree.map(strip, tree)


def build(
    env,
    network_factory: Callable,
    *,
    num_envs: int,
    episode_length: int,
    wrap_env_fn: Callable,
    action_repeat: int = 1,
    learning_rate: float = 1e-4,
    entropy_cost: float = 1e-4,
    discounting: float = 0.9,
    unroll_length: int = 10,
    batch_size: int = 32,
    num_minibatches: int = 16,
    num_updates_per_batch: int = 2,
    normalize_observations: bool = False,
    reward_scaling: float = 1.0,
    clipping_epsilon: float = 0.3,
    gae_lambda: float = 0.95,
    max_grad_norm: Optional[float] = None,
    normalize_advantage: bool = True,
    vf_loss_coefficient: float = 0.5,
) -> Programs:
    """The jitted programs of a run on ``wrap_env_fn(env, episode_length, action_repeat)``."""
    import optax
    from brax.training import acting
    from brax.training.acme import running_statistics, specs
    from brax.training.agents.ppo import losses as ppo_losses, networks as ppo_networks

    if batch_size * num_minibatches % num_envs:
        raise ValueError(f"batch_size: batch_size * num_minibatches ({batch_size} * {num_minibatches}) must be a "
                         f"multiple of num_envs ({num_envs})")
    wenv = wrap_env_fn(env, episode_length=episode_length, action_repeat=action_repeat, randomization_fn=None)
    normalize = running_statistics.normalize if normalize_observations else (lambda x, y: x)
    obs_size = env.observation_size
    if not isinstance(obs_size, int):
        raise ValueError(f"observation_size: {obs_size!r}; this trainer takes flat array observations")
    network = network_factory(obs_size, env.action_size, preprocess_observations_fn=normalize)
    make_policy = ppo_networks.make_inference_fn(network)
    adam = optax.adam(learning_rate=learning_rate)
    optimizer = adam if max_grad_norm is None else optax.chain(optax.clip_by_global_norm(max_grad_norm), adam)
    loss_fn = functools.partial(
        ppo_losses.compute_ppo_loss, ppo_network=network, entropy_cost=entropy_cost, discounting=discounting,
        reward_scaling=reward_scaling, gae_lambda=gae_lambda, clipping_epsilon=clipping_epsilon,
        normalize_advantage=normalize_advantage, vf_coefficient=vf_loss_coefficient)
    grad_fn = jax.value_and_grad(loss_fn, has_aux=True)
    unrolls = batch_size * num_minibatches // num_envs

    def init(key):
        global_key, local_key = jax.random.split(key)
        local_key = jax.random.fold_in(local_key, 0)  # process 0
        local_key, key_env, _ = jax.random.split(local_key, 3)  # the third is Brax's eval key (unused here)
        key_policy, key_value = jax.random.split(global_key)
        env_state = wenv.reset(jax.random.split(key_env, num_envs))
        params = ppo_losses.PPONetworkParams(policy=network.policy_network.init(key_policy),
                                             value=network.value_network.init(key_value))
        state = TrainingState(
            optimizer_state=optimizer.init(params), params=params,
            normalizer_params=running_statistics.init_state(specs.Array((obs_size,), jnp.dtype("float32"))))
        return _strong((state, env_state, local_key))

    def minibatch(carry, data, normalizer_params):
        opt_state, params, key = carry
        key, key_loss = jax.random.split(key)
        (_, metrics), grads = grad_fn(params, normalizer_params, data, key_loss)
        updates, opt_state = optimizer.update(grads, opt_state)
        return (opt_state, optax.apply_updates(params, updates), key), metrics

    def sgd_pass(carry, _, data, normalizer_params):
        opt_state, params, key = carry
        key, key_perm, key_grad = jax.random.split(key, 3)
        shuffled = jax.tree.map(
            lambda x: jax.random.permutation(key_perm, x).reshape((num_minibatches, -1) + x.shape[1:]), data)
        (opt_state, params, _), metrics = jax.lax.scan(
            functools.partial(minibatch, normalizer_params=normalizer_params), (opt_state, params, key_grad),
            shuffled, length=num_minibatches)
        return (opt_state, params, key), metrics

    def rollout(state, env_state, key):
        key_sgd, key_unroll, new_key = jax.random.split(key, 3)
        policy = make_policy((state.normalizer_params, state.params.policy, state.params.value))

        def one_unroll(c, _):
            s, k = c
            k, next_k = jax.random.split(k)
            s, data = acting.generate_unroll(wenv, s, policy, k, unroll_length,
                                             extra_fields=("truncation", "episode_metrics", "episode_done"))
            return (s, next_k), data

        (env_state, _), data = jax.lax.scan(one_unroll, (env_state, key_unroll), (), length=unrolls)
        data = jax.tree.map(lambda x: jnp.swapaxes(x, 1, 2), data)  # (unrolls, envs, T, ...)
        data = jax.tree.map(lambda x: x.reshape((-1,) + x.shape[2:]), data)  # (unrolls * envs, T, ...)
        return _strong((env_state, data, key_sgd, new_key))

    def learn(state, data, key_sgd):
        normalizer_params = running_statistics.update(state.normalizer_params, data.observation)
        (opt_state, params, _), metrics = jax.lax.scan(
            functools.partial(sgd_pass, data=data, normalizer_params=normalizer_params),
            (state.optimizer_state, state.params, key_sgd), (), length=num_updates_per_batch)
        new = TrainingState(optimizer_state=opt_state, params=params, normalizer_params=normalizer_params)
        return _strong(new), jax.tree.map(jnp.mean, metrics)

    def epoch_key(local_key):
        epoch, local_key = jax.random.split(local_key)
        return local_key, jax.random.split(epoch, 1)[0]  # Brax splits per device; device 0's

    programs = Programs(init=jax.jit(init), rollout=jax.jit(rollout, donate_argnums=1),
                        learn=jax.jit(learn, donate_argnums=0), epoch_key=jax.jit(epoch_key),
                        make_policy=make_policy,
                        env_steps_per_update=batch_size * unroll_length * num_minibatches * action_repeat)
    return programs


def _params(state: TrainingState):
    return (state.normalizer_params, state.params.policy, state.params.value)


def train(
    environment,
    num_timesteps: int,
    *,
    episode_length: int,
    wrap_env_fn: Callable,
    network_factory: Callable,
    num_envs: int = 1,
    num_evals: int = 1,
    seed: int = 0,
    progress_fn: Callable[[int, Dict[str, Any]], None] = lambda *a: None,
    policy_params_fn: Callable[..., None] = lambda *a: None,
    restore_params: Optional[Any] = None,
    on_first_update: Optional[Callable[[Dict[str, float]], None]] = None,
    eval_compile_fn: Optional[Callable[[Callable, Any], None]] = None,
    compile_fns: Optional[Dict[str, Callable[[], Any]]] = None,
    learning_rate: float = 1e-4,
    **ppo_kwargs,
):
    """Brax's ``ppo.train`` on one device (its arguments of :data:`SUPPORTED`; evals are the caller's, as with
    ``run_evals=False``): ``policy_params_fn(step, make_policy, params)`` at step 0 and after every one of the
    ``max(num_evals - 1, 1)`` intervals, then ``progress_fn(step, metrics)`` (``training/sps``,
    ``training/walltime``, ``training/learning_rate``, the loss terms as ``training/<name>``, each a mean over
    the interval's updates).

    ``restore_params``: ``(normalizer, policy, value)`` params to start from. ``eval_compile_fn(make_policy,
    params)``: compiles (without running) the caller's evaluation for params like these (``ShapeDtypeStruct``
    leaves), in a thread beside the trainer's compiles. ``compile_fns``: ``{name: fn}``, more compile work
    that runs nothing on the device (e.g. MJX-Warp's kernels, :mod:`mjx_ctrl.mjwarp_precompile`), each
    ``fn()`` in a thread from the start, joined with the compiles (``<name>_compiled_s`` in the times).
    ``on_first_update(times)``: called once the first PPO update has run, with seconds since this call
    began: ``rollout_traced_s`` (the rollout traced and lowered), ``traced_s`` (init and learn too),
    ``rollout_compiled_s``, ``init_compiled_s``, ``learn_compiled_s``, ``eval_compiled_s`` (each compile
    finished; they run in threads, beside each other and the tracing), ``init_s`` (init + reset run),
    ``first_update_s``.

    Nothing runs the environment before every compile has finished: MJX-Warp captures its kernels in CUDA
    graphs when a program first runs, and a program compiling beside it on the same GPU (XLA autotunes its
    matmuls on the device) can invalidate the capture (Warp CUDA error 901, then a crash; seen on an H200).
    Returns ``(make_policy, params, metrics)``.
    """
    t_start = time.time()
    programs = build(environment, network_factory, num_envs=num_envs, episode_length=episode_length,
                     wrap_env_fn=wrap_env_fn, learning_rate=learning_rate, **ppo_kwargs)
    per_update = programs.env_steps_per_update
    intervals = max(num_evals - 1, 1)
    updates_per_interval = int(np.ceil(num_timesteps / (intervals * per_update)))
    key = jax.random.PRNGKey(seed)
    times: Dict[str, float] = {}
    jobs: Dict[str, background.Job] = {}  # the compiles, and compile_fns' work, by name

    def in_thread(name, work):  # work() compiles (XLA releases the GIL while it does)
        def run():
            out = work()
            times[f"{name}_compiled_s"] = time.time() - t_start
            return out

        jobs[name] = background.Job(run, name=f"mjx_ctrl-compile-{name}")

    def compile_in_thread(name, lowered):
        in_thread(name, lowered.compile)

    # The rollout, the longest compile, is traced first (from the init's abstract output; the init's lowering
    # reuses that trace), then the init and the learn, then the caller's evaluation in its thread (no two
    # traces at once). Each compiles in a thread once lowered.
    with gc_thresholds.fewer_collections():  # shorter traces (mjx_ctrl/gc_thresholds.py)
        for name, fn in (compile_fns or {}).items():
            in_thread(name, fn)
        s_shape, e_shape, k_shape = jax.eval_shape(programs.init, key)
        if num_timesteps > 0:
            k0_shape = jax.eval_shape(programs.epoch_key, k_shape)[1]
            compile_in_thread("rollout", programs.rollout.lower(s_shape, e_shape, k0_shape))
            times["rollout_traced_s"] = time.time() - t_start
        compile_in_thread("init", programs.init.lower(key))
        if num_timesteps > 0:
            _, d_shape, ks_shape, _ = jax.eval_shape(programs.rollout, s_shape, e_shape, k0_shape)
            compile_in_thread("learn", programs.learn.lower(s_shape, d_shape, ks_shape))
            times["traced_s"] = time.time() - t_start
            if eval_compile_fn is not None:
                in_thread("eval", lambda: eval_compile_fn(programs.make_policy, _params(s_shape)))
        compiled = dict(zip(jobs, background.join_all(jobs.values())))
    state, env_state, local_key = compiled["init"](key)
    if restore_params is not None:
        norm, policy, value = restore_params
        state = state._replace(normalizer_params=norm, params=state.params.replace(policy=policy, value=value))
        state = jax.jit(_strong)(state)
    params = _params(state)
    jax.block_until_ready(params)
    times["init_s"] = time.time() - t_start
    if num_timesteps == 0:
        return programs.make_policy, params, {}
    policy_params_fn(0, programs.make_policy, params)
    rollout, learn = compiled["rollout"], compiled["learn"]
    step, walltime, metrics = 0, 0.0, {}
    for _ in range(intervals):
        t = time.time()
        local_key, k = programs.epoch_key(local_key)
        per = []
        for i in range(updates_per_interval):
            env_state, data, key_sgd, k = rollout(state, env_state, k)
            state, m = learn(state, data, key_sgd)
            per.append(m)
            if on_first_update is not None and step == 0 and i == 0:
                jax.block_until_ready(m)
                on_first_update({**times, "first_update_s": time.time() - t_start})
        per = jax.device_get(per)  # host-side means: no one-op device programs
        dt = time.time() - t
        walltime += dt
        step += updates_per_interval * per_update
        metrics = {"training/sps": updates_per_interval * per_update / dt, "training/walltime": walltime,
                   "training/learning_rate": float(learning_rate),
                   **{f"training/{k_}": float(np.mean([m_[k_] for m_ in per])) for k_ in per[0]}}
        params = _params(state)
        policy_params_fn(step, programs.make_policy, params)
        progress_fn(step, metrics)
    return programs.make_policy, params, metrics
