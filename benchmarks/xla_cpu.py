"""XLA:CPU regression check: one controlled substep (OSC_POSE on the Panda, MJX) at several batch sizes.

Run it under each jax you want to compare; it prints one JSON line per batch size:

    python benchmarks/xla_cpu.py --batch 256 1024 4096 --timeout 200

mjx_ctrl appends --xla_cpu_use_fusion_emitters=false to XLA_FLAGS on jax >= 0.7 unless
MJX_CTRL_KEEP_XLA_FLAGS=1 (then jax's default flags are measured).
"""

import argparse
import json
import os
import signal
import time


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--batch", type=int, nargs="+", default=[256, 1024, 4096])
    p.add_argument("--iters", type=int, default=20)
    p.add_argument("--timeout", type=float, default=200.0, help="seconds per batch size (compile + run)")
    args = p.parse_args()

    import mjx_ctrl  # sets the flag (or not) before jax starts
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from mjx_ctrl import models, sim

    mj = models.panda()
    arm = mjx_ctrl.Arm.from_model(mj, site=models.PANDA_SITE, joints=models.PANDA_ARM_JOINTS,
                                  base_site=models.PANDA_BASE_SITE)
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm))
    m = mjx.put_model(mj)
    d0 = mjx.make_data(m)
    d0 = d0.replace(qpos=d0.qpos.at[:7].set(jnp.asarray(models.PANDA_INIT_QPOS, d0.qpos.dtype)))

    def alarm(*_):
        raise TimeoutError

    signal.signal(signal.SIGALRM, alarm)
    for B in args.batch:
        row = {"jax": jax.__version__, "xla_flags": os.environ.get("XLA_FLAGS", ""), "batch": B}
        signal.alarm(int(args.timeout))
        try:
            d, st = jax.jit(jax.vmap(lambda _: sim.init(m, d0, stack)))(jnp.arange(B))
            f = jax.jit(jax.vmap(lambda d, s: sim.substep(m, d, stack, s)))
            t = time.time()
            d, st = f(d, st)
            jax.block_until_ready(d.qpos)
            row["compile_s"] = round(time.time() - t, 2)
            t = time.time()
            for _ in range(args.iters):
                d, st = f(d, st)
            jax.block_until_ready(d.qpos)
            row["substeps_per_s"] = round(args.iters * B / (time.time() - t))
        except TimeoutError:
            row["timeout_s"] = args.timeout
        finally:
            signal.alarm(0)
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
