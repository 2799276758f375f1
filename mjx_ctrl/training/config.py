"""Run configurations: the task presets, the env they build, and PPO settings fitted to the devices used.

A configuration is a JSON-serialisable dict: ``task``, ``env`` (the task env's keyword arguments),
``episode_length``, ``network`` (hidden layer sizes), ``ppo`` (``brax.training.agents.ppo.train`` keyword
arguments plus ``num_eval_envs``), ``seed``, ``randomize``, ``devices``.
"""

from __future__ import annotations

import copy
import functools
import math
from typing import Any, Dict, Optional

import jax

from mjx_ctrl import envs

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
    # Press (hybrid force/motion, contact): push the table with 5-15 N at a point within 5 cm, 3 s episodes.
    "press": {
        "task": "press",
        "env": {"substeps": 25},
        "episode_length": 60,
        "network": {"policy_hidden": [256, 256], "value_hidden": [256, 256, 256]},
        "ppo": {
            "num_timesteps": 10_000_000, "num_envs": 2048, "batch_size": 512, "num_minibatches": 32,
            "unroll_length": 10, "num_updates_per_batch": 8, "learning_rate": 3e-4, "entropy_cost": 1e-2,
            "discounting": 0.97, "reward_scaling": 1.0, "normalize_observations": True, "num_evals": 20,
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
    """The task env (``"reach"``, ``"pick_cube"`` or ``"press"``) with its keyword arguments."""
    if task not in envs.TASKS:
        raise ValueError(f"task: unknown {task!r}; expected one of {sorted(envs.TASKS)}")
    return envs.TASKS[task](**env_kwargs)


def fit_batch(num_envs: int, batch_size: int, num_minibatches: int, devices: int = 1) -> int:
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


def round_up(x: int, n: int) -> int:
    """``x`` rounded up to a multiple of ``n``."""
    return -(-int(x) // n) * n


def network_factory(network: Dict[str, Any]):
    """Brax's ``make_ppo_networks`` with the hidden layer sizes of a config's ``network`` entry."""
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
    impl: Optional[str] = None,
) -> Dict[str, Any]:
    """A complete, JSON-serialisable run configuration from a preset and overrides.

    ``impl``: the physics backend, ``"jax"`` (the presets') or ``"warp"`` (MJX-Warp; the env's ``worlds``
    capacity is set to the most envs one device steps at once: its share of ``num_envs`` or of
    ``num_eval_envs``). Domain randomization runs on ``"jax"`` only (ValueError naming ``randomize``).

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
    if impl is not None:
        env_kw["impl"] = impl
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
        ppo["num_envs"] = round_up(ppo["num_envs"], n * ppo["num_minibatches"])
    if "num_eval_envs" not in explicit:
        ppo["num_eval_envs"] = round_up(ppo["num_eval_envs"], n)
    ppo["batch_size"] = fit_batch(ppo["num_envs"], ppo["batch_size"], ppo["num_minibatches"], n)
    ppo["seed"] = int(seed)
    cfg["randomize"] = bool(randomize)
    cfg["devices"] = None if devices is None else n
    check_devices(cfg, n)
    _fit_backend(cfg, n)
    return cfg


WARP_OPTIONS = ("worlds", "contacts_per_world", "constraints_per_world", "graph_mode", "box_box")  # impl="warp" only


def _fit_backend(cfg: Dict[str, Any], n_devices: int) -> None:
    """``env["worlds"]`` for impl="warp" (at least the largest per-device batch); no Warp options otherwise."""
    env_kw = cfg["env"]
    if env_kw.get("impl", "jax") not in envs.base.IMPLS:
        raise ValueError(f"impl: must be one of {envs.base.IMPLS}, got {env_kw['impl']!r}")
    if env_kw.get("impl", "jax") != "warp":
        for k in WARP_OPTIONS:
            env_kw.pop(k, None)
        return
    if cfg["randomize"]:
        raise ValueError("randomize: domain randomization is not supported on impl='warp'; use impl='jax'")
    ppo = cfg["ppo"]
    need = -(-max(int(ppo["num_envs"]), int(ppo.get("num_eval_envs", 0))) // n_devices)
    env_kw["worlds"] = max(need, int(env_kw.get("worlds") or 0))  # a larger capacity asked for is kept
