"""Where one controller evaluation's time goes on a GPU: kernels per evaluation, busy time and gaps.

    python benchmarks/kernels.py                              # OSC_POSE, B = 4096, float32
    python benchmarks/kernels.py --controller JOINT_POSITION --batch 65536 --json out.json

Times the controller's ``torque`` for B arms inside a jitted loop (as ``run.py`` does: ``n`` chained
evaluations in one ``fori_loop``), and the stage before it, :func:`mjx_ctrl.arm.read` (site pose and
velocity, ``mjx.jac``, ``mjx.full_m``, bias forces). Then records one such loop with
``jax.profiler`` and counts the device's kernels from its Perfetto trace: kernels per evaluation, the
device-busy time per evaluation (the kernels' durations summed), the span per evaluation (first kernel
start to last kernel end, divided by the evaluations), and the kernels that take the most time.
A span much longer than the busy time, with many short kernels, means the evaluation is bound by
kernel launches and the gaps between them, not by arithmetic or memory traffic.
"""

from __future__ import annotations

import argparse
import collections
import functools
import glob
import gzip
import json
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)


def kernel_stats(trace_path: str, evals: int, top: int = 12) -> dict:
    """Device kernel statistics from a ``perfetto_trace.json.gz`` holding ``evals`` evaluations."""
    with gzip.open(trace_path, "rt") as f:
        trace = json.load(f)
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    pname = {e["pid"]: e["args"]["name"] for e in events
             if e.get("ph") == "M" and e.get("name") == "process_name" and "args" in e}
    dev = {p for p, n in pname.items() if "/device:" in n and "/device:cpu" not in n.lower()}
    ks = [e for e in events if e.get("ph") == "X" and e.get("pid") in dev and e.get("dur") is not None]
    d2h = sum(1 for e in ks if any(t in e.get("name", "") for t in ("DtoH", "D2H", "DeviceToHost")))
    if not ks:
        return {"device_processes": sorted(pname.values()), "kernels": 0}
    # One stream's kernels, ignoring the per-op duplicates on the "XLA Ops"/"XLA Modules" rows: the row
    # named like a stream with the most events (the compute stream), else the row with the most events.
    by_tid = collections.Counter((e["pid"], e["tid"]) for e in ks)
    tname = {(e["pid"], e["tid"]): e["args"]["name"] for e in events
             if e.get("ph") == "M" and e.get("name") == "thread_name" and "args" in e}
    rows = {k: tname.get(k, str(k)) for k in by_tid}
    stream = max((k for k in by_tid if "stream" in rows[k].lower()), key=by_tid.get, default=None)
    stream = stream or by_tid.most_common(1)[0][0]
    ks = [e for e in ks if (e["pid"], e["tid"]) == stream]
    busy = sum(float(e["dur"]) for e in ks)
    t0 = min(float(e["ts"]) for e in ks)
    t1 = max(float(e["ts"]) + float(e["dur"]) for e in ks)
    agg = collections.defaultdict(lambda: [0, 0.0])
    for e in ks:
        agg[e["name"]][0] += 1
        agg[e["name"]][1] += float(e["dur"])
    durs = sorted(float(e["dur"]) for e in ks)
    return {
        "row": rows[stream], "rows": {str(k): f"{v} ({by_tid[k]} events)" for k, v in rows.items()},
        "kernels": len(ks), "kernels_per_eval": len(ks) / evals,
        "busy_us_per_eval": busy / evals, "span_us_per_eval": (t1 - t0) / evals,
        "busy_fraction": busy / (t1 - t0) if t1 > t0 else 1.0,
        "median_kernel_us": durs[len(durs) // 2],
        "device_to_host_copies_per_eval": d2h / evals,
        "top": [{"name": n[:120], "count_per_eval": c / evals, "us_per_eval": d / evals}
                for n, (c, d) in sorted(agg.items(), key=lambda kv: -kv[1][1])[:top]],
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--controller", default="OSC_POSE")
    p.add_argument("--batch", type=int, default=4096)
    p.add_argument("--dtype", default="float32", choices=["float32", "float64"])
    p.add_argument("--evals", type=int, default=100, help="evaluations chained in the traced loop")
    p.add_argument("--distribution", default="uniform", help="state distribution (mjx_ctrl.states)")
    p.add_argument("--json", default=None, help="write the result here")
    args = p.parse_args()

    import mjx_ctrl  # noqa: F401  (XLA:CPU flag on new jax)
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from mjx_ctrl import arm as arm_lib
    from mjx_ctrl import sim
    from run import _compile, _device, _in_loop, _panda_setup, _random_states, _time_compiled

    jax.config.update("jax_enable_x64", args.dtype == "float64")
    mj, arm, _ = _panda_setup("arm")
    m = mjx.put_model(mj)
    d0 = mjx.make_data(m)
    qpos, qvel = _random_states(mj, args.batch, arm=arm, distribution=args.distribution)
    dt_ = d0.qpos.dtype
    d = jax.jit(jax.vmap(lambda q, v: sim.prepare(m, d0.replace(qpos=q, qvel=v))))(
        jnp.asarray(qpos, dt_), jnp.asarray(qvel, dt_))
    ctrl = mjx_ctrl.make(args.controller, arm)
    act = jnp.zeros(ctrl.action_dim, dt_) + 0.3
    s = jax.jit(jax.vmap(lambda d: ctrl.set_goal(ctrl.init(m, d), m, d, act)))(d)

    def read(s_, d_):  # the arm-state stage alone, its leaves flattened into one vector
        st = arm_lib.read(arm, m, d_)
        return jnp.concatenate([jnp.ravel(x) for x in jax.tree.leaves(st)])

    stages = {"arm.read": jax.vmap(read), "torque": jax.vmap(lambda s_, d_: ctrl.torque(s_, m, d_)[0])}
    hlo = jax.jit(stages["torque"]).lower(s, d).compile().as_text()
    static = {op: hlo.count(f" {op}(") for op in ("conditional", "while", "custom-call", "send", "recv", "outfeed")}
    print(f"compiled torque: {static} (conditionals, loops, library calls and host transfers in its HLO)",
          flush=True)
    n = args.evals
    out = {"device": _device(), "date": time.strftime("%Y-%m-%d"), "controller": args.controller,
           "batch": args.batch, "dtype": args.dtype, "distribution": args.distribution,
           "evals_per_loop": n, "compiled_torque_ops": static, "stages": {}}
    loops = {}
    for name, f in stages.items():
        loops[name], comp = _compile(jax.jit(functools.partial(_in_loop, f, n)), s, d)
        dt = _time_compiled(loops[name], s, d, max_iters=20)
        out["stages"][name] = {"us_per_eval_in_loop": dt / n * 1e6, "compile_s": comp}
        print(f"{name:9s} {args.controller} B={args.batch} {args.dtype}: {dt / n * 1e6:8.1f} us per evaluation "
              f"in a loop (compile {comp:.1f} s)", flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        for name, c in loops.items():  # compiled and run above: the trace holds no compile
            sub = os.path.join(tmp, name.replace(".", "_"))
            with jax.profiler.trace(sub, create_perfetto_trace=True):
                jax.block_until_ready(c(s, d))
            paths = glob.glob(os.path.join(sub, "**", "perfetto_trace.json.gz"), recursive=True)
            if not paths:
                print(f"{name}: no Perfetto trace written", flush=True)
                continue
            k = kernel_stats(paths[0], n + 1)  # the loop runs f once before its n chained iterations
            out["stages"][name]["trace"] = k
            if not k.get("kernels"):
                print(f"{name}: no device kernels in the trace (processes: {k['device_processes']})", flush=True)
                continue
            print(f"{name:9s} {k['kernels_per_eval']:6.1f} kernels per evaluation, busy "
                  f"{k['busy_us_per_eval']:7.1f} us, span {k['span_us_per_eval']:7.1f} us per evaluation "
                  f"({100 * k['busy_fraction']:.0f} % busy), median kernel {k['median_kernel_us']:.1f} us, "
                  f"{k['device_to_host_copies_per_eval']:.1f} device->host copies per evaluation "
                  f"[row {k['row']}]", flush=True)
            for t in k["top"]:
                print(f"    {t['us_per_eval']:7.2f} us  x{t['count_per_eval']:5.1f}  {t['name']}", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
