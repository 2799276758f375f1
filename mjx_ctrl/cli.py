"""``mjx-ctrl``: the commands a user types.

``mjx-ctrl demo``: many Panda arms on the CPU (default 1024), OSC_POSE in a closed MJX loop with
robosuite's timing (goal on substep 0, torque every substep, 25 substeps of 2 ms per 20 Hz policy
step), each arm reaching its own random target pose. Prints the final errors and the throughput and
writes a PNG of the tracking.
"""

from __future__ import annotations

import argparse
import sys
import time


def _demo(args) -> int:
    import jax
    import jax.numpy as jnp
    import numpy as np
    from mujoco import mjx

    import mjx_ctrl
    from mjx_ctrl import models, rotations, sim

    if args.x64:
        jax.config.update("jax_enable_x64", True)
    B, steps = args.arms, args.steps
    mj = models.panda()
    arm = mjx_ctrl.Arm.from_model(mj, site=models.PANDA_SITE, joints=models.PANDA_ARM_JOINTS,
                                  base_site=models.PANDA_BASE_SITE)
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm))
    m = mjx.put_model(mj)
    n_sub = sim.substeps_per_policy_step(mj, 20.0)

    d0 = mjx.make_data(m)
    q_home = jnp.asarray(models.PANDA_INIT_QPOS, d0.qpos.dtype)
    d0 = sim.prepare(m, d0.replace(qpos=d0.qpos.at[:7].set(q_home).at[7:9].set(
        jnp.asarray(models.PANDA_GRIPPER_INIT_QPOS, d0.qpos.dtype))))
    home_pos = d0.site_xpos[arm.site_id]
    home_rot = d0.site_xmat[arm.site_id].reshape(3, 3)

    key = jax.random.PRNGKey(args.seed)
    k1, k2 = jax.random.split(key)
    target_pos = home_pos + jax.random.uniform(k1, (B, 3), minval=-0.15, maxval=0.15, dtype=d0.qpos.dtype)
    target_rot = jax.vmap(lambda v: rotations.axis_angle_to_mat(v) @ home_rot)(
        jax.random.uniform(k2, (B, 3), minval=-0.4, maxval=0.4, dtype=d0.qpos.dtype))

    def policy(d, tp, tr):
        """A proportional "teleoperator": base-frame deltas towards the target, in action units."""
        p, r = d.site_xpos[arm.site_id], d.site_xmat[arm.site_id].reshape(3, 3)
        o, ro = d.site_xpos[arm.base_site_id], d.site_xmat[arm.base_site_id].reshape(3, 3)
        dp = ro.T @ (tp - p) / 0.05
        dr = ro.T @ rotations.mat_to_axis_angle(tr @ r.T) / 0.5
        return jnp.clip(jnp.concatenate([dp, dr]), -1.0, 1.0)

    def errors(d, tp, tr):
        p, r = d.site_xpos[arm.site_id], d.site_xmat[arm.site_id].reshape(3, 3)
        return jnp.linalg.norm(tp - p), jnp.linalg.norm(rotations.mat_to_axis_angle(tr @ r.T))

    @jax.jit
    def reset():
        return jax.vmap(lambda _: sim.init(m, d0, stack))(jnp.arange(B))

    @jax.jit
    def step(d, states, tp, tr):
        a = jax.vmap(policy)(d, tp, tr)
        d, states = jax.vmap(lambda d, s, a: sim.policy_step(m, d, stack, s, a, n_sub))(d, states, a)
        return d, states, jax.vmap(errors)(d, tp, tr)

    print(f"mjx_ctrl demo: {B} Panda arms, OSC_POSE, {steps} policy steps x {n_sub} substeps of "
          f"{mj.opt.timestep * 1e3:.0f} ms, {jax.devices()[0].platform}, {d0.qpos.dtype}")
    t0 = time.time()
    d, states = reset()
    d, states, _ = step(d, states, target_pos, target_rot)  # compiles; the timed run starts from reset
    jax.block_until_ready(d.qpos)
    t_compile = time.time() - t0
    d, states = reset()
    jax.block_until_ready(d.qpos)
    t0 = time.time()
    pos_err, ori_err = [], []
    for _ in range(steps):
        d, states, (pe, oe) = step(d, states, target_pos, target_rot)
        pos_err.append(pe)
        ori_err.append(oe)
    jax.block_until_ready(d.qpos)
    wall = time.time() - t0
    pos_err, ori_err = np.stack(pos_err), np.stack(ori_err)
    finite = bool(np.all(np.isfinite(np.asarray(d.qpos))))
    substeps = B * steps * n_sub
    print(f"compile {t_compile:.1f} s (first policy step included), run {wall:.2f} s")
    print(f"final position error: median {np.median(pos_err[-1]) * 1e3:.2f} mm, "
          f"95% {np.percentile(pos_err[-1], 95) * 1e3:.2f} mm, max {pos_err[-1].max() * 1e3:.2f} mm")
    print(f"final orientation error: median {np.degrees(np.median(ori_err[-1])):.3f} deg, "
          f"95% {np.degrees(np.percentile(ori_err[-1], 95)):.3f} deg, max {np.degrees(ori_err[-1].max()):.3f} deg")
    print(f"throughput: {substeps / wall:,.0f} substeps/s ({B * steps / wall:,.0f} policy steps/s), all finite: {finite}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        t = (np.arange(steps) + 1) / 20.0
        fig, axs = plt.subplots(1, 2, figsize=(10, 3.8))
        for ax, e, scale, label in ((axs[0], pos_err, 1e3, "position error [mm]"),
                                    (axs[1], np.degrees(ori_err), 1.0, "orientation error [deg]")):
            e = e * scale
            ax.fill_between(t, np.percentile(e, 5, 1), np.percentile(e, 95, 1), alpha=0.3, label="5-95%")
            ax.plot(t, np.median(e, 1), lw=2, label="median")
            for i in range(min(8, B)):
                ax.plot(t, e[:, i], lw=0.6, alpha=0.6)
            ax.set_yscale("log")
            ax.set_xlabel("time [s]")
            ax.set_ylabel(label)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend()
        fig.suptitle(f"{B} Panda arms, OSC_POSE (robosuite defaults), MJX closed loop")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"wrote {args.plot}")
    return 0 if finite else 1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="mjx-ctrl", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    demo = sub.add_parser("demo", help="many Panda arms reaching random targets with OSC_POSE")
    demo.add_argument("--arms", type=int, default=1024)
    demo.add_argument("--steps", type=int, default=40, help="policy steps (20 Hz)")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--x64", action="store_true", help="float64 (default float32)")
    demo.add_argument("--plot", default="demo_tracking.png", help="PNG path ('' to skip)")
    args = p.parse_args(argv)
    if args.cmd == "demo":
        return _demo(args)
    return 2


if __name__ == "__main__":
    sys.exit(main())
