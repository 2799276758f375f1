"""Brax environments driven through mjx_ctrl controllers.

* :class:`ControlledEnv` (``base.py``): a Brax ``Env`` whose action is a controller action in [-1, 1].
* :class:`ControllerWrapper` (``wrapper.py``): the same for an existing torque-actuated MJX Brax env;
  :func:`wrap_for_training` composes Brax's training wrappers with an auto-reset that samples a fresh
  episode (new target, new gains) on every reset.
* Tasks: :class:`Reach` (Panda / UR5e), :class:`PickCube` (Panda + gripper + cube), :class:`Press` (hybrid
  force/motion: push the table with a target force at a target point).
* :func:`make_randomization_fn` (``randomization.py``): masses, joint damping and controller stiffness,
  as Brax ``randomization_fn(sys, rng) -> (sys, in_axes)``.

``import mjx_ctrl`` (done here) must precede the first jax computation (it sets an XLA:CPU flag).
"""

import mjx_ctrl  # noqa: F401  (XLA flag before jax starts)

from mjx_ctrl.envs import robots  # noqa: E402
from mjx_ctrl.envs.base import (  # noqa: E402
    ControlledEnv, CtrlModel, PipelineState, controller_to_policy_action, ctrl_model, policy_to_controller_action,
)
from mjx_ctrl.envs.randomization import make_randomization_fn  # noqa: E402
from mjx_ctrl.envs.reach import Reach  # noqa: E402
from mjx_ctrl.envs.wrapper import ControllerWrapper, FreshAutoResetWrapper, wrap_for_training  # noqa: E402

from mjx_ctrl.envs.pick_cube import PickCube  # noqa: E402
from mjx_ctrl.envs.press import Press  # noqa: E402

TASKS = {"reach": Reach, "pick_cube": PickCube, "press": Press}

__all__ = [
    "ControlledEnv", "ControllerWrapper", "CtrlModel", "FreshAutoResetWrapper", "PickCube", "PipelineState", "Press",
    "Reach",
    "TASKS", "controller_to_policy_action", "ctrl_model", "make_randomization_fn", "policy_to_controller_action",
    "robots", "wrap_for_training",
]
