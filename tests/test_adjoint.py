"""The dense adjoint of MJX's composite-inertia stages (mjx_ctrl.adjoint): MJX's values, MJX's gradients."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import precision
from mujoco import mjx
from mujoco.mjx._src import support

from mjx_ctrl import adjoint, differentiable, models


@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_fwd_position_values_and_gradients_equal_mjx(robot):
    with precision("float64"):
        mj = models.panda() if robot == "panda" else models.ur5e()
        m = mjx.put_model(mj)
        assert adjoint.supported(m)
        rng = np.random.default_rng(3)
        q = jnp.asarray(mj.qpos0 + rng.normal(0, 0.5, (4, mj.nq)))  # 4 worlds, joints σ 0.5 rad about qpos0

        def run(f, q, bm, bi):
            mm = differentiable.with_params(m, body_mass=bm, body_inertia=bi)
            return f(mm, mjx.make_data(mm).replace(qpos=q))

        a = jax.vmap(lambda q: run(adjoint.fwd_position, q, m.body_mass, m.body_inertia))(q)
        b = jax.vmap(lambda q: run(mjx.fwd_position, q, m.body_mass, m.body_inertia))(q)
        for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y))

        w = {k: jnp.asarray(rng.normal(size=np.shape(getattr(b, k))[1:])) for k in ("subtree_com", "cdof", "xipos")}
        wm = jnp.asarray(rng.normal(size=(mj.nv, mj.nv)))

        def loss(f, q, bm, bi):
            def one(q):
                o = run(f, q, bm, bi)
                return (sum(jnp.sum(w[k] * getattr(o, k)) for k in w) + jnp.sum(wm * support.full_m(m, o))
                        + jnp.sum(o._impl.qLD ** 2) + jnp.sum(o._impl.actuator_moment ** 2))
            return jnp.sum(jax.vmap(one)(q))

        args = (q, m.body_mass, m.body_inertia)
        g1 = jax.grad(lambda *x: loss(adjoint.fwd_position, *x), argnums=(0, 1, 2))(*args)
        g2 = jax.grad(lambda *x: loss(mjx.fwd_position, *x), argnums=(0, 1, 2))(*args)
        for name, x, y in zip(("qpos", "body_mass", "body_inertia"), g1, g2):
            assert np.all(np.isfinite(np.asarray(x))), name
            np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-10, atol=1e-10 * float(jnp.max(jnp.abs(y))),
                                       err_msg=name)
            assert float(jnp.max(jnp.abs(y))) > 0, name


def test_models_with_free_joints_keep_mjx_fwd_position():
    m = mjx.put_model(models.panda_cube())
    assert not adjoint.supported(m)
