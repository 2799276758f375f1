"""OSC_POSE with the two forms of the Gram-Schmidt factorisation in ``linalg.qr_r``, side by side in one process.

    python benchmarks/qr_forms.py --json out.json           # B = 4096, float32, three state distributions

``one_pass`` (the shipped form) takes one reduction per column, ``g = s v``, and projects the remaining
columns by ``g_i / |v|²``; ``two_pass`` is textbook modified Gram-Schmidt, which normalises the column
first (its norm is a second reduction in front of the dot products). For each form and distribution it
prints the time per evaluation inside a jitted loop (as ``kernels.py``), per jitted call, and on a GPU
the device kernels and device->host copies per evaluation from a ``jax.profiler`` trace.
"""

from __future__ import annotations

import argparse
import functools
import glob
import json
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)


def two_pass_qr_r(w, d):
    """``linalg.qr_r`` as textbook modified Gram-Schmidt: normalise column j, then project the rest."""
    import jax.numpy as jnp

    from mjx_ctrl import linalg

    k = w.shape[-1]
    s = jnp.concatenate([jnp.swapaxes(w, -1, -2), jnp.sqrt(d)[..., :, None] * jnp.eye(k, dtype=w.dtype)], -1)
    rows, r = [], []
    for j in range(k):
        v = s[..., 0, :]
        nrm2 = jnp.sum(v * v, -1)
        rj = linalg.rsqrt(nrm2)
        r.append(rj)
        q = v * rj[..., None]
        rest = s[..., 1:, :]
        dots = jnp.sum(rest * q[..., None, :], -1)
        rows.append(jnp.concatenate([jnp.zeros(nrm2.shape + (j,), w.dtype), (nrm2 * rj)[..., None], dots], -1))
        s = rest - dots[..., :, None] * q[..., None, :]
    return jnp.stack(rows, -2), jnp.stack(r, -1)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--batch", type=int, default=4096)
    p.add_argument("--evals", type=int, default=100, help="evaluations chained in the timed loop")
    p.add_argument("--distributions", nargs="+", default=["uniform", "singular", "home_0.2"])
    p.add_argument("--rounds", type=int, default=5, help="alternating timing rounds (the best is kept)")
    p.add_argument("--json", default=None)
    args = p.parse_args()

    import mjx_ctrl
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from mjx_ctrl import linalg, sim
    from kernels import kernel_stats
    from run import _compile, _device, _in_loop, _panda_setup, _random_states, _time_compiled

    forms = {"one_pass": linalg.qr_r, "two_pass": two_pass_qr_r}
    mj, arm, _ = _panda_setup("arm")
    m = mjx.put_model(mj)
    d0 = mjx.make_data(m)
    ctrl = mjx_ctrl.make("OSC_POSE", arm)
    gpu = jax.default_backend() == "gpu"
    out = {"device": _device(), "batch": args.batch, "evals_per_loop": args.evals, "rows": []}
    n = args.evals
    for dist in args.distributions:
        qpos, qvel = _random_states(mj, args.batch, arm=arm, distribution=dist)
        d = jax.jit(jax.vmap(lambda q, v: sim.prepare(m, d0.replace(qpos=q, qvel=v))))(
            jnp.asarray(qpos, jnp.float32), jnp.asarray(qvel, jnp.float32))
        act = jnp.zeros(ctrl.action_dim, jnp.float32) + 0.3
        s = jax.jit(jax.vmap(lambda d: ctrl.set_goal(ctrl.init(m, d), m, d, act)))(d)
        compiled = {}
        try:
            for name, qr in forms.items():
                linalg.qr_r = qr  # read at trace time by opspace.factor
                f = jax.vmap(lambda s_, d_: ctrl.torque(s_, m, d_)[0])
                compiled[name] = (_compile(jax.jit(functools.partial(_in_loop, f, n)), s, d)[0],
                                  _compile(jax.jit(f), s, d)[0])
        finally:
            linalg.qr_r = forms["one_pass"]
        loop = {k: [] for k in forms}
        call = {k: [] for k in forms}
        for _ in range(args.rounds):  # in alternation
            for name, (cl, cc) in compiled.items():
                loop[name].append(_time_compiled(cl, s, d, max_iters=20, min_time=0.2) / n * 1e6)
                call[name].append(_time_compiled(cc, s, d, max_iters=200, min_time=0.2) * 1e6)
        for name, (cl, _) in compiled.items():
            row = {"form": name, "distribution": dist, "us_per_eval_in_loop": min(loop[name]),
                   "us_per_call": min(call[name])}
            if gpu:
                with tempfile.TemporaryDirectory() as tmp:
                    with jax.profiler.trace(tmp, create_perfetto_trace=True):
                        jax.block_until_ready(cl(s, d))
                    paths = glob.glob(os.path.join(tmp, "**", "perfetto_trace.json.gz"), recursive=True)
                    if paths:
                        k = kernel_stats(paths[0], n + 1)
                        row.update(kernels_per_eval=k.get("kernels_per_eval"),
                                   device_to_host_copies_per_eval=k.get("device_to_host_copies_per_eval"))
            out["rows"].append(row)
            extra = (f"  {row['kernels_per_eval']:.0f} kernels, {row['device_to_host_copies_per_eval']:.0f} "
                     f"device->host copies per evaluation" if "kernels_per_eval" in row else "")
            print(f"{name:8s} {dist:9s} {row['us_per_eval_in_loop']:8.1f} us per evaluation in a loop, "
                  f"{row['us_per_call']:8.1f} us per call{extra}", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
