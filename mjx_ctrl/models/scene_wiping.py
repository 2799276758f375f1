"""The wiping scene: ``panda_cube`` without the cube, the Panda carrying a compliant wiping pad.

The pad: a 1 cm ball on a sprung slide along the gripper axis (0.1 kg, 10 kN/m, critically damped; 10 N
compresses it 1 mm), fixed to the hand 12 mm beyond the grip site, so the fingertips stay ~11 mm clear of
the table while pressing. The only contact is pad-table (pair ``pad_table``: friction 1, pyramidal cone,
condim 3). Why a pad and not the fingertips: a heavy contact pressed by a light force chatters while it
slides in MuJoCo's soft contact model; the sprung pad puts 0.1 kg at the contact (examples/wiping.py).
"""

import mujoco
import numpy as np

from .scene_lift import (
    CUBE_BODY, PANDA_CUBE_INIT_CTRL, PANDA_CUBE_INIT_QPOS, SCENE_KEYFRAME, TABLE_GEOM, panda_cube_spec,
)

WIPE_PAD_RADIUS = 0.01  # m, the pad's ball
WIPE_PAD_OFFSET = 0.012  # m, ball centre beyond the grip site along the gripper axis
WIPE_PAD_STIFFNESS = 1e4  # N/m, the pad's spring (10 N: 1 mm)
WIPE_PAD_MASS = 0.1  # kg
WIPE_PAD_TIP = WIPE_PAD_OFFSET + WIPE_PAD_RADIUS  # m: grip site above the table at first touch
WIPE_PAD_GEOM = "wipe_pad_geom"
WIPE_PAD_JOINT = "wipe_pad_slide"
WIPE_HAND_BODY = "gripper0_right_right_gripper"  # the gripper body (the wrist sensor's), 97 mm behind the grip site


def wiping_scene() -> mujoco.MjModel:
    """``panda_cube`` without the cube and its contact pairs, plus the wiping pad on the gripper body: body
    ``wipe_pad`` on the slide joint ``wipe_pad_slide`` (qpos 9, m, positive = compressed towards the hand,
    range -5 to 10 mm), ball geom ``wipe_pad_geom``, pair ``pad_table`` (friction 1, solref 0.02 1).
    qpos = [7 arm, 2 fingers, pad]; keyframe ``home``."""
    spec = panda_cube_spec()
    for p in list(spec.pairs):
        spec.delete(p)
    spec.delete(spec.body(CUBE_BODY))
    pad = spec.body(WIPE_HAND_BODY).add_body(name="wipe_pad", pos=[0.0, 0.0, 0.097 + WIPE_PAD_OFFSET])
    pad.add_joint(name=WIPE_PAD_JOINT, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, -1.0],
                  stiffness=WIPE_PAD_STIFFNESS, damping=2.0 * np.sqrt(WIPE_PAD_STIFFNESS * WIPE_PAD_MASS),
                  limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[-0.005, 0.01])
    pad.add_geom(name=WIPE_PAD_GEOM, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[WIPE_PAD_RADIUS, 0.0, 0.0],
                 mass=WIPE_PAD_MASS, contype=0, conaffinity=0, group=1, rgba=[0.9, 0.45, 0.1, 1.0])
    spec.add_pair(name="pad_table", geomname1=TABLE_GEOM, geomname2=WIPE_PAD_GEOM, condim=3,
                  friction=[1.0, 1.0, 0.005, 0.0001, 0.0001], solref=[0.02, 1.0],
                  solimp=[0.9, 0.95, 0.001, 0.5, 2.0])
    key = spec.key(SCENE_KEYFRAME)
    key.qpos = np.concatenate([np.asarray(PANDA_CUBE_INIT_QPOS)[:9], [0.0]])
    key.ctrl = np.asarray(PANDA_CUBE_INIT_CTRL)
    return spec.compile()
