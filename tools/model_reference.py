#!/usr/bin/env python
"""Record robosuite's own Panda model quantities for tests/test_models.py.

Run with the interpreter of a venv that has robosuite 1.5.1 and mujoco 3.3.7
(no jax needed)::

    /path/to/robosuite-venv/bin/python tools/model_reference.py [--out tests/fixtures/panda_model_ref.npz]

It builds ``robosuite.make("Lift", robots="Panda")`` and, for N random robot
states (arm joints uniform within their ranges, fingers uniform within theirs,
qvel ~ U(-1, 1) rad/s or m/s), evaluates robosuite's own MuJoCo model/data
(``env.sim``) and stores, for the 9 robot dofs (7 arm, 2 fingers):

  q, qd        (N, 9)     robot joint positions / velocities
  jacp, jacr   (N, 3, 9)  mj_jacSite of gripper0_right_grip_site (world frame)
  M            (N, 9, 9)  robot block of mj_fullM (includes armature)
  bias         (N, 9)     qfrc_bias (gravity + Coriolis/centrifugal)
  rel_pos      (N, 3)     grip-site position in the robot0_right_center site frame
  rel_mat      (N, 3, 3)  grip-site orientation in the robot0_right_center site frame

The robot base in Lift is translated (-0.56, 0, 0.912) with identity
orientation, so J, M and qfrc_bias (world-frame quantities) are directly
comparable with mjx_ctrl's panda.xml at the origin; the pose is stored
relative to the base site.
"""

import argparse
import os

import mujoco
import numpy as np
import robosuite

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
DEFAULT_OUT = os.path.join(REPO, "tests", "fixtures", "panda_model_ref.npz")

ARM_JOINTS = tuple(f"robot0_joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("gripper0_right_finger_joint1", "gripper0_right_finger_joint2")
SITE = "gripper0_right_grip_site"
BASE_SITE = "robot0_right_center"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=DEFAULT_OUT)
    parser.add_argument("--n", type=int, default=24)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    env = robosuite.make(
        "Lift",
        robots="Panda",
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
    )
    env.reset()
    m = env.sim.model._model
    d = env.sim.data._data

    joints = ARM_JOINTS + FINGER_JOINTS
    jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joints]
    qadr = np.array([m.jnt_qposadr[j] for j in jid])
    vadr = np.array([m.jnt_dofadr[j] for j in jid])
    lo, hi = m.jnt_range[jid, 0], m.jnt_range[jid, 1]
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, SITE)
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, BASE_SITE)

    rng = np.random.default_rng(args.seed)
    n, nr = args.n, len(joints)
    out = {
        "q": np.zeros((n, nr)),
        "qd": np.zeros((n, nr)),
        "jacp": np.zeros((n, 3, nr)),
        "jacr": np.zeros((n, 3, nr)),
        "M": np.zeros((n, nr, nr)),
        "bias": np.zeros((n, nr)),
        "rel_pos": np.zeros((n, 3)),
        "rel_mat": np.zeros((n, 3, 3)),
    }
    jacp = np.zeros((3, m.nv))
    jacr = np.zeros((3, m.nv))
    full_m = np.zeros((m.nv, m.nv))
    for k in range(n):
        q = rng.uniform(lo, hi)
        qd = rng.uniform(-1.0, 1.0, nr)
        mujoco.mj_resetData(m, d)
        d.qpos[qadr] = q
        d.qvel[vadr] = qd
        mujoco.mj_forward(m, d)
        mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        mujoco.mj_fullM(m, full_m, d.qM)
        rb = d.site_xmat[bid].reshape(3, 3)
        out["q"][k] = q
        out["qd"][k] = qd
        out["jacp"][k] = jacp[:, vadr]
        out["jacr"][k] = jacr[:, vadr]
        out["M"][k] = full_m[np.ix_(vadr, vadr)]
        out["bias"][k] = d.qfrc_bias[vadr]
        out["rel_pos"][k] = rb.T @ (d.site_xpos[sid] - d.site_xpos[bid])
        out["rel_mat"][k] = rb.T @ d.site_xmat[sid].reshape(3, 3)

    meta = {
        "joints": np.array(joints),
        "site": np.array(SITE),
        "base_site": np.array(BASE_SITE),
        "robosuite_version": np.array(robosuite.__version__),
        "mujoco_version": np.array(mujoco.__version__),
        "seed": np.array(args.seed),
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    np.savez_compressed(args.out, **{k: v.astype(np.float64) for k, v in out.items()}, **meta)
    print(f"wrote {args.out} ({os.path.getsize(args.out)} bytes, {n} states)")


if __name__ == "__main__":
    main()
