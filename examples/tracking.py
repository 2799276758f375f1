"""The differentiable objective shared by the gain-tuning and system-identification examples.

B Panda arms (the shipped model, OSC_POSE with absolute world-frame targets + GRIP) each track one target
pose for T policy steps of S substeps, from their own initial joints. One function of

    theta = {log_kp (6,), log_damping_ratio (6,), log_mass_scale (7,), log_damping_scale (7,)}
    batch = {q0 (B, 7) rad, target (B, 7) [pos m, axis-angle rad, grip], q_rec (B, T, 7) rad,
             tau_rec (B, T, 7) N·m, weights (3,) [tracking, torque, fit]}

returns ``loss = w0 · mean |x - x_target|² (m²) + w1 · mean |τ|² + w2 · (mean |q - q_rec|² + 1e-4 mean |τ - τ_rec|²)``
and the trajectories ``(x (B, T, 3), q (B, T, 7), tau (B, T, 7))`` (after each policy step; τ is the arm's
applied torque). The link masses (bodies of joints 1-7) and the arm joints' damping are the nominal model's
times ``exp(log_*_scale)``. Gains are shared by all arms (one gain set to tune); :func:`problem` jits
``value_and_grad`` of it once for a (B, T, S), so both examples reuse one compile.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

import mjx_ctrl
from mjx_ctrl import differentiable, models, sim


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
    d_home = mjx.make_data(m0).replace(qpos=jnp.asarray(mj.qpos0, jnp.float32))

    def model(theta):
        mass = m0.body_mass.at[links].multiply(jnp.exp(theta["log_mass_scale"]))
        damp = m0.dof_damping.at[di].multiply(jnp.exp(theta["log_damping_scale"]))
        return differentiable.with_params(m0, body_mass=mass, dof_damping=damp)

    def arm_loss(theta, m, q0, target, q_rec, tau_rec, w):
        d = d_home.replace(qpos=d_home.qpos.at[qi].set(q0))
        d, (_, gs) = sim.init(m, d, stack)
        s = ctrl.init(m, d, kp=jnp.exp(theta["log_kp"]), damping_ratio=jnp.exp(theta["log_damping_ratio"]))
        obs = lambda m_, d_: (d_.site_xpos[arm.site_id], d_.qpos[qi], d_.ctrl[ai])  # noqa: E731
        actions = jnp.broadcast_to(target, (T, target.shape[0]))
        _, _, (x, q, tau) = differentiable.rollout(m, d, stack, (s, gs), actions, S, observe=obs)
        track = jnp.mean(jnp.sum((x - target[:3]) ** 2, -1))
        effort = jnp.mean(jnp.sum(tau ** 2, -1))
        fit = jnp.mean(jnp.sum((q - q_rec) ** 2, -1)) + 1e-4 * jnp.mean(jnp.sum((tau - tau_rec) ** 2, -1))
        return w[0] * track + w[1] * effort + w[2] * fit, (x, q, tau)

    def objective(theta, batch):
        m = model(theta)
        per, aux = jax.vmap(arm_loss, in_axes=(None, None, 0, 0, 0, 0, None))(
            theta, m, batch["q0"], batch["target"], batch["q_rec"], batch["tau_rec"], batch["weights"])
        return jnp.mean(per), aux

    helpers = dict(mj=mj, arm=arm, links=links, m0=m0, dof_idx=di)
    return jax.jit(jax.value_and_grad(objective, has_aux=True)), helpers


def nominal_theta(kp=150.0, damping_ratio=1.0) -> dict:
    """The shipped gains (robosuite's OSC defaults) and the nominal model (scales 1)."""
    return dict(log_kp=jnp.full(6, np.log(kp), jnp.float32),
                log_damping_ratio=jnp.full(6, np.log(damping_ratio), jnp.float32),
                log_mass_scale=jnp.zeros(7, jnp.float32), log_damping_scale=jnp.zeros(7, jnp.float32))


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
    f = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    return dict(q0=f(q0), target=f(target), q_rec=jnp.zeros((B, T, 7), jnp.float32),
                tau_rec=jnp.zeros((B, T, 7), jnp.float32), weights=f([1.0, 0.0, 0.0]))
