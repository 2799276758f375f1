"""Cost of a gradient through the controlled loop: time and memory against the forward rollout.

    python benchmarks/gradients.py                          # B=1024 Panda arms, 100 policy steps, substep checkpoints
    python benchmarks/gradients.py --checkpoint substep nested policy_step none --steps 10
    python benchmarks/gradients.py --solver implicit unrolled --batch 256 --steps 20   # the solver's derivative
    python benchmarks/gradients.py --adjoint dense mjx --batch 256 --steps 4   # mjx_ctrl.adjoint against MJX's own
    python benchmarks/gradients.py --distribution uniform    # joints uniform over 80 % of their ranges

The task: OSC_POSE (absolute input, the shipped Panda with its gripper) tracks one random target pose per
arm (within ±15 cm of its start) for ``--steps`` policy steps of 25 substeps, from joints σ 0.2 rad about
the init pose or from a ``--distribution`` of ``mjx_ctrl.states``; the loss is the mean squared
end-effector position error over the policy steps plus a torque penalty. The gradient is
``jax.value_and_grad`` of that loss w.r.t. every arm's ``kp`` (6,), ``damping_ratio`` (6,) and target
actions (steps, 7), vmapped over arms.

``--solver``: ``implicit`` is what ships (MJX's 5-iteration Newton solve, its implicit derivative,
:mod:`mjx_ctrl.constraint_solve`); ``unrolled`` is the alternative the library does not take: one Newton
iteration (``opt.iterations = 1``, no while_loop), differentiated through MJX's solve as it is. With both,
it also prints how far the one-iteration trajectory moves from the shipped one (end-effector position, per
policy step) and how the two gradients differ (relative norm, cosine).

Each checkpoint mode runs in its own process, so ``peak RSS`` is that mode's own (compile included);
``XLA temp`` is the compiled program's scratch memory (``memory_analysis``), known before running.
Prints a table; ``--json`` writes the rows.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def _setup(batch: int, steps: int, substeps: int, dtype: str, checkpoint, solver: str = "implicit",
           adjoint: str = "dense", distribution=None):
    import jax
    import jax.numpy as jnp
    import numpy as np

    import mjx_ctrl  # before mujoco.mjx: keeps MJX's optional-backend import notices quiet
    from mjx_ctrl import differentiable, models, sim
    from mujoco import mjx

    if dtype == "float64":
        jax.config.update("jax_enable_x64", True)
    mj = models.panda()
    arm, grip = models.panda_arms(mj)
    if adjoint == "mjx":
        # The comparison: MJX's own smooth dynamics, differentiated by jax as they are (same values).
        from mjx_ctrl import adjoint as adj

        adj.fwd_position, adj.fwd_velocity = mjx.fwd_position, mjx.fwd_velocity
    if solver == "unrolled":
        # The alternative not shipped: one Newton iteration (MJX then runs no while_loop) differentiated
        # through MJX's own solve and line search, instead of the 5-iteration solve's implicit derivative.
        from mjx_ctrl import constraint_solve

        mj.opt.iterations = 1
        constraint_solve.solve = mjx.solve
    m = mjx.put_model(mj)
    ctrl = mjx_ctrl.make("OSC_POSE", arm, input_type="absolute", input_ref_frame="world")
    g = mjx_ctrl.make("GRIP", grip)
    stack = sim.Stack.of(ctrl, g)
    rng = np.random.default_rng(0)
    q = np.tile(np.asarray(mj.qpos0), (batch, 1))
    if distribution is None:  # the recorded rows' states: σ 0.2 rad about the init pose, unclipped
        q[:, np.asarray(arm.qpos_idx)] = np.asarray(models.PANDA_INIT_QPOS) + rng.normal(0, 0.2, (batch, arm.n))
    else:
        from mjx_ctrl import states as states_lib

        q[:, np.asarray(arm.qpos_idx)] = states_lib.for_robot("panda", distribution, batch, 0)[0]
    d0 = jax.vmap(lambda q: sim.prepare(m, mjx.make_data(m).replace(qpos=q)))(jnp.asarray(q))
    ee0 = np.asarray(d0.site_xpos[:, arm.site_id])
    target = ee0 + rng.uniform(-0.15, 0.15, ee0.shape)
    rot0 = np.asarray(d0.site_xmat[:, arm.site_id]).reshape(batch, 3, 3)
    aa = jax.vmap(mjx_ctrl.rotations.mat_to_axis_angle)(jnp.asarray(rot0))
    act = jnp.concatenate([jnp.asarray(target), jnp.asarray(aa), jnp.zeros((batch, 1))], -1)
    actions = jnp.repeat(act[:, None], steps, axis=1)
    params = dict(kp=jnp.full((batch, 6), 150.0), damping_ratio=jnp.ones((batch, 6)), actions=actions)
    params = jax.tree.map(lambda x: x.astype(d0.qpos.dtype), params)
    target = jnp.asarray(target, d0.qpos.dtype)

    def one(p, d, tgt):
        states = (ctrl.init(m, d, kp=p["kp"], damping_ratio=p["damping_ratio"]), g.init(m, d))
        obs = lambda m_, d_: (d_.site_xpos[arm.site_id], d_.ctrl[np.asarray(arm.actuator_idx)])  # noqa: E731
        if checkpoint == "none":
            _, _, (x, u) = sim.rollout(m, d, stack, states, p["actions"], substeps, observe=obs)
        else:
            _, _, (x, u) = differentiable.rollout(m, d, stack, states, p["actions"], substeps, observe=obs,
                                                  checkpoint=checkpoint)
        return jnp.mean(jnp.sum((x - tgt) ** 2, -1)) + 1e-6 * jnp.mean(jnp.sum(u ** 2, -1))

    def loss(p):
        return jnp.mean(jax.vmap(one)(p, d0, target))

    def trajectory(p):
        """End-effector positions (B, steps, 3) m of the forward rollout."""
        def tr(p, d):
            states = (ctrl.init(m, d, kp=p["kp"], damping_ratio=p["damping_ratio"]), g.init(m, d))
            return sim.rollout(m, d, stack, states, p["actions"], substeps,
                               observe=lambda m_, d_: d_.site_xpos[arm.site_id])[2]
        return jax.vmap(tr)(p, d0)

    return jax, params, loss, trajectory


def run_one(a) -> dict:
    jax, params, loss, trajectory = _setup(a.batch, a.steps, a.substeps, a.dtype, a.checkpoint, a.solver,
                                           a.adjoint, a.distribution)
    row = dict(checkpoint=a.checkpoint, batch=a.batch, steps=a.steps, substeps=a.substeps, dtype=a.dtype,
               solver=a.solver, adjoint=a.adjoint, distribution=a.distribution or "init_sigma0.2")
    t = time.perf_counter()
    fwd = jax.jit(loss).lower(params).compile()
    row["compile_forward_s"] = time.perf_counter() - t
    t = time.perf_counter()
    vg = jax.jit(jax.value_and_grad(loss)).lower(params).compile()
    row["compile_grad_s"] = time.perf_counter() - t
    try:
        row["xla_temp_gib"] = vg.memory_analysis().temp_size_in_bytes / 2**30
    except Exception:  # memory_analysis is not on every backend
        row["xla_temp_gib"] = None
    if a.compile_only:
        return row
    jax.block_until_ready(fwd(params))
    tf, tg = [], []
    for _ in range(a.repeats):  # alternated, so that a slow phase of a shared CPU hits both
        t = time.perf_counter()
        jax.block_until_ready(fwd(params))
        tf.append(time.perf_counter() - t)
        t = time.perf_counter()
        val, grad = vg(params)
        jax.block_until_ready(grad)
        tg.append(time.perf_counter() - t)
    row["forward_s"], row["grad_s"] = min(tf), min(tg)
    row["forward_all_s"], row["grad_all_s"] = tf, tg
    row["ratio"] = row["grad_s"] / row["forward_s"]
    if a.save_grad:
        import numpy as np

        x = jax.jit(trajectory)(params)
        np.savez(a.save_grad, x=np.asarray(x), **{k: np.asarray(v) for k, v in grad.items()}, loss=float(val))
    row["finite"] = bool(all(bool(jax.numpy.all(jax.numpy.isfinite(x))) for x in jax.tree.leaves(grad)))
    row["peak_rss_gib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    row["device"] = str(jax.devices()[0].device_kind)
    row["jax"] = jax.__version__
    return row


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batch", type=int, default=1024)
    p.add_argument("--steps", type=int, default=100, help="policy steps")
    p.add_argument("--substeps", type=int, default=25)
    p.add_argument("--dtype", default="float32", choices=["float32", "float64"])
    p.add_argument("--checkpoint", nargs="+", default=["substep"],
                   choices=["substep", "nested", "policy_step", "none"])
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--distribution", default=None, choices=["home_0.2", "home_0.5", "uniform", "singular"],
                   help="joint states from mjx_ctrl.states (zero velocity); default: σ 0.2 rad about the init "
                        "pose, unclipped (the recorded rows)")
    p.add_argument("--solver", nargs="+", default=["implicit"], choices=["implicit", "unrolled"],
                   help="implicit: the shipped 5-iteration solve with its implicit derivative; unrolled: "
                        "opt.iterations = 1 differentiated through MJX's solve (compared: trajectory and gradient)")
    p.add_argument("--adjoint", nargs="+", default=["dense"], choices=["dense", "mjx"],
                   help="dense: mjx_ctrl.adjoint's tangents of MJX's tree sweeps (what ships); mjx: MJX's stages "
                        "differentiated as they are (the comparison; same values)")
    p.add_argument("--save-grad", default=None, help=argparse.SUPPRESS)
    p.add_argument("--compile-only", action="store_true", help="compile and report XLA temp memory only")
    p.add_argument("--json", default=None)
    p.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.one:
        a.checkpoint, a.solver, a.adjoint = a.checkpoint[0], a.solver[0], a.adjoint[0]
        print("ROW " + json.dumps(run_one(a)), flush=True)
        return
    rows, saved = [], {}
    tmp = tempfile.mkdtemp()
    for solver, mode, adj in ((s, c, j) for s in a.solver for c in a.checkpoint for j in a.adjoint):
        saved[solver, mode] = os.path.join(tmp, f"{solver}_{mode}.npz")
        cmd = [sys.executable, __file__, "--one", "--checkpoint", mode, "--solver", solver, "--adjoint", adj] + (
            ["--save-grad", saved[solver, mode]] if len(a.solver) > 1 else []) + sum(
            ([f"--{k}", str(getattr(a, k))] for k in ("batch", "steps", "substeps", "dtype", "repeats")), []) + (
            ["--distribution", a.distribution] if a.distribution else [])
        if a.compile_only:
            cmd.append("--compile-only")
        out = subprocess.run(cmd, capture_output=True, text=True)
        row = next((json.loads(l[4:]) for l in out.stdout.splitlines() if l.startswith("ROW ")), None)
        if row is None:
            row = dict(checkpoint=mode, solver=solver, error=(out.stderr.strip().splitlines() or ["?"])[-1])
        rows.append(row)
        print(json.dumps(row), flush=True)
    if len(a.solver) > 1 and len(a.adjoint) == 1 and not a.compile_only:
        import numpy as np

        for mode in a.checkpoint:
            ref, alt = (np.load(saved[s, mode]) for s in ("implicit", "unrolled"))
            err = np.linalg.norm(alt["x"] - ref["x"], axis=-1)  # (B, steps) m
            cmp = dict(checkpoint=mode, ee_error_mean_mm=1e3 * float(err.mean()),
                       ee_error_p95_mm=1e3 * float(np.percentile(err, 95)), ee_error_max_mm=1e3 * float(err.max()),
                       loss_implicit=float(ref["loss"]), loss_unrolled=float(alt["loss"]))
            for k in ("kp", "damping_ratio", "actions"):
                g0, g1 = ref[k], alt[k]
                cmp[f"grad_{k}_rel_diff"] = float(np.linalg.norm(g1 - g0) / np.linalg.norm(g0))
                cmp[f"grad_{k}_cosine"] = float(np.sum(g0 * g1) / (np.linalg.norm(g0) * np.linalg.norm(g1)))
            rows.append(dict(comparison="unrolled vs implicit", **cmp))
            print(json.dumps(rows[-1]), flush=True)
    keys = ["solver", "adjoint", "checkpoint", "batch", "steps", "dtype", "compile_forward_s", "compile_grad_s",
            "forward_s", "grad_s", "ratio", "xla_temp_gib", "peak_rss_gib", "finite"]
    print("| " + " | ".join(keys) + " |\n|" + "---|" * len(keys))
    for r in (r for r in rows if "comparison" not in r):
        print("| " + " | ".join(f"{r[k]:.3g}" if isinstance(r.get(k), float) else str(r.get(k, "")) for k in keys) + " |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(dict(rows=rows, machine=platform.processor() or platform.machine()), f, indent=1)


if __name__ == "__main__":
    main()
