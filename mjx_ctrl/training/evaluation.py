"""Success rate and return of a policy: fresh episodes in parallel, split over the local devices.

Success rate = ``eval/episode_solved``: the fraction of eval episodes with at least one successful step;
``eval/final_success``: the fraction successful at the last step.
"""

from __future__ import annotations

import time
from typing import Any, Dict, Optional, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from mjx_ctrl.training import background, config, runs


def strong(tree: Any) -> Any:
    """Params as plain (non-weakly-typed) device arrays, so one compiled eval serves every eval."""
    return jax.tree.map(lambda x: jnp.asarray(np.asarray(x)), tree)


def eval_metrics(stats: Dict[str, float]) -> Dict[str, float]:
    """:func:`make_evaluator`'s stats under the ``eval/`` metric names of a run's history (without the prefix)."""
    return {
        "episode_reward": stats["return_mean"], "episode_reward_std": stats["return_std"],
        "episode_solved": stats["success_rate"], "final_success": stats["final_success_rate"],
        "final_distance": stats["final_distance_mean"], "eval_time_s": stats["eval_time_s"],
    }


def evaluate(
    run: Any,
    num_episodes: int = 128,
    seed: int = 1,
    deterministic: bool = True,
    episode_length: Optional[int] = None,
    devices: Optional[int] = None,
    warp_precompile: bool = True,
    warp_no_mathdx: Sequence[str] = (),
) -> Dict[str, float]:
    """Success rate and return of a policy: ``run`` is a run directory or a
    :class:`~mjx_ctrl.training.runs.TrainResult`.

    Runs ``num_episodes`` fresh episodes in parallel (one batch) for the task's episode length. Returns
    ``success_rate`` (episodes with a successful step), ``final_success_rate`` (successful at the last
    step), ``return_mean``/``return_std``, ``final_distance_mean`` (m: EE-target distance for reach,
    EE-cube for pick_cube), ``episodes``, ``eval_time_s`` (compilation included on a first call).
    ``devices``: the episodes are split over this many local devices (default all; ``num_episodes`` must be a
    multiple of it). ``warp_precompile``: on an MJX-Warp env, MuJoCo Warp's kernels compile in parallel
    threads while XLA compiles the evaluation (:mod:`mjx_ctrl.mjwarp_precompile`), not one after the other
    in its first run; ``warp_no_mathdx``: its groups of modules built without libmathdx
    (:func:`mjx_ctrl.mjwarp_precompile.without_mathdx`; ValueError without the precompile).
    """
    check_no_mathdx(warp_precompile, warp_no_mathdx)
    if isinstance(run, runs.TrainResult):
        env, cfg, params, make_policy = run.env, run.config, run.params, run.make_policy
    else:
        env, cfg, params, make_policy = runs.load_run(run)
    if getattr(env, "worlds", None) is not None and num_episodes > env.worlds:  # MJX-Warp: room for the batch
        env = config.make_env(cfg["task"], **{**cfg["env"], "worlds": int(num_episodes)})
    T = int(episode_length or cfg["episode_length"])
    fn = make_evaluator(env, make_policy, num_episodes, T, deterministic, devices=config.local_devices(devices))
    params, key = strong(params), jax.random.PRNGKey(seed)
    if warp_precompile and getattr(env, "impl", "jax") == "warp":
        t0 = time.time()
        background.beside(lambda: warp_kernels(env, warp_no_mathdx), lambda: fn.precompile(params, key),
                          name="mjx_ctrl-warp-precompile")
        stats = fn(params, key)
        return dict(stats, eval_time_s=time.time() - t0)
    return fn(params, key)


def warp_kernels(env, no_mathdx: Sequence[str] = ()):
    """MuJoCo Warp's kernels of an MJX-Warp ``env`` compiled in parallel threads, the ``no_mathdx`` groups
    without libmathdx (:func:`mjx_ctrl.mjwarp_precompile.precompile`); its ``Report``."""
    from mjx_ctrl import mjwarp_precompile

    return mjwarp_precompile.precompile(env.mj_model, env.sys, env.warp_data, no_mathdx=no_mathdx)


def check_no_mathdx(warp_precompile: bool, warp_no_mathdx: Sequence[str]) -> None:
    """ValueError naming ``warp_no_mathdx`` if it names groups the run would not apply: the module options
    are set on the modules the precompile records (:mod:`mjx_ctrl.mjwarp_precompile`), or unknown groups."""
    from mjx_ctrl import mjwarp_precompile

    mjwarp_precompile.no_mathdx_prefixes(warp_no_mathdx, "warp_no_mathdx")
    if warp_no_mathdx and not warp_precompile:
        raise ValueError(f"warp_no_mathdx: {list(warp_no_mathdx)} needs warp_precompile=True (the precompile "
                         "finds the modules it changes)")


def make_evaluator(env, make_policy, num_episodes: int, episode_length: int, deterministic: bool = True,
                   devices: Optional[list] = None):
    """``fn(params, key) -> stats`` running ``num_episodes`` episodes of ``make_policy(params)`` (jitted once;
    ``fn.precompile(params, key)`` compiles it ahead of the first call).

    The episodes are split evenly over ``devices`` (jax devices, default all local ones; ValueError naming
    ``num_episodes`` unless it is a multiple of their number), each device stepping its own share with no
    communication. Every episode has its own reset and action keys, so the stats do not depend on how many
    devices run them.
    """
    from mjx_ctrl import sharding

    msh = sharding.mesh(devices)
    n = sharding.size(msh)
    if num_episodes % n:
        raise ValueError(f"num_episodes: {num_episodes} eval episodes are not divisible by the {n} devices used; "
                         f"use a multiple of {n}")

    def episodes(params, reset_keys, act_keys):  # one device's share: (b, 2) keys each
        policy = make_policy(params, deterministic=deterministic)
        state = jax.vmap(env.reset)(reset_keys)
        b = reset_keys.shape[0]

        def act(obs, key):  # one episode, its own key
            return policy(obs[None], key)[0][0]

        def body(carry, t):
            s, ret, solved, alive = carry
            if deterministic:  # the mode: no key is used
                a, _ = policy(s.obs, act_keys[0])
            else:
                a = jax.vmap(act)(s.obs, jax.vmap(jax.random.fold_in, (0, None))(act_keys, t))
            s = jax.vmap(env.step)(s, a)
            ret = ret + alive * s.reward
            succ = s.metrics.get("success", jnp.zeros_like(s.reward))
            solved = jnp.maximum(solved, alive * succ)
            alive = alive * (1.0 - s.done)
            return (s, ret, solved, alive), None

        z = jnp.zeros(b)
        (s, ret, solved, alive), _ = jax.lax.scan(body, (state, z, z, jnp.ones(b)), jnp.arange(episode_length))
        final = s.metrics.get("success", z)
        dist = s.metrics.get("distance", s.metrics.get("reach_dist", jnp.full(b, jnp.nan)))
        return ret, solved, final, dist

    sharded = sharding.batched(episodes, msh, field="num_episodes", replicated=(0,))
    keys = jax.jit(lambda key: tuple(jax.random.split(k, num_episodes) for k in jax.random.split(key)))

    def run(params, key):
        return sharded(params, *keys(key))

    def precompile(params, key) -> None:
        """Traces and compiles the evaluation for arguments like these (``params`` may be ShapeDtypeStructs)
        without running it (may run in a thread while another program compiles: XLA releases the GIL)."""
        sharded.precompile(params, *keys(key))

    def fn(params, key) -> Dict[str, float]:
        t0 = time.time()
        ret, solved, final, dist = jax.device_get(run(params, key))
        return {
            "success_rate": float(np.mean(solved)),
            "final_success_rate": float(np.mean(final)),
            "return_mean": float(np.mean(ret)),
            "return_std": float(np.std(ret)),
            "final_distance_mean": float(np.mean(dist)),
            "episodes": int(num_episodes),
            "eval_time_s": time.time() - t0,
        }

    fn.precompile = precompile
    return fn
