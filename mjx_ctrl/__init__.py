"""mjx_ctrl: robosuite's arm controllers as pure JAX functions over MJX state.

Quick use::

    import mjx_ctrl
    from mujoco import mjx
    mj = mjx_ctrl.models.panda()
    arm = mjx_ctrl.Arm.from_model(mj, site=mjx_ctrl.models.PANDA_SITE, joints=mjx_ctrl.models.PANDA_ARM_JOINTS,
                                  base_site=mjx_ctrl.models.PANDA_BASE_SITE)
    ctrl = mjx_ctrl.make("OSC_POSE", arm)
    m = mjx.put_model(mj); d = mjx.fwd_velocity(m, mjx.fwd_position(m, mjx.make_data(m)))
    state = ctrl.init(m, d)
    state = ctrl.set_goal(state, m, d, action)   # (ctrl.action_dim,)
    tau, state = ctrl.torque(state, m, d)
"""

from mjx_ctrl import _xla_cpu

_xla_cpu.configure()

from mjx_ctrl import _quiet_import  # noqa: E402

_quiet_import.import_mjx()

from mjx_ctrl._xla_cpu import enable_compilation_cache  # noqa: E402
from mjx_ctrl import compat, gc_thresholds, interpolators, models, rotations  # noqa: E402
from mjx_ctrl.arm import Arm, ArmState, read as read_arm  # noqa: E402
from mjx_ctrl.base import Controller, nums2array, scale_action  # noqa: E402
from mjx_ctrl.factory import NAMES, from_config, make  # noqa: E402
from mjx_ctrl import sharding, sim  # noqa: E402  (batched rollouts over local devices)

__all__ = [
    "Arm", "ArmState", "Controller", "NAMES", "compat", "enable_compilation_cache", "from_config", "gc_thresholds",
    "interpolators", "make", "models", "nums2array", "read_arm", "rotations", "scale_action", "sharding", "sim",
]
__version__ = "0.1.0"
