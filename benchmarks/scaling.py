"""Multi-device scaling: env steps/s of sharded controlled rollouts and of Brax PPO per device count.

    python benchmarks/scaling.py                              # every local GPU: 1, 2, 4, ..., N devices
    python benchmarks/scaling.py --devices 1 2 3 4 --skip ppo # rollouts only, these device counts
    python benchmarks/scaling.py --tiny --host-devices 4      # CPU smoke run on 4 forced host devices
    XLA_FLAGS=--xla_force_host_platform_device_count=4 python benchmarks/scaling.py --tiny   # the same

Sections, each run on the first n of ``jax.local_devices()`` for every n in ``--devices``:

* **rollout**: :func:`mjx_ctrl.sharding.rollout` of ``--steps`` policy steps (Panda, OSC_POSE, ``--substeps``
  controlled substeps each; ``--scene cube``: Panda + gripper + cube, OSC_POSE + GRIP) over
  ``B = n * --batch-per-device`` worlds split across the n devices (weak scaling: the same work per
  device). env steps/s = policy steps/s = ``B * steps / time``, median of ``--repeats`` timed calls after
  a first (compiling) call.
* **ppo**: :func:`mjx_ctrl.train.train` of each ``--ppo-presets`` preset with ``devices=n``,
  ``num_envs = n * --envs-per-device``, ``batch_size = n *`` the preset's (each device the same share),
  ``num_evals=3`` (two training epochs). env steps/s = Brax's ``training/sps`` of the *second* epoch (the
  first one compiles).

Scaling efficiency = steps/s at n / (n * steps/s at 1 device); 1.0 is perfect. Results go to ``--out``
(default ``benchmarks/results``) as ``<tag>.json`` (every row, saved as it comes) and ``<tag>.md``;
the tag defaults to ``scaling_<platform><N>``.

On CPU, ``--xla_force_host_platform_device_count`` splits one host into N "devices" that share its
cores: the script runs there (``--tiny`` sizes, a few minutes on 2 cores, compilation dominating) to
check the code path, but its numbers say nothing about multi-GPU scaling. GPU figures come from running
this script on a multi-GPU machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
FAST_COMPILE_FLAGS = ("--xla_llvm_disable_expensive_passes=true", "--xla_backend_optimization_level=0",
                      "--xla_disable_hlo_passes=simplify-while-loops")


def _add_xla_flags(*flags: str) -> None:
    """Appends to XLA_FLAGS (before jax starts) the flags whose name is not there yet."""
    cur = os.environ.get("XLA_FLAGS", "")
    for f in flags:
        if f.split("=")[0] not in cur:
            cur = (cur + " " + f).strip()
    os.environ["XLA_FLAGS"] = cur


def _device_info(n_local: int):
    import jax

    d = jax.local_devices()[0]
    kind = getattr(d, "device_kind", d.platform)
    if d.platform == "cpu":
        kind = f"{platform.processor() or platform.machine()} CPU, {os.cpu_count()} cores, {n_local} host devices"
    return {"platform": d.platform, "device": kind, "local_devices": n_local, "jax": jax.__version__}


def _rollout_setup(scene: str):
    import mjx_ctrl
    from mjx_ctrl import models, sim

    mj = models.panda() if scene == "arm" else models.panda_cube()
    arm, grip = models.panda_arms(mj)
    ctrls = [mjx_ctrl.make("OSC_POSE", arm)]
    if scene == "cube":
        ctrls.append(mjx_ctrl.make("GRIP", grip))
    return mj, sim.Stack.of(*ctrls)


def bench_rollout(counts, args, log, save, rows):
    import jax
    import jax.numpy as jnp
    import numpy as np
    from mujoco import mjx

    from mjx_ctrl import models, sharding, sim

    mj, stack = _rollout_setup(args.scene)
    m = mjx.put_model(mj)
    d0 = mjx.make_data(m)
    q_home = d0.qpos.at[:7].set(jnp.asarray(models.PANDA_INIT_QPOS, d0.qpos.dtype))
    for n in counts:
        devices = jax.local_devices()[:n]
        msh = sharding.mesh(devices)
        B = n * args.batch_per_device
        k_q, k_a = jax.random.split(jax.random.PRNGKey(n))
        qpos = q_home + 0.1 * jax.random.normal(k_q, (B, q_home.shape[0]), q_home.dtype).at[:, 7:].set(0.0)
        actions = jax.random.uniform(k_a, (B, args.steps, stack.action_dim), q_home.dtype, -0.5, 0.5)
        init = sharding.batched(jax.vmap(lambda q: sim.init(m, d0.replace(qpos=q), stack)), msh)
        d, states = init(qpos)
        actions = sharding.shard(actions, msh)
        run = sharding.rollout(m, stack, msh, substeps=args.substeps)
        t = time.perf_counter()
        out = run(d, states, actions)
        jax.block_until_ready(out)
        first = time.perf_counter() - t
        times = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            out = run(d, states, actions)
            jax.block_until_ready(out)
            times.append(time.perf_counter() - t)
        dt = statistics.median(times)
        finite = bool(np.all(np.isfinite(np.asarray(out[0].qpos))))
        row = {"section": "rollout", "devices": n, "scene": args.scene, "batch": B,
               "batch_per_device": args.batch_per_device,
               "policy_steps": args.steps, "substeps": args.substeps, "first_call_s": first, "seconds": dt,
               "times": times, "env_steps_per_s": B * args.steps / dt,
               "substeps_per_s": B * args.steps * args.substeps / dt, "finite": finite,
               "output_devices": len(out[0].qpos.sharding.device_set)}
        rows.append(row)
        save()
        log(f"rollout  devices {n:2d}  B {B:7d}  {row['env_steps_per_s']:12,.0f} env steps/s "
            f"({row['substeps_per_s']:,.0f} substeps/s)  first call {first:6.1f} s  finite {finite}")


def bench_ppo(counts, args, log, save, rows):
    from mjx_ctrl import train

    for preset in args.ppo_presets:
        base = train.preset(preset)["ppo"]
        for n in counts:
            num_envs = n * args.envs_per_device
            bs = n * (args.batch_per_device_ppo or base["batch_size"])
            ppo = {"batch_size": bs, "num_eval_envs": n * args.eval_envs_per_device}
            if args.num_minibatches:
                ppo["num_minibatches"] = args.num_minibatches
            env_over = {"substeps": args.ppo_substeps} if args.ppo_substeps else None
            cfg = train.build_config(preset, num_envs=num_envs, num_timesteps=n * args.ppo_steps_per_device,
                                     num_evals=3, devices=n, env_overrides=env_over, ppo_overrides=ppo)
            if args.episode_length:
                cfg["episode_length"] = args.episode_length
            t = time.perf_counter()
            res = train.train(config=cfg, progress=None, video=False)
            wall = time.perf_counter() - t
            hist = [h for h in res.history if "training/sps" in h]
            sps = hist[-1]["training/sps"] if hist else float("nan")
            row = {"section": "ppo", "preset": preset, "devices": n, "devices_used": res.devices, "num_envs": num_envs,
                   "batch_size": cfg["ppo"]["batch_size"], "num_minibatches": cfg["ppo"]["num_minibatches"],
                   "num_timesteps": cfg["ppo"]["num_timesteps"], "env_steps_per_s": sps,
                   "first_epoch_env_steps_per_s": hist[0]["training/sps"] if hist else float("nan"),
                   "wall_s": wall, "final_return": res.history[-1].get("eval/episode_reward")}
            rows.append(row)
            save()
            log(f"ppo {preset:10s} devices {n:2d}  envs {num_envs:6d}  {sps:12,.0f} env steps/s "
                f"(first epoch, compiling: {row['first_epoch_env_steps_per_s']:,.0f})  wall {wall:6.1f} s")


def efficiency(rows):
    """Adds ``efficiency`` = steps/s at n / (n * steps/s at 1) to every row that has a 1-device row."""
    base = {}
    for r in rows:
        if r["devices"] == 1:
            base[(r["section"], r.get("preset"))] = r["env_steps_per_s"]
    for r in rows:
        b = base.get((r["section"], r.get("preset")))
        r["efficiency"] = r["env_steps_per_s"] / (r["devices"] * b) if b else None
    return rows


def markdown(result) -> str:
    dev = result["device"]
    lines = [f"Device: {dev['device']} ({dev['platform']}), {dev['local_devices']} local devices, jax {dev['jax']}; "
             f"{result['date']}", ""]
    if dev["platform"] == "cpu":
        lines += ["CPU host devices share the same cores: these numbers check the code path, they do not measure "
                  "multi-device scaling.", ""]

    def eff(r):
        return "" if r.get("efficiency") is None else f"{r['efficiency']:.2f}"

    roll = [r for r in result["rows"] if r["section"] == "rollout"]
    if roll:
        a = result["args"]
        lines += [f"Sharded rollouts ({a['scene']}, OSC_POSE, {a['steps']} policy steps x {a['substeps']} substeps, "
                  f"{a['batch_per_device']} worlds per device):", "",
                  "| devices | worlds | env steps/s | substeps/s | efficiency | first call (compile) s |",
                  "|---:|---:|---:|---:|---:|---:|"]
        lines += [f"| {r['devices']} | {r['batch']} | {r['env_steps_per_s']:,.0f} | {r['substeps_per_s']:,.0f} | "
                  f"{eff(r)} | {r['first_call_s']:.1f} |" for r in roll]
        lines.append("")
    ppo = [r for r in result["rows"] if r["section"] == "ppo"]
    if ppo:
        lines += ["Brax PPO (training/sps of the second epoch):", "",
                  "| preset | devices | envs | batch | env steps/s | efficiency | wall s |",
                  "|---|---:|---:|---:|---:|---:|---:|"]
        lines += [f"| {r['preset']} | {r['devices']} | {r['num_envs']} | {r['batch_size']} | "
                  f"{r['env_steps_per_s']:,.0f} | {eff(r)} | {r['wall_s']:.1f} |" for r in ppo]
        lines.append("")
    return "\n".join(lines)


def _counts(requested, n_local):
    if requested:
        bad = [n for n in requested if not 1 <= n <= n_local]
        if bad:
            raise SystemExit(f"--devices: {bad} not in 1..{n_local} (the local device count)")
        return sorted(set(requested))
    counts, n = [], 1
    while n < n_local:
        counts.append(n)
        n *= 2
    return counts + [n_local]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--devices", type=int, nargs="+", default=None, help="device counts (default 1, 2, 4, ..., N)")
    p.add_argument("--tiny", action="store_true", help="CPU-sized defaults for every size below, fast-compile flags")
    p.add_argument("--host-devices", type=int, default=None, metavar="N",
                   help="CPU: force N host devices (--xla_force_host_platform_device_count, set before jax starts)")
    p.add_argument("--fast-compile", action="store_true", help=f"XLA flags {' '.join(FAST_COMPILE_FLAGS)} "
                   "(faster compiles, slower programs; implied by --tiny)")
    p.add_argument("--skip", nargs="*", default=[], choices=["rollout", "ppo"])
    p.add_argument("--scene", default="arm", choices=["arm", "cube"])
    p.add_argument("--batch-per-device", type=int, default=None,
                   help="rollout worlds per device (default 4096; tiny 2)")
    p.add_argument("--steps", type=int, default=None, help="rollout policy steps (default 20; tiny 2)")
    p.add_argument("--substeps", type=int, default=None, help="rollout substeps per policy step (default 25; tiny 2)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--ppo-presets", nargs="+", default=None, help="default reach (tiny: reach_tiny)")
    p.add_argument("--envs-per-device", type=int, default=None, help="PPO envs per device (default 1024; tiny 4)")
    p.add_argument("--batch-per-device-ppo", type=int, default=None,
                   help="PPO batch_size per device (default: the preset's batch_size; tiny 4)")
    p.add_argument("--num-minibatches", type=int, default=None, help="default: the preset's (tiny 2)")
    p.add_argument("--ppo-steps-per-device", type=int, default=None,
                   help="PPO env steps per device, two epochs (default 1,048,576; tiny 640)")
    p.add_argument("--ppo-substeps", type=int, default=None, help="env substeps (default: the preset's; tiny 2)")
    p.add_argument("--episode-length", type=int, default=None, help="default: the preset's (tiny 20)")
    p.add_argument("--eval-envs-per-device", type=int, default=None, help="default 64 (tiny 4)")
    p.add_argument("--out", default=os.path.join(HERE, "results"))
    p.add_argument("--tag", default=None, help="file name stem (default scaling_<platform><N>)")
    args = p.parse_args(argv)
    tiny = args.tiny
    defaults = {"batch_per_device": (4096, 2), "steps": (20, 2), "substeps": (25, 2),
                "ppo_presets": (["reach"], ["reach_tiny"]),
                "envs_per_device": (1024, 4), "batch_per_device_ppo": (None, 4), "num_minibatches": (None, 2),
                "ppo_steps_per_device": (1_048_576, 640), "ppo_substeps": (None, 2), "episode_length": (None, 20),
                "eval_envs_per_device": (64, 4)}
    for k, (full, small) in defaults.items():
        if getattr(args, k) is None:
            setattr(args, k, small if tiny else full)
    if args.host_devices:
        _add_xla_flags(f"--xla_force_host_platform_device_count={args.host_devices}")
    if tiny or args.fast_compile:
        _add_xla_flags(*FAST_COMPILE_FLAGS)
    sys.path.insert(0, REPO)
    import mjx_ctrl  # noqa: F401  (XLA:CPU flag before jax starts)
    import jax

    n_local = jax.local_device_count()
    counts = _counts(args.devices, n_local)
    result = {"device": _device_info(n_local), "date": time.strftime("%Y-%m-%d %H:%M"), "counts": counts,
              "args": {k: v for k, v in vars(args).items() if k != "out"},
              "xla_flags": os.environ.get("XLA_FLAGS", ""), "rows": []}
    tag = args.tag or f"scaling_{result['device']['platform']}{n_local}"
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, tag)

    def save():
        efficiency(result["rows"])
        with open(path + ".json", "w") as f:
            json.dump(result, f, indent=1)
        with open(path + ".md", "w") as f:
            f.write(markdown(result))

    def log(msg):
        print(msg, flush=True)

    log(f"# scaling on {result['device']['device']} ({result['device']['platform']}): device counts {counts}")
    if "rollout" not in args.skip:
        bench_rollout(counts, args, log, save, result["rows"])
    if "ppo" not in args.skip:
        bench_ppo(counts, args, log, save, result["rows"])
    save()
    print(markdown(result))
    log(f"wrote {path}.json, {path}.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
