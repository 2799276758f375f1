"""PickCube (robosuite's Lift): Panda + Panda gripper lifts a cube off the table.

Scene: :func:`mjx_ctrl.models.panda_cube` (robosuite Lift's layout: table top at ``TABLE_HEIGHT`` = 0.8 m,
Panda base at (-0.56, 0, 0.912), cube of half size ``CUBE_HALF_SIZE``). Controllers: the arm controller
(default ``OSC_POSE``, robosuite's Lift default) then ``GRIP``: action ``[arm action, gripper]`` in [-1, 1]
(gripper > 0 closes, < 0 opens: each step moves each finger's command by 0.2 within [-1, 1], a tenth of
the stroke).

Episode: arm at robosuite's ``init_qpos`` plus uniform joint noise (``init_noise`` rad), fingers at their
initial opening, cube at rest on the table at a uniform ``(x, y)`` in ``±cube_xy_range`` (robosuite: 0.03 m)
with a uniformly random yaw. Episodes end on the time limit, when the cube leaves the table
(``cube z < TABLE_HEIGHT - 0.05``), or on a non-finite state.

Reward: robosuite ``Lift.reward`` with ``reward_shaping=True``, staged::

    lifted   = cube_z > TABLE_HEIGHT + 0.04                     (robosuite's _check_success; success)
    reaching = 1 - tanh(10 * |cube - grip_site|)                 (stage 1, in [0, 1])
    grasping = 0.25 if both fingers touch the cube else 0        (stage 2; robosuite's _check_grasp:
               a contact between the cube and {finger1, finger1 pad} and one with {finger2, finger2 pad})
    reward   = 2.25 if lifted else reaching + grasping           (stage 3, lifting, is worth 1.0 more than
                                                                  a perfect reach + grasp)
    reward  *= reward_scale / 2.25                               (robosuite's normalisation; reward_scale=1
                                                                  -> rewards in [0, 1]; None: unnormalised)

``reward="dense"`` (mjx_ctrl's, not robosuite's) adds the one gradient robosuite's staging lacks, from a
grasp to a lift: while grasping, ``lifting = clip(rise / rise_success, 0, 1)``, with ``rise`` the cube's
height above its resting height and ``rise_success`` the rise at which it counts as lifted (0.02 m for the
0.02 m half-size cube), so ``reward = reaching + grasping + lifting`` below the success height and 2.25
(continuous) above it. Success, ``done`` and the metrics are the same for both rewards.

Observation: arm joint pos/vel (7 + 7), finger pos/vel (2 + 2), the gripper command (1), EE position (3),
EE rotation (its first two columns, the (3, 2) block flattened row by row: 6), cube position (3), cube
quaternion (4, w x y z), cube - EE (3): 38 numbers; positions in m, world frame.

Metrics: ``success`` (lifted this step), ``grasp``, ``reach_dist`` (m), ``cube_height`` (m above the table).
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Union

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import models
from mjx_ctrl.envs import base

EPISODE_LENGTH = 200
LIFT_HEIGHT = 0.04  # robosuite: cube_height > table_height + 0.04
REWARDS = ("robosuite", "dense")


def _check_reward(kind: str) -> None:
    if kind not in REWARDS:
        raise ValueError(f"pick_cube: reward must be one of {REWARDS}, got {kind!r}")


def lift_reward(reach_dist, grasp, cube_height, kind: str = "robosuite", reward_scale: Optional[float] = 1.0,
                half_size: float = models.CUBE_HALF_SIZE):
    """The staged reward of the module docstring from the EE-cube distance (m), the grasp flag and the
    cube centre's height above the table top (m); ``kind`` "robosuite" or "dense"."""
    _check_reward(kind)
    reaching = 1.0 - jnp.tanh(10.0 * reach_dist)
    held = jnp.asarray(grasp).astype(reaching.dtype)
    shaped = reaching + 0.25 * held
    if kind == "dense":
        rise_success = LIFT_HEIGHT - half_size
        shaped = shaped + held * jnp.clip((cube_height - half_size) / rise_success, 0.0, 1.0)
    reward = jnp.where(cube_height > LIFT_HEIGHT, 2.25, shaped)
    return reward if reward_scale is None else reward * (reward_scale / 2.25)


# the finger geoms of robosuite's _check_grasp (finger 1 and its pad, finger 2 and its pad) and the Warp scene's
# contact sensor for each: (sensor name, finger geom); a sensor counts that geom's contacts with the cube
_GRASP_GEOMS = (("grasp_finger1", "gripper0_right_finger1_collision"),
                ("grasp_finger1_pad", "gripper0_right_finger1_pad_collision"),
                ("grasp_finger2", "gripper0_right_finger2_collision"),
                ("grasp_finger2_pad", "gripper0_right_finger2_pad_collision"))
GRASP_SENSORS = tuple(n for n, _ in _GRASP_GEOMS)


def grasp_sensor_scene() -> mujoco.MjModel:
    """:func:`mjx_ctrl.models.panda_cube` plus one MuJoCo contact sensor per finger geom (``GRASP_SENSORS``):
    matches that geom with the cube, ``data="found"`` (the number of their contacts with dist < margin - gap,
    here dist < 0), one slot. Sensors do not change the dynamics."""
    spec = models.panda_cube_spec()
    for name, geom in _GRASP_GEOMS:
        s = spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=mujoco.mjtObj.mjOBJ_GEOM,
                            objname=geom, reftype=mujoco.mjtObj.mjOBJ_GEOM, refname=models.CUBE_GEOM)
        s.intprm[0], s.intprm[1], s.intprm[2] = 1, 0, 1  # data = found, reduce = none, num = 1
    return spec.compile()


def _geom_id(mj: mujoco.MjModel, name: str) -> int:
    i = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, name)
    if i < 0:
        raise ValueError(f"pick_cube: the scene has no geom {name!r}")
    return i


class PickCube(base.ControlledEnv):
    """robosuite Lift on MJX (see the module docstring).

    Args:
      controller: arm controller name (default ``"OSC_POSE"``) or a built controller for the Panda arm.
      controller_kwargs: robosuite keyword arguments of a named controller.
      impedance: shortcut for ``controller_kwargs["impedance_mode"]``.
      cube_xy_range: half width (m) of the cube's initial (x, y) square around the table centre.
      init_noise: uniform arm joint noise at reset (rad).
      reward_scale: robosuite's ``reward_scale`` (rewards scaled by ``reward_scale / 2.25``); None: raw.
      reward: ``"robosuite"`` (Lift's staged reward) or ``"dense"`` (plus a lifting stage; module docstring).
      substeps: physics substeps (2 ms) per env step (default 25: 20 Hz).
      impl, worlds, contacts_per_world, constraints_per_world, graph_mode, box_box: the physics backend and
        its options (:class:`~mjx_ctrl.envs.base.ControlledEnv`). On ``impl="warp"`` the scene gains four
        MuJoCo contact sensors (each finger geom with the cube, ``data="found"``) and :meth:`grasping` reads
        them: Warp's contact buffer holds every world's contacts, the sensors are per world. Same rule
        (dist < 0, the scene's margins are 0), tested against the contact list.
    """

    def __init__(
        self,
        controller: Union[str, Any] = "OSC_POSE",
        controller_kwargs: Optional[Mapping[str, Any]] = None,
        impedance: Optional[str] = None,
        cube_xy_range: float = 0.03,
        init_noise: float = 0.02,
        reward_scale: Optional[float] = 1.0,
        reward: str = "robosuite",
        substeps: int = 25,
        impl: str = "jax",
        worlds: Optional[int] = None,
        contacts_per_world: Optional[int] = None,
        constraints_per_world: Optional[int] = None,
        graph_mode: Optional[str] = None,
        box_box: Optional[str] = None,
    ):
        _check_reward(reward)  # here, not first at trace time
        mj = models.panda_cube() if impl != "warp" else grasp_sensor_scene()
        kw = dict(controller_kwargs or {})
        if impedance is not None:
            kw["impedance_mode"] = impedance
        arm = arm_lib.Arm.from_model(mj, site=models.PANDA_SITE, joints=models.PANDA_ARM_JOINTS,
                                     base_site=models.PANDA_BASE_SITE)
        grip = arm_lib.Arm.from_model(mj, site=None, joints=models.PANDA_GRIPPER_JOINTS)
        super().__init__(mj, arm=arm, controller=controller, controller_kwargs=kw, gripper=grip, substeps=substeps,
                         impl=impl, worlds=worlds, contacts_per_world=contacts_per_world,
                         constraints_per_world=constraints_per_world, graph_mode=graph_mode, box_box=box_box)
        self.arm, self.grip = arm, grip
        self.cube_xy_range = float(cube_xy_range)
        self.init_noise = float(init_noise)
        self.reward_scale = None if reward_scale is None else float(reward_scale)
        self.reward_kind = reward
        self.table_height = float(models.TABLE_HEIGHT)
        jid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, models.CUBE_JOINT)
        if jid < 0:
            raise ValueError(f"pick_cube: the scene has no joint {models.CUBE_JOINT!r}")
        self.cube_qpos = int(mj.jnt_qposadr[jid])
        self.cube_body = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, models.CUBE_BODY)
        key = mj.key(models.SCENE_KEYFRAME).id
        self.home_qpos = np.array(mj.key_qpos[key], np.float64)
        self.home_ctrl = np.array(mj.key_ctrl[key], np.float64)
        cube = _geom_id(mj, models.CUBE_GEOM)
        fingers = [_geom_id(mj, geom) for _, geom in _GRASP_GEOMS]  # finger 1, its pad, finger 2, its pad
        self._cube_geom, self._left, self._right = cube, tuple(fingers[:2]), tuple(fingers[2:])
        self._touch_adr = None
        if impl == "warp":
            ids = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SENSOR, n) for n in GRASP_SENSORS]
            self._touch_adr = np.asarray([mj.sensor_adr[i] for i in ids])  # left, left pad, right, right pad

    # -- episode --------------------------------------------------------------------------------
    def sample_init(self, rng):
        """Home keyframe plus arm joint noise; cube at a random (x, y) offset (m) and yaw on the table."""
        k_q, k_xy, k_yaw = jax.random.split(rng, 3)
        q = jnp.asarray(self.home_qpos, jnp.float32)
        noise = jax.random.uniform(k_q, (self.arm.n,), minval=-self.init_noise, maxval=self.init_noise)
        q = q.at[np.asarray(self.arm.qpos_idx)].add(noise)
        xy = jax.random.uniform(k_xy, (2,), minval=-self.cube_xy_range, maxval=self.cube_xy_range)
        yaw = jax.random.uniform(k_yaw, (), minval=-jnp.pi, maxval=jnp.pi)
        c = self.cube_qpos
        q = q.at[c : c + 2].set(xy)
        q = q.at[c + 3 : c + 7].set(jnp.stack([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)]))
        return q, jnp.zeros(self.mj_model.nv), {}

    def init_data(self, d, task):
        """``ctrl`` from the home keyframe (finger servos at their initial opening)."""
        return d.replace(ctrl=jnp.asarray(self.home_ctrl, d.ctrl.dtype))

    # -- task quantities ------------------------------------------------------------------------
    def _contacts(self, d):
        con = getattr(getattr(d, "_impl", None), "contact", None)
        if con is None:
            con = d.contact
        return con

    def grasping(self, d) -> jnp.ndarray:
        """robosuite's ``_check_grasp``: each finger group touches the cube (a contact with dist < 0)."""
        if self._touch_adr is not None:  # Warp: the per-world contact sensors (numbers of such contacts)
            n = d.sensordata[self._touch_adr]
            return ((n[0] + n[1]) > 0) & ((n[2] + n[3]) > 0)
        con = self._contacts(d)
        g1, g2 = con.geom1, con.geom2
        active = con.dist < 0.0
        with_cube = (g1 == self._cube_geom) | (g2 == self._cube_geom)
        other = jnp.where(g1 == self._cube_geom, g2, g1)

        def touches(group):
            return jnp.any(active & with_cube & jnp.isin(other, jnp.asarray(group)))

        return touches(self._left) & touches(self._right)

    def _quantities(self, ps):
        d = ps.data
        ee = d.site_xpos[self.arm.site_id]
        cube = d.xpos[self.cube_body]
        reach_dist = jnp.linalg.norm(cube - ee)
        lifted = cube[2] > self.table_height + LIFT_HEIGHT
        return ee, cube, reach_dist, lifted

    def observe(self, ps):
        """(38,): the layout in the module docstring."""
        d = ps.data
        ee, cube, _, _ = self._quantities(ps)
        rot = d.site_xmat[self.arm.site_id].reshape(3, 3)
        c = self.cube_qpos
        grip_cmd = ps.ctrl[1].current[:1]
        return jnp.concatenate([
            d.qpos[np.asarray(self.arm.qpos_idx)], d.qvel[np.asarray(self.arm.dof_idx)],
            d.qpos[np.asarray(self.grip.qpos_idx)], d.qvel[np.asarray(self.grip.dof_idx)], grip_cmd.astype(d.qpos.dtype),
            ee, rot[:, :2].reshape(-1), cube, d.qpos[c + 3 : c + 7], cube - ee,
        ])

    def evaluate(self, prev, new, action):
        """Staged reward, done (cube off the table) and metrics, as in the module docstring."""
        d = new.data
        _, cube, reach_dist, lifted = self._quantities(new)
        grasp = self.grasping(d)
        reward = lift_reward(reach_dist, grasp, cube[2] - self.table_height, self.reward_kind, self.reward_scale)
        done = (cube[2] < self.table_height - 0.05).astype(reward.dtype)
        return reward, done, {
            "success": lifted.astype(reward.dtype),
            "grasp": grasp.astype(reward.dtype),
            "reach_dist": reach_dist,
            "cube_height": cube[2] - self.table_height,
        }
