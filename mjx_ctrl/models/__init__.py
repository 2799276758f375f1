"""Mesh-free MJCF robot models for mjx_ctrl.

This package deliberately imports only ``os``, ``collections``, ``numpy`` and
``mujoco`` (never jax): it is also used from the robosuite reference virtualenv.
This file only hands the builders' names on: ``robot_panda`` / ``robot_ur5e``
(the arms), ``scene_lift`` / ``scene_two_pandas`` / ``scene_ur5e`` (the table
scenes), ``options`` (robosuite's simulation options), ``_mjcf`` (text helpers).

Models
------
``panda.xml``
    robosuite 1.5.1's Panda with its Panda gripper, as assembled in
    ``robosuite.make("Lift", robots="Panda")``: identical names, body frames,
    inertials, joint damping/armature/frictionloss and actuators (the compiled
    values are bit-identical to robosuite's); primitive collision geometry; base
    body ``robot0_base`` at the world origin.  Only the friction cone differs
    (pyramidal instead of elliptic, see the comment in the XML).
``ur5e.xml``
    a UR5e-like 6-DoF arm built from the public UR5e DH parameters and link
    masses.
``panda_cube.xml``
    robosuite's Lift scene tuned for MJX: the Panda above, at robosuite's
    Lift placement, table, floor, a free cube, explicit contact pairs only
    (``panda_cube``; see the XML header and docs/scenes.md).

Scenes built from these files: ``panda_cube`` (grasp-and-lift), ``wiping_scene`` (the
Panda with a compliant wiping pad over the table, no cube),
``two_pandas`` (two prefixed Pandas facing each other across the table,
MjSpec attach, optional cube) and ``ur5e_scene`` (the UR5e beside the table).

Conventions: lengths in metres, angles in radians, quaternions in MuJoCo
``(w, x, y, z)`` order, torques in N*m, finger positions in metres.
"""

# The names below are defined in the modules they are imported from; see each for details.
from .robot_panda import (  # noqa: F401
    PANDA_XML, panda, panda_xml_string, PANDA_BASE_BODY, PANDA_ARM_JOINTS, PANDA_ARM_ACTUATORS,
    PANDA_TORQUE_LIMITS, PANDA_GRIPPER_JOINTS, PANDA_GRIPPER_ACTUATORS, PANDA_SITE, PANDA_BASE_SITE,
    PANDA_INIT_QPOS, PANDA_GRIPPER_INIT_QPOS, PANDA_STRETCHED_QPOS, panda_names, PandaNames, panda_arms,
)
from .robot_ur5e import (  # noqa: F401
    UR5E_XML, ur5e, ur5e_xml_string, UR5E_DH, UR5E_BASE_BODY, UR5E_ARM_JOINTS, UR5E_ARM_ACTUATORS,
    UR5E_TORQUE_LIMITS, UR5E_SITE, UR5E_FLANGE_SITE, UR5E_BASE_SITE, UR5E_INIT_QPOS, UR5E_SINGULAR_QPOS,
)
from .options import (  # noqa: F401
    ROBOSUITE_OPTIONS, robosuite_options,
)
from .scene_lift import (  # noqa: F401
    PANDA_CUBE_XML, panda_cube, panda_cube_spec, SCENE_KEYFRAME, TABLE_FULL_SIZE, TABLE_OFFSET, TABLE_HEIGHT,
    TABLE_BODY, TABLE_GEOM, FLOOR_GEOM, CUBE_BODY, CUBE_JOINT, CUBE_GEOM, CUBE_SITE, CUBE_HALF_SIZE,
    CUBE_INIT_POS, PANDA_CUBE_BASE_POS, PANDA_CUBE_INIT_QPOS, PANDA_CUBE_INIT_CTRL, PANDA_CUBE_PAIRS,
)
from .scene_wiping import (  # noqa: F401
    wiping_scene, WIPE_PAD_RADIUS, WIPE_PAD_OFFSET, WIPE_PAD_STIFFNESS, WIPE_PAD_MASS, WIPE_PAD_TIP, WIPE_PAD_GEOM,
    WIPE_PAD_JOINT, WIPE_HAND_BODY,
)
from .scene_two_pandas import (  # noqa: F401
    two_pandas, two_pandas_spec, TWO_PANDAS_PREFIXES, TWO_PANDAS_BASE_POSES,
)
from .scene_ur5e import (  # noqa: F401
    ur5e_scene, ur5e_scene_xml_string, UR5E_SCENE_BASE_POS, UR5E_SCENE_BASE_QUAT,
)

__all__ = [
    "wiping_scene", "WIPE_PAD_RADIUS", "WIPE_PAD_OFFSET", "WIPE_PAD_STIFFNESS", "WIPE_PAD_MASS", "WIPE_PAD_TIP",
    "WIPE_PAD_GEOM", "WIPE_PAD_JOINT", "WIPE_HAND_BODY",
    "ROBOSUITE_OPTIONS",
    "robosuite_options",
    "panda_arms",
    "PANDA_XML",
    "UR5E_XML",
    "panda",
    "panda_xml_string",
    "ur5e",
    "ur5e_xml_string",
    "PANDA_BASE_BODY",
    "PANDA_ARM_JOINTS",
    "PANDA_ARM_ACTUATORS",
    "PANDA_TORQUE_LIMITS",
    "PANDA_GRIPPER_JOINTS",
    "PANDA_GRIPPER_ACTUATORS",
    "PANDA_SITE",
    "PANDA_BASE_SITE",
    "PANDA_INIT_QPOS",
    "PANDA_GRIPPER_INIT_QPOS",
    "PANDA_STRETCHED_QPOS",
    "UR5E_DH",
    "UR5E_BASE_BODY",
    "UR5E_ARM_JOINTS",
    "UR5E_ARM_ACTUATORS",
    "UR5E_TORQUE_LIMITS",
    "UR5E_SITE",
    "UR5E_FLANGE_SITE",
    "UR5E_BASE_SITE",
    "UR5E_INIT_QPOS",
    "UR5E_SINGULAR_QPOS",
    "PANDA_CUBE_XML",
    "panda_cube",
    "panda_cube_spec",
    "two_pandas",
    "two_pandas_spec",
    "ur5e_scene",
    "ur5e_scene_xml_string",
    "panda_names",
    "PandaNames",
    "SCENE_KEYFRAME",
    "TABLE_FULL_SIZE",
    "TABLE_OFFSET",
    "TABLE_HEIGHT",
    "TABLE_BODY",
    "TABLE_GEOM",
    "FLOOR_GEOM",
    "CUBE_BODY",
    "CUBE_JOINT",
    "CUBE_GEOM",
    "CUBE_SITE",
    "CUBE_HALF_SIZE",
    "CUBE_INIT_POS",
    "PANDA_CUBE_BASE_POS",
    "PANDA_CUBE_INIT_QPOS",
    "PANDA_CUBE_INIT_CTRL",
    "PANDA_CUBE_PAIRS",
    "TWO_PANDAS_PREFIXES",
    "TWO_PANDAS_BASE_POSES",
    "UR5E_SCENE_BASE_POS",
    "UR5E_SCENE_BASE_QUAT",
]
