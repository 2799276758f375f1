"""mjx_ctrl throughput benchmarks: one command, a table, JSON and PNG plots.

    python benchmarks/run.py                                   # CPU, the full set
    python benchmarks/run.py --quick                           # small sizes, a minute or two
    python benchmarks/run.py --robosuite-python .venv-robosuite/bin/python   # + robosuite side by side

Sections:

* **controller**: a controller's ``torque`` alone from a prepared ``mjx.Data`` (site pose and
  velocity, ``mjx.jac``, ``mjx.full_m``, Λ, nullspace, torques), vmapped over B arms: arm-evals/s
  per jitted call (dispatch included), and the device time of one evaluation inside a jitted loop
  (what it costs inside ``lax.scan``, as in the substep loop); the state distributions of one compiled
  function are timed in alternation, three rounds, and each row keeps its best round.
* **loop**: one jitted 20 Hz policy step (goal on substep 0, 25 controlled substeps of 2 ms in
  ``lax.scan``, the split MJX step), vmapped over B worlds: substeps/s and policy steps/s, with the
  controller and with the same substeps replaying the controlled run's ctrl (the same trajectory, so
  the same constraint-solver work; the difference is the controllers' share of the substep),
  for the bare arm and the arm + gripper + cube scene.
* **compile**: seconds to compile each of those functions (cold, no persistent cache).
* **robosuite**: robosuite 1.5.1's own ``run_controller`` µs per call and ``env.step`` rate (Lift,
  Panda), from ``tools/robosuite_bench.py`` run by ``--robosuite-python``, and our ratio to it.

Results go to ``--out`` (default ``benchmarks/results``) as ``<tag>.json``, ``<tag>.md`` and ``<tag>.png``;
``--merge A.json B.json`` joins results of one device (sections run as separate jobs) without measuring.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)


def _compile(f, *args):
    """(compiled ``f`` for ``args``, seconds the compile took) of a ``jax.jit``-ed ``f``."""
    t = time.perf_counter()
    c = f.lower(*args).compile()
    return c, time.perf_counter() - t


def _timeit(f, *args, min_time=0.5, max_iters=200):
    """(compile_s, seconds per call) of ``jax.jit``-ed ``f`` (already jitted, lowered here)."""
    c, compile_s = _compile(f, *args)
    return compile_s, _time_compiled(c, *args, min_time=min_time, max_iters=max_iters)


def _time_compiled(c, *args, min_time=0.5, max_iters=200):
    """Seconds per call of compiled ``c`` on ``args``: one warm-up call, then calls until ``min_time`` s
    or ``max_iters`` calls."""
    import jax

    out = c(*args)
    jax.block_until_ready(out)
    n, t0 = 0, time.perf_counter()
    while True:
        out = c(*args)
        n += 1
        if n >= max_iters or time.perf_counter() - t0 > min_time:
            break
    jax.block_until_ready(out)
    return (time.perf_counter() - t0) / n


def _alternate(fns, rounds=3, calls=3):
    """Best seconds per call of each compiled thunk in ``fns``, timed in alternation: ``rounds`` rounds
    of ``calls`` calls each (one warm-up call first)."""
    import jax

    for f in fns:
        jax.block_until_ready(f())
    best = [float("inf")] * len(fns)
    for _ in range(rounds):
        for i, f in enumerate(fns):
            t0 = time.perf_counter()
            for _ in range(calls):
                out = f()
            jax.block_until_ready(out)
            best[i] = min(best[i], (time.perf_counter() - t0) / calls)
    return best


def _used_leaves(f, *args):
    """Which leaves of ``args`` the output of ``f(*args)`` depends on (jaxpr dead-code elimination);
    all of them where that internal API is missing."""
    import jax

    n = len(jax.tree.leaves(args))
    try:
        from jax._src.interpreters import partial_eval as pe

        closed = jax.make_jaxpr(f)(*args)
        _, used = pe.dce_jaxpr(closed.jaxpr, [True] * len(closed.jaxpr.outvars))
        return list(used) if len(used) == n else [True] * n
    except Exception:  # noqa: BLE001 - a benchmark helper; perturbing every leaf is only slower
        return [True] * n


def _in_loop(f, n, s, d):
    """``n`` chained evaluations of the batched controller ``f(s, d)`` in one ``fori_loop``. Each adds
    1e-30 x the previous evaluation's first torque to every float input the controller reads, so XLA can
    neither hoist the work out of the loop nor drop an iteration (one entry, not the torques' sum: a sum is
    one more kernel per evaluation on a GPU). Divided by ``n`` its time is the device time of
    one evaluation inside a jitted loop, without the per-call dispatch (the perturbation included)."""
    import jax
    import jax.numpy as jnp

    leaves, tree = jax.tree.flatten((s, d))
    used = _used_leaves(f, s, d)

    def body(_, tau):
        e = 1e-30 * tau[..., 0]

        def nudge(x, u):
            if not u or not jnp.issubdtype(x.dtype, jnp.floating):
                return x
            return x + e.reshape(e.shape + (1,) * (x.ndim - 1)).astype(x.dtype)

        s_, d_ = jax.tree.unflatten(tree, [nudge(x, u) for x, u in zip(leaves, used)])
        return f(s_, d_)

    return jax.lax.fori_loop(0, n, body, f(s, d))


def _device():
    import jax

    d = jax.devices()[0]
    kind = getattr(d, "device_kind", d.platform)
    if d.platform == "cpu":
        kind = f"{platform.processor() or platform.machine()} CPU, {os.cpu_count()} cores"
    return {"platform": d.platform, "device": kind, "jax": jax.__version__}


def _panda_setup(scene: str):
    from mjx_ctrl import models

    mj = models.panda() if scene == "arm" else models.panda_cube()
    arm, grip = models.panda_arms(mj)
    return mj, arm, grip


def robot_arm(robot: str):
    """(mujoco model, arm) of a shipped arm: ``"panda"`` or ``"ur5e"``."""
    import mjx_ctrl
    from mjx_ctrl import models

    if robot == "panda":
        mj = models.panda()
        return mj, models.panda_arms(mj)[0]
    mj = models.ur5e()
    return mj, mjx_ctrl.Arm.from_model(mj, site=models.UR5E_SITE, joints=models.UR5E_ARM_JOINTS,
                                       base_site=models.UR5E_BASE_SITE)


def _random_states(mj, B, seed=0, robot="panda", arm=None, distribution="home_0.2"):
    """Full (qpos (B, nq), qvel (B, nv)) with the arm's joints from ``mjx_ctrl.states`` (``distribution``)."""
    from mjx_ctrl import states

    if arm is None:
        arm = robot_arm(robot)[1]
    return full_state(mj, arm, *states.for_robot(robot, distribution, B, seed))


def full_state(mj, arm, q, qd):
    """Full (qpos (B, nq), qvel (B, nv)): ``mj.qpos0`` and zero velocity with the arm's joints set to
    ``q`` (B, n) rad, ``qd`` (B, n) rad/s."""
    import numpy as np

    qpos = np.tile(mj.qpos0, (len(q), 1))
    qvel = np.zeros((len(q), mj.nv))
    qpos[:, list(arm.qpos_idx)] = q
    qvel[:, list(arm.dof_idx)] = qd
    return qpos, qvel


def bench_controllers(batches, names, dtypes, log, save=lambda: None, rows=None, robots=("panda",),
                      distributions=("home_0.2",), robot_batches=None, rounds=3):
    """Controller-alone rows for every robot x state distribution x controller x dtype x batch. One
    compile per (robot, controller, dtype, batch): the distributions only change the data. Each row is the
    best of ``rounds`` rounds timed in alternation with the other distributions (all rounds in the JSON).
    ``robot_batches`` maps a robot to its own batch sizes (default: ``batches``)."""
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    import mjx_ctrl
    from mjx_ctrl import sim

    rows = [] if rows is None else rows
    for dtype in dtypes:
        jax.config.update("jax_enable_x64", dtype == "float64")
        for robot in robots:
            mj, arm = robot_arm(robot)
            m = mjx.put_model(mj)
            d0 = mjx.make_data(m)
            bs = (robot_batches or {}).get(robot, batches)
            prep = jax.jit(jax.vmap(lambda q, v: sim.prepare(m, d0.replace(qpos=q, qvel=v))))
            data = {}
            for dist in distributions:
                qpos, qvel = _random_states(mj, max(bs), robot=robot, arm=arm, distribution=dist)
                data[dist] = prep(jnp.asarray(qpos, d0.qpos.dtype), jnp.asarray(qvel, d0.qpos.dtype))
            for name in names:
                ctrl = mjx_ctrl.make(name, arm)
                act = jnp.zeros(ctrl.action_dim, d0.qpos.dtype) + 0.3

                def init(d):
                    return ctrl.set_goal(ctrl.init(m, d), m, d, act)

                one = jax.vmap(lambda s, d: ctrl.torque(s, m, d)[0])
                for B in bs:
                    d_first = jax.tree.map(lambda x: x[:B], data[distributions[0]])
                    s_first = jax.jit(jax.vmap(init))(d_first)
                    f, comp = _compile(jax.jit(one), s_first, d_first)
                    args = {}
                    for dist in distributions:
                        d = jax.tree.map(lambda x: x[:B], data[dist])
                        args[dist] = (jax.jit(jax.vmap(init))(d), d)
                    n = int(min(200, max(5, 0.05 / _time_compiled(f, s_first, d_first, min_time=0.1))))
                    loop, _ = _compile(jax.jit(functools.partial(_in_loop, one, n)), s_first, d_first)
                    # The distributions are timed in alternation, `rounds` rounds, each distribution's best
                    # round kept: the shared CPU's slow phases (up to 2x, lasting seconds) then fall on every
                    # distribution alike instead of on whichever was timed during one.
                    call = {dist: [] for dist in distributions}
                    in_loop = {dist: [] for dist in distributions}
                    for _ in range(rounds):
                        for dist in distributions:
                            call[dist].append(_time_compiled(f, *args[dist], min_time=0.2))
                            in_loop[dist].append(_time_compiled(loop, *args[dist], min_time=0.2, max_iters=10) / n)
                    for dist in distributions:
                        dt, dt_loop = min(call[dist]), min(in_loop[dist])
                        row = {"section": "controller", "robot": robot, "distribution": dist, "controller": name,
                               "dtype": dtype, "batch": B, "compile_s": comp, "us_per_call": dt * 1e6,
                               "arm_evals_per_s": B / dt, "us_in_loop": dt_loop * 1e6, "rounds": rounds,
                               "us_per_call_rounds": [t * 1e6 for t in call[dist]]}
                        rows.append(row)
                        save()
                        log(f"controller {robot:5s} {dist:9s} {name:14s} {dtype}  B={B:6d}  "
                            f"{B / dt / 1e6:8.3f} M arm-evals/s  {dt * 1e3:8.3f} ms/call  "
                            f"{dt_loop * 1e3:8.3f} ms/eval in a loop  compile {comp:5.1f} s  "
                            f"(rounds: {' '.join(f'{t * 1e3:.2f}' for t in call[dist])} ms)")
    jax.config.update("jax_enable_x64", False)
    return rows


def bench_loop(batches, scenes, substeps, log, policy_steps=1, rounds=3, save=lambda: None, rows=None,
               impls=("jax",), graph_mode=None):
    """Closed loop (OSC_POSE + GRIP) per scene, physics backend (``impls``: "jax" and/or "warp") and B."""
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    import mjx_ctrl
    from mjx_ctrl import mjwarp, sim

    rows = [] if rows is None else rows
    setups = {s: _panda_setup(s) for s in scenes}
    warp = lambda mj: mjwarp.put_model(mj, graph_mode=graph_mode)  # noqa: E731
    put = {"jax": mjx.put_model, "warp": warp, "warp-forward": warp}
    models_ = {(s, i): put[i](setups[s][0]) for s in scenes for i in impls}

    def _loop_row(scene, impl, B):
        mj, arm, grip = setups[scene]
        m = models_[scene, impl]
        d0 = mjx.make_data(m) if impl == "jax" else mjwarp.make_data(mj, B)  # Warp: capacity for B worlds
        stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm), mjx_ctrl.make("GRIP", grip))
        qpos, qvel = _random_states(mj, B, arm=arm)
        qpos, qvel = jnp.asarray(qpos, d0.qpos.dtype), jnp.asarray(qvel, d0.qpos.dtype)
        d, st = jax.jit(jax.vmap(lambda q, v: sim.init(m, d0.replace(qpos=q, qvel=v), stack)))(qpos, qvel)
        acts = jnp.asarray(
            __import__("numpy").random.default_rng(1).uniform(-1, 1, (B, stack.action_dim)), d0.qpos.dtype)

        ctrl_step = jax.jit(jax.vmap(lambda d, s, a: sim.policy_step(m, d, stack, s, a, substeps)))

        def record(d, s, a):  # the controlled policy step's ctrl at every substep
            d, s = sim.policy_step(m, d, stack, s, a, 0)  # set_goal only

            def body(carry, _):
                d_, s_ = sim.substep(m, carry[0], stack, carry[1])
                return (d_, s_), d_.ctrl

            return jax.lax.scan(body, (d, s), None, length=substeps)[1]

        phys = sim.physics(m)

        def physics_only(d, ctrls):  # the same substeps with those ctrl replayed: same trajectory,
            def body(d_, u):          # so the same constraint-solver work, without the controllers
                return phys.prepare_stepped(m, phys.finish(m, d_.replace(ctrl=u))), None

            return jax.lax.scan(body, d, ctrls)[0]

        ctrls = jax.jit(jax.vmap(record))(d, st, acts)
        phys_step = jax.jit(jax.vmap(physics_only))
        # Compile both, then time them in alternation and keep each one's best round: on a shared or
        # frequency-scaling machine this keeps the overhead fraction from comparing different moments.
        f1, c1 = _compile(ctrl_step, d, st, acts)
        f0, c0 = _compile(phys_step, d, ctrls)
        t1, t0 = _alternate([lambda: f1(d, st, acts), lambda: f0(d, ctrls)], rounds=rounds,
                            calls=policy_steps)
        row = {"section": "loop", "scene": scene, "impl": impl, "batch": B, "substeps": substeps,
               "states": "home_0.2", **({"graph_mode": graph_mode or "default"} if impl != "jax" else {}),
               "compile_s": c1, "compile_physics_only_s": c0,
               "substeps_per_s": B * substeps / t1, "policy_steps_per_s": B / t1,
               "physics_only_substeps_per_s": B * substeps / t0,
               "controller_share": max(0.0, 1.0 - t0 / t1)}
        rows.append(row)
        save()
        log(f"loop {scene:8s} {impl:12s} B={B:6d}  {row['substeps_per_s'] / 1e3:9.1f} k substeps/s "
            f"({row['policy_steps_per_s']:9.0f} policy steps/s)  physics only "
            f"{row['physics_only_substeps_per_s'] / 1e3:9.1f} k/s  controller share "
            f"{100 * row['controller_share']:5.1f} %  compile {c1:5.1f} s (physics only {c0:5.1f} s)")

    for scene, impl, B in [(s, i, b) for s in scenes for b in batches for i in impls]:  # backends side by side
        with mjwarp.step_mode("forward" if impl == "warp-forward" else "split"):  # read while tracing
            _loop_row(scene, impl, B)
    return rows


def bench_robosuite(python, log):
    if not python:
        log("robosuite: no --robosuite-python given; the side-by-side columns are left out")
        return None
    if not os.path.exists(python):
        log(f"robosuite: interpreter {python!r} not found; the side-by-side columns are left out")
        return None
    out = subprocess.run([python, os.path.join(REPO, "tools", "robosuite_bench.py")], capture_output=True,
                         text=True, timeout=1800)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
    if not lines:
        log("robosuite: the reference run failed:\n" + out.stderr[-2000:])
        return None
    ref = json.loads(lines[-1])
    for r in ref["rows"]:
        log(f"robosuite {r['controller']:14s} run_controller {r['run_controller_us']:7.1f} us/call   "
            f"env.step {r['env_steps_per_s']:6.1f} steps/s ({r['substeps_per_s']:7.0f} substeps/s)")
    return ref


def _ratio(x: float) -> str:
    return f"{x:,.0f}×" if x >= 10 else f"{x:.2g}×"


def table(result) -> str:
    """The markdown table the README shows."""
    ref = {r["controller"]: r for r in (result.get("robosuite") or {}).get("rows", [])}
    lines = [f"Device: {result['device']['device']} ({result['device']['platform']}), jax "
             f"{result['device']['jax']}, {result['date']}", "",
             "Controller rows: the best of the rounds timed in alternation over the state distributions "
             "(`us_per_call_rounds` in the JSON).", "",
             "| controller alone | arm | states | dtype | B | arm-evals/s | µs per call | µs per eval in a loop | "
             "× robosuite per arm | compile s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["controller"]:
        rs = ref.get(r["controller"])
        ratio = _ratio(r['arm_evals_per_s'] * rs['run_controller_us'] * 1e-6) if rs else "–"
        loop = f"{r['us_in_loop']:,.1f}" if "us_in_loop" in r else "–"
        lines.append(f"| {r['controller']} | {r.get('robot', 'panda')} | {r.get('distribution', 'home_0.2')} | "
                     f"{r['dtype']} | {r['batch']} | {r['arm_evals_per_s']:,.0f} | "
                     f"{r['us_per_call']:,.1f} | {loop} | {ratio} | {r['compile_s']:.1f} |")
    lines += ["", "| closed loop (OSC_POSE + GRIP) | impl | B | substeps/s | policy steps/s | "
              "physics only substeps/s | controller share | × robosuite env.step | compile s |",
              "|---|---|---|---|---|---|---|---|---|"]
    rs = ref.get("OSC_POSE")
    for r in result["loop"]:
        ratio = _ratio(r['policy_steps_per_s'] / rs['env_steps_per_s']) if rs else "–"
        name = "Panda" if r["scene"] == "arm" else "Panda + table + cube"
        phys, share = (("– (note)", "–") if r.get("note") else
                       (f"{r['physics_only_substeps_per_s']:,.0f}", f"{100 * r['controller_share']:.1f} %"))
        lines.append(f"| {name} | {r.get('impl', 'jax')} | {r['batch']} | {r['substeps_per_s']:,.0f} | "
                     f"{r['policy_steps_per_s']:,.0f} | {phys} | {share} | {ratio} | {r['compile_s']:.1f} |")
    notes = sorted({r["note"] for r in result["loop"] if r.get("note")})
    if notes:
        lines += [""] + [f"Note: {n}." for n in notes]
    if ref:
        where = (f"measured on the CPU run {result['robosuite']['source']}" if result["robosuite"].get("source")
                 else "same machine")
        lines += ["", f"robosuite 1.5.1 ({where}, one env): " + ", ".join(
            f"{k} run_controller {v['run_controller_us']:.0f} µs, env.step {v['env_steps_per_s']:.0f}/s"
            for k, v in ref.items())]
    return "\n".join(lines)


def plot(result, path):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    ax = axes[0]
    def ckey(r):
        return (r.get("robot", "panda"), r["controller"], r["dtype"])

    for k in sorted({ckey(r) for r in result["controller"]}):
        rs = [r for r in result["controller"] if ckey(r) == k]
        bs = sorted({r["batch"] for r in rs})
        if len(bs) < 2:
            continue
        worst = [min(r["arm_evals_per_s"] for r in rs if r["batch"] == b) for b in bs]
        ax.plot(bs, worst, "o-", label=f"{k[1]} {k[2]} ({k[0]}, worst state distribution)")
    for r in (result.get("robosuite") or {}).get("rows", []):
        ax.axhline(1e6 / r["run_controller_us"], ls="--", lw=0.8, color="gray")
    ax.set(xscale="log", yscale="log", xlabel="arms (B)", ylabel="arm-evals/s",
           title="controller alone (dashed: robosuite run_controller, one arm)")
    if ax.get_legend_handles_labels()[0]:  # (rows at a single B draw no line)
        ax.legend(fontsize=7)
    ax = axes[1]
    for scene in sorted({r["scene"] for r in result["loop"]}):
        rs = [r for r in result["loop"] if r["scene"] == scene]
        ax.plot([r["batch"] for r in rs], [r["substeps_per_s"] for r in rs], "o-", label=f"{scene}: with OSC_POSE")
        ax.plot([r["batch"] for r in rs], [r["physics_only_substeps_per_s"] for r in rs], "x--",
                label=f"{scene}: physics only")
    ref = {r["controller"]: r for r in (result.get("robosuite") or {}).get("rows", [])}
    if "OSC_POSE" in ref:
        ax.axhline(ref["OSC_POSE"]["substeps_per_s"], ls="--", lw=0.8, color="gray")
    ax.set(xscale="log", yscale="log", xlabel="worlds (B)", ylabel="physics substeps/s",
           title="closed loop, 25 substeps per policy step (dashed: robosuite Lift)")
    if ax.get_legend_handles_labels()[0]:  # (a controller-only run has no loop rows)
        ax.legend(fontsize=7)
    fig.suptitle(f"mjx_ctrl on {result['device']['device']}, {result['date']}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def write_outputs(result, out, tag) -> str:
    """Writes ``<out>/<tag>.json``, ``.md`` (the table) and ``.png`` (the plot, where matplotlib is
    installed); returns the table and what was written."""
    with open(os.path.join(out, f"{tag}.json"), "w") as f:
        json.dump(result, f, indent=1)
    md = table(result)
    with open(os.path.join(out, f"{tag}.md"), "w") as f:
        f.write(md + "\n")
    png = plot(result, os.path.join(out, f"{tag}.png"))
    return md + f"\n\nwrote {os.path.join(out, tag)}.json/.md" + (f" and {png}" if png else "")


def merge(paths, out, tag):
    """Join the ``controller`` and ``loop`` rows of result files from one device into one result."""
    parts = []
    for path in paths:
        with open(path) as f:
            parts.append(json.load(f))
    devs = {(r["device"]["device"], r["device"]["jax"], r.get("matmul_precision", "default")) for r in parts}
    if len(devs) != 1:
        raise SystemExit(f"--merge: the results differ in device, jax version or matmul precision: {sorted(devs)}")
    result = dict(parts[0], controller=[], loop=[], argv=[r["argv"] for r in parts],
                  date=max(r["date"] for r in parts), merged_from=[os.path.basename(p) for p in paths])
    for r in parts:
        result["controller"] += r["controller"]
        result["loop"] += r["loop"]
        result["robosuite"] = result["robosuite"] or r.get("robosuite")
    os.makedirs(out, exist_ok=True)
    print(write_outputs(result, out, tag))


def main():
    import mjx_ctrl  # noqa: F401 - first: sets its XLA:CPU flags and keeps MJX's optional-backend notices quiet
    from mjx_ctrl import mjwarp

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="small sizes (B up to 256), for a smoke run")
    p.add_argument("--batch", type=int, nargs="+", default=None, help="controller-alone batch sizes")
    p.add_argument("--loop-batch", type=int, nargs="+", default=None, help="closed-loop batch sizes")
    p.add_argument("--controllers", nargs="+", default=["OSC_POSE", "OSC_POSITION", "JOINT_POSITION"])
    p.add_argument("--dtypes", nargs="+", default=["float32", "float64"])
    p.add_argument("--distributions", nargs="+", default=None,
                   help="state distributions of the controller rows (mjx_ctrl.states; default: all)")
    p.add_argument("--robots", nargs="+", default=["panda", "ur5e"], choices=["panda", "ur5e"],
                   help="arms of the controller rows (the UR5e at the largest batch <= 4096 only)")
    p.add_argument("--scenes", nargs="+", default=["arm", "cube"], choices=["arm", "cube"])
    p.add_argument("--impls", nargs="+", default=["jax"], choices=["jax", "warp", "warp-forward"],
                   help="closed-loop physics backends, side by side in one run (warp: pip install 'mjx_ctrl[warp]'; "
                        "warp: MuJoCo Warp's step1 / step2, warp-forward: mjx.forward + mjx.step, mjwarp.step_mode)")
    p.add_argument("--warp-graph-mode", default=None, choices=list(mjwarp.GRAPH_MODES),
                   help="CUDA graph capture of the Warp calls (mjwarp.put_model; default MJX's)")
    p.add_argument("--substeps", type=int, default=25)
    p.add_argument("--robosuite-python", default=os.environ.get("ROBOSUITE_PYTHON"),
                   help="interpreter of a venv with robosuite 1.5.1 + mujoco 3.3.7 (or $ROBOSUITE_PYTHON)")
    p.add_argument("--robosuite-from", default=None, metavar="JSON",
                   help="take the robosuite rows from an earlier result (e.g. the CPU run, on a GPU machine "
                        "without robosuite); the table says where they came from")
    p.add_argument("--skip", nargs="*", default=[], choices=["controller", "loop", "robosuite"])
    p.add_argument("--matmul-precision", default=None, choices=["default", "high", "highest"],
                   help="jax_default_matmul_precision for the whole run (on NVIDIA GPUs the default float32 "
                        "matmul may be TF32; 'highest' is full float32)")
    p.add_argument("--out", default=os.path.join(HERE, "results"))
    p.add_argument("--tag", default=None, help="file name stem (default: platform)")
    p.add_argument("--merge", nargs="+", default=None, metavar="JSON",
                   help="measure nothing: join the sections of earlier results from one device (e.g. the "
                        "controller and loop sections run as separate jobs) into <out>/<tag>.json/.md/.png")
    args = p.parse_args()
    if args.merge:
        return merge(args.merge, args.out, args.tag or "merged")

    sys.path.insert(0, REPO)
    import mjx_ctrl  # noqa: F401  (sets the XLA:CPU flag before jax starts, on new jax)

    if args.matmul_precision:
        import jax

        jax.config.update("jax_default_matmul_precision", args.matmul_precision)

    batches = args.batch or ([1, 64, 256] if args.quick else [1, 64, 256, 1024, 4096, 16384])
    loop_batches = args.loop_batch or ([64] if args.quick else [1024, 4096])

    def log(msg):
        print(msg, flush=True)

    hidden = {"--out": "<out>", "--robosuite-python": "<robosuite python>"}  # no local paths in the JSON
    raw = sys.argv[1:]
    argv = [hidden.get(prev) or (os.path.join(*a.split(os.sep)[-3:]) if os.sep in a else a)
            for prev, a in zip([None] + raw[:-1], raw)]
    result = {"device": _device(), "date": time.strftime("%Y-%m-%d"), "argv": argv,
              "matmul_precision": args.matmul_precision or "default",
              "controller": [], "loop": [], "robosuite": None}
    log(f"# mjx_ctrl benchmarks on {result['device']['device']} ({result['device']['platform']}), "
        f"jax {result['device']['jax']}")
    os.makedirs(args.out, exist_ok=True)
    tag = args.tag or result["device"]["platform"]

    def save():  # after every row, so a run cut short still leaves its numbers
        with open(os.path.join(args.out, f"{tag}.json"), "w") as f:
            json.dump(result, f, indent=1)

    if args.robosuite_from:
        with open(args.robosuite_from) as f:
            ref = json.load(f).get("robosuite")
        if ref:
            ref = dict(ref, source=os.path.basename(args.robosuite_from))
            log(f"robosuite: rows taken from {ref['source']} (measured there, not on this machine)")
        result["robosuite"] = ref
    elif "robosuite" not in args.skip:
        result["robosuite"] = bench_robosuite(args.robosuite_python, log)
    save()
    if "controller" not in args.skip:
        from mjx_ctrl import states

        dists = tuple(args.distributions or states.DISTRIBUTIONS)
        ur_b = [max([b for b in batches if b <= 4096] or [min(batches)])]
        result["controller"] = bench_controllers(batches, args.controllers, args.dtypes, log, save,
                                                 rows=result["controller"], robots=tuple(args.robots),
                                                 distributions=dists, robot_batches={"ur5e": ur_b})
    if "loop" not in args.skip:
        result["loop"] = bench_loop(loop_batches, args.scenes, args.substeps, log, save=save, rows=result["loop"],
                                    impls=args.impls, graph_mode=args.warp_graph_mode)
    log("\n" + write_outputs(result, args.out, tag))


if __name__ == "__main__":
    main()
