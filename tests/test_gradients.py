"""Gradients of every controller's torques by default: forward and reverse mode, and vmap of them, w.r.t.
the joint state (through MJX's ``sim.prepare``), the action, goals and gains; central finite differences at
a regular pose (float64), finite values at exactly singular ones (float32 and float64).

MJX's part of the chain (q, q̇ -> mjx.Data) is differentiated once per model and shared by the controllers
(its compile is most of the cost); one test runs ``jax.grad`` end to end through ``sim.prepare``.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.flatten_util import ravel_pytree
from mujoco import mjx

import mjx_ctrl
from mjx_ctrl import compat, models, sim
from conftest import panda_arm, precision, put, ur5e_arm

# robosuite rounds the OSC goal orientation to float32 (quirk goal_ori_float32): a staircase that finite
# differences cannot see through; its derivative is the identity (test below), so FD checks run without it.
SMOOTH = compat.Quirks(goal_ori_float32=False)
NAMES = ["OSC_POSE", "OSC_POSITION", "IK_POSE", "JOINT_POSITION", "JOINT_VELOCITY", "JOINT_TORQUE"]


def _robot(robot):
    if robot == "panda":
        mj, arm, _ = panda_arm()
        return mj, arm, np.asarray(models.PANDA_INIT_QPOS)
    mj, arm = ur5e_arm()
    return mj, arm, np.asarray(models.UR5E_INIT_QPOS)


@functools.lru_cache(maxsize=None)
def _chain(robot, x64):
    """MJX's part, per robot and dtype: ``prep(q, q̇) -> d`` jitted, its JVP and VJP jitted, and ``prep`` itself."""
    mj, arm, home = _robot(robot)
    m = put(mj)
    d0 = mjx.make_data(m)
    qi, di = np.asarray(arm.qpos_idx), np.asarray(arm.dof_idx)

    def prep(q, qd):
        return sim.prepare(m, d0.replace(qpos=d0.qpos.at[qi].set(q), qvel=d0.qvel.at[di].set(qd)))

    def vjp(q, qd, ct):
        d, back = jax.vjp(prep, q, qd)
        return back(_with_float0(ct, d))

    return m, arm, home, jax.jit(prep), jax.jit(lambda q, qd, tq, tqd: jax.jvp(prep, (q, qd), (tq, tqd))), jax.jit(vjp), prep


def _with_float0(ct, primal):
    """Cotangents with float0 zeros for the integer leaves (as jax.vjp wants them)."""
    return jax.tree.map(lambda c, p: c if jnp.issubdtype(p.dtype, jnp.inexact)
                        else np.zeros(p.shape, jax.dtypes.float0), ct, primal)


def _floats_only(tree):
    """float0 / integer leaves -> float zeros of the same shape (to pass between jitted functions)."""
    return jax.tree.map(lambda x: x if jnp.issubdtype(x.dtype, jnp.inexact) else jnp.zeros(x.shape), tree)


def _fd(f, x, h=1e-6):
    return np.stack([np.asarray(f(x.at[i].add(h)) - f(x.at[i].add(-h))) / (2 * h) for i in range(x.shape[0])], -1)


def _close(ad, fd, tol):
    scale = np.maximum(1.0, np.abs(fd).max(axis=-1, keepdims=True))  # per torque row
    err = np.abs(np.asarray(ad) - fd) / scale
    assert err.max() <= tol, err.max()


def _float_state(state):
    """(flat float leaves, rebuild) of a controller state: goals, gains, buffers; ints/bools held fixed."""
    leaves, tree = jax.tree.flatten(state)
    is_f = [jnp.issubdtype(x.dtype, jnp.floating) for x in leaves]
    flat, unravel = ravel_pytree([x for x, f in zip(leaves, is_f) if f])

    def rebuild(v):
        it = iter(unravel(v))
        return jax.tree.unflatten(tree, [next(it) if f else x for x, f in zip(leaves, is_f)])

    return flat, rebuild


@pytest.mark.parametrize("name", NAMES)
def test_gradients_match_finite_differences(name):
    """d τ / d (q, q̇, action) by forward mode and by reverse mode (each torque row's gradient), chained
    through sim.prepare, equal central differences to 1e-5 relative (float64, a regular Panda pose); the
    controller's reverse mode under vmap equals it unbatched; d τ / d (goals, gains) matches too."""
    with precision("float64"):
        m, arm, home, prep, prep_jvp, prep_vjp, _ = _chain("panda", True)
        ctrl = mjx_ctrl.make(name, arm, **({"quirks": SMOOTH} if name.startswith("OSC") else {}))
        g = np.random.default_rng(2)
        q, qd = jnp.asarray(home + g.normal(0, 0.1, home.shape)), jnp.asarray(g.normal(0, 0.2, home.shape))
        act = jnp.asarray(g.uniform(-0.5, 0.5, ctrl.action_dim))
        n = arm.n

        def tau(d, a):
            return ctrl.torque(ctrl.set_goal(ctrl.init(m, d), m, d, a), m, d)[0]

        tau_j = jax.jit(tau)
        jvp = jax.jit(lambda d, a, dd, da: jax.jvp(tau, (d, a), (dd, da))[1])
        vjp = jax.jit(lambda d, a, ct: _floats_only(jax.vjp(tau, d, a)[1](ct)))
        d = prep(q, qd)
        x = jnp.concatenate([q, qd, act])

        def f(x):
            return tau_j(prep(x[:n], x[n:2 * n]), x[2 * n:])

        fd = _fd(f, x)
        fwd = []
        for i in range(x.shape[0]):
            e = jnp.zeros_like(x).at[i].set(1.0)
            _, dd = prep_jvp(q, qd, e[:n], e[n:2 * n])
            fwd.append(np.asarray(jvp(d, act, dd, e[2 * n:])))
        _close(np.stack(fwd, -1), fd, 1e-5)
        rev = []
        for k in range(n):
            ct_d, ct_a = vjp(d, act, jnp.zeros(n).at[k].set(1.0))
            ct_q, ct_qd = prep_vjp(q, qd, ct_d)
            rev.append(np.concatenate([ct_q, ct_qd, ct_a]))
        _close(np.stack(rev), fd, 1e-5)
        # vmap of the controller's reverse mode (w.r.t. the action) equals the unbatched one
        w = jnp.asarray(g.normal(size=n))
        grad_a = jax.grad(lambda d, a: jnp.sum(w * tau(d, a)), argnums=1)
        batched = jax.jit(jax.vmap(grad_a, in_axes=(None, 0)))(d, jnp.stack([act, 0.5 * act]))
        np.testing.assert_allclose(batched[0], jax.jit(grad_a)(d, act), rtol=1e-10, atol=1e-12)
        # goals and gains: the controller state after set_goal
        s = ctrl.set_goal(ctrl.init(m, d), m, d, act)
        sflat, rebuild = _float_state(s)

        def fs(v):
            return ctrl.torque(rebuild(v), m, d)[0]

        js = np.asarray(jax.jit(jax.jacfwd(fs))(sflat))
        assert np.abs(js).max() > 0
        _close(js, _fd(jax.jit(fs), sflat), 1e-5)


@pytest.mark.parametrize("robot, dtype", [("ur5e", "float32"), ("panda", "float64")])
def test_gradients_are_finite_at_exact_singularities(robot, dtype):
    """OSC_POSE, OSC_POSITION, IK_POSE: forward and reverse derivatives of the torques w.r.t. the MJX data
    (everything the arm state is read from) and the action are finite at the exactly singular poses (the
    UR5e's three in float32, the stretched Panda in float64; each compile is ~10 s)."""
    poses = list(models.UR5E_SINGULAR_QPOS.values()) if robot == "ur5e" else [models.PANDA_STRETCHED_QPOS]
    with precision(dtype):
        m, arm, home, prep, _, _, _ = _chain(robot, dtype == "float64")
        dt = jnp.float64 if dtype == "float64" else jnp.float32
        for name in ("OSC_POSE", "OSC_POSITION", "IK_POSE"):
            ctrl = mjx_ctrl.make(name, arm)

            def tau(d, a):
                return ctrl.torque(ctrl.set_goal(ctrl.init(m, d), m, d, a), m, d)[0]

            both = jax.jit(lambda d, a: (jax.jacfwd(tau, argnums=1)(d, a), _floats_only(
                jax.vjp(tau, d, a)[1](jnp.ones(arm.n, dt)))))
            for p in poses:
                d = prep(jnp.asarray(p, dt), jnp.full(len(p), 0.1, dt))
                out = both(d, jnp.full(ctrl.action_dim, 0.3, dt))
                assert all(np.all(np.isfinite(np.asarray(o))) for o in jax.tree.leaves(out)), (dtype, name, p)


def test_jax_grad_through_sim_prepare_end_to_end():
    """``jax.grad`` of a loss of the default OSC_POSE's torques w.r.t. the joint positions, straight through
    ``sim.prepare`` (float32): finite at a UR5e wrist singularity; at a regular pose equal to the chained
    pieces."""
    m, arm, home, prep, _, prep_vjp, prep_raw = _chain("ur5e", False)
    ctrl = mjx_ctrl.make("OSC_POSE", arm)
    qd = jnp.full(6, 0.1, jnp.float32)
    act = jnp.full(6, 0.3, jnp.float32)

    def tau(d):
        return ctrl.torque(ctrl.set_goal(ctrl.init(m, d), m, d, act), m, d)[0]

    grad = jax.jit(jax.grad(lambda q: jnp.sum(tau(prep_raw(q, qd)) ** 2)))
    assert np.all(np.isfinite(grad(jnp.asarray(models.UR5E_SINGULAR_QPOS["wrist"], jnp.float32))))
    q = jnp.asarray(home + 0.1, jnp.float32)
    gq = grad(q)
    d = prep(q, qd)
    ct_d = jax.jit(lambda d: _floats_only(jax.vjp(tau, d)[1](2 * tau(d))[0]))(d)  # jitted: ~650 one-op programs
    np.testing.assert_allclose(gq, prep_vjp(q, qd, ct_d)[0], rtol=1e-3, atol=1e-3 * float(np.abs(gq).max()))


def test_float32_goal_rounding_differentiates_as_the_identity():
    """OSC_POSE with robosuite's float32 goal-orientation rounding: the same action Jacobian as without it,
    to the rounding (float64)."""
    with precision("float64"):
        m, arm, home, prep, _, _, _ = _chain("panda", True)
        d = prep(jnp.asarray(home + 0.05), jnp.full(7, 0.1))
        a = jnp.asarray([0.2, -0.1, 0.3, 0.4, -0.2, 0.1])
        outs = []
        for quirks in ("robosuite", SMOOTH):
            ctrl = mjx_ctrl.make("OSC_POSE", arm, quirks=quirks)
            outs.append(np.asarray(jax.jit(jax.jacfwd(
                lambda a: ctrl.torque(ctrl.set_goal(ctrl.init(m, d), m, d, a), m, d)[0]))(a)))
        np.testing.assert_allclose(outs[0], outs[1], rtol=1e-5, atol=1e-5 * np.abs(outs[1]).max())


def test_critical_damping_has_a_finite_derivative_at_zero_stiffness():
    """kd = 2√kp·ζ (robosuite's) with d kd / d kp finite at kp = 0: a variable-impedance kp clipped to its
    lower limit 0 (clip's derivative 0) times √'s infinite slope would make the gradient NaN."""
    from mjx_ctrl import base

    kp = jnp.asarray([0.0, 4.0, 150.0])
    np.testing.assert_allclose(base.critical_damping(kp, 0.5), 2 * np.sqrt(np.asarray(kp)) * 0.5)
    g = jax.grad(lambda a: jnp.sum(base.critical_damping(jnp.clip(a, 0.0, 300.0), 1.0)))(jnp.asarray([-1.0, 4.0, 0.0]))
    assert np.all(np.isfinite(np.asarray(g))) and float(g[1]) == pytest.approx(1 / 2.0)
