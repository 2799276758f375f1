"""The dense adjoint of MJX's tree sweeps (mjx_ctrl.adjoint): MJX's values, MJX's gradients."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import precision
from mujoco import mjx
from mujoco.mjx._src import support

from mjx_ctrl import adjoint, differentiable, models


def _mjx_prepare(m, d):
    return mjx.fwd_velocity(m, mjx.fwd_position(m, d))


def _adjoint_prepare(m, d):
    return adjoint.fwd_velocity(m, adjoint.fwd_position(m, d))


@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_prepare_values_and_gradients_equal_mjx(robot):
    """fwd_position + fwd_velocity: every output bit for bit; gradients w.r.t. joint positions and velocities,
    link masses and inertias, and a kinematic model field (body_pos: MJX's own tangent) within 1e-10."""
    with precision("float64"):
        mj = models.panda() if robot == "panda" else models.ur5e()
        m = mjx.put_model(mj)
        assert adjoint.supported(m)
        rng = np.random.default_rng(3)
        q = jnp.asarray(mj.qpos0 + rng.normal(0, 0.5, (4, mj.nq)))  # 4 worlds, joints σ 0.5 rad about qpos0
        v = jnp.asarray(rng.normal(0, 1.0, (4, mj.nv)))  # rad/s

        def run(f, q, v, bm, bi, bp):
            mm = differentiable.with_params(m, body_mass=bm, body_inertia=bi).replace(body_pos=bp)
            return f(mm, mjx.make_data(mm).replace(qpos=q, qvel=v))

        args = (q, v, m.body_mass, m.body_inertia, m.body_pos)
        # jitted: op by op the two robots compiled ~4,000 one-op programs (150 s against 58 s jitted)
        a = jax.jit(jax.vmap(lambda q, v: run(_adjoint_prepare, q, v, *args[2:])))(q, v)
        b = jax.jit(jax.vmap(lambda q, v: run(_mjx_prepare, q, v, *args[2:])))(q, v)
        for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y))

        keys = ("subtree_com", "cdof", "xipos", "xpos", "site_xpos", "geom_xmat", "xquat", "xanchor", "cvel",
                "cdof_dot", "qfrc_bias")
        w = {k: jnp.asarray(rng.normal(size=np.shape(getattr(b, k))[1:])) for k in keys}
        wm = jnp.asarray(rng.normal(size=(mj.nv, mj.nv)))

        def loss(f, q, v, bm, bi, bp):
            def one(q, v):
                o = run(f, q, v, bm, bi, bp)
                return (sum(jnp.sum(w[k] * getattr(o, k)) for k in w) + jnp.sum(wm * support.full_m(m, o))
                        + jnp.sum(o._impl.qLD ** 2) + jnp.sum(o._impl.actuator_moment ** 2))
            return jnp.sum(jax.vmap(one)(q, v))

        g1 = jax.jit(jax.grad(lambda *x: loss(_adjoint_prepare, *x), argnums=(0, 1, 2, 3, 4)))(*args)
        g2 = jax.jit(jax.grad(lambda *x: loss(_mjx_prepare, *x), argnums=(0, 1, 2, 3, 4)))(*args)
        for name, x, y in zip(("qpos", "qvel", "body_mass", "body_inertia", "body_pos"), g1, g2):
            assert np.all(np.isfinite(np.asarray(x))), name
            np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-10,
                                       atol=1e-10 * float(jnp.max(jnp.abs(y))), err_msg=name)
            assert float(jnp.max(jnp.abs(y))) > 0, name

        # forward mode: a joint-space tangent through both
        dq, dv = (jnp.asarray(rng.normal(size=x.shape)) for x in (q, v))
        def tangent(f):
            return jax.jit(lambda q, v: jax.jvp(lambda q, v: loss(f, q, v, *args[2:]), (q, v), (dq, dv))[1])(q, v)

        t1, t2 = tangent(_adjoint_prepare), tangent(_mjx_prepare)
        np.testing.assert_allclose(float(t1), float(t2), rtol=1e-10)


def test_models_with_free_joints_keep_mjx():
    m = mjx.put_model(models.panda_cube())
    assert not adjoint.supported(m)
