"""``mjx-ctrl``: the commands a user types.

``mjx-ctrl train reach|pick_cube|press``: Brax PPO on a controller-action task (mjx_ctrl.train): progress
lines with the periodic eval's return and success rate, then saved params, a reward-curve PNG and, where
MuJoCo can render, a rollout GIF in ``--out``. ``mjx-ctrl evaluate DIR``: success rate and return of a
saved run.

``mjx-ctrl demo``: many Panda arms on the CPU (default 1024), OSC_POSE in a closed MJX loop with
robosuite's timing (goal on substep 0, torque every substep, 25 substeps of 2 ms per 20 Hz policy
step), each arm reaching its own random target pose. Prints the final errors and the throughput and
writes a PNG of the tracking.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from mjx_ctrl import gc_thresholds


def _demo(args) -> int:
    _compile_cache(args)
    import jax
    import jax.numpy as jnp
    import numpy as np
    from mujoco import mjx

    import mjx_ctrl
    from mjx_ctrl import models, progress, rotations, sharding, sim
    from mjx_ctrl.envs import robots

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
    q_home = robots.home_qpos(mj, robots.PANDA)
    d0 = d0.replace(qpos=jnp.asarray(q_home, d0.qpos.dtype))  # sim.init prepares it
    # the home pose from MuJoCo's kinematics: no MJX program to compile for it
    home_pos, home_rot = (jnp.asarray(x, d0.qpos.dtype) for x in robots.site_pose_at(mj, q_home, models.PANDA_SITE))

    key = jax.random.PRNGKey(args.seed)
    k1, k2 = jax.random.split(key)
    target_pos = home_pos + jax.random.uniform(k1, (B, 3), minval=-0.15, maxval=0.15, dtype=d0.qpos.dtype)
    target_rot = jax.vmap(lambda v: rotations.axis_angle_to_mat(v) @ home_rot)(
        jax.random.uniform(k2, (B, 3), minval=-0.4, maxval=0.4, dtype=d0.qpos.dtype))

    def policy(d, tp, tr):
        """A proportional "teleoperator": base-frame deltas towards the target, in action units."""
        p, r = d.site_xpos[arm.site_id], d.site_xmat[arm.site_id].reshape(3, 3)
        ro = d.site_xmat[arm.base_site_id].reshape(3, 3)
        dp = ro.T @ (tp - p) / 0.05
        dr = ro.T @ rotations.mat_to_axis_angle(tr @ r.T) / 0.5
        return jnp.clip(jnp.concatenate([dp, dr]), -1.0, 1.0)

    def errors(d, tp, tr):
        p, r = d.site_xpos[arm.site_id], d.site_xmat[arm.site_id].reshape(3, 3)
        return jnp.linalg.norm(tp - p), jnp.linalg.norm(rotations.mat_to_axis_angle(tr @ r.T))

    def world_step(d, s, tp, tr):
        d, s = sim.policy_step(m, d, stack, s, policy(d, tp, tr), n_sub)
        return d, s, errors(d, tp, tr)

    # the arms split over the local devices, each device stepping its own B / n (one device: a jitted vmap)
    if args.devices is not None and not 1 <= args.devices <= jax.local_device_count():
        print(f"--devices: {args.devices} requested, {jax.local_device_count()} local device(s)", file=sys.stderr)
        return 2
    msh = sharding.mesh(jax.local_devices()[: args.devices] if args.devices else None)
    target_pos, target_rot = sharding.shard((target_pos, target_rot), msh, field="arms")
    init_all = sharding.batched(jax.vmap(lambda _: sim.init(m, d0, stack)), msh, field="arms")
    step = sharding.batched(jax.vmap(world_step), msh, field="arms")

    def reset():
        return init_all(jnp.arange(B))

    print(f"mjx_ctrl demo: {B} Panda arms, OSC_POSE, {steps} policy steps x {n_sub} substeps of "
          f"{mj.opt.timestep * 1e3:.0f} ms, {sharding.size(msh)} {jax.devices()[0].platform} device(s), "
          f"{d0.qpos.dtype}")
    t0 = time.time()
    with progress.Status("compiling the reset and one policy step (XLA, first call)"):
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


_FAST_COMPILE_FLAG = "--xla_llvm_disable_expensive_passes=true"
_FAST_COMPILE_PASSES = ("simplify-while-loops",)


def _fast_compile() -> None:
    """Cheaper XLA compiles of nested scans; must run before jax's first computation.

    Disables XLA's ``simplify-while-loops`` pass, which re-simplifies the whole module several times over on a
    scan of scans (a rollout of 4 policy steps, 1024 Panda arms, jax 0.6.2, 2-core CPU: compile 174 -> 46 s,
    run ~5 % slower; one policy step alone gains nothing), and LLVM's expensive passes.
    """
    import os

    from mjx_ctrl import _xla_cpu

    flags = _xla_cpu.disable_passes(os.environ.get("XLA_FLAGS", ""), *_FAST_COMPILE_PASSES)
    if "xla_llvm_disable_expensive_passes" not in flags:
        flags = flags + " " + _FAST_COMPILE_FLAG
    os.environ["XLA_FLAGS"] = flags.strip()


_GPU_GEMM_FLAG = "--xla_gpu_enable_triton_gemm=false"


def _gpu_compile(args) -> None:
    """XLA:GPU's matmuls on cuBLAS rather than Triton-generated kernels, unless ``--triton-gemm`` or
    ``XLA_FLAGS`` sets ``xla_gpu_enable_triton_gemm``; must run before jax's first computation. XLA:CPU
    ignores the flag. train and evaluate set it alike, so evaluate finds train's cached programs.

    Triton's gemm fusions are autotuned when a program compiles, the PPO learner's most of all: one H100,
    jax 0.11.2, Reach on Warp, 4,096 envs from its own reset states, jax's cache off: the first PPO update
    12.0-14.0 s after the training line instead of 19.7-21.9 s, the same 158-160k env steps/s while
    training (``benchmarks/results/train_reach_gpu_flags_h100_1224/``).
    """
    flags = os.environ.get("XLA_FLAGS", "")
    if not args.triton_gemm and "xla_gpu_enable_triton_gemm" not in flags:
        os.environ["XLA_FLAGS"] = (flags + " " + _GPU_GEMM_FLAG).strip()


def _compile_cache(args) -> None:
    """JAX's persistent compilation cache (``mjx_ctrl.enable_compilation_cache``) unless ``--no-cache``: a
    repeated run, or ``evaluate`` after ``train`` with the same settings, loads its compiled programs."""
    if not args.no_cache:
        import mjx_ctrl

        mjx_ctrl.enable_compilation_cache(args.cache_dir)


def _env_overrides(args):
    kw = {}
    if args.substeps:
        kw["substeps"] = args.substeps
    if args.reward is not None:
        kw["reward"] = args.reward
    if getattr(args, "box_box", None) is not None:
        kw["box_box"] = args.box_box
    return kw or None


def _default_impl(args):
    """``--impl`` when not given: MJX-Warp for a new run where jax's default backend is a GPU and the
    ``[warp]`` extra is installed, unless ``--randomize`` or ``--x64`` (MJX-JAX only); otherwise None (the
    preset's, MJX-JAX). A resumed run keeps its own. One H200 host, jax 0.11.2, Reach, 4,096 envs from its
    own reset states, jax's cache cold: the first PPO update 10.6-12.7 s after the training line on Warp,
    69.0 s on MJX-JAX, whose physics XLA:GPU compiles
    (``benchmarks/results/train_reach_gpu_race_h200_1224/reorder_only``)."""
    if args.impl is not None or args.resume or args.randomize or args.x64:
        return args.impl
    from mjx_ctrl import mjwarp

    if not mjwarp.installed():
        return None
    import jax

    return "warp" if jax.default_backend() == "gpu" else None


def _train_config(args, train):
    """The run config of ``mjx-ctrl train`` (None after printing why the arguments do not fit)."""
    name = args.preset or args.task
    env_overrides = _env_overrides(args)
    if args.resume:  # the previous run's env settings, unless given again here
        prev = train.read_config(args.resume)
        if prev.get("task") != args.task:
            print(f"--resume: {args.resume} is a {prev.get('task')} run, not {args.task}", file=sys.stderr)
            return None
        name = args.preset or prev.get("preset", name)
        given = {k: v for k, v in (("controller", args.controller), ("impedance", args.impedance),
                                   ("robot", args.robot)) if v is not None}
        env_overrides = {**prev["env"], **given, **(env_overrides or {})}  # a difference: train names it
    if args.reward is not None and args.task != "pick_cube":
        print("--reward: only the pick_cube task has a reward choice", file=sys.stderr)
        return None
    cfg = train.build_config(
        name, controller=args.controller, impedance=args.impedance, robot=args.robot, num_envs=args.num_envs,
        num_timesteps=args.timesteps, num_evals=args.num_evals, seed=args.seed, randomize=args.randomize,
        env_overrides=env_overrides, devices=args.devices, impl=_default_impl(args),
    )
    if cfg["task"] != args.task:
        print(f"preset {name!r} is a {cfg['task']} preset, not {args.task}", file=sys.stderr)
        return None
    if args.resume:
        train.check_resume(args.resume, cfg)
    return cfg


def _no_mathdx_without_precompile(args, cmd: str) -> bool:
    if args.warp_no_mathdx and args.no_warp_precompile:
        print(f"mjx-ctrl {cmd}: --warp-no-mathdx needs the precompile (drop --no-warp-precompile): it changes "
              "the modules the precompile records", file=sys.stderr)
        return True
    return False


def _train(args) -> int:
    if _no_mathdx_without_precompile(args, "train"):
        return 2
    if args.fast_compile:
        _fast_compile()
    _gpu_compile(args)
    _compile_cache(args)
    if args.x64:
        import jax

        jax.config.update("jax_enable_x64", True)
    from mjx_ctrl import train

    try:  # settings that do not fit: one line naming the field, no traceback
        cfg = _train_config(args, train)
    except ValueError as e:
        print(f"mjx-ctrl train: {e}", file=sys.stderr)
        return 2
    if cfg is None:
        return 2
    from mjx_ctrl.training import ppo

    try:
        ppo.uses_jit_trainer(cfg, args.trainer)
    except ValueError as e:
        print(f"mjx-ctrl train: --{e}", file=sys.stderr)
        return 2
    limit = args.time_limit * 60.0 if args.time_limit else None
    result = train.train(cfg["preset"], args.out, config=cfg, video=not args.no_video, time_limit_s=limit,
                         resume=args.resume, overlap_compile=not args.serial_compile, trainer=args.trainer,
                         warp_precompile=not args.no_warp_precompile, warp_no_mathdx=args.warp_no_mathdx)
    final = result.history[-1] if result.history else {}
    print(f"done in {result.train_time:.1f} s: return {final.get('eval/episode_reward', float('nan')):.3f}, "
          f"success rate {final.get('eval/episode_solved', float('nan')):.1%}; saved to {args.out}")
    for k, v in sorted(result.files.items()):
        print(f"  {k}: {v}")
    return 0


def _evaluate(args) -> int:
    if _no_mathdx_without_precompile(args, "evaluate"):
        return 2
    if args.fast_compile:
        _fast_compile()
    _gpu_compile(args)
    _compile_cache(args)
    import json

    from mjx_ctrl import progress, train

    with progress.Status(f"evaluating {args.dir}: compiling and running {args.episodes or 'the preset'} episodes"):
        stats = train.evaluate(args.dir, num_episodes=args.episodes, seed=args.seed,
                               deterministic=not args.stochastic, devices=args.devices,
                               warp_precompile=not args.no_warp_precompile,
                               warp_no_mathdx=args.warp_no_mathdx)
    print(f"{args.dir}: success rate {stats['success_rate']:.1%} (at the last step {stats['final_success_rate']:.1%}),"
          f" return {stats['return_mean']:.3f} ± {stats['return_std']:.3f} over {stats['episodes']} episodes")
    if args.json:
        print(json.dumps(stats))
    if args.video:
        env, cfg, params, make_policy = train.load_run(args.dir)
        path, note = train.render_rollout(env, make_policy, params, cfg["episode_length"],
                                          os.path.join(args.dir, "rollout.gif"), seed=args.seed)
        print(note)
    return 0


def _gpu_args(p) -> None:
    p.add_argument("--triton-gemm", action="store_true",
                   help="GPU: keep XLA's Triton matmul kernels (autotuned at compile time; default: cuBLAS's, "
                        "shorter compiles at the same training speed)")
    p.add_argument("--warp-no-mathdx", nargs="+", default=(), metavar="GROUP", choices=("mass_matrix", "newton"),
                   help="MJX-Warp on a GPU: build these groups of MuJoCo Warp's kernels without libmathdx, a "
                        "shorter compile where Warp's cache lacks them, slower steps (mass_matrix: ~6 s and "
                        "1.5%%; newton: ~3 s and 6.7%%; mjx_ctrl.mjwarp_precompile.NO_MATHDX_MODULES)")


def _cache_args(p) -> None:
    p.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="persistent compilation cache (default $MJX_CTRL_CACHE_DIR or ~/.cache/mjx_ctrl/xla); "
                        "evaluate reuses train's compiled eval when --episodes equals the preset's eval batch")
    p.add_argument("--no-cache", action="store_true", help="no persistent compilation cache")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mjx-ctrl", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    demo = sub.add_parser("demo", help="many Panda arms reaching random targets with OSC_POSE")
    demo.add_argument("--arms", type=int, default=1024)
    demo.add_argument("--steps", type=int, default=60, help="policy steps (20 Hz)")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--x64", action="store_true", help="float64 (default float32)")
    demo.add_argument("--devices", type=int, default=None, metavar="N",
                      help="split the arms over the first N local devices (default: all)")
    demo.add_argument("--plot", default="demo_tracking.png", help="PNG path ('' to skip)")
    _cache_args(demo)

    tr = sub.add_parser("train", help="Brax PPO on a controller-action task; saves params, curve, video")
    tr.add_argument("task", choices=("reach", "pick_cube", "press"))
    tr.add_argument("--preset", default=None, help="preset name (default: the task's; e.g. reach_tiny)")
    tr.add_argument("--controller", default=None, help="arm controller (default OSC_POSE)")
    tr.add_argument("--impedance", default=None, choices=("fixed", "variable", "variable_kp"))
    tr.add_argument("--robot", default=None, choices=("panda", "ur5e"), help="reach only")
    tr.add_argument("--num-envs", type=int, default=None)
    tr.add_argument("--timesteps", type=int, default=None, help="env steps")
    tr.add_argument("--num-evals", type=int, default=None)
    tr.add_argument("--substeps", type=int, default=None, help="physics substeps per env step")
    tr.add_argument("--reward", default=None, choices=("robosuite", "dense"),
                    help="pick_cube only: robosuite's staged Lift reward (default) or with a lifting stage")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--devices", type=int, default=None, metavar="N",
                    help="train on the first N local devices (default: all; num_envs must be a multiple of N)")
    tr.add_argument("--randomize", action="store_true", help="domain randomization (masses, damping, kp)")
    tr.add_argument("--impl", default=None, choices=("jax", "warp"),
                    help="physics backend: MJX-JAX or MJX-Warp (NVIDIA GPUs; pip install 'mjx_ctrl[warp]'); "
                         "default Warp on a GPU with the warp extra (not with --randomize or --x64), else JAX")
    tr.add_argument("--out", required=True, help="run directory")
    tr.add_argument("--resume", default=None, metavar="DIR",
                    help="continue from a saved run's params (its env settings; --timesteps counts new steps)")
    tr.add_argument("--no-video", action="store_true")
    tr.add_argument("--time-limit", type=float, default=None, metavar="MIN",
                    help="stop at the first eval after MIN minutes and keep that policy")
    tr.add_argument("--x64", action="store_true")
    tr.add_argument("--serial-compile", action="store_true",
                    help="compile the evaluation before the PPO training step instead of beside it (the step-0 "
                         "eval then runs before the first training chunk)")
    tr.add_argument("--no-warp-precompile", action="store_true",
                    help="MJX-Warp: let Warp compile its kernels one module after the other in the first step, "
                         "instead of all at once in parallel threads before it (mjx_ctrl.mjwarp_precompile)")
    tr.add_argument("--box-box", default=None, choices=("primitive", "ccd"),
                    help="MJX-Warp: box-box contacts by MuJoCo C's algorithm (primitive, the default) or by "
                         "MuJoCo Warp's convex collider (ccd; its kernel compiles ~40 s on a GPU's first run)")
    tr.add_argument("--trainer", default="auto", choices=("auto", "jit", "brax"),
                    help="Brax's PPO as this package's jitted programs on one device (jit: shorter compiles) "
                         "or brax's ppo.train (several devices, --randomize); auto (default): jit where it runs")
    tr.add_argument("--fast-compile", action="store_true",
                    help="faster compiles of the training program's nested scans, ~5%% slower steps: disables "
                         "XLA's simplify-while-loops pass and LLVM's expensive passes (a 4-policy-step rollout "
                         "of 1024 Panda arms on a 2-core CPU: compile 174 -> 46 s)")
    _gpu_args(tr)
    _cache_args(tr)
    ev = sub.add_parser("evaluate", help="success rate and return of a saved run")
    ev.add_argument("dir")
    ev.add_argument("--episodes", type=int, default=128)
    ev.add_argument("--seed", type=int, default=1)
    ev.add_argument("--devices", type=int, default=None, metavar="N",
                    help="split the episodes over the first N local devices (default: all)")
    ev.add_argument("--stochastic", action="store_true", help="sample actions (default: the mean action)")
    ev.add_argument("--json", action="store_true", help="also print the numbers as JSON")
    ev.add_argument("--video", action="store_true", help="also render one episode to DIR/rollout.gif")
    ev.add_argument("--fast-compile", action="store_true")
    ev.add_argument("--no-warp-precompile", action="store_true",
                    help="MJX-Warp: let Warp compile its kernels one module after the other in the first step, "
                         "instead of in parallel threads beside XLA's compile of the evaluation")
    _gpu_args(ev)
    _cache_args(ev)
    return p


def main(argv=None) -> int:
    gc_thresholds.raise_thresholds()  # shorter traces (mjx_ctrl.gc_thresholds)
    args = _parser().parse_args(argv)
    if args.cmd == "demo":
        return _demo(args)
    if args.cmd == "train":
        return _train(args)
    if args.cmd == "evaluate":
        return _evaluate(args)
    return 2


if __name__ == "__main__":
    sys.exit(main())
