"""XLA:CPU regression check: one controlled substep (OSC_POSE on the Panda, MJX) at several batch sizes.

Run it under each jax you want to compare; it prints one JSON line per batch size (each size runs in
its own process, killed after ``--timeout`` seconds, compile included):

    python benchmarks/xla_cpu.py --batch 256 1024 4096 --timeout 200

mjx_ctrl appends --xla_cpu_use_fusion_emitters=false to XLA_FLAGS on jax >= 0.7 unless
MJX_CTRL_KEEP_XLA_FLAGS=1 (then jax's default flags are measured). docs/xla_cpu.md has the results.
"""

import argparse
import json
import os
import subprocess
import sys
import time


def worker(B: int, iters: int) -> dict:
    import mjx_ctrl  # sets the flag (or not) before jax starts
    import jax
    import jax.numpy as jnp
    import jaxlib
    from mujoco import mjx

    from mjx_ctrl import models, sim

    mj = models.panda()
    arm, _ = models.panda_arms(mj)
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm))
    m = mjx.put_model(mj)
    d0 = mjx.make_data(m)
    d0 = d0.replace(qpos=d0.qpos.at[:7].set(jnp.asarray(models.PANDA_INIT_QPOS, d0.qpos.dtype)))
    row = {"jax": jax.__version__, "jaxlib": jaxlib.__version__, "xla_flags": os.environ.get("XLA_FLAGS", ""),
           "batch": B}
    d, st = jax.jit(jax.vmap(lambda _: sim.init(m, d0, stack)))(jnp.arange(B))
    f = jax.jit(jax.vmap(lambda d, s: sim.substep(m, d, stack, s)))
    t = time.time()
    f = f.lower(d, st).compile()
    row["compile_s"] = round(time.time() - t, 2)
    d, st = f(d, st)
    jax.block_until_ready(d.qpos)
    t = time.time()
    for _ in range(iters):
        d, st = f(d, st)
    jax.block_until_ready(d.qpos)
    row["substeps_per_s"] = round(iters * B / (time.time() - t))
    return row


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--batch", type=int, nargs="+", default=[256, 1024, 4096])
    p.add_argument("--iters", type=int, default=20)
    p.add_argument("--timeout", type=float, default=200.0, help="seconds per batch size (compile + run)")
    p.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker is not None:
        print(json.dumps(worker(args.worker, args.iters)), flush=True)
        return
    for B in args.batch:
        t = time.time()
        try:
            out = subprocess.run([sys.executable, __file__, "--worker", str(B), "--iters", str(args.iters)],
                                 capture_output=True, text=True, timeout=args.timeout)
            lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
            row = json.loads(lines[-1]) if lines else {"batch": B, "error": out.stderr.strip()[-300:]}
        except subprocess.TimeoutExpired:
            row = {"batch": B, "xla_flags": os.environ.get("XLA_FLAGS", ""),
                   "keep_xla_flags": bool(os.environ.get("MJX_CTRL_KEEP_XLA_FLAGS")), "timeout_s": args.timeout}
        row["wall_s"] = round(time.time() - t, 1)
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
