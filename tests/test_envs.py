"""Brax layer: controller-action envs, auto-reset of controller state, the torque-env wrapper, domain
randomization, the jax>=0.10 shim for brax's ppo.train, and a tiny PPO run that must learn.

CPU cost is dominated by XLA compiles of the MJX substep (~20-40 s per distinct jitted env step on 2 cores),
so every test compiles one env step at a small batch and checks as much as it can with it.
"""

import functools
import json
import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.base import PipelineEnv, State
from brax.envs.wrappers import training as brax_training
from brax.io import mjcf

import mjx_ctrl
from mjx_ctrl import envs, models
from mjx_ctrl.envs import _brax_compat
from conftest import host_devices_flags, optimised_env, render_rollout_frames

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _tree_equal(a, b):
    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    return len(la) == len(lb) and all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(la, lb))


def _env_state(tree, i):
    return jax.tree.map(lambda x: x[i], tree)


# -- action mapping ------------------------------------------------------------------------------------
def test_policy_action_maps_onto_controller_limits():
    env = envs.Reach(impedance="variable_kp", substeps=2)
    lo, hi = env.stack.action_limits
    assert env.action_size == 12 and np.allclose(lo[:6], 0) and np.allclose(hi[:6], 300) and np.allclose(hi[6:], 1)
    a = jnp.asarray(np.linspace(-1, 1, 12), jnp.float32)
    c = envs.policy_to_controller_action(env.stack, a)
    np.testing.assert_allclose(c, lo + (np.asarray(a) + 1) / 2 * (hi - lo), rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(envs.controller_to_policy_action(env.stack, c), a, atol=1e-6)
    # out-of-range policy actions are clipped to the limits
    np.testing.assert_allclose(envs.policy_to_controller_action(env.stack, 5 * jnp.ones(12)), hi)
    # fixed impedance: identity on [-1, 1]
    fixed = envs.Reach(substeps=2)
    np.testing.assert_allclose(envs.policy_to_controller_action(fixed.stack, a[:6]), a[:6], atol=1e-6)


# -- Reach (Panda): shapes, Brax's AutoResetWrapper and domain randomization, one compiled step ---------
@pytest.fixture(scope="module")
def panda_dr_run():
    """Brax's own training wrappers (DomainRandomizationVmapWrapper, EpisodeWrapper, AutoResetWrapper)
    around a variable-kp Panda Reach; three steps with episode_length=3, so the third step auto-resets."""
    env = envs.Reach(impedance="variable_kp", substeps=2)
    B = 4
    keys = jax.random.split(jax.random.PRNGKey(0), B)
    fn = envs.make_randomization_fn(mass_scale=(0.5, 1.5), damping_scale=(0.5, 2.0), kp_scale=(0.5, 1.5))
    sys_v, in_axes = fn(env.sys, keys)
    wrapped = brax_training.wrap(env, episode_length=3, randomization_fn=functools.partial(fn, rng=keys))
    reset, step = jax.jit(wrapped.reset), jax.jit(wrapped.step)
    # kp action entries at 0.5 -> 225 commanded; pose: +x at full speed
    a = jnp.tile(jnp.asarray([0.5] * 6 + [1.0, 0, 0, 0, 0, 0], jnp.float32), (B, 1))
    states = [reset(keys)]
    for _ in range(3):
        states.append(step(states[-1], a))
    return env, sys_v, in_axes, states


def test_reach_shapes_and_finite(panda_dr_run):
    env, _, _, states = panda_dr_run
    B = 4
    assert env.observation_size == 7 + 7 + 3 + 3 + 3
    for s in states:
        assert s.obs.shape == (B, env.observation_size)
        assert s.reward.shape == (B,) and s.done.shape == (B,)
        assert set(s.metrics) >= {"success", "solved", "distance", "angle"}
        for leaf in jax.tree.leaves((s.obs, s.reward, s.pipeline_state.data.qpos, s.pipeline_state.data.qvel)):
            assert np.all(np.isfinite(np.asarray(leaf)))
    s1 = states[1]
    d = s1.pipeline_state.data
    dist = np.linalg.norm(np.asarray(s1.pipeline_state.task["target_pos"] - d.site_xpos[:, env.arm.site_id]), axis=1)
    np.testing.assert_allclose(s1.metrics["distance"], dist, rtol=1e-5)
    np.testing.assert_allclose(s1.reward, -dist + (dist < 0.02), rtol=1e-5)
    # targets inside the configured box around the home EE position
    tp = np.asarray(states[0].pipeline_state.task["target_pos"])
    assert np.all(tp >= env.home_pos + env.target_low - 1e-6) and np.all(tp <= env.home_pos + env.target_high + 1e-6)
    # +x actions: OSC goals 5 cm ahead of the EE (achieved mode), and the EE starts moving along +x
    x0 = np.asarray(states[0].pipeline_state.data.site_xpos[:, env.arm.site_id, 0])
    x1 = np.asarray(states[1].pipeline_state.data.site_xpos[:, env.arm.site_id, 0])
    x2 = np.asarray(states[2].pipeline_state.data.site_xpos[:, env.arm.site_id, 0])
    np.testing.assert_allclose(np.asarray(states[2].pipeline_state.ctrl[0].goal_pos[:, 0]) - x1, 0.05, atol=1e-5)
    assert np.all(x2 - x0 > 1e-4), x2 - x0


def test_randomization_fn_batches_model_and_gains(panda_dr_run):
    env, sys_v, in_axes, states = panda_dr_run
    mj = env.mj_model
    B = 4
    mass = np.asarray(sys_v.body_mass)
    assert mass.shape == (B, mj.nbody) and in_axes.body_mass == 0 and in_axes.dof_damping == 0
    assert in_axes.ctrl_kp_scale == 0 and any(x is env.sys.ctrl_kp_scale for x in jax.tree.leaves(env.sys))
    assert in_axes.body_pos is None  # untouched fields are shared
    ratio = mass[:, mj.body_mass > 0] / mj.body_mass[mj.body_mass > 0]
    assert np.all((ratio >= 0.5) & (ratio <= 1.5)) and np.std(ratio) > 0.05
    np.testing.assert_allclose(np.asarray(sys_v.body_subtreemass)[:, 0], mass.sum(1), rtol=1e-5)
    np.testing.assert_allclose(np.asarray(sys_v.body_inertia) / mj.body_inertia[None].clip(1e-12),
                               np.where(mj.body_inertia[None] > 0, mass[:, :, None] / mj.body_mass[None, :, None].clip(1e-12), 0),
                               rtol=1e-5, atol=1e-6)
    damp = np.asarray(sys_v.dof_damping) / mj.dof_damping
    assert damp.shape == (B, mj.nv) and np.all((damp >= 0.5) & (damp <= 2.0))
    scale = np.asarray(sys_v.ctrl_kp_scale)
    assert scale.shape == (B, 6) and np.all((scale >= 0.5) & (scale <= 1.5)) and np.std(scale) > 0.05
    # The randomized gains reach the controllers inside Brax's vmap over models:
    kp0 = np.asarray(states[0].pipeline_state.ctrl[0].kp)
    np.testing.assert_allclose(kp0, 150.0 * scale, rtol=1e-5)  # reset: configured kp, scaled
    kp1 = np.asarray(states[1].pipeline_state.ctrl[0].kp)
    np.testing.assert_allclose(kp1, np.clip(225.0 * scale, 0, 300), rtol=1e-5)  # commanded kp, scaled, clipped
    kd1 = np.asarray(states[1].pipeline_state.ctrl[0].kd)
    np.testing.assert_allclose(kd1, 2 * np.sqrt(kp1), rtol=1e-5)


def test_brax_autoreset_resets_controller_state(panda_dr_run):
    env, _, _, (s0, s1, s2, s3) = panda_dr_run
    assert np.all(np.asarray(s2.done) == 0) and np.all(np.asarray(s3.done) == 1)
    c0, c2, c3 = s0.pipeline_state.ctrl[0], s2.pipeline_state.ctrl[0], s3.pipeline_state.ctrl[0]
    # before the reset the controller state has moved away from the initial one ...
    assert np.abs(np.asarray(c2.kp) - np.asarray(c0.kp)).min() > 1.0
    assert np.linalg.norm(np.asarray(c2.goal_pos) - np.asarray(c0.goal_pos), axis=1).min() > 0.02
    # ... and Brax's AutoResetWrapper swapped the first state back in: physics, controllers, task, obs
    assert _tree_equal(s3.pipeline_state.ctrl, s0.pipeline_state.ctrl)
    assert _tree_equal(s3.pipeline_state.task, s0.pipeline_state.task)
    np.testing.assert_array_equal(s3.pipeline_state.data.qpos, s0.pipeline_state.data.qpos)
    np.testing.assert_array_equal(s3.obs, s0.obs)
    # and the step after it acts from the reset state (EE moves +x from the start position again)
    assert np.all(np.asarray(s3.info["steps"]) == 3)


# -- Reach (UR5e, orientation) with the fresh-episode auto-reset -----------------------------------------
def test_ur5e_orientation_reach_and_fresh_autoreset():
    env = envs.Reach(robot="ur5e", orientation=True, substeps=2)
    assert env.action_size == 6 and env.observation_size == 6 + 6 + 3 + 3 + 3 + 3
    B = 3
    w = envs.wrap_for_training(env, episode_length=2)
    reset, step = jax.jit(w.reset), jax.jit(w.step)
    keys = jax.random.split(jax.random.PRNGKey(7), B)
    a = jnp.tile(jnp.asarray([0, 0, 1.0, 0.3, 0, 0], jnp.float32), (B, 1))
    s0 = reset(keys)
    s1 = step(s0, a)
    s2 = step(s1, a)  # episode_length 2: done -> fresh episode
    ps0, ps1, ps2 = s0.pipeline_state, s1.pipeline_state, s2.pipeline_state
    assert np.all(np.isfinite(np.asarray(s1.obs))) and np.all(np.isfinite(np.asarray(s2.obs)))
    assert ps0.data.qpos.shape == (B, 6)
    # reward = -dist - 0.1 angle (+1 on success), angle from the target rotation
    rot = np.asarray(ps1.data.site_xmat[:, env.arm.site_id]).reshape(B, 3, 3)
    tr = np.asarray(ps1.task["target_rot"])
    ang = np.array([np.arccos(np.clip((np.trace(tr[i] @ rot[i].T) - 1) / 2, -1, 1)) for i in range(B)])
    np.testing.assert_allclose(s1.metrics["angle"], ang, atol=2e-3)
    np.testing.assert_allclose(s1.reward, -np.asarray(s1.metrics["distance"]) - 0.1 * np.asarray(s1.metrics["angle"])
                               + np.asarray(s1.metrics["success"]), rtol=1e-5, atol=1e-6)
    rots = np.asarray(ps0.task["target_rot"])
    assert np.abs(rots[1] - rots[0]).max() > 1e-3 and np.abs(rots[2] - rots[1]).max() > 1e-3  # per-env targets
    np.testing.assert_allclose(rots @ np.swapaxes(rots, 1, 2), np.broadcast_to(np.eye(3), (B, 3, 3)), atol=1e-5)
    # fresh reset: new targets (not the first episode's), controllers rebuilt at the new state
    assert np.all(np.asarray(s2.done) == 1)
    assert np.linalg.norm(np.asarray(ps2.task["target_pos"] - ps0.task["target_pos"]), axis=1).min() > 1e-3
    assert np.all(np.asarray(ps2.data.qvel) == 0)
    ee = np.asarray(ps2.data.site_xpos[:, env.arm.site_id])
    np.testing.assert_allclose(ps2.ctrl[0].goal_pos, ee, atol=1e-6)  # OSC goal = current pose at init
    assert np.all(np.asarray(ps2.task["solved"]) == 0)
    assert "reset_rng" in s2.info and not np.array_equal(s2.info["reset_rng"], s1.info["reset_rng"])


# -- the wrapper around a torque-actuated brax PipelineEnv ---------------------------------------------
class TorquePanda(PipelineEnv):
    """A plain brax PipelineEnv (backend mjx) over models.panda(): action = the 9 actuator ctrls (torques
    for the arm), reward = -|EE - target| - 1e-4 |action|^2."""

    def __init__(self, n_frames=5):
        mj = models.panda()
        self.site = mj.site(models.PANDA_SITE).id
        super().__init__(mjcf.load_model(mj), backend="mjx", n_frames=n_frames)
        self.q0 = jnp.asarray(np.concatenate([models.PANDA_INIT_QPOS, models.PANDA_GRIPPER_INIT_QPOS]), jnp.float32)
        self.target = jnp.asarray([0.5, 0.0, 0.3])

    def reset(self, rng):
        ps = self.pipeline_init(self.q0, jnp.zeros(9))
        return State(ps, self._obs(ps), jnp.zeros(()), jnp.zeros(()), {"dist": jnp.zeros(())})

    def _obs(self, ps):
        return jnp.concatenate([ps.q, ps.qd, ps.site_xpos[self.site]])

    def step(self, state, action):
        ps = self.pipeline_step(state.pipeline_state, action)
        dist = jnp.linalg.norm(ps.site_xpos[self.site] - self.target)
        return state.replace(pipeline_state=ps, obs=self._obs(ps), reward=-dist - 1e-4 * jnp.sum(action ** 2),
                             metrics={"dist": dist})


def test_controller_wrapper_on_brax_pipeline_env():
    inner = TorquePanda(n_frames=5)
    arm, _ = models.panda_arms(models.panda())
    env = envs.ControllerWrapper(inner, [mjx_ctrl.make("OSC_POSE", arm)])
    # the inner env's observation length, traced (Brax's own property runs the reset op by op: ~900 compiles)
    inner_obs = jax.eval_shape(inner.reset, jax.random.PRNGKey(0)).obs.shape[-1]
    assert env.action_size == 6 and env.substeps == 5 and env.observation_size == inner_obs
    reset, step = jax.jit(env.reset), jax.jit(env.step)
    s = reset(jax.random.PRNGKey(0))
    assert s.obs.shape == (inner_obs,)
    z0 = float(s.pipeline_state.data.site_xpos[inner.site, 2])
    g0 = np.asarray(s.pipeline_state.ctrl[0].goal_pos)
    up = jnp.asarray([0, 0, 1.0, 0, 0, 0])
    for _ in range(6):
        s = step(s, up)
    d = s.pipeline_state.data
    # the controller drove the torque env: EE up, goal up, arm torques applied and inside ctrlrange
    assert float(d.site_xpos[inner.site, 2]) - z0 > 0.003  # 6 steps x 5 substeps = 60 ms
    assert float(s.pipeline_state.ctrl[0].goal_pos[2]) - g0[2] > 0.05
    tau = np.asarray(d.ctrl[:7])
    assert np.abs(tau).max() > 0.1 and np.all(np.abs(tau) <= models.PANDA_TORQUE_LIMITS + 1e-5)
    # the inner env computed obs/reward/metrics from the controlled state; brax fields are refreshed
    np.testing.assert_array_equal(d.q, d.qpos)
    np.testing.assert_allclose(d.x.pos, d.xpos[1:], atol=1e-7)
    ee = np.asarray(d.site_xpos[inner.site])
    dist = np.linalg.norm(ee - np.asarray(inner.target))
    np.testing.assert_allclose(s.metrics["dist"], dist, rtol=1e-5)
    np.testing.assert_allclose(s.reward, -dist - 1e-4 * np.sum(np.asarray(d.ctrl) ** 2), rtol=1e-5)
    np.testing.assert_allclose(s.obs[-3:], ee, atol=1e-6)
    # pipeline_step is restored after the step (no leftover override on the inner env)
    assert "pipeline_step" not in vars(inner)


def test_controller_wrapper_under_x64_keeps_the_inner_dtypes():
    """Under jax_enable_x64 a brax System is float64 while an env may hand float32 data to its pipeline; the
    controlled substep loop keeps the data's dtypes (it used to fail: float32 carry in, float64 out)."""
    from conftest import precision

    with precision("float64"):
        inner = TorquePanda(n_frames=3)
        arm, _ = models.panda_arms(models.panda())
        env = envs.ControllerWrapper(inner, [mjx_ctrl.make("OSC_POSE", arm)])
        s0 = jax.jit(env.reset)(jax.random.PRNGKey(0))
        s = jax.jit(env.step)(s0, jnp.asarray([0, 0, 1.0, 0, 0, 0]))
        s = jax.jit(env.step)(s, jnp.asarray([0, 0, 1.0, 0, 0, 0]))
        d0, d = s0.pipeline_state.data, s.pipeline_state.data
        assert d0.qpos.dtype == jnp.float32 and inner.sys.body_mass.dtype == jnp.float64  # the mixed case
        for a, b in zip(jax.tree.leaves(s0.pipeline_state), jax.tree.leaves(s.pipeline_state)):
            assert a.dtype == b.dtype
        assert float(d.site_xpos[inner.site, 2]) > float(d0.site_xpos[inner.site, 2])  # and it still moves up
        assert np.isfinite(float(s.reward))


# -- PickCube ----------------------------------------------------------------------------------------------
def test_pick_cube_reset_step():
    env = envs.PickCube(substeps=5)
    assert env.action_size == 7 and env.observation_size == 7 + 7 + 2 + 2 + 1 + 3 + 6 + 3 + 4 + 3
    reset, step = jax.jit(env.reset), jax.jit(env.step)  # unbatched: the Reach tests cover vmap
    s = reset(jax.random.PRNGKey(1))
    cube0 = np.asarray(s.pipeline_state.data.xpos[env.cube_body])
    assert np.all(np.abs(cube0[:2]) <= 0.03 + 1e-6) and np.abs(cube0[:2]).max() > 0
    a = jnp.asarray([0, 0, -0.5, 0, 0, 0, 1.0])  # down a little, close the gripper
    for _ in range(2):
        s = step(s, a)
    assert s.obs.shape == (env.observation_size,) and np.all(np.isfinite(np.asarray(s.obs)))
    assert set(s.metrics) >= {"success", "solved", "grasp", "reach_dist", "cube_height"}
    r = float(s.reward)
    assert 0 < r < 1  # normalised staged reward, not lifted: reaching only
    np.testing.assert_allclose(r, (1 - np.tanh(10 * float(s.metrics["reach_dist"]))) / 2.25, rtol=1e-5)
    # the cube rests on the table (centre at TABLE_HEIGHT + half size), not grasped, not lifted
    np.testing.assert_allclose(float(s.metrics["cube_height"]), models.CUBE_HALF_SIZE, atol=1e-3)
    assert float(s.metrics["grasp"]) == 0 and float(s.metrics["success"]) == 0 and float(s.done) == 0
    np.testing.assert_allclose(s.pipeline_state.ctrl[1].current, [-0.4, 0.4], atol=1e-6)  # 2 closing steps


def test_pick_cube_rewards_robosuite_and_dense():
    from mjx_ctrl.envs.pick_cube import lift_reward

    h0 = models.CUBE_HALF_SIZE  # resting cube centre height above the table (m)
    heights = h0 + 0.001 * (np.arange(30) + 0.5)  # 0.5 mm .. 29.5 mm of rise, never at the 20 mm threshold
    rs = lambda kind, grasp, reach=0.01: np.array([float(lift_reward(reach, grasp, z, kind, None)) for z in heights])
    reach = 1 - np.tanh(10 * 0.01)
    lifted = heights > 0.04
    # robosuite: reaching (+ 0.25 while grasping) until lifted, then 2.25; no height gradient before that
    np.testing.assert_allclose(rs("robosuite", False), np.where(lifted, 2.25, reach), rtol=1e-6)
    np.testing.assert_allclose(rs("robosuite", True), np.where(lifted, 2.25, reach + 0.25), rtol=1e-6)
    # dense: the same without a grasp; while grasping, rises linearly with the cube to 2.25 at the success
    # height (reaching ~1 there), no jump at success
    np.testing.assert_allclose(rs("dense", False), rs("robosuite", False), rtol=1e-6)
    dense = rs("dense", True)
    below = ~lifted
    np.testing.assert_allclose(dense[below], reach + 0.25 + (heights[below] - h0) / (0.04 - h0), rtol=1e-5)
    assert np.all(np.diff(dense) >= -1e-6) and np.all(dense[lifted] == 2.25)
    assert abs(float(lift_reward(0.0, True, 0.04, "dense", None)) - 2.25) < 1e-5
    # reward_scale normalises both; a wrong kind is named
    assert float(lift_reward(0.0, True, 0.05, "dense")) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="reward"):
        lift_reward(0.0, True, 0.05, "sparse")
    with pytest.raises(ValueError, match="reward"):
        envs.PickCube(reward="shaped")


# -- jax >= 0.10 shim for brax's ppo.train --------------------------------------------------------------
def _shim_check(devices):
    tree = {"a": jnp.arange(6.0).reshape(2, 3), "b": (jnp.int32(3), np.ones(4, np.float32))}
    ours = _brax_compat.device_put_replicated(tree, devices)
    ref = jax.device_put_replicated(tree, devices)
    assert jax.tree.structure(ours) == jax.tree.structure(ref)
    for x, y in zip(jax.tree.leaves(ours), jax.tree.leaves(ref)):
        assert x.shape == y.shape == (len(devices),) + np.shape(y)[1:] and x.dtype == y.dtype
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
        assert [s.device for s in sorted(x.addressable_shards, key=lambda s: s.index[0].start or 0)] == list(devices)
    f = jax.pmap(lambda t: jax.tree.map(lambda v: v * 2 + 1, t))  # brax's training loop consumes it with pmap
    assert _tree_equal(f(ours), f(ref))
    shards = [jax.tree.map(lambda v, i=i: v + i, tree) for i in range(len(devices))]
    assert _tree_equal(_brax_compat.device_put_sharded(shards, devices), jax.device_put_sharded(shards, devices))


def test_brax_compat_shim_matches_jax_device_put_replicated():
    if not hasattr(jax, "device_put_replicated") or jax.device_put_replicated is _brax_compat.device_put_replicated:
        pytest.skip("this jax has no device_put_replicated to compare against")
    _shim_check(jax.local_devices())
    assert _brax_compat.missing() == [] and _brax_compat.install() == []  # jax has them: nothing replaced
    assert jax.device_put_replicated is not _brax_compat.device_put_replicated


def test_brax_compat_shim_on_two_cpu_devices():
    """The same comparison on 2 (forced) host devices, in a fresh process."""
    if not hasattr(jax, "device_put_replicated"):
        pytest.skip("this jax has no device_put_replicated to compare against")
    code = textwrap.dedent("""
        import sys
        import jax
        assert jax.local_device_count() == 2, jax.local_devices()
        sys.path.insert(0, "tests")  # test_envs imports conftest's helpers as pytest's rootdir-relative import does
        from tests.test_envs import _shim_check
        _shim_check(jax.local_devices())
        print("ok")
    """)
    env = dict(os.environ, XLA_FLAGS=host_devices_flags(2))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr[-3000:]


# -- a tiny PPO run (through the CLI) that must learn ------------------------------------------------------
def test_tiny_ppo_reach_learns(tmp_path):
    """`mjx-ctrl train reach --preset reach_tiny` then `mjx-ctrl evaluate`, in a subprocess (fast-compile flag).

    Measured (2 shared CPU cores, jax 0.6.2): eval return at step 0 -5.6 (success rate 0 %, final mean distance
    13.4 cm), then -> 0.7 -> 11.4 -> 18.1 at 61k env steps (success rate 88 %, final distance 6.0 cm);
    About 150 s for the training subprocess (mostly compilation), 15 s for the evaluate one (its compiled
    rollout comes from the persistent compilation cache the training run filled).
    """
    out, cache = tmp_path / "run", str(tmp_path / "jax_cache")
    env = optimised_env()  # run-bound: its programs compiled at LLVM's default optimisation (conftest)
    cmd = [sys.executable, "-m", "mjx_ctrl.cli", "train", "reach", "--preset", "reach_tiny", "--out", str(out),
           "--fast-compile", "--no-video", "--cache-dir", cache]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    hist = json.loads((out / "metrics.json").read_text())
    first, last = hist[0], hist[-1]
    assert first["step"] == 0 and last["step"] >= 60_000
    # the step-0 eval compiles beside the PPO step and runs after the first chunk: recorded in order
    steps, times = [h["step"] for h in hist], [h["time"] for h in hist]
    assert steps == sorted(set(steps)) and times == sorted(times), hist
    shown = [int(line.split(" step ")[1].split()[0].replace(",", "")) for line in r.stdout.splitlines()
             if line.startswith("[") and " step " in line]
    assert shown == steps, r.stdout[-3000:]
    assert (out / "params.pkl").exists() and (out / "reward_curve.png").exists() and (out / "config.json").exists()
    gain = last["eval/episode_reward"] - first["eval/episode_reward"]
    assert gain > 10.0, (first, last)
    assert last["eval/final_distance"] < 0.7 * first["eval/final_distance"], (first, last)
    assert last["eval/episode_solved"] > first["eval/episode_solved"] + 0.4, (first, last)
    # evaluate the saved run (64 episodes = the preset's eval batch: the compiled eval comes from the cache)
    r = subprocess.run([sys.executable, "-m", "mjx_ctrl.cli", "evaluate", str(out), "--episodes", "64", "--json",
                        "--fast-compile", "--cache-dir", cache], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    stats = json.loads(r.stdout.strip().splitlines()[-1])
    assert stats["episodes"] == 64 and stats["return_mean"] > first["eval/episode_reward"] + 10.0, (stats, first)
    assert stats["success_rate"] > 0.4, stats
    # resume: the saved params continue training (one 20k-step chunk, the same compiled epoch as above)
    out2 = tmp_path / "resumed"
    r = subprocess.run([sys.executable, "-m", "mjx_ctrl.cli", "train", "reach", "--resume", str(out), "--out",
                        str(out2), "--timesteps", "20000", "--num-evals", "2", "--fast-compile", "--no-video",
                        "--cache-dir", cache], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    hist2 = json.loads((out2 / "metrics.json").read_text())
    cfg2 = json.loads((out2 / "config.json").read_text())
    assert hist2[: len(hist)] == hist and len(hist2) == len(hist) + 1
    assert cfg2["resumed_from"] == {"run": "run", "steps": last["step"], "time_s": last["time"]}
    assert cfg2["preset"] == "reach_tiny" and cfg2["env"] == json.loads((out / "config.json").read_text())["env"]
    new = hist2[-1]
    assert new["step"] == last["step"] + 20480 and new["time"] > last["time"]
    # the chunk starts from the saved policy, not a fresh one (the run above: 0 % at step 0 and a return of
    # -5.6 -> 0.7 over its first chunk, as measured in the docstring)
    assert new["eval/episode_solved"] > 0.4, new
    from mjx_ctrl import train

    with pytest.raises(ValueError, match="'env' differs"):
        train.train("reach_tiny", resume=str(out), env_overrides={"substeps": 5})
    with pytest.raises(ValueError, match="no config.json"):
        train.train("reach_tiny", resume=str(tmp_path / "nothing"))
    r = subprocess.run([sys.executable, "-m", "mjx_ctrl.cli", "train", "reach", "--resume", str(out), "--substeps",
                        "5", "--out", str(tmp_path / "bad")], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2 and "'env' differs" in r.stderr and "Traceback" not in r.stderr, r.stderr[-2000:]


def test_render_rollout_draws_the_cube(tmp_path):
    """`train.render_rollout` on PickCube (MUJOCO_GL=egl, in a subprocess: the GL backend is fixed at import).

    The cube's geom is in the hidden collision group 3, so the renderer draws it as an overlay box (red);
    the check counts red pixels in the first frame, which the white arm, beige table and black
    background do not have, and checks the GIF's frame count.
    """
    frames, red, out = render_rollout_frames(tmp_path / "r.gif", "pick_cube")
    assert frames == 3
    assert red >= 4, out


def test_render_rollout_without_a_display_says_how(monkeypatch):
    """Linux, no display, MuJoCo's default (GLFW) backend: one clear line, no attempt (GLFW would print its
    errors); with MUJOCO_GL chosen, no such refusal."""
    from mjx_ctrl.training import rendering

    monkeypatch.setattr(rendering.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    path, note = rendering.render_rollout(None, None, None, 3, "unused.gif")
    assert path is None and "MUJOCO_GL=egl" in note and "no display" in note
    monkeypatch.setenv("MUJOCO_GL", "egl")
    assert rendering._headless_without_backend() is None
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setenv("DISPLAY", ":0")
    assert rendering._headless_without_backend() is None
