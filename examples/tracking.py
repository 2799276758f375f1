"""The differentiable objective shared by the gain-tuning and system-identification examples.

B Panda arms (the shipped model, OSC_POSE with absolute world-frame targets + GRIP) each track one target
pose for T policy steps of S substeps, from their own initial joints. One function of

    theta = {log_kp (6,), log_damping_ratio (6,), log_mass_scale (7,), log_damping_scale (7,)}
    batch = {q0 (B, 7) rad, target (B, 7) [pos m, axis-angle rad, grip], q_rec (B, T, 7) rad,
             qd_rec (B, T, 7) rad/s, tau_rec (B, T, 7) N·m, weights (3,) [tracking, torque, fit]}

returns ``loss = w0 · mean |x - x_target|² (m²) + w1 · mean |τ|² + w2 · fit`` with
``fit = mean |q - q_rec|² + 1e-2 mean |q̇ - q̇_rec|² + 1e-4 mean |τ - τ_rec|²``, and the trajectories
``(x (B, T, 3), q (B, T, 7), qd (B, T, 7), tau (B, T, 7))`` after each policy step (τ: the arm's applied
torque). Float64 under ``jax_enable_x64`` (the examples set it: identification resolves small effects). The link masses (bodies of joints 1-7) and the arm joints' damping are the nominal model's
times ``exp(log_*_scale)``. Gains are shared by all arms (one gain set to tune); :func:`problem` jits
``value_and_grad`` of it once for a (B, T, S), so both examples reuse one compile.
"""

from __future__ import annotations

import argparse
import functools
import json

import jax
import jax.numpy as jnp
import numpy as np

import mjx_ctrl  # before mujoco.mjx: keeps MJX's optional-backend import notices quiet
from mjx_ctrl import differentiable, models, sim
from mujoco import mjx


@functools.lru_cache(maxsize=None)
def problem(B: int, T: int, S: int = 25):
    """``(value_and_grad(objective, has_aux=True) jitted, helpers)`` for B arms, T policy steps, S substeps."""
    mj = models.panda()
    arm, grip = models.panda_arms(mj)
    m0 = mjx.put_model(mj)
    ctrl = mjx_ctrl.make("OSC_POSE", arm, input_type="absolute", input_ref_frame="world", kp_limits=(0, 1e4))
    stack = sim.Stack.of(ctrl, mjx_ctrl.make("GRIP", grip))
    qi, di, ai = (np.asarray(x) for x in (arm.qpos_idx, arm.dof_idx, arm.actuator_idx))
    links = np.asarray([mj.joint(j).bodyid[0] for j in arm.joints])
    d_home = mjx.make_data(m0).replace(qpos=jnp.asarray(mj.qpos0))

    def model(theta):
        mass = m0.body_mass.at[links].set(m0.body_mass[links] * jnp.exp(theta["log_mass_scale"]))
        damp = m0.dof_damping.at[di].set(m0.dof_damping[di] * jnp.exp(theta["log_damping_scale"]))
        return differentiable.with_params(m0, body_mass=mass, dof_damping=damp)

    def arm_loss(theta, m, q0, target, q_rec, qd_rec, tau_rec, w):
        d = d_home.replace(qpos=d_home.qpos.at[qi].set(q0))
        d, (_, gs) = sim.init(m, d, stack)
        s = ctrl.init(m, d, kp=jnp.exp(theta["log_kp"]), damping_ratio=jnp.exp(theta["log_damping_ratio"]))
        obs = lambda m_, d_: (d_.site_xpos[arm.site_id], d_.qpos[qi], d_.qvel[di], d_.ctrl[ai])  # noqa: E731
        actions = jnp.broadcast_to(target, (T, target.shape[0]))
        _, _, (x, q, qd, tau) = differentiable.rollout(m, d, stack, (s, gs), actions, S, observe=obs)
        track = jnp.mean(jnp.sum((x - target[:3]) ** 2, -1))
        effort = jnp.mean(jnp.sum(tau ** 2, -1))
        fit = (jnp.mean(jnp.sum((q - q_rec) ** 2, -1)) + 1e-2 * jnp.mean(jnp.sum((qd - qd_rec) ** 2, -1))
               + 1e-4 * jnp.mean(jnp.sum((tau - tau_rec) ** 2, -1)))
        return w[0] * track + w[1] * effort + w[2] * fit, (x, q, qd, tau)

    def objective(theta, batch):
        m = model(theta)
        per, aux = jax.vmap(arm_loss, in_axes=(None, None, 0, 0, 0, 0, 0, None))(
            theta, m, batch["q0"], batch["target"], batch["q_rec"], batch["qd_rec"], batch["tau_rec"],
            batch["weights"])
        return jnp.mean(per), aux

    def residuals(theta, batch):
        """The fit term as a residual vector (its squared norm / (B·T) is ``fit``), for Gauss-Newton."""
        m = model(theta)

        def one(q0, target, q_rec, qd_rec, tau_rec):
            _, (x, q, qd, tau) = arm_loss(theta, m, q0, target, q_rec, qd_rec, tau_rec, jnp.zeros(3))
            return jnp.concatenate([(q - q_rec).ravel(), 0.1 * (qd - qd_rec).ravel(), 1e-2 * (tau - tau_rec).ravel()])

        r = jax.vmap(one)(batch["q0"], batch["target"], batch["q_rec"], batch["qd_rec"], batch["tau_rec"])
        return r.ravel() / np.sqrt(B * T)

    def model_jacobian(theta, batch):
        """``(r, ∂r/∂[log_mass_scale, log_damping_scale])``: (R,), (R, 14), by forward mode (14 tangents)."""
        def f(x):
            return residuals(dict(theta, log_mass_scale=x[:7], log_damping_scale=x[7:]), batch)

        x = jnp.concatenate([theta["log_mass_scale"], theta["log_damping_scale"]])
        return f(x), jax.jacfwd(f)(x)

    helpers = dict(mj=mj, arm=arm, links=links, m0=m0, dof_idx=di, model_jacobian=jax.jit(model_jacobian))
    return jax.jit(jax.value_and_grad(objective, has_aux=True)), helpers


def nominal_theta(kp=150.0, damping_ratio=1.0) -> dict:
    """The shipped gains (robosuite's OSC defaults) and the nominal model (scales 1)."""
    return dict(log_kp=jnp.asarray(np.full(6, np.log(kp))),
                log_damping_ratio=jnp.asarray(np.full(6, np.log(damping_ratio))),
                log_mass_scale=jnp.asarray(np.zeros(7)), log_damping_scale=jnp.asarray(np.zeros(7)))


def random_batch(B: int, T: int, seed: int = 0, reach: float = 0.15) -> dict:
    """B arms near robosuite's init pose (σ 0.1 rad) with targets within ±``reach`` m of their start
    position, the start orientation held; the recorded trajectories zero (fill them for a fit)."""
    rng = np.random.default_rng(seed)
    mj = models.panda()
    arm, _ = models.panda_arms(mj)
    q0 = np.asarray(models.PANDA_INIT_QPOS) + rng.normal(0, 0.1, (B, 7))
    import mujoco

    target = np.zeros((B, 7))
    dm = mujoco.MjData(mj)
    for b in range(B):
        dm.qpos[:] = mj.qpos0
        dm.qpos[np.asarray(arm.qpos_idx)] = q0[b]
        mujoco.mj_kinematics(mj, dm)
        target[b, :3] = dm.site_xpos[arm.site_id] + rng.uniform(-reach, reach, 3)
        target[b, 3:6] = np.asarray(mjx_ctrl.rotations.mat_to_axis_angle(jnp.asarray(dm.site_xmat[arm.site_id].reshape(3, 3))))
    z = jnp.asarray(np.zeros((B, T, 7)))
    return dict(q0=jnp.asarray(q0), target=jnp.asarray(target), q_rec=z, qd_rec=z, tau_rec=z,
                weights=jnp.asarray(np.array([1.0, 0.0, 0.0])))


def example_main(argv, doc: str, run, plot, *, arms: int, iters: int, plot_name: str, lr=None) -> dict:
    """The examples' command line: sizes, ``--plot`` PNG, ``--json`` results; returns ``run``'s results."""
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--arms", type=int, default=arms)
    p.add_argument("--steps", type=int, default=10, help="policy steps")
    p.add_argument("--substeps", type=int, default=25)
    p.add_argument("--iters", type=int, default=iters)
    if lr is not None:
        p.add_argument("--lr", type=float, default=lr)
    p.add_argument("--float32", action="store_true",
                   help="float32 instead of float64 (about half the time and memory; fine for gain tuning, "
                        "too coarse for identifying small effects)")
    p.add_argument("--plot", default=plot_name)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    if a.float32:
        jax.config.update("jax_enable_x64", False)
    out = run(a.arms, a.steps, a.substeps, a.iters, **({"lr": a.lr} if lr is not None else {}))
    plot(out, a.plot)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return out
