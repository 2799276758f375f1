"""float32 accuracy of the controllers on this device, against float64 on the same device.

    python benchmarks/accuracy.py            # B = 256 random Panda states and actions

For each controller: max |Δτ| (N·m) and max |Δτ| / (1 + |τ|) of the float32 torques against the
float64 ones, with jax's default matmul precision and with ``jax.default_matmul_precision("highest")``.
On NVIDIA GPUs the default float32 matmul may use TF32 (10-bit mantissa); this shows what it costs.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import mjx  # noqa: E402

import mjx_ctrl  # noqa: E402
from mjx_ctrl import models, sim  # noqa: E402

NAMES = ["OSC_POSE", "OSC_POSITION", "JOINT_POSITION", "JOINT_VELOCITY", "IK_POSE"]


def torques(name, qpos, qvel, act, precision=None):
    mj = models.panda()
    arm, _ = models.panda_arms(mj)
    m = mjx.put_model(mj)
    d0 = mjx.make_data(m)
    ctrl = mjx_ctrl.make(name, arm)
    dt = d0.qpos.dtype

    def one(q, v, a):
        d = sim.prepare(m, d0.replace(qpos=q, qvel=v))
        s = ctrl.set_goal(ctrl.init(m, d), m, d, a[: ctrl.action_dim])
        return ctrl.torque(s, m, d)[0]

    f = jax.jit(jax.vmap(one))
    args = (jnp.asarray(qpos, dt), jnp.asarray(qvel, dt), jnp.asarray(act, dt))
    if precision is None:
        return np.asarray(f(*args), np.float64)
    with jax.default_matmul_precision(precision):
        return np.asarray(f(*args), np.float64)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--json", default=None, help="also write the rows here")
    args = p.parse_args()
    rng = np.random.default_rng(0)
    mj = models.panda()
    qpos = np.tile(mj.qpos0, (args.batch, 1))
    qpos[:, :7] = np.asarray(models.PANDA_INIT_QPOS) + rng.normal(0, 0.3, (args.batch, 7))
    qvel = np.zeros((args.batch, mj.nv))
    qvel[:, :7] = rng.normal(0, 0.3, (args.batch, 7))
    act = rng.uniform(-1, 1, (args.batch, 7))
    dev = jax.devices()[0]
    print(f"# float32 vs float64 torques on {getattr(dev, 'device_kind', dev.platform)}, jax {jax.__version__}, "
          f"B={args.batch}")
    rows = []
    for name in NAMES:
        jax.config.update("jax_enable_x64", True)
        ref = torques(name, qpos, qvel, act)
        jax.config.update("jax_enable_x64", False)
        row = {"controller": name, "tau_max": float(np.abs(ref).max())}
        for label, prec in (("default", None), ("highest", "highest")):
            tau = torques(name, qpos, qvel, act, prec)
            err = np.abs(tau - ref)
            row[f"{label}_abs"] = float(err.max())
            row[f"{label}_rel"] = float((err / (1 + np.abs(ref))).max())
        rows.append(row)
        print(f"{name:15s} |tau| max {row['tau_max']:8.2f} N·m   default: {row['default_abs']:.2e} N·m "
              f"(rel {row['default_rel']:.1e})   highest: {row['highest_abs']:.2e} N·m (rel {row['highest_rel']:.1e})",
              flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"device": str(getattr(dev, "device_kind", dev.platform)), "jax": jax.__version__,
                       "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
