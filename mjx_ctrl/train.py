"""Brax PPO on the controller-action tasks: presets, training, evaluation, saved runs.

::

    from mjx_ctrl import train
    result = train.train("reach", out_dir="runs/reach", num_envs=256, num_timesteps=2_000_000)
    print(train.evaluate("runs/reach"))

A run directory holds ``config.json`` (task, env and PPO settings: enough to rebuild the env and the
networks), ``params.pkl`` (``brax.io.model.save_params`` of ``(normalizer, policy, value)`` params),
``metrics.json`` (every eval), ``reward_curve.png`` and, where MuJoCo can render (an OpenGL context:
``MUJOCO_GL=egl`` on a headless GPU machine), ``rollout.gif``.

Success rate = ``eval/episode_solved``: the fraction of eval episodes with at least one successful step;
``eval/final_success``: the fraction successful at the last step.

jax >= 0.10 removed ``jax.device_put_replicated``, which brax 0.14.2's ``ppo.train`` calls; importing this
module installs the stand-in from :mod:`mjx_ctrl.envs._brax_compat` only when jax lacks it.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import math
import os
import time
from typing import Any, Callable, Dict, List, Optional, Tuple

import mjx_ctrl  # noqa: F401  (XLA:CPU flag before jax starts)

import jax
import jax.numpy as jnp
import numpy as np

from mjx_ctrl import envs, models, progress as progress_lib
from mjx_ctrl.envs import _brax_compat

_brax_compat.install()

PRESETS: Dict[str, Dict[str, Any]] = {
    # Reach, robosuite timing (25 x 2 ms, 20 Hz), 5 s episodes. Sized for one GPU.
    "reach": {
        "task": "reach",
        "env": {"robot": "panda", "substeps": 25},
        "episode_length": 100,
        "network": {"policy_hidden": [128, 128], "value_hidden": [256, 256]},
        "ppo": {
            "num_timesteps": 2_000_000, "num_envs": 1024, "batch_size": 256, "num_minibatches": 8,
            "unroll_length": 10, "num_updates_per_batch": 8, "learning_rate": 5e-4, "entropy_cost": 1e-3,
            "discounting": 0.95, "reward_scaling": 10.0, "normalize_observations": True, "num_evals": 10,
            "max_grad_norm": 1.0, "num_eval_envs": 256,
        },
    },
    # A CPU-sized Reach (tests, smoke runs): 10 x 2 ms substeps (50 Hz), 1 s episodes, closer targets.
    "reach_tiny": {
        "task": "reach",
        "env": {"robot": "panda", "substeps": 10, "target_low": [-0.1, -0.1, -0.05], "target_high": [0.1, 0.1, 0.1],
                "init_noise": 0.02},
        "episode_length": 50,
        "network": {"policy_hidden": [64, 64], "value_hidden": [64, 64]},
        "ppo": {
            "num_timesteps": 60_000, "num_envs": 64, "batch_size": 64, "num_minibatches": 4,
            "unroll_length": 10, "num_updates_per_batch": 8, "learning_rate": 1e-3, "entropy_cost": 1e-3,
            "discounting": 0.9, "reward_scaling": 10.0, "normalize_observations": True, "num_evals": 4,
            "max_grad_norm": 1.0, "num_eval_envs": 64,
        },
    },
    # PickCube / Lift: Panda + gripper + cube, robosuite timing, 10 s episodes.
    "pick_cube": {
        "task": "pick_cube",
        "env": {"substeps": 25},
        "episode_length": 200,
        "network": {"policy_hidden": [256, 256], "value_hidden": [256, 256, 256]},
        "ppo": {
            "num_timesteps": 20_000_000, "num_envs": 2048, "batch_size": 512, "num_minibatches": 32,
            "unroll_length": 10, "num_updates_per_batch": 8, "learning_rate": 3e-4, "entropy_cost": 1e-2,
            "discounting": 0.97, "reward_scaling": 1.0, "normalize_observations": True, "num_evals": 10,
            "max_grad_norm": 1.0, "num_eval_envs": 256,
        },
    },
}


def preset(name: str) -> Dict[str, Any]:
    """A deep copy of ``PRESETS[name]``."""
    if name not in PRESETS:
        raise ValueError(f"preset: unknown {name!r}; expected one of {sorted(PRESETS)}")
    return copy.deepcopy(PRESETS[name])


def make_env(task: str, **env_kwargs) -> envs.ControlledEnv:
    """The task env (``"reach"`` or ``"pick_cube"``) with its keyword arguments."""
    if task not in envs.TASKS:
        raise ValueError(f"task: unknown {task!r}; expected one of {sorted(envs.TASKS)}")
    return envs.TASKS[task](**env_kwargs)


def _fit_batch(num_envs: int, batch_size: int, num_minibatches: int, devices: int = 1) -> int:
    """Smallest batch_size >= the given one with ``batch_size * num_minibatches % num_envs == 0`` (ppo.train)
    and ``batch_size % devices == 0`` (each device's share of a batch splits into the minibatches)."""
    unit = math.lcm(num_envs // math.gcd(num_envs, num_minibatches), devices)
    return max(1, math.ceil(batch_size / unit)) * unit


def local_devices(devices: Optional[int] = None) -> list:
    """The first ``devices`` of ``jax.local_devices()`` (all for None): what ``ppo.train`` pmaps over."""
    avail = jax.local_devices()
    if devices is None:
        return list(avail)
    n = int(devices)
    if not 1 <= n <= len(avail):
        raise ValueError(f"devices: {devices} requested, but this process has {len(avail)} local "
                         f"{avail[0].platform} device(s)")
    return list(avail[:n])


def check_devices(cfg: Dict[str, Any], n_devices: int) -> None:
    """ValueError naming the field if ``num_envs``, ``num_eval_envs`` or ``batch_size`` does not split
    evenly over ``n_devices`` (Brax's PPO gives every device the same share)."""
    for field in ("num_envs", "num_eval_envs", "batch_size"):
        v = int(cfg["ppo"].get(field, n_devices))
        if v % n_devices:
            raise ValueError(f"{field}: {v} is not divisible by the {n_devices} devices used; use a multiple of "
                             f"{n_devices}, or fewer devices (devices= / --devices)")


def _round_up(x: int, n: int) -> int:
    return -(-int(x) // n) * n


def _network_factory(network: Dict[str, Any]):
    from brax.training.agents.ppo import networks as ppo_networks

    return functools.partial(
        ppo_networks.make_ppo_networks,
        policy_hidden_layer_sizes=tuple(network["policy_hidden"]),
        value_hidden_layer_sizes=tuple(network["value_hidden"]),
    )


def build_config(
    task_or_preset: str = "reach",
    controller: Optional[str] = None,
    impedance: Optional[str] = None,
    robot: Optional[str] = None,
    num_envs: Optional[int] = None,
    num_timesteps: Optional[int] = None,
    num_evals: Optional[int] = None,
    seed: int = 0,
    randomize: bool = False,
    env_overrides: Optional[Dict[str, Any]] = None,
    ppo_overrides: Optional[Dict[str, Any]] = None,
    devices: Optional[int] = None,
) -> Dict[str, Any]:
    """A complete, JSON-serialisable run configuration from a preset and overrides.

    ``devices``: how many local devices PPO runs on (None: all of them, resolved when training). The preset's
    ``num_envs`` (if the device count does not divide it: up to a multiple of devices x ``num_minibatches``)
    and ``num_eval_envs`` are rounded up; values given here (``num_envs``, ``ppo_overrides``) must divide
    evenly, else ValueError naming the field.
    """
    cfg = preset(task_or_preset)
    cfg["preset"] = task_or_preset
    env_kw = cfg["env"]
    if controller is not None:
        env_kw["controller"] = controller
    if impedance is not None:
        env_kw["impedance"] = impedance
    if robot is not None:
        if cfg["task"] != "reach":
            raise ValueError("robot: only the reach task has a robot choice")
        env_kw["robot"] = robot
    env_kw.update(env_overrides or {})
    ppo = cfg["ppo"]
    if num_envs is not None:
        ppo["num_envs"] = int(num_envs)
        ppo["num_eval_envs"] = min(ppo["num_eval_envs"], max(int(num_envs), 16))
    if num_timesteps is not None:
        ppo["num_timesteps"] = int(num_timesteps)
    if num_evals is not None:
        ppo["num_evals"] = int(num_evals)
    ppo.update(ppo_overrides or {})
    n = len(local_devices(devices))
    explicit = set(ppo_overrides or {}) | ({"num_envs"} if num_envs is not None else set())
    if "num_envs" not in explicit and ppo["num_envs"] % n:  # keeps batch_size close to the preset's
        ppo["num_envs"] = _round_up(ppo["num_envs"], n * ppo["num_minibatches"])
    if "num_eval_envs" not in explicit:
        ppo["num_eval_envs"] = _round_up(ppo["num_eval_envs"], n)
    ppo["batch_size"] = _fit_batch(ppo["num_envs"], ppo["batch_size"], ppo["num_minibatches"], n)
    ppo["seed"] = int(seed)
    cfg["randomize"] = bool(randomize)
    cfg["devices"] = None if devices is None else n
    check_devices(cfg, n)
    return cfg


@dataclasses.dataclass
class TrainResult:
    """What :func:`train` returns: the env, the config, the trained ``params`` and ``make_policy(params,
    deterministic)`` (Brax's inference function: batched observations -> ``(actions in [-1, 1], extras)``),
    the eval history, and the saved files (``files``: kind -> path) when ``out_dir`` was given."""

    env: Any
    config: Dict[str, Any]
    params: Any  # (normalizer, policy, value)
    make_policy: Callable
    history: List[Dict[str, Any]]  # one entry per eval: {"step", "time", metrics...}
    train_time: float  # s, wall clock of ppo.train (compilation included)
    out_dir: Optional[str] = None
    files: Dict[str, str] = dataclasses.field(default_factory=dict)
    notes: List[str] = dataclasses.field(default_factory=list)
    devices: List[str] = dataclasses.field(default_factory=list)  # the local devices PPO and the evals ran on


def _scalar_metrics(metrics: Dict[str, Any]) -> Dict[str, float]:
    out = {}
    for k, v in metrics.items():
        try:
            out[k] = float(np.asarray(v))
        except (TypeError, ValueError):
            pass
    return out


def _printer(t0: float):
    def show(step: int, m: Dict[str, float]) -> None:
        sps = m.get("training/sps", float("nan"))
        print(f"[{time.time() - t0:7.1f} s] step {step:>10,}  return {m['eval/episode_reward']:9.3f}"
              f" ± {m['eval/episode_reward_std']:.3f}  success {m['eval/episode_solved']:6.1%}"
              f" (last step {m['eval/final_success']:6.1%})  final dist {m['eval/final_distance']:.4f}"
              f"  train sps {sps:,.0f}", flush=True)

    return show


def _strong(tree: Any) -> Any:
    """Params as plain (non-weakly-typed) device arrays, so one compiled eval serves every eval."""
    return jax.tree.map(lambda x: jnp.asarray(np.asarray(x)), tree)


def train(
    task_or_preset: str = "reach",
    out_dir: Optional[str] = None,
    *,
    config: Optional[Dict[str, Any]] = None,
    progress: Optional[Callable[[int, Dict[str, float]], None]] = "print",
    video: bool = True,
    time_limit_s: Optional[float] = None,
    resume: Optional[str] = None,
    **config_kwargs,
) -> TrainResult:
    """Trains PPO on a task preset (``"reach"``, ``"reach_tiny"``, ``"pick_cube"``).

    ``config_kwargs`` go to :func:`build_config` (``controller``, ``impedance``, ``robot``, ``num_envs``,
    ``num_timesteps``, ``num_evals``, ``seed``, ``randomize``, ``env_overrides``, ``ppo_overrides``, ``devices``),
    or pass a complete ``config``. Brax pmaps the training over the first ``config["devices"]`` local devices
    (all of them for None) and the evals are split over the same devices (see docs/multi_gpu.md). With
    ``out_dir`` the run is saved there (see the module docstring).
    ``progress``: ``"print"`` (default), None, or ``fn(step, metrics)``, called after every eval.

    Evals (``num_evals`` of them, the first at step 0) run here, not in Brax's evaluator (``ppo.train`` gets
    ``run_evals=False``): ``num_eval_envs`` fresh episodes of the deterministic policy, one compiled
    function for all evals (Brax's evaluator compiles twice: its normaliser's ``std_eps`` changes weak type
    after the first update). Metrics: ``eval/episode_reward`` (+ ``_std``), ``eval/episode_solved`` (success
    rate), ``eval/final_success``, ``eval/final_distance``.

    With ``out_dir`` the latest params, config and metrics are also written after every eval, so a run
    that is killed keeps its last evaluated policy. ``time_limit_s``: stop at the first eval after this
    many seconds (wall clock, compilation included) and return that eval's policy (``notes`` says so).

    ``resume``: a run directory to continue from: PPO starts from its params (normaliser, policy, value),
    and the eval history continues its steps and wall clock (``config["resumed_from"]``). Its task, env,
    network, episode length and observation normalisation must equal this run's (ValueError naming the
    field); the other PPO settings (``num_envs``, ``num_timesteps``, ...) may differ, e.g. a CPU run
    continued on a GPU with more envs. ``num_timesteps`` counts the new steps only.
    """
    from brax.training.agents.ppo import train as ppo

    cfg = config if config is not None else build_config(task_or_preset, **config_kwargs)
    devices = local_devices(cfg.get("devices"))
    check_devices(cfg, len(devices))
    restore, step0, time0, history = None, 0, 0.0, []
    if resume is not None:
        cfg = dict(cfg)
        restore, prev_history, cfg["resumed_from"] = _resume_state(resume, cfg)
        step0, time0 = cfg["resumed_from"]["steps"], cfg["resumed_from"]["time_s"]
        history = list(prev_history)
    env = make_env(cfg["task"], **cfg["env"])
    ppo_kw = dict(cfg["ppo"])
    num_eval_envs = int(ppo_kw.pop("num_eval_envs", 128))
    randomization_fn = envs.make_randomization_fn() if cfg.get("randomize") else None
    t0 = time.time()
    shower = _printer(t0 - time0) if progress == "print" else progress
    evaluator: Dict[str, Any] = {}
    eval_key = [jax.random.PRNGKey(int(ppo_kw.get("seed", 0)) + 12345)]

    latest: Dict[str, Any] = {}
    status: Dict[str, Any] = {}  # the status line shown while XLA compiles (progress="print")

    def policy_params_fn(step, make_policy, params):  # called at step 0 and after every training chunk
        if "fn" not in evaluator:
            evaluator["fn"] = make_evaluator(env, make_policy, num_eval_envs, cfg["episode_length"],
                                             devices=devices)
        eval_key[0], k = jax.random.split(eval_key[0])
        stats = evaluator["fn"](_strong(params), k)
        entry = {"step": step0 + int(step), "time": time0 + time.time() - t0,
                 **{f"eval/{k_}": v for k_, v in _eval_metrics(stats).items()}}
        if step > 0 or not resume:  # a resumed run's step 0 is the previous run's last eval
            history.append(entry)
        if step == 0 and shower is not None:  # later entries are shown with their training metrics
            status.get("s") and status["s"].stop()
            shower(step0, entry)
            if progress == "print":
                status["s"] = progress_lib.Status("compiling the PPO training step, then the first training chunk")
                status["s"].__enter__()
        latest.update(make_policy=make_policy, params=params, step=int(step))
        if out_dir is not None:
            _save_checkpoint(out_dir, cfg, params, history)
        if time_limit_s is not None and step > 0 and time.time() - t0 > time_limit_s:
            status.get("s") and status["s"].stop()
            if shower is not None:
                shower(step0 + int(step), history[-1])
            raise _TimeUp()

    def progress_fn(step, metrics):  # right after policy_params_fn for the same step (run_evals=False)
        entry = history[-1] if step > 0 and history and history[-1]["step"] == step0 + int(step) else None
        if entry is None:
            return
        entry.update({k: v for k, v in _scalar_metrics(metrics).items() if not k.startswith("eval/")})
        status.get("s") and status["s"].stop()
        if shower is not None:
            shower(step0 + int(step), entry)

    if progress == "print":
        print(f"training {cfg['preset']}: {type(env).__name__}, controller {env.arm_controller.name}"
              f" ({getattr(env.arm_controller, 'impedance_mode', 'fixed')}), action {env.action_size}, "
              f"obs {env.observation_size}, {env.substeps} substeps/step, {ppo_kw['num_envs']} envs, "
              f"{ppo_kw['num_timesteps']:,} steps, {len(devices)} device(s) {devices}"
              + (f", resuming at step {step0:,}" if resume else ""), flush=True)
    notes = []
    if progress == "print":
        status["s"] = progress_lib.Status("compiling the environment reset and the evaluation (XLA, first call)")
        status["s"].__enter__()
    try:
        make_policy, params, _ = ppo.train(
            environment=env,
            episode_length=cfg["episode_length"],
            wrap_env_fn=envs.wrap_for_training,
            randomization_fn=randomization_fn,
            network_factory=_network_factory(cfg["network"]),
            progress_fn=progress_fn,
            policy_params_fn=policy_params_fn,
            run_evals=False,
            num_eval_envs=1,
            max_devices_per_host=len(devices),  # brax pmaps over jax.local_devices()[:len(devices)]
            restore_params=restore,
            **ppo_kw,
        )
    except _TimeUp:
        make_policy, params = latest["make_policy"], latest["params"]
        notes.append(f"stopped by time_limit_s={time_limit_s} at step {latest['step']:,} "
                     f"(of {ppo_kw['num_timesteps']:,})")
        print(notes[-1], flush=True)
    finally:
        status.get("s") and status["s"].stop("stopped")
    train_time = time.time() - t0
    result = TrainResult(env=env, config=cfg, params=params, make_policy=make_policy, history=history,
                         train_time=train_time, out_dir=out_dir, notes=notes, devices=[str(d) for d in devices])
    if out_dir is not None:
        save_run(result, out_dir, video=video)
    return result


_RESUME_FIELDS = ("task", "env", "network", "episode_length")


def check_resume(run_dir: str, cfg: Dict[str, Any]) -> Dict[str, Any]:
    """The config of the run at ``run_dir`` after checking it can be resumed under ``cfg``: the files are
    there and task, env, network, episode length and observation normalisation agree (else ValueError
    naming the field)."""
    prev = read_config(run_dir)
    for name in ("params.pkl", "metrics.json"):
        if not os.path.isfile(os.path.join(run_dir, name)):
            raise ValueError(f"resume: {run_dir!r} has no {name} (not a run directory of mjx_ctrl.train)")
    for field in _RESUME_FIELDS:
        if prev.get(field) != cfg.get(field):
            raise ValueError(f"resume: config field {field!r} differs: {prev.get(field)!r} in {run_dir!r}, "
                             f"{cfg.get(field)!r} here")
    norm = lambda c: bool(c.get("ppo", {}).get("normalize_observations"))  # noqa: E731
    if norm(prev) != norm(cfg):
        raise ValueError(f"resume: config field 'ppo.normalize_observations' differs: {norm(prev)} in "
                         f"{run_dir!r}, {norm(cfg)} here")
    return prev


def _resume_state(run_dir: str, cfg: Dict[str, Any]):
    """(params, eval history, ``resumed_from``) of the run at ``run_dir``, checked against ``cfg``."""
    from brax.io import model as brax_model

    check_resume(run_dir, cfg)
    with open(os.path.join(run_dir, "metrics.json")) as f:
        history = json.load(f)
    params = brax_model.load_params(os.path.join(run_dir, "params.pkl"))
    last = history[-1] if history else {"step": 0, "time": 0.0}
    info = {"run": os.path.basename(os.path.normpath(run_dir)), "steps": int(last["step"]),
            "time_s": float(last["time"])}
    return params, history, info


def _eval_metrics(stats: Dict[str, float]) -> Dict[str, float]:
    return {
        "episode_reward": stats["return_mean"], "episode_reward_std": stats["return_std"],
        "episode_solved": stats["success_rate"], "final_success": stats["final_success_rate"],
        "final_distance": stats["final_distance_mean"], "eval_time_s": stats["eval_time_s"],
    }


class _TimeUp(Exception):
    """Raised from the eval callback to end ``ppo.train`` at ``time_limit_s``."""


# -- saved runs ---------------------------------------------------------------------------------------
def _save_checkpoint(out_dir: str, cfg: Dict[str, Any], params: Any, history: List[Dict[str, Any]]) -> None:
    """config.json, params.pkl (the latest evaluated policy) and metrics.json, as :func:`save_run` names them."""
    from brax.io import model as brax_model

    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "config.json"), "w") as f:
        json.dump(cfg, f, indent=2)
    brax_model.save_params(os.path.join(out_dir, "params.pkl"), jax.tree.map(np.asarray, params))
    with open(os.path.join(out_dir, "metrics.json"), "w") as f:
        json.dump(history, f, indent=1)


def save_run(result: TrainResult, out_dir: str, video: bool = True) -> None:
    """Writes ``config.json``, ``params.pkl``, ``metrics.json``, ``reward_curve.png`` and, with ``video``
    and where MuJoCo can render, ``rollout.gif`` into ``out_dir``; records them in ``result.files``."""
    files = result.files
    cfg = dict(result.config, train_time_s=result.train_time, notes=list(result.notes), devices_used=result.devices)
    _save_checkpoint(out_dir, cfg, result.params, result.history)
    for key, name in (("config", "config.json"), ("params", "params.pkl"), ("metrics", "metrics.json")):
        files[key] = os.path.join(out_dir, name)
    try:
        files["curve"] = plot_curve(result.history, os.path.join(out_dir, "reward_curve.png"),
                                    title=f"{cfg['preset']}: {result.env.arm_controller.name}")
    except Exception as e:  # pragma: no cover - matplotlib problems
        result.notes.append(f"no reward curve: {e}")
    if video:
        path, note = render_rollout(result.env, result.make_policy, result.params, cfg["episode_length"],
                                    os.path.join(out_dir, "rollout.gif"))
        if path:
            files["video"] = path
        result.notes.append(note)
        print(note, flush=True)


def plot_curve(history: List[Dict[str, Any]], path: str, title: str = "") -> str:
    """Eval return (± std) and success rate against env steps, saved as a PNG at ``path`` (returned).
    Switches matplotlib to its non-interactive ``Agg`` backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = [e for e in history if "eval/episode_reward" in e]
    steps = np.array([e["step"] for e in h], float)
    ret = np.array([e["eval/episode_reward"] for e in h])
    std = np.array([e.get("eval/episode_reward_std", 0.0) for e in h])
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    ax.plot(steps, ret, "o-", label="eval return")
    ax.fill_between(steps, ret - std, ret + std, alpha=0.25)
    ax.set_xlabel("env steps")
    ax.set_ylabel("episode return")
    ax.grid(True, alpha=0.3)
    if any("eval/episode_solved" in e for e in h):
        ax2 = ax.twinx()
        ax2.plot(steps, [100 * e.get("eval/episode_solved", np.nan) for e in h], "s--", color="tab:green",
                 label="success rate")
        ax2.set_ylabel("success rate [%]")
        ax2.set_ylim(-2, 102)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def read_config(run_dir: str) -> Dict[str, Any]:
    """The ``config.json`` of a saved run (ValueError naming ``run_dir`` if it has none)."""
    path = os.path.join(run_dir, "config.json")
    if not os.path.isfile(path):
        raise ValueError(f"{run_dir!r} has no config.json (not a run directory of mjx_ctrl.train)")
    with open(path) as f:
        return json.load(f)


def load_run(run_dir: str):
    """``(env, config, params, make_policy)`` of a saved run."""
    from brax.io import model as brax_model
    from brax.training.acme import running_statistics
    from brax.training.agents.ppo import networks as ppo_networks

    cfg = read_config(run_dir)
    env = make_env(cfg["task"], **cfg["env"])
    params = brax_model.load_params(os.path.join(run_dir, "params.pkl"))
    normalize = running_statistics.normalize if cfg["ppo"].get("normalize_observations") else (lambda x, y: x)
    nets = _network_factory(cfg["network"])(env.observation_size, env.action_size, preprocess_observations_fn=normalize)
    make_policy = ppo_networks.make_inference_fn(nets)
    return env, cfg, params, make_policy


def evaluate(
    run: Any,
    num_episodes: int = 128,
    seed: int = 1,
    deterministic: bool = True,
    episode_length: Optional[int] = None,
    devices: Optional[int] = None,
) -> Dict[str, float]:
    """Success rate and return of a policy: ``run`` is a run directory or a :class:`TrainResult`.

    Runs ``num_episodes`` fresh episodes in parallel (one batch) for the task's episode length. Returns
    ``success_rate`` (episodes with a successful step), ``final_success_rate`` (successful at the last
    step), ``return_mean``/``return_std``, ``final_distance_mean`` (m: EE-target distance for reach,
    EE-cube for pick_cube), ``episodes``, ``eval_time_s`` (compilation included on a first call).
    ``devices``: the episodes are split over this many local devices (default all; ``num_episodes`` must be a
    multiple of it).
    """
    if isinstance(run, TrainResult):
        env, cfg, params, make_policy = run.env, run.config, run.params, run.make_policy
    else:
        env, cfg, params, make_policy = load_run(run)
    T = int(episode_length or cfg["episode_length"])
    fn = make_evaluator(env, make_policy, num_episodes, T, deterministic, devices=local_devices(devices))
    return fn(_strong(params), jax.random.PRNGKey(seed))


def make_evaluator(env, make_policy, num_episodes: int, episode_length: int, deterministic: bool = True,
                   devices: Optional[list] = None):
    """``fn(params, key) -> stats`` running ``num_episodes`` episodes of ``make_policy(params)`` (jitted once).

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

    return fn


def _overlay(scene, geom_type, size, pos, mat, rgba) -> None:
    """Appends one geom (``mjtGeom``, size, world position, 3x3 orientation, RGBA) to an ``MjvScene``
    after ``update_scene``; nothing when the scene is full."""
    import mujoco

    if scene.ngeom < scene.maxgeom:
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], geom_type, np.asarray(size, float), np.asarray(pos, float),
                            np.asarray(mat, float).ravel(), np.asarray(rgba, np.float32))
        scene.ngeom += 1


def render_rollout(env, make_policy, params, episode_length: int, path: str, width: int = 480, height: int = 360,
                   seed: int = 0) -> Tuple[Optional[str], str]:
    """One deterministic episode rendered with ``mujoco.Renderer`` to a GIF (PIL).

    Returns ``(path or None, message)``; never raises (no OpenGL context -> ``(None, reason)``).
    """
    try:
        import mujoco
        from PIL import Image

        renderer = mujoco.Renderer(env.mj_model, height, width)
        cam = mujoco.MjvCamera()  # a free camera on the model's centre, from the front-right, slightly above
        cam.lookat[:] = env.mj_model.stat.center
        cam.distance, cam.azimuth, cam.elevation = 1.4 * float(env.mj_model.stat.extent), 145.0, -25.0
        light = env.mj_model.vis.headlight
        saved_light = (np.array(light.ambient), np.array(light.diffuse))
        light.ambient[:], light.diffuse[:] = 0.45, 0.65  # the shipped models have no lights of their own
    except Exception as e:  # no GL context, no PIL, ...
        return None, f"no rollout video: rendering unavailable ({type(e).__name__}: {e}); try MUJOCO_GL=egl"
    try:
        policy = make_policy(params, deterministic=True)
        reset, step = jax.jit(env.reset), jax.jit(env.step)
        act = jax.jit(lambda o, k: policy(o[None], k)[0][0])
        s = reset(jax.random.PRNGKey(seed))
        target0 = s.pipeline_state.task.get("target_pos")
        if target0 is not None:  # frame the arm and its target
            cam.lookat[:] = 0.5 * (np.asarray(env.mj_model.stat.center) + np.asarray(target0, float))
        # the cube's geom is in collision group 3, which the renderer hides: it is drawn as an overlay
        cube_geom = mujoco.mj_name2id(env.mj_model, mujoco.mjtObj.mjOBJ_GEOM, models.CUBE_GEOM)
        if target0 is None and cube_geom >= 0:  # frame the cube and the space above it (not the whole floor)
            cube_pos = s.pipeline_state.data.xpos[env.mj_model.geom_bodyid[cube_geom]]
            cam.lookat[:] = np.asarray(cube_pos, float) + np.array([0.0, 0.0, 0.25])
            cam.distance, cam.elevation = 1.7, -20.0
        mj_data = mujoco.MjData(env.mj_model)
        frames = []
        key = jax.random.PRNGKey(seed + 1)
        for _ in range(episode_length):
            key, k = jax.random.split(key)
            s = step(s, act(s.obs, k))
            d = s.pipeline_state.data
            mj_data.qpos[:] = np.asarray(d.qpos)
            mj_data.qvel[:] = np.asarray(d.qvel)
            mujoco.mj_forward(env.mj_model, mj_data)
            renderer.update_scene(mj_data, camera=cam)
            target = s.pipeline_state.task.get("target_pos")
            if target is not None:
                _overlay(renderer.scene, mujoco.mjtGeom.mjGEOM_SPHERE, [0.035, 0, 0], target, np.eye(3),
                         [1.0, 0.2, 0.2, 0.8])
            if cube_geom >= 0:
                _overlay(renderer.scene, mujoco.mjtGeom.mjGEOM_BOX, env.mj_model.geom_size[cube_geom],
                         mj_data.geom_xpos[cube_geom], mj_data.geom_xmat[cube_geom], [0.85, 0.15, 0.15, 1.0])
            frames.append(Image.fromarray(renderer.render()))
        frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(1000 * env.dt), loop=0)
        return path, f"wrote rollout video {path} ({len(frames)} frames)"
    except Exception as e:
        return None, f"no rollout video: rendering failed ({type(e).__name__}: {e})"
    finally:
        light.ambient[:], light.diffuse[:] = saved_light
        try:
            renderer.close()
        except Exception:
            pass
