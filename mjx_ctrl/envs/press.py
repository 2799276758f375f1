"""Press: push the table with a target force at a target point, with hybrid force/motion control.

Scene: :func:`mjx_ctrl.models.wiping_scene` (the Panda carrying the sprung wiping pad over the table; the
only contact is pad-table). Controller: ``OSC_HYBRID`` in the table-top frame (site ``table_top``, z up)
with z in closed-loop force control on the measured contact wrench (PI, as ``examples/wiping.py``) and
the other five axes in motion control (delta pose). The fingers hold their keyframe opening.

Action (12, each in [-1, 1], affinely onto the controller's limits): pose delta ``[dx, dy, dz, dax, day,
daz]`` (robosuite's OSC scaling: 0.05 m, 0.5 rad per step at ±1; dz unused: z is a force axis), then the
wrench target ``[fx, fy, fz, tx, ty, tz]`` (task axes, robot on the table; only ``fz`` is used, in
``[-WRENCH_MAX, 0]`` N: -1 pushes with ``WRENCH_MAX``, +1 not at all).

Episode: arm at the keyframe plus uniform joint noise (``init_noise`` rad), pad 2–3 cm above the table;
target point uniform in ``±target_range`` m (x, y) around the pad's start, target normal force uniform in
``[force_low, force_high]`` N. Episodes end on the time limit (:data:`EPISODE_LENGTH` = 60 policy steps,
3 s), or on a non-finite state.

Observation (22): arm joint pos / vel (7 + 7), pad position in the table frame (3, m), target - pad (x, y:
2, m), measured normal force, target force and their difference (3, N / 10).

Reward per step (``f``: the table's normal force on the pad, N, from the contact solve; ``e``: the x-y
distance of the pad to the target, m)::

    r = (1 - tanh(e / 0.02)) + (1 - tanh(|f - f*| / 2)) * (f > 0.5)  + success
    success = e < position_tolerance (1 cm) and |f - f*| < force_tolerance (1 N)

Metrics: ``success``, ``distance`` (e, m), ``force`` (f, N), ``force_error`` (|f - f*|, N).
"""

from __future__ import annotations

from typing import Optional

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_ctrl import arm as arm_lib
from mjx_ctrl import factory, models, wrench
from mjx_ctrl.envs import base

EPISODE_LENGTH = 60
START_HEIGHT = 0.025  # m, the pad's lowest point above the table at the start posture
WRENCH_MAX = 25.0  # N, the largest push the action can command
TABLE_FRAME = "table_top"

CONTROLLER = dict(
    input_type="delta", task_frame=f"site:{TABLE_FRAME}", impedance_mode="fixed",
    kp=(1500.0, 1500.0, 1500.0, 300.0, 300.0, 300.0), kp_limits=(0, 2000), damping_ratio=1.0,
    force_axes=(0, 0, 1, 0, 0, 0), force_control="closed_loop", force_kp=(0, 0, 0.5, 0, 0, 0),
    force_ki=(0, 0, 20.0, 0, 0, 0), force_kd=(0, 0, 20.0, 0, 0, 0), force_source="contact",
    force_integral_limit=(10.0, 10.0, 0.25, 1.0, 1.0, 1.0),
    wrench_limits=((-1.0, -1.0, -WRENCH_MAX, -1.0, -1.0, -1.0), (1.0, 1.0, 0.0, 1.0, 1.0, 1.0)),
)


def _to_table_np(d, frame: int, p) -> np.ndarray:
    return np.asarray(d.site_xmat[frame]).reshape(3, 3).T @ (np.asarray(p) - d.site_xpos[frame])


def start_posture(mj: mujoco.MjModel, q_home: np.ndarray, arm: arm_lib.Arm, pad_geom: int, height: float,
                  iters: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """``q_home`` with the arm moved (damped least squares on the grip site's pose, MuJoCo C) straight down
    until the pad's lowest point is ``height`` m above the table, orientation unchanged: ``(qpos (nq,), pad
    centre (3,) m in the table frame)``."""
    d = mujoco.MjData(mj)
    d.qpos[:] = q_home
    mujoco.mj_kinematics(mj, d)
    frame = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, TABLE_FRAME)
    site, dofs, qadr = arm.site_id, np.asarray(arm.dof_idx), np.asarray(arm.qpos_idx)
    drop = _to_table_np(d, frame, d.geom_xpos[pad_geom])[2] - models.WIPE_PAD_RADIUS - height
    goal_p = d.site_xpos[site] - drop * np.asarray(d.site_xmat[frame]).reshape(3, 3)[:, 2]
    goal_q = np.zeros(4)
    mujoco.mju_mat2Quat(goal_q, d.site_xmat[site])
    jp, jr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    for _ in range(iters):
        mujoco.mj_kinematics(mj, d)
        mujoco.mj_comPos(mj, d)
        mujoco.mj_jacSite(mj, d, jp, jr, site)
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, d.site_xmat[site])
        dq = np.zeros(3)
        mujoco.mju_subQuat(dq, goal_q, q)
        err = np.concatenate([goal_p - d.site_xpos[site], np.asarray(d.site_xmat[site]).reshape(3, 3) @ dq])
        J = np.concatenate([jp, jr])[:, dofs]
        d.qpos[qadr] += J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), err)
    mujoco.mj_kinematics(mj, d)
    pad = _to_table_np(d, frame, d.geom_xpos[pad_geom])
    if abs(pad[2] - models.WIPE_PAD_RADIUS - height) > 1e-3:
        raise ValueError("press: could not place the pad above the table")
    return np.array(d.qpos), pad


class Press(base.ControlledEnv):
    """Press task (see the module docstring).

    Args:
      target_range: half width (m) of the target square around the pad's start (x, y, table frame).
      force_low, force_high: range of the target normal force (N).
      position_tolerance: m; force_tolerance: N (success).
      init_noise: uniform joint noise at reset (rad).
      controller_kwargs: overrides of :data:`CONTROLLER` (OSC_HYBRID keywords).
      substeps: physics substeps (2 ms) per env step (default 25: 20 Hz).
      impl: ``"jax"`` only (ValueError otherwise; ``warp_options`` are refused with it).
    """

    def __init__(
        self,
        target_range: float = 0.05,
        force_low: float = 5.0,
        force_high: float = 15.0,
        position_tolerance: float = 0.01,
        force_tolerance: float = 1.0,
        init_noise: float = 0.02,
        controller_kwargs: Optional[dict] = None,
        substeps: int = 25,
        impl: str = "jax",
        **warp_options,
    ):
        if impl != "jax":  # the contact-wrench force source reads one world's contacts (MJX-JAX data)
            raise ValueError("impl: the press task runs on impl='jax' only (its force feedback reads the "
                             "world's own contact list)")
        if not 0.0 < force_low <= force_high <= WRENCH_MAX:
            raise ValueError(f"force_low/force_high: need 0 < low <= high <= {WRENCH_MAX} N, got "
                             f"{force_low}, {force_high}")
        mj = models.wiping_scene()
        arm = arm_lib.Arm.from_model(mj, site=models.PANDA_SITE, joints=models.PANDA_ARM_JOINTS,
                                     base_site=models.PANDA_BASE_SITE)
        kw = {**CONTROLLER, **dict(controller_kwargs or {})}
        ctrl = factory.make("OSC_HYBRID", arm, model=mj, **kw)
        super().__init__(mj, stack=[ctrl], substeps=substeps)
        self.arm = arm
        self.target_range = float(target_range)
        self.force_low, self.force_high = float(force_low), float(force_high)
        self.position_tolerance = float(position_tolerance)
        self.force_tolerance = float(force_tolerance)
        self.init_noise = float(init_noise)
        key = mj.key(models.SCENE_KEYFRAME).id
        self.home_ctrl = np.array(mj.key_ctrl[key], np.float64)
        self._truth = wrench.WrenchSource.from_model(mj, "contact")
        self._frame = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, TABLE_FRAME)
        self._pad = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, models.WIPE_PAD_GEOM)
        self.home_qpos, self._pad_start = start_posture(mj, np.array(mj.key_qpos[key], np.float64), arm, self._pad,
                                                        START_HEIGHT)

    def _to_table(self, d, p):
        return d.site_xmat[self._frame].reshape(3, 3).T @ (p - d.site_xpos[self._frame])

    # -- episode --------------------------------------------------------------------------------
    def sample_init(self, rng):
        """Keyframe plus arm joint noise; target point (table frame, m) and target normal force (N)."""
        k_q, k_xy, k_f = jax.random.split(rng, 3)
        q = jnp.asarray(self.home_qpos, jnp.float32)
        noise = jax.random.uniform(k_q, (self.arm.n,), minval=-self.init_noise, maxval=self.init_noise)
        q = q.at[np.asarray(self.arm.qpos_idx)].add(noise)
        xy = jnp.asarray(self._pad_start[:2], jnp.float32) + jax.random.uniform(
            k_xy, (2,), minval=-self.target_range, maxval=self.target_range)
        f = jax.random.uniform(k_f, (), minval=self.force_low, maxval=self.force_high)
        return q, jnp.zeros(self.mj_model.nv), {"target": xy, "force": f}

    def init_data(self, d, task):
        """``ctrl`` from the keyframe (finger servos at their opening)."""
        return d.replace(ctrl=jnp.asarray(self.home_ctrl, d.ctrl.dtype))

    # -- task quantities ------------------------------------------------------------------------
    def normal_force(self, d) -> jnp.ndarray:
        """The table's normal force on the end-effector (N, along the table's z; the contact solve's)."""
        w = wrench.contact_wrench(self._truth, self.sys, d, d.site_xpos[self.arm.site_id])
        return d.site_xmat[self._frame].reshape(3, 3)[:, 2] @ w[:3]

    def _quantities(self, ps):
        d = ps.data
        pad = self._to_table(d, d.geom_xpos[self._pad])
        f = self.normal_force(d)
        e = jnp.linalg.norm(pad[:2] - ps.task["target"])
        ferr = jnp.abs(f - ps.task["force"])
        return pad, f, e, ferr

    def observe(self, ps):
        """(22,): the layout in the module docstring."""
        d = ps.data
        pad, f, _, _ = self._quantities(ps)
        return jnp.concatenate([
            d.qpos[np.asarray(self.arm.qpos_idx)], d.qvel[np.asarray(self.arm.dof_idx)], pad,
            ps.task["target"] - pad[:2], jnp.stack([f, ps.task["force"], ps.task["force"] - f]) / 10.0,
        ]).astype(d.qpos.dtype)

    def evaluate(self, prev, new, action):
        """Reward, done (never, before the time limit) and metrics, as in the module docstring."""
        _, f, e, ferr = self._quantities(new)
        success = (e < self.position_tolerance) & (ferr < self.force_tolerance)
        touching = (f > 0.5).astype(f.dtype)
        reward = (1.0 - jnp.tanh(e / 0.02)) + (1.0 - jnp.tanh(ferr / 2.0)) * touching + success.astype(f.dtype)
        return reward, jnp.zeros_like(reward), {
            "success": success.astype(f.dtype), "distance": e, "force": f, "force_error": ferr,
        }
