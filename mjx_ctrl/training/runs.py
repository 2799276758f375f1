"""Run directories: what :func:`mjx_ctrl.train.train` returns and writes, and reading it back.

A run directory holds ``config.json`` (task, env and PPO settings: enough to rebuild the env and the
networks), ``params.pkl`` (``brax.io.model.save_params`` of ``(normalizer, policy, value)`` params),
``metrics.json`` (every eval), ``reward_curve.png`` and, where MuJoCo can render, ``rollout.gif``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import warnings
from typing import Any, Callable, Dict, List, Optional

import jax
import numpy as np

from mjx_ctrl.training import config, plots, rendering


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


_RESUME_FIELDS = ("task", "env", "network", "episode_length")
# env settings of the physics backend: a policy may continue (or be evaluated) on the other one
_BACKEND_FIELDS = ("impl",) + config.WARP_OPTIONS


def _without_backend(env_cfg: Dict[str, Any]) -> Dict[str, Any]:
    """A run's env settings without the physics backend's (those of MJX-JAX, the default)."""
    return {k: v for k, v in env_cfg.items() if k not in _BACKEND_FIELDS}


def check_resume(run_dir: str, cfg: Dict[str, Any]) -> Dict[str, Any]:
    """The config of the run at ``run_dir`` after checking it can be resumed under ``cfg``: the files are
    there and task, env (its physics backend aside), network, episode length and observation normalisation
    agree (else ValueError naming the field)."""
    prev = read_config(run_dir)
    for name in ("params.pkl", "metrics.json"):
        if not os.path.isfile(os.path.join(run_dir, name)):
            raise ValueError(f"resume: {run_dir!r} has no {name} (not a run directory of mjx_ctrl.train)")
    strip = lambda c, f: _without_backend(c.get(f, {})) if f == "env" else c.get(f)  # noqa: E731
    for field in _RESUME_FIELDS:
        if strip(prev, field) != strip(cfg, field):
            raise ValueError(f"resume: config field {field!r} differs: {prev.get(field)!r} in {run_dir!r}, "
                             f"{cfg.get(field)!r} here")
    norm = lambda c: bool(c.get("ppo", {}).get("normalize_observations"))  # noqa: E731
    if norm(prev) != norm(cfg):
        raise ValueError(f"resume: config field 'ppo.normalize_observations' differs: {norm(prev)} in "
                         f"{run_dir!r}, {norm(cfg)} here")
    return prev


def resume_state(run_dir: str, cfg: Dict[str, Any]):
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


def save_checkpoint(out_dir: str, cfg: Dict[str, Any], params: Any, history: List[Dict[str, Any]]) -> None:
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
    save_checkpoint(out_dir, cfg, result.params, result.history)
    for key, name in (("config", "config.json"), ("params", "params.pkl"), ("metrics", "metrics.json")):
        files[key] = os.path.join(out_dir, name)
    try:
        files["curve"] = plots.plot_curve(result.history, os.path.join(out_dir, "reward_curve.png"),
                                    title=f"{cfg['preset']}: {result.env.arm_controller.name}")
    except Exception as e:  # pragma: no cover - matplotlib problems
        result.notes.append(f"no reward curve: {e}")
    if video:
        path, note = rendering.render_rollout(result.env, result.make_policy, result.params, cfg["episode_length"],
                                    os.path.join(out_dir, "rollout.gif"))
        if path:
            files["video"] = path
        result.notes.append(note)
        print(note, flush=True)


def read_config(run_dir: str) -> Dict[str, Any]:
    """The ``config.json`` of a saved run (ValueError naming ``run_dir`` if it has none)."""
    path = os.path.join(run_dir, "config.json")
    if not os.path.isfile(path):
        raise ValueError(f"{run_dir!r} has no config.json (not a run directory of mjx_ctrl.train)")
    with open(path) as f:
        return json.load(f)


def load_run(run_dir: str):
    """``(env, config, params, make_policy)`` of a saved run (a run of MJX-Warp on MJX-JAX, with a warning,
    where warp-lang is not installed)."""
    from brax.io import model as brax_model
    from brax.training.acme import running_statistics
    from brax.training.agents.ppo import networks as ppo_networks

    cfg = read_config(run_dir)
    if cfg["env"].get("impl") == "warp":
        from mjx_ctrl import mjwarp

        if not mjwarp.installed():  # a policy trained on a GPU, loaded where warp-lang is not installed
            warnings.warn(f"{run_dir}: trained on MJX-Warp; warp-lang is not installed here, so it runs on "
                          "MJX-JAX", stacklevel=2)
            cfg = {**cfg, "env": _without_backend(cfg["env"])}
    env = config.make_env(cfg["task"], **cfg["env"])
    params = brax_model.load_params(os.path.join(run_dir, "params.pkl"))
    normalize = running_statistics.normalize if cfg["ppo"].get("normalize_observations") else (lambda x, y: x)
    nets = config.network_factory(cfg["network"])(env.observation_size, env.action_size, preprocess_observations_fn=normalize)
    make_policy = ppo_networks.make_inference_fn(nets)
    return env, cfg, params, make_policy
