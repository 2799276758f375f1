"""Policy learning through the simulator: Brax's analytic policy gradient (APG) on Reach, OSC_POSE actions.

    python examples/apg_reach.py --plot apg.png      # 32 envs, horizon 10, 300 updates (README's run)
    python examples/apg_reach.py --envs 16 --horizon 8 --updates 20 --evals 3 --eval-envs 32   # a quick look

``brax.training.agents.apg`` differentiates the summed reward of ``--horizon`` env steps (each one
policy step: OSC_POSE on the shipped Panda, 25 physics substeps) w.r.t. the policy's weights, straight
through MJX and the controller (``jax.grad`` of the rollout; no value function, no likelihood ratio).
Reach's reward is ``-distance + 1{distance < 2 cm}``: the distance term carries the gradient, the
success bonus has none. Two wrappers are added to Brax's training wrappers:

* ``Remat``: each env step under ``jax.checkpoint`` (reverse mode keeps one state per env step and
  recomputes a step's substeps, as ``mjx_ctrl.differentiable.rollout(checkpoint="policy_step")``);
* ``FinalSuccess``: metric ``final_success`` = success at the step that ends the episode (Brax's
  evaluator sums metrics over an episode, so ``eval/episode_final_success`` is the fraction of eval
  episodes that end within 2 cm of the target: the success measure of ``mjx-ctrl train``).

Prints one line per eval (env steps, wall clock, final success, episode reward) and, with ``--json``,
writes them; ``--plot`` draws success against env steps and wall clock.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp

import mjx_ctrl  # noqa: F401  (XLA:CPU flags before jax starts)
from mjx_ctrl import envs
from mjx_ctrl.envs import _brax_compat


def wrappers():
    """``wrap_env_fn`` for ``apg.train``: Brax's ``training.wrap`` with Remat and FinalSuccess inserted."""
    from brax.envs import base as brax_base
    from brax.envs.wrappers import training

    class Remat(brax_base.Wrapper):
        def step(self, state, action):
            return jax.checkpoint(self.env.step)(state, action)

    class FinalSuccess(brax_base.Wrapper):  # below Brax's EpisodeWrapper, which counts info["steps"]
        def __init__(self, env, episode_length):
            super().__init__(env)
            self.episode_length = episode_length

        def reset(self, rng):
            s = self.env.reset(rng)
            return s.replace(metrics={**s.metrics, "final_success": jnp.zeros_like(s.metrics["success"])})

        def step(self, state, action):
            last = state.info["steps"] + 1 >= self.episode_length
            s = self.env.step(state, action)
            return s.replace(metrics={**s.metrics, "final_success": s.metrics["success"] * last})

    def wrap(env, episode_length, action_repeat=1, randomization_fn=None):
        if action_repeat != 1:
            raise ValueError("action_repeat: this example uses 1")
        env = Remat(env)
        env = training.VmapWrapper(env) if randomization_fn is None else \
            training.DomainRandomizationVmapWrapper(env, randomization_fn)
        env = FinalSuccess(env, episode_length)
        return training.AutoResetWrapper(training.EpisodeWrapper(env, episode_length, action_repeat))

    return wrap


def run(envs_n=32, horizon=10, updates=300, evals=11, lr=1e-3, eval_envs=128, seed=0, log=print, substeps=25,
        episode_length=None) -> dict:
    """APG on Reach; returns the eval history and the settings. ``substeps`` physics substeps per env step,
    ``episode_length`` env steps per episode (default Reach's); smaller values only for quick checks."""
    from brax.training.agents.apg import networks as apg_networks
    from brax.training.agents.apg import train as apg

    _brax_compat.install()
    env = envs.Reach(robot="panda", substeps=substeps)
    history = []
    t0 = time.time()

    per_epoch = round(updates / max(evals - 1, 1))  # APG's updates between evals

    def progress(epoch, metrics):
        row = {"step": int(epoch) * per_epoch * envs_n * horizon, "updates": int(epoch) * per_epoch,
               "time": time.time() - t0,
               "final_success": float(metrics.get("eval/episode_final_success", float("nan"))),
               "solved": float(metrics.get("eval/episode_solved", float("nan"))),  # within 2 cm at any step
               "mean_distance": float(metrics.get("eval/episode_distance", float("nan"))) / env_episode,
               "episode_reward": float(metrics.get("eval/episode_reward", float("nan")))}
        if "training/grad_norm" in metrics:
            row["grad_norm"] = float(metrics["training/grad_norm"])
        history.append(row)
        log(f"steps {row['step']:8d}  {row['time']:6.0f} s  final success {row['final_success']:.3f}  "
            f"solved {row['solved']:.3f}  "
            f"reward {row['episode_reward']:8.2f}")

    env_episode = int(episode_length or envs.reach.EPISODE_LENGTH)
    network = lambda obs, act, preprocess_observations_fn: apg_networks.make_apg_networks(  # noqa: E731
        obs, act, hidden_layer_sizes=(128, 128), preprocess_observations_fn=preprocess_observations_fn)
    apg.train(
        environment=env, episode_length=env_episode, policy_updates=updates, horizon_length=horizon,
        num_envs=envs_n, num_evals=evals, learning_rate=lr, num_eval_envs=eval_envs, seed=seed,
        normalize_observations=True, deterministic_eval=True, wrap_env_fn=wrappers(), network_factory=network,
        progress_fn=progress)
    return {"history": history, "envs": envs_n, "horizon": horizon, "updates": updates, "lr": lr,
            "substeps": substeps, "episode_length": env_episode,
            "env_steps_per_update": envs_n * horizon, "jax": jax.__version__,
            "device": jax.devices()[0].device_kind, "wall_s": time.time() - t0}


def plot(out, path, ppo=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = out["history"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    for a, key, label in ((ax[0], "step", "env steps"), (ax[1], "time", "wall clock (s)")):
        a.plot([r[key] for r in h], [r["final_success"] for r in h], "o-", label="APG")
        if ppo:
            a.plot([r[key] for r in ppo], [r["eval/final_success"] for r in ppo], "s-", label="PPO")
        a.axhline(0.95, color="k", lw=0.8, ls="--")
        if key == "step":
            a.set_xscale("symlog", linthresh=1e3)
            a.set_xlim(left=0)
        a.set_xlabel(label)
        a.set_ylabel("final success")
        a.legend()
    fig.suptitle(f"Reach (Panda, OSC_POSE): APG {out['envs']} envs, horizon {out['horizon']}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", type=int, default=32)
    p.add_argument("--horizon", type=int, default=10, help="env steps per gradient (APG's horizon_length)")
    p.add_argument("--updates", type=int, default=300, help="policy updates")
    p.add_argument("--evals", type=int, default=11)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--eval-envs", type=int, default=128)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--substeps", type=int, default=25, help="physics substeps per env step")
    p.add_argument("--episode-length", type=int, default=None, help="env steps per episode (default Reach's)")
    p.add_argument("--ppo", default=None, help="a PPO run's metrics.json to compare in the plot")
    p.add_argument("--plot", default=None)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    out = run(a.envs, a.horizon, a.updates, a.evals, a.lr, a.eval_envs, a.seed, substeps=a.substeps,
              episode_length=a.episode_length)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    if a.plot:
        ppo = json.load(open(a.ppo)) if a.ppo else None
        plot(out, a.plot, ppo)
    return out


if __name__ == "__main__":
    main()
