"""robosuite controller names and JSON part configs -> mjx_ctrl controllers."""

from __future__ import annotations

import warnings
from typing import Any, Mapping

from mjx_ctrl import arm as arm_lib
from mjx_ctrl.controllers import gripper, hybrid_osc, ik, joint_position, joint_torque, joint_velocity, osc

_BUILDERS = {
    "OSC_POSE": lambda arm, **kw: osc.make(arm, control_ori=True, **kw),
    "OSC_POSITION": lambda arm, **kw: osc.make(arm, control_ori=False, **kw),
    "JOINT_POSITION": joint_position.make,
    "JOINT_VELOCITY": joint_velocity.make,
    "JOINT_TORQUE": joint_torque.make,
    "IK_POSE": ik.make,
    "GRIP": gripper.make,
    "OSC_HYBRID": hybrid_osc.make,
}
_NEEDS_MODEL = {"OSC_HYBRID"}  # builders that take ``model=`` (the mujoco.MjModel, for names)
NAMES = tuple(_BUILDERS)

# Keys robosuite's configs and Robot class add that mean nothing here (the Arm carries the indices).
_IGNORED_CONFIG_KEYS = {
    "type", "gripper", "lite_physics", "sim", "ref_name", "joint_indexes", "actuator_range", "part_name",
    "naming_prefix", "ndim", "control_delta", "robot_name", "use_action_scaling",
}


def make(name: str, arm: arm_lib.Arm, **kwargs: Any):
    """Builds the controller ``name`` (robosuite's names) with robosuite's keyword arguments and defaults.

    Raises:
      ValueError: unknown name or keyword, or an invalid value (the message names the field).
    """
    if name not in _BUILDERS:
        raise ValueError(f"name: unknown controller {name!r}; expected one of {list(NAMES)}")
    if not isinstance(arm, arm_lib.Arm):
        raise ValueError(f"arm: expected mjx_ctrl.Arm, got {type(arm).__name__}")
    ctrl, rest = _BUILDERS[name](arm, **dict(kwargs))
    if rest:
        raise ValueError(f"{name}: unknown keyword(s) {sorted(rest)}")
    return ctrl


def from_config(config: Mapping[str, Any], arm: arm_lib.Arm, policy_freq: float = None, model=None):
    """Builds a controller from a robosuite part-controller config dict (e.g. ``osc_pose.json``), unchanged.

    ``config["type"]`` picks the controller. Keys robosuite itself ignores (``gripper``, ``lite_physics``, …)
    are ignored; any other unknown key warns. ``policy_freq`` (Hz) is robosuite's robot ``control_freq``
    (default 20) unless the config sets it. ``model`` (``mujoco.MjModel``): given to the controllers that
    resolve names (OSC_HYBRID's named task frame and force source).
    """
    if not isinstance(config, Mapping):
        raise ValueError(f"config: expected a dict, got {type(config).__name__}")
    if "type" not in config:
        raise ValueError("config: missing 'type' (e.g. 'OSC_POSE')")
    name = config["type"]
    kw = {k: v for k, v in config.items() if k not in _IGNORED_CONFIG_KEYS}
    if policy_freq is not None and "policy_freq" not in kw:
        kw["policy_freq"] = policy_freq
    if name not in _BUILDERS:
        raise ValueError(f"type: unknown controller {name!r}; expected one of {list(NAMES)}")
    if model is not None and name in _NEEDS_MODEL:
        kw["model"] = model
    ctrl, rest = _BUILDERS[name](arm, **kw)
    if rest:
        warnings.warn(f"{name}: ignoring unknown config key(s) {sorted(rest)}", stacklevel=2)
    return ctrl
