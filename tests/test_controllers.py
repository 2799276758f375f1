"""Behaviour beyond the robosuite fixtures: mjx_ctrl's own extensions, fixes and helper methods."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

import mjx_ctrl
from mjx_ctrl import compat, interpolators, models, rotations, sim
from conftest import closed_loop, precision


@pytest.fixture(scope="module")
def panda64():
    with precision("float64"):
        mj = models.panda(base_pos=(0.1, -0.2, 0.5), base_quat=(np.cos(0.3), 0, 0, np.sin(0.3)))
        arm = mjx_ctrl.Arm.from_model(mj, site=models.PANDA_SITE, joints=models.PANDA_ARM_JOINTS,
                                      base_site=models.PANDA_BASE_SITE)
        m = mjx.put_model(mj)
        d = mjx.make_data(m)
        d = sim.prepare(m, d.replace(qpos=d.qpos.at[:7].set(jnp.asarray(models.PANDA_INIT_QPOS))))
    # float64 arrays, but x64 is not left on for the module: each test enters precision("float64") itself
    return mj, arm, m, d


def _rollout(ctrl, m, d, actions, substeps=25, grip=None):
    """Closed-loop MJX rollout of one arm (plus optional gripper); returns the final data and states."""
    stack = sim.Stack.of(ctrl) if grip is None else sim.Stack.of(ctrl, grip)
    return closed_loop(stack, m, d, actions, substeps)


def test_rotations_round_trip_and_robosuite_float32_quat2mat():
    with precision("float64"):
        v = jnp.asarray(np.random.default_rng(1).normal(size=(64, 3)))
        r = jax.vmap(rotations.axis_angle_to_mat)(v)
        np.testing.assert_allclose(jax.vmap(rotations.quat_to_mat)(jax.vmap(rotations.mat_to_quat)(r)), r, atol=1e-12)
        np.testing.assert_allclose(jnp.swapaxes(r, 1, 2) @ r, np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
        # orientation_error is sin(theta) * axis
        e = jax.vmap(rotations.orientation_error)(r, jnp.broadcast_to(jnp.eye(3), r.shape))
        th = np.linalg.norm(np.asarray(v), axis=1)
        np.testing.assert_allclose(np.linalg.norm(e, axis=1), np.abs(np.sin(th)), atol=1e-12)
        # the float32 emulation is float32-rounded but within 1e-6 of the exact rotation
        r32 = jax.vmap(lambda x: compat.quat2mat_f32(compat.axisangle2quat(x)))(v)
        assert 0 < np.abs(r32 - r).max() < 1e-6
        # zero vector -> identity, no NaN
        assert np.all(np.asarray(rotations.axis_angle_to_mat(jnp.zeros(3))) == np.eye(3))
        assert np.all(np.isfinite(jax.grad(lambda x: rotations.axis_angle_to_mat(x).sum())(jnp.zeros(3))))


def test_interpolator_modes():
    s = interpolators.init(jnp.zeros(1))
    s = interpolators.set_goal(s, jnp.ones(1), "robosuite")
    out = []
    for _ in range(7):
        x, s = interpolators.linear(s, 5.0, "robosuite")
        out.append(float(x[0]))
    np.testing.assert_allclose(out, [1 / 5, 1 / 4, 1 / 3, 1 / 2, 1, 1, 1])
    s = interpolators.init(jnp.zeros(1))
    s = interpolators.set_goal(s, jnp.ones(1), "corrected")
    out = []
    for _ in range(6):
        x, s = interpolators.linear(s, 5.0, "corrected")
        out.append(float(x[0]))
    np.testing.assert_allclose(out, [0.2, 0.4, 0.6, 0.8, 1, 1], atol=1e-7)
    # corrected: a new goal ramps from where the output is, robosuite: from the previous goal
    s = interpolators.set_goal(s._replace(last=jnp.full(1, 0.5)), jnp.full(1, 2.0), "corrected")
    assert float(interpolators.linear(s, 5.0, "corrected")[0][0]) == pytest.approx(0.8)


def test_frames_and_delta_to_abs_action(panda64):
    mj, arm, m, d = panda64
    with precision("float64"):
        ctrl = mjx_ctrl.make("OSC_POSE", arm)
        s = ctrl.init(m, d)
        a = mjx_ctrl.read_arm(arm, m, d)
        p_b = ctrl.world_to_origin_frame(s, a.pos)
        np.testing.assert_allclose(s.origin_pos + s.origin_ori @ p_b, a.pos, atol=1e-12)
        T = np.asarray(ctrl.goal_origin_to_eef_pose(s, a))
        np.testing.assert_allclose(T[:3, 3], p_b, atol=1e-12)
        np.testing.assert_allclose(s.origin_ori @ T[:3, :3], a.rot, atol=1e-12)
        delta = jnp.array([0.01, -0.02, 0.03, 0.1, 0.0, -0.05])
        ab = np.asarray(ctrl.delta_to_abs_action(s, m, d, delta, "achieved"))
        np.testing.assert_allclose(ab[:3], p_b + delta[:3], atol=1e-12)
        r_goal = rotations.axis_angle_to_mat(jnp.asarray(ab[3:]))
        np.testing.assert_allclose(r_goal, rotations.axis_angle_to_mat(delta[3:]) @ T[:3, :3], atol=1e-6)
        # an absolute controller driven by that action holds the same goal as the delta one
        ctrl_abs = mjx_ctrl.make("OSC_POSE", arm, input_type="absolute")
        s_abs = ctrl_abs.set_goal(ctrl_abs.init(m, d), m, d, jnp.asarray(ab))
        s_del = ctrl.set_goal(s, m, d, delta / jnp.array([0.05] * 3 + [0.5] * 3))
        np.testing.assert_allclose(s_abs.goal_pos, s_del.goal_pos, atol=1e-12)
        np.testing.assert_allclose(s_abs.goal_ori, s_del.goal_ori, atol=1e-6)


def test_update_origin_and_initial_joints(panda64):
    mj, arm, m, d = panda64
    with precision("float64"):
        free = mjx_ctrl.Arm.from_model(mj, site=models.PANDA_SITE, joints=models.PANDA_ARM_JOINTS)  # no base site
        ctrl = mjx_ctrl.make("OSC_POSE", free, input_type="absolute")
        s = ctrl.init(m, d)
        s = ctrl.update_origin(s, jnp.array([1.0, 2.0, 3.0]), rotations.axis_angle_to_mat(jnp.array([0, 0, 0.5])))
        s = ctrl.set_goal(s, m, d, jnp.array([0.1, 0.0, 0.0, 0, 0, 0]))
        np.testing.assert_allclose(s.origin_pos, [1, 2, 3])
        x_d = s.origin_pos + s.origin_ori @ s.goal_pos
        np.testing.assert_allclose(x_d, [1 + 0.1 * np.cos(0.5), 2 + 0.1 * np.sin(0.5), 3], atol=1e-12)
        q0 = jnp.asarray(models.PANDA_INIT_QPOS) + 0.1
        s2 = ctrl.update_initial_joints(s, m, d, q0)
        np.testing.assert_allclose(s2.q0, q0)
        # the nullspace term pulls toward q0 without moving the task: torques change, task-space wrench does not
        t1, _ = ctrl.torque(s, m, d)
        t2, _ = ctrl.torque(s2._replace(goal_pos=s.goal_pos, goal_ori=s.goal_ori), m, d)
        assert np.abs(np.asarray(t1 - t2)).max() > 1e-3


def test_position_and_orientation_limits(panda64):
    mj, arm, m, d = panda64
    with precision("float64"):
        ctrl0 = mjx_ctrl.make("OSC_POSE", arm)
        s0 = ctrl0.init(m, d)
        p_b, r_b = ctrl0._current(s0, mjx_ctrl.read_arm(arm, m, d))
        lo, hi = np.asarray(p_b) - 0.01, np.asarray(p_b) + 0.01
        e = np.asarray(rotations.mat_to_euler(r_b))
        ctrl = mjx_ctrl.make("OSC_POSE", arm, position_limits=[lo.tolist(), hi.tolist()],
                             orientation_limits=[(e - 0.02).tolist(), (e + 0.02).tolist()])
        s = ctrl.set_goal(ctrl.init(m, d), m, d, jnp.ones(6))
        np.testing.assert_allclose(s.goal_pos, hi, atol=1e-12)
        unclipped = np.asarray(rotations.mat_to_euler(rotations.axis_angle_to_mat(jnp.full(3, 0.5)) @ r_b))
        expected = np.clip(unclipped, e - 0.02, e + 0.02)
        assert np.abs(expected - unclipped).max() > 0.01  # the limit binds
        np.testing.assert_allclose(rotations.mat_to_euler(s.goal_ori), expected, atol=1e-5)


@pytest.mark.parametrize("quirks", ["robosuite", "corrected"])
def test_osc_reaches_targets_in_closed_loop(panda64, quirks):
    """Absolute world-frame targets with interpolation: the arm gets there (corrected ramps are exact)."""
    mj, arm, m, d = panda64
    with precision("float64"):
        a = mjx_ctrl.read_arm(arm, m, d)
        target = a.pos + jnp.array([0.05, -0.04, 0.03])
        rot = rotations.axis_angle_to_mat(jnp.array([0.0, 0.0, 0.2])) @ a.rot
        ctrl = mjx_ctrl.make("OSC_POSE", arm, input_type="absolute", input_ref_frame="world",
                             interpolation="linear", ramp_ratio=0.5, quirks=quirks)
        act = jnp.concatenate([target, rotations.mat_to_axis_angle(rot)])
        d2, _ = _rollout(ctrl, m, d, jnp.tile(act, (30, 1)))
        err_p = float(jnp.linalg.norm(d2.site_xpos[arm.site_id] - target))
        err_o = float(jnp.linalg.norm(rotations.mat_to_axis_angle(rot @ d2.site_xmat[arm.site_id].reshape(3, 3).T)))
        assert err_p < 5e-3 and err_o < 2e-2, (err_p, err_o)


def test_ik_pose_is_stationary_and_tracks(panda64):
    """robosuite's IK drifts with zero actions (bug F); this one holds still and follows deltas."""
    mj, arm, m, d = panda64
    with precision("float64"):
        ctrl = mjx_ctrl.make("IK_POSE", arm)
        x0 = d.site_xpos[arm.site_id]
        d2, _ = _rollout(ctrl, m, d, jnp.zeros((20, 6)))
        assert float(jnp.linalg.norm(d2.site_xpos[arm.site_id] - x0)) < 2e-3
        ctrl_d = mjx_ctrl.make("IK_POSE", arm, input_ref_frame="world")
        d3, _ = _rollout(ctrl_d, m, d, jnp.tile(jnp.array([0.01, 0, 0, 0, 0, 0]), (10, 1)))
        moved = np.asarray(d3.site_xpos[arm.site_id] - x0)
        # achieved mode: each step's target is the current pose + 1 cm, the joint servo lags behind it
        assert moved[0] > 0.01 and np.abs(moved[1:]).max() < 0.1 * moved[0], moved


def test_gripper_closes_and_opens(panda64):
    mj, arm, m, d = panda64
    with precision("float64"):
        garm = mjx_ctrl.Arm.from_model(mj, site=None, joints=models.PANDA_GRIPPER_JOINTS)
        grip = mjx_ctrl.make("GRIP", garm)
        osc = mjx_ctrl.make("OSC_POSE", arm)
        acts = jnp.concatenate([jnp.zeros((6, 6)), jnp.ones((6, 1))], axis=1)
        d2, st = _rollout(osc, m, d, acts, grip=grip)
        np.testing.assert_allclose(st[1].current, [-1.0, 1.0])  # fully closed after 5+ steps of +1
        q = np.asarray(d2.qpos[7:9])
        assert q[0] < 0.005 and q[1] > -0.005
        d3, st = _rollout(osc, m, d, acts.at[:, 6].set(-1.0), grip=grip)
        assert np.asarray(d3.qpos[7]) > 0.03


def test_from_config_takes_robosuite_json_unchanged(panda64):
    mj, arm, m, d = panda64
    cfg = json.loads("""{"type": "OSC_POSE", "input_max": 1, "input_min": -1,
        "output_max": [0.05, 0.05, 0.05, 0.5, 0.5, 0.5], "output_min": [-0.05, -0.05, -0.05, -0.5, -0.5, -0.5],
        "kp": 150, "damping_ratio": 1, "impedance_mode": "variable", "kp_limits": [0, 300],
        "damping_ratio_limits": [0, 10], "position_limits": null, "orientation_limits": null,
        "uncouple_pos_ori": true, "input_type": "delta", "input_ref_frame": "base",
        "interpolation": "linear", "ramp_ratio": 0.2, "gripper": {"type": "GRIP"}}""")
    ctrl = mjx_ctrl.from_config(cfg, arm)
    assert ctrl.name == "OSC_POSE" and ctrl.action_dim == 18 and ctrl.total_steps == 5
    lo, hi = ctrl.action_limits
    np.testing.assert_array_equal(hi, [10] * 6 + [300] * 6 + [1] * 6)
    jv = mjx_ctrl.from_config({"type": "JOINT_VELOCITY", "kp": 3.0, "velocity_limits": [-1, 1],
                               "output_max": 0.5, "output_min": -0.5, "interpolation": None}, arm)
    np.testing.assert_allclose(jv.kp, [480] * 5 + [72] * 2)
    with pytest.warns(UserWarning, match="bogus"):
        mjx_ctrl.from_config({"type": "JOINT_TORQUE", "bogus": 1}, arm)


def test_two_pandas_in_one_world():
    """Two arms, two stacks of controllers, one MJX world: both reach their own targets."""
    import mujoco

    spec_xml = models.panda_xml_string()
    mj1 = mujoco.MjModel.from_xml_string(spec_xml)
    assert mj1.nu == 9
    # Two copies through MjSpec attach with prefixes.
    parent = mujoco.MjSpec()
    for i, y in enumerate((-0.4, 0.4)):
        child = mujoco.MjSpec.from_string(spec_xml)
        for f in ("timestep", "impratio", "tolerance", "iterations", "ls_iterations", "integrator", "cone",
                  "solver"):  # the Panda's solver settings in the world (attach would keep the parent's)
            setattr(parent.option, f, getattr(child.option, f))
        frame = parent.worldbody.add_frame(pos=[0, y, 0])
        frame.attach_body(child.body(models.PANDA_BASE_BODY), f"a{i}_", "")
    mj = parent.compile()
    arms = [mjx_ctrl.Arm.from_model(mj, site=f"a{i}_{models.PANDA_SITE}",
                                    joints=[f"a{i}_{j}" for j in models.PANDA_ARM_JOINTS],
                                    base_site=f"a{i}_{models.PANDA_BASE_SITE}") for i in range(2)]
    assert arms[0].actuator_idx != arms[1].actuator_idx
    stack = sim.Stack.of(*(mjx_ctrl.make("OSC_POSITION", a) for a in arms))
    m = mjx.put_model(mj)
    d = mjx.make_data(m)
    q = d.qpos
    for a in arms:
        q = q.at[np.asarray(a.qpos_idx)].set(jnp.asarray(models.PANDA_INIT_QPOS, q.dtype))
    d = d.replace(qpos=q)

    d = sim.prepare(m, d.replace(qpos=q))
    x0 = np.stack([d.site_xpos[a.site_id] for a in arms])
    act = jnp.array([1.0, 0, 0, 0, 0, -1.0])  # arm 0: +x, arm 1: -z (each in its base frame)
    d, _ = closed_loop(stack, m, d, jnp.tile(act, (8, 1)))
    moved = np.stack([d.site_xpos[a.site_id] for a in arms]) - x0
    assert moved[0, 0] > 0.03 and abs(moved[0, 2]) < 0.2 * moved[0, 0], moved
    assert moved[1, 2] < -0.03 and abs(moved[1, 0]) < 0.2 * abs(moved[1, 2]), moved


def test_policy_step_equals_the_step_by_step_loop(panda):
    """sim.policy_step (one jitted lax.scan, the default float32 path) == the loop the other tests use."""
    mj, arm, grip = panda
    m = mjx.put_model(mj)
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm), mjx_ctrl.make("GRIP", grip))
    d = mjx.make_data(m)
    d = sim.prepare(m, d.replace(qpos=d.qpos.at[:7].set(jnp.asarray(models.PANDA_INIT_QPOS, d.qpos.dtype))))
    acts = jnp.array([[0.5, -0.3, 0.2, 0.1, 0.0, -0.2, 1.0], [-0.2, 0.4, 0.0, 0.0, 0.3, 0.0, -1.0]])
    d_ref, s_ref = closed_loop(stack, m, d, acts, substeps=10)

    @jax.jit
    def run(d):
        def body(carry, a):  # policy steps in lax.scan: the step is compiled once
            return sim.policy_step(m, carry[0], stack, carry[1], a, substeps=10), None

        return jax.lax.scan(body, sim.init(m, d, stack), acts)[0]

    d_scan, s_scan = run(d)
    assert float(jnp.abs(d_ref.qpos - d.qpos).max()) > 1e-3  # the arm moved
    np.testing.assert_allclose(d_scan.qpos, d_ref.qpos, atol=2e-5)
    np.testing.assert_allclose(d_scan.qvel, d_ref.qvel, atol=2e-3)
    np.testing.assert_allclose(s_scan[1].current, s_ref[1].current)


def test_physics_is_traced_once_per_model(panda):
    """sim's physics halves are jitted functions of (m, d): a reset, a policy step and a rollout of the same
    model share one trace of MJX (the compile time of every program after the first)."""
    mj, arm, grip = panda
    m = mjx.put_model(mj)
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm), mjx_ctrl.make("GRIP", grip))
    d0 = mjx.make_data(m)
    prep, fin = sim.JAX_PHYSICS.prepare, sim.JAX_PHYSICS.finish
    d, s = jax.eval_shape(jax.jit(jax.vmap(lambda _: sim.init(m, d0, stack))), jnp.arange(3))
    n_prep = prep._cache_size()
    acts = jax.ShapeDtypeStruct((3, 4, stack.action_dim), d.qpos.dtype)
    jax.eval_shape(jax.jit(jax.vmap(lambda d, s, a: sim.policy_step(m, d, stack, s, a[0], 2))), d, s, acts)
    n_fin = fin._cache_size()
    jax.eval_shape(jax.jit(jax.vmap(lambda d, s, a: sim.rollout(m, d, stack, s, a, 3)[:2])), d, s, acts)
    assert prep._cache_size() == n_prep  # the step's and the rollout's prepare reused the reset's trace
    assert fin._cache_size() == n_fin  # the rollout reused the step's finish
