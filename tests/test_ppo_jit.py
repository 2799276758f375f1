"""``mjx_ctrl.training.ppo_jit``: Brax's PPO as jitted programs gives Brax's own updates, and says where it
cannot run. (That it learns is ``test_envs.py::test_tiny_ppo_reach_learns``: the CLI's default trainer.)"""

import gc
import threading
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs import base as brax_base

from mjx_ctrl import envs, gc_thresholds
from mjx_ctrl.envs import _brax_compat
from mjx_ctrl.training import config as config_lib, ppo_jit


class PointMass(brax_base.Env):
    """A point in the plane moved by its action toward a random target (episodes of the wrapper's length): the
    trainers' comparison needs an env, not a robot, and this one compiles in a second."""

    def reset(self, rng):
        pos, target = jax.random.uniform(rng, (2, 2), minval=-1.0, maxval=1.0)
        return brax_base.State(pipeline_state=(pos, target), obs=self._obs(pos, target), reward=jnp.zeros(()),
                               done=jnp.zeros(()), metrics={"distance": jnp.linalg.norm(target - pos)})

    def step(self, state, action):
        pos, target = state.pipeline_state
        pos = pos + 0.1 * jnp.clip(action, -1.0, 1.0)
        dist = jnp.linalg.norm(target - pos)
        return state.replace(pipeline_state=(pos, target), obs=self._obs(pos, target), reward=-dist,
                             metrics={"distance": dist})

    @staticmethod
    def _obs(pos, target):
        return jnp.concatenate([pos, target - pos])

    @property
    def observation_size(self):
        return 4

    @property
    def action_size(self):
        return 2

    @property
    def backend(self):
        return "none"


def test_same_updates_as_brax_ppo_train():
    """Same settings and seed through ``ppo_jit.train`` and ``brax ... ppo.train``: the same networks, resets and
    unrolls, so the same params and loss metrics after 4 PPO updates (float32 rounding only: the two compile
    different programs). 16 point masses, unrolls of 5, 2 minibatches, 2 passes, observation normalisation."""
    _brax_compat.install()
    from brax.training.agents.ppo import train as brax_ppo

    cfg = config_lib.build_config(
        "reach_tiny", num_envs=16, num_timesteps=640, num_evals=2,
        ppo_overrides={"batch_size": 16, "num_minibatches": 2, "num_updates_per_batch": 2, "unroll_length": 5})
    env = PointMass()
    kw = {k: v for k, v in cfg["ppo"].items() if k != "num_eval_envs"}
    assert ppo_jit.supports(kw) is None
    common = dict(environment=env, episode_length=cfg["episode_length"], wrap_env_fn=envs.wrap_for_training,
                  network_factory=config_lib.network_factory(cfg["network"]), **kw)
    seen, firsts, evals = {"jit": [], "brax": []}, [], []

    def eval_compile(make_policy, params):  # the caller's eval program, compiled beside the update's
        assert all(isinstance(x, jax.ShapeDtypeStruct) for x in jax.tree.leaves(params))
        obs = jax.ShapeDtypeStruct((4, env.observation_size), jnp.float32)
        act = jax.jit(lambda p, o, k: make_policy(p, deterministic=True)(o, k)[0])
        evals.append(act.lower(params, obs, jax.random.PRNGKey(0)).compile())
        thresholds.append(gc.get_threshold())

    extra_threads = []

    def extra():  # more compile work (MJX-Warp's kernels in mjx_ctrl.train): in a thread, joined before the env runs
        time.sleep(0.5)
        extra_threads.append(threading.get_ident())

    thresholds, suite_thresholds = [], gc.get_threshold()
    gc.set_threshold(700, 10, 10)  # Python's defaults: the trainer raises them while it traces, then restores them
    try:
        _, p_jit, m_jit = ppo_jit.train(**common, policy_params_fn=lambda s, mp, p: seen["jit"].append(s),
                                        on_first_update=firsts.append, eval_compile_fn=eval_compile,
                                        compile_fns={"extra": extra})
        assert thresholds == [gc_thresholds.TRACING] and gc.get_threshold() == (700, 10, 10), thresholds
    finally:
        gc.set_threshold(*suite_thresholds)
    _, p_brax, m_brax = brax_ppo.train(**common, policy_params_fn=lambda s, mp, p: seen["brax"].append(s),
                                       run_evals=False, num_eval_envs=1)
    assert seen["jit"] == seen["brax"] == [0, 640], seen
    assert len(evals) == 1 and len(firsts) == 1, (evals, firsts)
    t = firsts[0]
    assert extra_threads and extra_threads[0] != threading.get_ident(), extra_threads
    compiles = ("rollout_compiled_s", "init_compiled_s", "learn_compiled_s", "eval_compiled_s", "extra_compiled_s")
    assert set(t) == {"rollout_traced_s", "traced_s", "init_s", "first_update_s", *compiles}, t
    assert 0 < t["rollout_traced_s"] < t["traced_s"] < t["init_s"] < t["first_update_s"], t
    assert max(t[k] for k in compiles) < t["init_s"], t  # the env runs only once everything has compiled
    assert jax.tree.structure(p_jit) == jax.tree.structure(p_brax)
    moved = 0.0
    for a, b in zip(jax.tree.leaves(p_jit), jax.tree.leaves(p_brax)):
        a, b = np.asarray(a), np.asarray(b)
        assert a.shape == b.shape and a.dtype == b.dtype
        np.testing.assert_allclose(a, b, rtol=2e-4, atol=2e-5 * (1.0 + float(np.max(np.abs(b)))))
    _, p_init, _ = ppo_jit.train(**{**common, "num_timesteps": 0})
    with pytest.raises(ZeroDivisionError):  # a failed compile_fns entry is raised in the caller's thread
        ppo_jit.train(**{**common, "num_timesteps": 0}, compile_fns={"bad": lambda: 1 / 0})
    for a, b in zip(jax.tree.leaves(p_init), jax.tree.leaves(p_jit)):
        moved = max(moved, float(np.max(np.abs(np.asarray(a) - np.asarray(b)))))
    assert moved > 1e-3  # the updates changed the params (the comparison above is not of two inits)
    for k in ("training/policy_loss", "training/v_loss", "training/entropy_loss", "training/total_loss"):
        assert np.isfinite(m_jit[k]) and m_jit[k] == pytest.approx(float(m_brax[k]), rel=1e-3, abs=1e-5), k
    assert m_jit["training/sps"] > 0 and m_jit["training/learning_rate"] == pytest.approx(cfg["ppo"]["learning_rate"])


def test_supports_names_what_it_cannot_run():
    kw = config_lib.preset("reach")["ppo"]
    kw.pop("num_eval_envs")
    assert ppo_jit.supports(kw) is None
    assert "devices" in ppo_jit.supports(kw, n_devices=2)
    assert "randomize" in ppo_jit.supports(kw, randomized=True)
    assert "learning_rate_schedule" in ppo_jit.supports({**kw, "learning_rate_schedule": "ADAPTIVE_KL"})
    env = config_lib.make_env("reach", substeps=2)
    with pytest.raises(ValueError, match="batch_size"):
        ppo_jit.build(env, config_lib.network_factory({"policy_hidden": [8], "value_hidden": [8]}), num_envs=8,
                      episode_length=10, wrap_env_fn=envs.wrap_for_training, batch_size=3, num_minibatches=2)
    from mjx_ctrl import train

    with pytest.raises(ValueError, match="trainer"):
        train.train("reach_tiny", trainer="fast", progress=None, video=False)
