"""Gradients through the controlled loop: ``jax.value_and_grad`` of a rollout loss w.r.t. actions, controller
gains, the initial joint state and model parameters, at the shipped solver settings (5 Newton iterations,
MJX's constraint solve differentiated implicitly), vmapped over worlds; central finite differences
(float64) along random directions, finite values at exactly singular poses.

One compile per scene (each ~2-4 min on a small CPU): the Panda + table + cube scene (the shipped Panda, its
gripper, contacts) and the bare UR5e.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

import mjx_ctrl
from mjx_ctrl import compat, constraint_solve, differentiable, models, sim
from conftest import precision

SMOOTH = compat.Quirks(goal_ori_float32=False)  # robosuite's float32 goal rounding: a staircase FD cannot see
T, S = 2, 3  # policy steps, substeps per policy step


def _loss_fn(m0, stack, ctrl, d0, observe_body, checkpoint="substep"):
    arm = ctrl.arm
    qi = np.asarray(arm.qpos_idx)

    def world(p, mp):
        m = differentiable.with_params(m0, **mp)
        d = d0.replace(qpos=d0.qpos.at[qi].set(p["q"]))
        d, states = sim.init(m, d, stack)
        s0 = ctrl.init(m, d, kp=p["kp"], damping_ratio=p["damping_ratio"], nullspace_kp=p["nullspace_kp"])
        states = (s0,) + states[1:]

        def obs(m_, d_):
            return d_.site_xpos[arm.site_id], d_.qpos[qi], d_.xpos[observe_body]

        d, _, (x, q, b) = differentiable.rollout(m, d, stack, states, p["actions"], S, observe=obs,
                                                 checkpoint=checkpoint)
        return (jnp.sum((x - jnp.array([0.45, 0.1, 1.05])) ** 2) + 0.1 * jnp.sum((q - p["q"]) ** 2)
                + jnp.sum(b ** 2) + 1e-3 * jnp.sum(d.qvel ** 2) + 1e-6 * jnp.sum(d.ctrl ** 2))

    def loss(p, mp):
        return jnp.sum(jax.vmap(world, in_axes=(0, None))(p, mp))

    return jax.jit(jax.value_and_grad(loss, argnums=(0, 1)))


def _world_params(ctrl, q, action_dim, rng):
    B = len(q)
    return dict(
        q=jnp.asarray(q), kp=jnp.full((B, 6), 150.0) * jnp.asarray(rng.uniform(0.7, 1.3, (B, 6))),
        damping_ratio=jnp.asarray(rng.uniform(0.7, 1.3, (B, 6))), nullspace_kp=jnp.full((B,), 10.0),
        actions=jnp.asarray(rng.uniform(-0.6, 0.6, (B, T, action_dim))))


def _check_fd(vg, p, mp, rng, tol, world=0):
    """Directional central differences of world ``world``'s parameters (and the shared model ones)."""
    (_, (gp, gm)) = vg(p, mp)
    groups = [("p", k) for k in p] + [("m", k) for k in mp]
    for kind, k in groups:
        base = p if kind == "p" else mp
        x = base[k]
        v = jnp.asarray(rng.normal(size=x.shape))
        if kind == "p":  # perturb one world only
            v = jnp.zeros_like(x).at[world].set(v[world])
        h = 1e-6 * max(1.0, float(jnp.abs(x).max()))

        def at(s):
            q = dict(base)
            q[k] = x + s * h * v
            return vg(q, mp)[0] if kind == "p" else vg(p, q)[0]

        fd = float(at(1.0) - at(-1.0)) / (2 * h)
        ad = float(jnp.sum((gp if kind == "p" else gm)[k] * v))
        assert abs(ad - fd) <= tol * max(abs(fd), 1e-8), (k, ad, fd)


def test_rollout_gradients_panda_cube_scene():
    """The Panda + table + cube scene (OSC_POSE + GRIP, the cube resting on the table): gradients of a loss
    over 2 policy steps w.r.t. actions, kp, damping ratio, nullspace kp, initial joints (per world) and link
    masses, joint damping, armature, friction loss (shared) equal central differences to 1e-4 relative at a
    regular pose; world 1 sits at the exactly stretched (singular) Panda and its gradients are finite.
    With the default rematerialisation (``checkpoint="substep"``: the substep state carries the contacts'
    constraint forces); the UR5e test below runs ``"nested"``."""
    with precision("float64"):
        mj = models.panda_cube()
        arm, grip = models.panda_arms(mj)
        m0 = mjx.put_model(mj)
        ctrl = mjx_ctrl.make("OSC_POSE", arm, quirks=SMOOTH)
        stack = sim.Stack.of(ctrl, mjx_ctrl.make("GRIP", grip))
        d0 = mjx.make_data(m0).replace(qpos=jnp.asarray(mj.key_qpos[mj.key(models.SCENE_KEYFRAME).id]))
        cube = mj.body(models.CUBE_BODY).id
        vg = _loss_fn(m0, stack, ctrl, d0, cube)
        rng = np.random.default_rng(0)
        q = np.stack([np.asarray(models.PANDA_INIT_QPOS) + rng.normal(0, 0.1, 7), models.PANDA_STRETCHED_QPOS])
        p = _world_params(ctrl, q, stack.action_dim, rng)
        mp = dict(body_mass=m0.body_mass, dof_damping=m0.dof_damping, dof_armature=m0.dof_armature,
                  dof_frictionloss=m0.dof_frictionloss)
        val, grads = vg(p, mp)
        assert np.isfinite(float(val))
        for g in jax.tree.leaves(grads):
            assert np.all(np.isfinite(np.asarray(g)))
        assert float(jnp.abs(grads[1]["body_mass"][cube])) > 0  # the cube's mass acts through its contacts
        assert float(jnp.abs(grads[0]["actions"][1]).max()) > 0  # the singular world's gradient is not zero
        _check_fd(vg, p, mp, rng, 1e-4)


def test_rollout_gradients_ur5e_and_singular_poses():
    """The bare UR5e: FD-exact gradients at a regular pose; finite at its three exact singularities (wrist,
    elbow, shoulder), vmapped in one batch with the regular world, which they do not change."""
    with precision("float64"):
        mj = models.ur5e()
        arm = mjx_ctrl.Arm.from_model(mj, site=models.UR5E_SITE, joints=models.UR5E_ARM_JOINTS,
                                      base_site=models.UR5E_BASE_SITE)
        m0 = mjx.put_model(mj)
        ctrl = mjx_ctrl.make("OSC_POSE", arm, quirks=SMOOTH)
        stack = sim.Stack.of(ctrl)
        d0 = mjx.make_data(m0)
        vg = _loss_fn(m0, stack, ctrl, d0, 0, checkpoint="nested")
        rng = np.random.default_rng(1)
        q = np.stack([np.asarray(models.UR5E_INIT_QPOS) + rng.normal(0, 0.1, 6)]
                     + [np.asarray(v) for v in models.UR5E_SINGULAR_QPOS.values()])
        p = _world_params(ctrl, q, stack.action_dim, rng)
        mp = dict(body_mass=m0.body_mass, dof_damping=m0.dof_damping)
        val, (gp, gm) = vg(p, mp)
        for g in jax.tree.leaves((gp, gm)):
            assert np.all(np.isfinite(np.asarray(g)))
        regular = jax.tree.map(lambda x: jnp.broadcast_to(x[:1], x.shape), p)  # same shapes: no recompile
        (_, (gr, _)) = vg(regular, mp)
        for k in p:  # the regular world's gradient does not depend on its singular neighbours
            np.testing.assert_allclose(gr[k][0], gp[k][0], rtol=1e-9, atol=1e-12)
        _check_fd(vg, p, mp, rng, 1e-4)


def test_checkpointed_rollout_is_sim_rollout_with_force_feedback():
    """``differentiable.rollout`` carries between substeps only the fields a substep writes
    (``state_fields``), the rest from the initial data. Here OSC_HYBRID's closed-loop force feedback reads
    the previous constraint solve's contact forces and ``sensors=True`` fills ``sensordata`` in both halves
    of the step: the rollout (the press scene's pad pushed into the table, 2 policy steps of 3 substeps,
    float64) equals ``sim.rollout``'s, final data, controller states and trace."""
    from mjx_ctrl import wrench
    from mjx_ctrl.envs import press

    with precision("float64"):
        mj = models.wiping_scene()
        arm = mjx_ctrl.Arm.from_model(mj, site=models.PANDA_SITE, joints=models.PANDA_ARM_JOINTS,
                                      base_site=models.PANDA_BASE_SITE)
        ctrl = mjx_ctrl.make("OSC_HYBRID", arm, model=mj, **press.CONTROLLER)
        key = mj.key(models.SCENE_KEYFRAME).id
        q, _ = press.start_posture(mj, np.array(mj.key_qpos[key]), arm, mj.geom(models.WIPE_PAD_GEOM).id, -0.002)
        m = mjx.put_model(mj)
        stack = sim.Stack.of(ctrl)
        d = mjx.make_data(m).replace(qpos=jnp.asarray(q), ctrl=jnp.asarray(mj.key_ctrl[key]))
        d, states = sim.init(m, d, stack, sensors=True)
        flat = jax.tree_util.tree_flatten_with_path(d)[0]
        names = {jax.tree_util.keystr(flat[i][0]) for i in differentiable.state_fields(m, d, stack, states, True)}
        assert {".qpos", ".qvel", ".ctrl", ".qacc_warmstart", ".sensordata", "._impl.efc_force"} <= names, names
        assert not any(k in n for n in names for k in ("xpos", "xmat", "cdof", "efc_J", "qLD")), names
        source = wrench.WrenchSource.from_model(mj, "contact")
        actions = np.zeros((T, stack.action_dim))
        actions[:, 8] = [-15.0, -5.0]  # push the table with 15 N, then 5 N

        def obs(m_, d_):
            return (d_.qpos, d_.qacc, d_.sensordata, d_.ctrl,
                    wrench.contact_wrench(source, m_, d_, d_.site_xpos[arm.site_id]))

        run = jax.jit(lambda f: f(m, d, stack, states, jnp.asarray(actions), S, sensors=True, observe=obs),
                      static_argnums=0)
        ref = run(sim.rollout)
        out = run(differentiable.rollout)
        assert float(jnp.abs(ref[2][4][:, 2]).min()) > 1.0  # the pad presses on the table at every step
        for a, b in zip(jax.tree.leaves(ref), jax.tree.leaves(out)):
            np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-10, atol=1e-10)


def test_implicit_solve_matches_mjx_and_its_derivative():
    """``constraint_solve.solve`` returns MJX's solve unchanged; its JVP (w.r.t. the smooth force) equals the
    central difference of MJX's own solve run to convergence (Panda at a joint limit, with friction loss)."""
    with precision("float64"):
        mj = models.panda()
        mj.opt.iterations, mj.opt.tolerance = 100, 1e-12
        m = mjx.put_model(mj)
        q = np.asarray(mj.qpos0).copy()
        q[:7] = models.PANDA_INIT_QPOS
        q[3] = mj.jnt_range[3][0] - 0.01  # past the lower limit of joint 4: an active limit row
        d = mjx.make_data(m).replace(qpos=jnp.asarray(q), qvel=jnp.full(mj.nv, 0.2))
        d = mjx.fwd_acceleration(m, mjx.fwd_actuation(m, sim.prepare(m, d)))
        assert int(jnp.sum(d._impl.efc_aref != 0)) > 0
        ours = jax.jit(constraint_solve.solve)(m, d)
        ref = jax.jit(mjx.solve)(m, d)
        np.testing.assert_array_equal(np.asarray(ours.qacc), np.asarray(ref.qacc))
        v = jnp.asarray(np.random.default_rng(0).normal(size=mj.nv))

        def qacc(f, solver):
            return solver(m, d.replace(qfrc_smooth=d.qfrc_smooth + f)).qacc

        jvp = jax.jit(lambda: jax.jvp(lambda f: qacc(f, constraint_solve.solve), (jnp.zeros(mj.nv),), (v,))[1])()
        h = 1e-6
        fd = (jax.jit(qacc, static_argnums=1)(h * v, mjx.solve) - jax.jit(qacc, static_argnums=1)(-h * v, mjx.solve)) / (2 * h)
        np.testing.assert_allclose(jvp, fd, rtol=1e-5, atol=1e-6 * float(jnp.abs(fd).max()))


def test_elliptic_cone_derivative_raises_clearly():
    """Derivatives of the solve are for the pyramidal cone: an elliptic model names ``opt.cone``."""
    import mujoco

    mj = models.panda()
    mj.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    with pytest.raises(NotImplementedError, match="opt.cone"):
        constraint_solve._check(mjx.put_model(mj))


def test_with_params_rejects_bad_input():
    m = mjx.put_model(models.panda())
    with pytest.raises(ValueError, match="body_mass"):
        differentiable.with_params(m, body_mass=jnp.ones(3))
    with pytest.raises(ValueError, match="geom_size"):
        differentiable.with_params(m, geom_size=m.geom_size)
    with pytest.raises(ValueError, match="checkpoint"):
        differentiable.rollout(m, mjx.make_data(m), None, (), jnp.zeros((1, 7)), checkpoint="everything")
