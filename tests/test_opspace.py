"""The branch-free operational-space math: small factorisations, Λ against numpy's pinv, rank loss, the
float32 accuracy promise at every state distribution, and no data-dependent control flow."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

import mjx_ctrl
from mjx_ctrl import arm as arm_lib
from mjx_ctrl import linalg, models, sim, states
from mjx_ctrl.controllers import opspace
from conftest import panda_arm, precision, prepare_batch, put, ur5e_arm

g = np.random.default_rng(7)


def _spd(n, B):
    s = g.normal(size=(B, n, n))
    return s @ s.transpose(0, 2, 1) + 0.1 * np.eye(n)


def test_small_products_and_factorisations():
    """mm / mv / tmv equal ``@``; the unrolled Cholesky, triangular solves and the stacked QR equal numpy's
    (float64, under vmap)."""
    with precision("float64"):
        a, b, x = g.normal(size=(4, 6, 7)), g.normal(size=(4, 7, 3)), g.normal(size=(4, 7))
        np.testing.assert_allclose(linalg.mm(a, b), a @ b, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(linalg.mv(a, x), np.einsum("bij,bj->bi", a, x), rtol=1e-12, atol=1e-12)
        y = g.normal(size=(4, 6))
        np.testing.assert_allclose(linalg.tmv(a, y), np.einsum("bji,bj->bi", a, y), rtol=1e-12, atol=1e-12)
        spd = _spd(7, 4)
        L, r = jax.vmap(linalg.cholesky)(jnp.asarray(spd))
        np.testing.assert_allclose(L, np.linalg.cholesky(spd), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(r, 1 / np.diagonal(np.linalg.cholesky(spd), axis1=1, axis2=2), rtol=1e-10)
        b = g.normal(size=(4, 7, 6))
        np.testing.assert_allclose(jax.vmap(linalg.solve_lower)(L, r, jnp.asarray(b)),
                                   np.linalg.solve(np.linalg.cholesky(spd), b), rtol=1e-9, atol=1e-12)
        w, dd = g.normal(size=(4, 7, 6)), np.abs(g.normal(size=(4, 6)))
        R, r = jax.vmap(linalg.qr_r)(jnp.asarray(w), jnp.asarray(dd))
        R = np.asarray(R)
        assert np.all(np.tril(R, -1) == 0) and np.all(np.diagonal(R, axis1=1, axis2=2) > 0)
        gram = w.transpose(0, 2, 1) @ w + dd[:, :, None] * np.eye(6)
        np.testing.assert_allclose(R.transpose(0, 2, 1) @ R, gram, rtol=1e-10, atol=1e-10)
        X = np.asarray(jax.vmap(linalg.upper_inverse)(jnp.asarray(R), r))
        assert np.all(np.tril(X, -1) == 0)
        np.testing.assert_allclose(X, np.linalg.inv(R), rtol=1e-9, atol=1e-12)


def _lam_inv(M, J):
    return J @ np.linalg.solve(M, J.T)


@pytest.mark.parametrize("method", ["qr", "eigh"])
def test_lambda_equals_numpy_pinv_at_regular_states(method):
    """Λ_full, Λ_pos, Λ_ori = robosuite's ``np.linalg.pinv`` of J M⁻¹ Jᵀ and its blocks (float64, 1e-9)."""
    with precision("float64"):
        M, J = _spd(7, 16), g.normal(size=(16, 6, 7))
        f = jax.jit(jax.vmap(lambda M, J: opspace.factor(M, J, opspace.default_rtol(M.dtype, method), method).matrices()))
        full, pos, ori = (np.asarray(x) for x in f(jnp.asarray(M), jnp.asarray(J)))
        for b in range(16):
            a = _lam_inv(M[b], J[b])
            for got, ref in ((full[b], np.linalg.pinv(a, rcond=1e-15)), (pos[b], np.linalg.pinv(a[:3, :3], rcond=1e-15)),
                             (ori[b], np.linalg.pinv(a[3:, 3:], rcond=1e-15))):
                np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_rank_loss_behaves_like_the_pseudo_inverse():
    """J of exact rank 5: a task acceleration in the range of J M⁻¹ Jᵀ gets the torque of its pseudo-inverse
    (float64); a unit task acceleration along the lost direction gets a torque within the filter's bound
    0.8 |L| / √δ whatever the rounding left of the lost eigenvalue, and (float64) a smaller one than along the
    weakest direction kept; all finite (float32 and float64)."""
    for dtype in ("float64", "float32"):
        with precision(dtype):
            M = _spd(7, 8)
            J = g.normal(size=(8, 6, 7))
            J[:, 5] = J[:, 0] - 2 * J[:, 3]  # row 5 dependent: rank 5
            dt = jnp.float64 if dtype == "float64" else jnp.float32
            rtol = opspace.default_rtol(dt)

            def one(M, J, F):
                ts = opspace.factor(M, J, rtol)
                return ts.matrices()[0], opspace.task_torque(ts, F[:3], F[3:], uncoupled=False)

            for b in range(8):
                a = _lam_inv(M[b], J[b])
                w, v = np.linalg.eigh(a)
                null, reg = v[:, 0], v[:, 1]
                lam, tau_null = jax.jit(one)(jnp.asarray(M[b], dt), jnp.asarray(J[b], dt), jnp.asarray(null, dt))
                _, tau_reg = jax.jit(one)(jnp.asarray(M[b], dt), jnp.asarray(J[b], dt), jnp.asarray(reg, dt))
                assert np.all(np.isfinite(lam)) and np.all(np.isfinite(tau_null))
                # bounded: |Jᵀ Λ| <= |L| max_σ σ(σ² + 2δ)/(σ² + δ)² <= 0.8 |L| / √δ on every direction
                wj = np.linalg.solve(np.linalg.cholesky(M[b]), J[b].T)
                delta = rtol * min((wj[:, :3] ** 2).sum(), (wj[:, 3:] ** 2).sum())
                bound = 0.8 * np.linalg.norm(np.linalg.cholesky(M[b]), 2) / np.sqrt(delta)
                assert np.linalg.norm(tau_null) <= bound, (dtype, b)
                if dtype == "float64":  # where rounding leaves the lost eigenvalue far below δ
                    assert np.linalg.norm(tau_null) < np.linalg.norm(tau_reg), (dtype, b)
                if dtype == "float64":  # a task acceleration in the range: robosuite's Jᵀ pinv(a) F
                    F = a @ np.random.default_rng(b).normal(size=6)
                    ref = J[b].T @ np.linalg.pinv(a, rcond=1e-12) @ F
                    _, tau = jax.jit(one)(jnp.asarray(M[b]), jnp.asarray(J[b]), jnp.asarray(F))
                    np.testing.assert_allclose(tau, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())


def _arm(robot):
    if robot == "panda":
        mj, arm, _ = panda_arm()
        return mj, arm
    return ur5e_arm()


@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_float32_matches_float64_at_every_state_distribution(robot):
    """OSC_POSE float32 torques within 1e-3 (1 + |τ|) of float64 wherever cond(J M⁻¹ Jᵀ) <= 1e6, at every
    distribution of mjx_ctrl.states (64 states each), and finite everywhere, exact-singular neighbourhoods
    included."""
    mj, arm = _arm(robot)
    ctrl = mjx_ctrl.make("OSC_POSE", arm)
    B = 64
    out = {}
    for kind in states.DISTRIBUTIONS:
        q, qd = states.for_robot(robot, kind, B, seed=3)
        qpos, qvel = np.tile(mj.qpos0, (B, 1)), np.zeros((B, mj.nv))
        qpos[:, list(arm.qpos_idx)], qvel[:, list(arm.dof_idx)] = q, qd
        qpos, qvel = qpos.astype(np.float32), qvel.astype(np.float32)
        act = np.random.default_rng(1).uniform(-1, 1, (B, 6)).astype(np.float32)
        res = {}
        for dtype in ("float64", "float32"):
            with precision(dtype):
                m = put(mj)
                d = prepare_batch(m, qpos.astype(np.float64), qvel.astype(np.float64))
                a = jax.vmap(lambda d: arm_lib.read(arm, m, d))(d)
                res[dtype] = np.asarray(jax.jit(jax.vmap(
                    lambda d, x: ctrl.torque(ctrl.set_goal(ctrl.init(m, d), m, d, x), m, d)[0]))(d, act), np.float64)
                if dtype == "float64":
                    J = np.concatenate([np.asarray(a.J_pos), np.asarray(a.J_ori)], 1)
                    w = np.linalg.eigvalsh(J @ np.linalg.solve(np.asarray(a.M), J.transpose(0, 2, 1)))
                    cond = w[:, -1] / np.maximum(w[:, 0], 1e-300)
        assert np.all(np.isfinite(res["float32"])), kind
        rel = (np.abs(res["float32"] - res["float64"]) / (1 + np.abs(res["float64"]))).max(axis=1)
        ok = cond <= 1e6
        out[kind] = (ok.mean(), rel[ok].max() if ok.any() else 0.0)
        assert np.all(rel[ok] <= 1e-3), (kind, rel[ok].max(), cond[ok][np.argmax(rel[ok])])
    assert out["uniform"][0] > 0.5 and out["home_0.2"][0] == 1.0, out


def _primitives(jaxpr, acc):
    for eqn in jaxpr.eqns:
        acc.add(eqn.primitive.name)
        for p in eqn.params.values():
            for sub in (p if isinstance(p, (list, tuple)) else [p]):
                if hasattr(sub, "jaxpr") and hasattr(sub.jaxpr, "eqns"):
                    _primitives(sub.jaxpr, acc)
                elif hasattr(sub, "eqns"):
                    _primitives(sub, acc)
    return acc


@pytest.mark.parametrize("name", ["OSC_POSE", "OSC_POSITION", "IK_POSE"])
def test_no_data_dependent_control_flow(name):
    """The batched controller (set_goal and torque, from prepared data) has no cond, switch, while, scan,
    custom_vmap or host callback: one instruction stream for every arm state."""
    mj, arm, _ = panda_arm()
    m = put(mj)
    ctrl = mjx_ctrl.make(name, arm)
    d = prepare_batch(m, np.tile(mj.qpos0, (4, 1)), np.zeros((4, mj.nv)))

    def step(d, a):
        s = ctrl.set_goal(ctrl.init(m, d), m, d, a)
        return ctrl.torque(s, m, d)[0]

    jaxpr = jax.make_jaxpr(jax.vmap(step))(d, jnp.zeros((4, ctrl.action_dim)))
    prims = _primitives(jaxpr.jaxpr, set())
    banned = {"cond", "while", "scan", "custom_vmap_call", "pure_callback", "io_callback"}
    assert not prims & banned, prims & banned


def test_rtol_zero_is_the_plain_inverse():
    """pinv_rtol = 0: no regularisation, Λ = (J M⁻¹ Jᵀ)⁻¹ exactly at regular states (float64)."""
    with precision("float64"):
        M, J = _spd(7, 4), g.normal(size=(4, 6, 7))
        full = np.asarray(jax.vmap(lambda M, J: opspace.factor(M, J, 0.0).matrices()[0])(jnp.asarray(M), jnp.asarray(J)))
        for b in range(4):
            np.testing.assert_allclose(full[b], np.linalg.inv(_lam_inv(M[b], J[b])), rtol=1e-9)
    with pytest.raises(ValueError, match="pinv_method"):
        opspace.factor(jnp.eye(7), jnp.ones((6, 7)), 1e-9, "svd")
