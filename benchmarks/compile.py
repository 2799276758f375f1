"""Cold compile time of one controlled policy step, and what each XLA setting costs in run time.

    python benchmarks/compile.py                                  # arm + cube, float32, B = 4096
    python benchmarks/compile.py --scenes arm --batch 1024 --dtypes float32 float64 --rounds 3

Each measurement is a fresh interpreter (nothing cached in memory, no persistent cache): jit of
``vmap(sim.policy_step)`` (OSC_POSE + GRIP, 25 substeps), or with ``--program rollout`` of ``vmap(sim.rollout)``
over ``--steps`` policy steps (a scan of scans, as in training), Panda arm or arm + table + cube, joints from
``mjx_ctrl.states`` (``--distribution``). It prints

* ``trace``: Python tracing to a jaxpr (s); ``lower``: tracing + lowering to StableHLO (s);
* ``compile``: XLA's optimisation + code generation (s); ``cold`` = lower + compile, what a user waits for
  before the first policy step runs;
* ``reset``: the cold reset program before it (``jit(vmap(sim.init))``: trace, compile, run, s), which the
  step's tracing may reuse (``sim``'s physics is traced once per model); ``reset + step``: the two together;
* ``run``: the best of ``--calls`` calls of the compiled step (ms), and the largest ``|qpos|`` difference
  of its result from the first setting's (the settings must compute the same trajectory).

``--python NAME=PATH ...`` runs every setting under each interpreter too (e.g. two jax versions side by
side); the rows then carry the interpreter's name and jax version.

Settings (``--settings``): ``mjx_ctrl`` (the flags ``import mjx_ctrl`` sets for that jax,
mjx_ctrl/_xla_cpu.py) and ``no-gather-flag`` (the same without ``--xla_disable_hlo_passes=gather_expander``),
plus any ``NAME=XLA_FLAGS`` given (used as they are). The settings are run in alternation, ``--rounds`` times; each keeps its best
round. Results go to ``--json``. ``--gc default tracing`` runs each setting at Python's default garbage-collector
thresholds and at ``mjx_ctrl.gc_thresholds.TRACING`` (what ``mjx-ctrl`` sets), raised after the imports.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)

_WORKER = r"""
import json, sys, time
import numpy as np
t_start = time.perf_counter()
import mjx_ctrl
import jax
cfg = json.loads(sys.argv[1])
if cfg["gc"] == "tracing":
    mjx_ctrl.gc_thresholds.raise_thresholds()
if cfg["dtype"] == "float64":
    jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp
from mujoco import mjx
from mjx_ctrl import models, sim, states
mj = models.panda() if cfg["scene"] == "arm" else models.panda_cube()
arm, grip = models.panda_arms(mj)
m = mjx.put_model(mj)
d0 = mjx.make_data(m)
dt = jnp.float64 if cfg["dtype"] == "float64" else jnp.float32
stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm), mjx_ctrl.make("GRIP", grip))
B = cfg["batch"]
q, qd = states.for_robot("panda", cfg["distribution"], B, 0)
qpos = np.tile(mj.qpos0, (B, 1)); qpos[:, list(arm.qpos_idx)] = q
qvel = np.zeros((B, mj.nv)); qvel[:, list(arm.dof_idx)] = qd
t_init = time.perf_counter()
d, st = jax.jit(jax.vmap(lambda a, b: sim.init(m, d0.replace(qpos=a, qvel=b), stack)))(
    jnp.asarray(qpos, dt), jnp.asarray(qvel, dt))
jax.block_until_ready(d)
t_init = time.perf_counter() - t_init
T = cfg["steps"]
shape = (B, T, stack.action_dim) if cfg["program"] == "rollout" else (B, stack.action_dim)
acts = jnp.asarray(np.random.default_rng(1).uniform(-1, 1, shape), dt)
jax.block_until_ready(d)
if cfg["program"] == "rollout":
    f = jax.jit(jax.vmap(lambda d, s, a: sim.rollout(m, d, stack, s, a, cfg["substeps"])[:2]))
else:
    f = jax.jit(jax.vmap(lambda d, s, a: sim.policy_step(m, d, stack, s, a, cfg["substeps"])))
t0 = time.perf_counter(); traced = f.trace(d, st, acts); t1 = time.perf_counter()
lowered = traced.lower(); t2 = time.perf_counter()
c = lowered.compile(); t3 = time.perf_counter()
out = c(d, st, acts); jax.block_until_ready(out); t4 = time.perf_counter()
runs = []
for _ in range(cfg["calls"]):
    t = time.perf_counter(); jax.block_until_ready(c(d, st, acts)); runs.append(time.perf_counter() - t)
np.save(cfg["qpos_out"], np.asarray(out[0].qpos))
print("RESULT " + json.dumps({"gc": cfg["gc"], "trace_s": t1 - t0, "lower_s": t2 - t0, "compile_s": t3 - t2,
      "cold_s": t3 - t0, "first_call_s": t4 - t3, "reset_s": t_init, "total_s": t_init + t3 - t0, "run_ms": 1e3 * min(runs), "setup_s": t0 - t_start,
      "xla_flags": __import__("os").environ.get("XLA_FLAGS", ""), "jax": jax.__version__,
      "device": str(jax.devices()[0].device_kind)}))
"""


def _settings(extra):
    """{name: environment changes} of every setting. ``mjx_ctrl`` leaves the choice to ``import mjx_ctrl`` in
    the measured interpreter (its jax version decides); ``no-gather-flag`` pre-sets an empty
    ``--xla_disable_hlo_passes`` so that import keeps every other flag but adds no gather flag."""
    out = {"mjx_ctrl": {}, "no-gather-flag": {"XLA_FLAGS": "--xla_disable_hlo_passes="}}
    for s in extra:
        name, _, flags = s.partition("=")
        out[name] = {"XLA_FLAGS": flags, "MJX_CTRL_KEEP_XLA_FLAGS": "1"}
    return out


def _run(cfg, env_changes, timeout, python=sys.executable, platform_name="cpu"):
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "MJX_CTRL_KEEP_XLA_FLAGS")}
    env.update(env_changes)
    if platform_name:
        env["JAX_PLATFORMS"] = platform_name
    try:
        p = subprocess.run([python, "-c", _WORKER, json.dumps(cfg)], env=env, capture_output=True,
                           text=True, timeout=timeout, cwd=REPO)
    except subprocess.TimeoutExpired:
        return {"error": f"did not finish in {timeout} s"}
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    if p.returncode or not line:
        return {"error": p.stderr[-1500:]}
    return json.loads(line[-1][len("RESULT "):])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["arm", "cube"], choices=["arm", "cube"])
    ap.add_argument("--dtypes", nargs="+", default=["float32"], choices=["float32", "float64"])
    ap.add_argument("--batch", type=int, nargs="+", default=[4096])
    ap.add_argument("--distribution", default="home_0.2")
    ap.add_argument("--substeps", type=int, default=25)
    ap.add_argument("--program", default="policy_step", choices=["policy_step", "rollout"],
                    help="one policy step, or sim.rollout of --steps policy steps (a scan of scans)")
    ap.add_argument("--steps", type=int, default=10, help="policy steps of --program rollout")
    ap.add_argument("--settings", nargs="*", default=[], help="extra NAME=XLA_FLAGS settings")
    ap.add_argument("--only", nargs="*", default=None, help="run only these setting names")
    ap.add_argument("--python", nargs="*", default=[], help="NAME=PATH interpreters to alternate")
    ap.add_argument("--platform", default="cpu", help="JAX_PLATFORMS of the measured processes ('' = jax's choice)")
    ap.add_argument("--gc", nargs="+", default=["default"], choices=["default", "tracing"],
                    help="Python's garbage-collector thresholds: its defaults, mjx_ctrl.gc_thresholds.TRACING")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--calls", type=int, default=5)
    ap.add_argument("--timeout", type=float, default=600)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    settings = _settings(a.settings)
    if a.only:
        settings = {k: v for k, v in settings.items() if k in a.only}
    pythons = dict(p.partition("=")[::2] for p in a.python) or {"": sys.executable}
    settings = {(f"{py}:{name}" if py else name) + (f"+gc-{g}" if len(a.gc) > 1 else ""): (env, exe, g)
                for py, exe in pythons.items() for name, env in settings.items() for g in a.gc}
    rows = []
    tmp = tempfile.mkdtemp()
    for scene in a.scenes:
        for dtype in a.dtypes:
            for B in a.batch:
                best, ref = {}, None
                for r in range(a.rounds):
                    for name, (env, exe, gc_mode) in settings.items():
                        qfile = os.path.join(tmp, f"{name}.npy")
                        cfg = {"scene": scene, "dtype": dtype, "batch": B, "distribution": a.distribution,
                               "substeps": a.substeps, "calls": a.calls, "qpos_out": qfile,
                               "program": a.program, "steps": a.steps, "gc": gc_mode}
                        res = _run(cfg, env, a.timeout, exe, a.platform)
                        if "error" in res:
                            print(f"{scene} {dtype} B={B} {name}: {res['error']}", flush=True)
                            continue
                        import numpy as np

                        q = np.load(qfile)
                        if ref is None:
                            ref = q
                        res["qpos_max_abs_diff"] = float(np.max(np.abs(q - ref)))
                        print(f"{scene:4s} {dtype} B={B:5d} {name:22s} round {r}: trace {res['trace_s']:5.1f} "
                              f"lower {res['lower_s']:5.1f} compile {res['compile_s']:5.1f} "
                              f"cold {res['cold_s']:5.1f} s (+ reset {res['reset_s']:4.1f})  run {res['run_ms']:8.1f} ms  "
                              f"|dqpos| {res['qpos_max_abs_diff']:.1e}", flush=True)
                        b = best.setdefault(name, {"rounds": []})
                        b["rounds"].append(res)
                for name, b in best.items():
                    rs = b["rounds"]
                    rows.append({"scene": scene, "dtype": dtype, "batch": B, "setting": name,
                                 "distribution": a.distribution, "substeps": a.substeps,
                                 "program": a.program, "steps": a.steps if a.program == "rollout" else 1,
                                 "gc": rs[0]["gc"],
                                 "xla_flags": rs[0]["xla_flags"], "jax": rs[0]["jax"],
                                 **{k: min(x[k] for x in rs) for k in
                                    ("trace_s", "lower_s", "compile_s", "cold_s", "reset_s", "total_s", "run_ms")},
                                 "qpos_max_abs_diff": max(x["qpos_max_abs_diff"] for x in rs), "rounds": rs})
    print("\n| scene | dtype | B | setting | jax | lower s | compile s | cold s | reset s | reset + step s | run ms |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scene']} | {r['dtype']} | {r['batch']} | {r['setting']} | {r['jax']} | {r['lower_s']:.1f} | "
              f"{r['compile_s']:.1f} | {r['cold_s']:.1f} | {r['reset_s']:.1f} | {r['total_s']:.1f} | "
              f"{r['run_ms']:.1f} |")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                       "python": platform.python_version(), "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
