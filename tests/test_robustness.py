"""Scale, singularities, bad input: the promises that matter with thousands of arms in one batch."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

import mjx_ctrl
from mjx_ctrl import models, sim
from conftest import panda_arm, prepare_batch, precision, put, ur5e_arm

rng = np.random.default_rng(0)


def _panda(ctrl_name="OSC_POSE", **kw):
    mj, arm, _ = panda_arm()
    return mj, arm, mjx_ctrl.make(ctrl_name, arm, **kw)


def _ur5e(ctrl_name="OSC_POSE", **kw):
    mj, arm = ur5e_arm()
    return mj, arm, mjx_ctrl.make(ctrl_name, arm, **kw)


def _eval(ctrl, m, d, actions):
    """Batched: init, set_goal, one torque. ``d``: prepared, with a leading batch axis."""
    def one(d, a):
        s = ctrl.init(m, d)
        s = ctrl.set_goal(s, m, d, a)
        tau, _ = ctrl.torque(s, m, d)
        return tau
    return jax.jit(jax.vmap(one))(d, actions)


def _batch(m, qpos, qvel):
    """Prepared data for (B, nq)/(B, nv) states (the MJX prepare is compiled once per model and dtype)."""
    return prepare_batch(m, qpos, qvel)


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_batch_of_4096_equals_per_arm_results(dtype):
    """Per-arm gains and goals; float64 agrees to 1e-9, float32 to its stated tolerance 2e-3 (1 + |tau|)."""
    with precision(dtype):
        mj, arm, ctrl = _panda("OSC_POSE", uncouple_pos_ori=False)
        m = put(mj)
        B = 4096
        qpos = np.zeros((B, mj.nq))
        qpos[:, :7] = np.asarray(models.PANDA_INIT_QPOS) + rng.normal(0, 0.3, (B, 7))
        qvel = np.zeros((B, mj.nv))
        qvel[:, :7] = rng.normal(0, 0.3, (B, 7))
        acts = rng.uniform(-1, 1, (B, 6))
        kp = rng.uniform(50, 300, (B, 6))

        def one(d, a, kp):
            s = ctrl.set_goal(ctrl.init(m, d, kp=kp), m, d, a)
            return ctrl.torque(s, m, d)[0]

        f = jax.jit(jax.vmap(one))
        tau = np.asarray(f(_batch(m, qpos, qvel), acts, kp))
        assert tau.shape == (B, 7) and np.all(np.isfinite(tau))
        for i in rng.choice(B, 6, replace=False):
            t1 = np.asarray(f(_batch(m, qpos[i:i + 1], qvel[i:i + 1]), acts[i:i + 1], kp[i:i + 1]))[0]
            if dtype == "float64":
                np.testing.assert_allclose(tau[i], t1, rtol=1e-9, atol=1e-9)
            else:
                assert np.all(np.abs(tau[i] - t1) <= 2e-3 * (1 + np.abs(t1)))
        # Different gains really give different torques (the batch is not one arm repeated).
        assert np.std(tau[:, 0]) > 1.0


@pytest.mark.parametrize("dtype", ["float32", "float64"])
@pytest.mark.parametrize("name", ["OSC_POSE", "OSC_POSITION", "IK_POSE"])
def test_exact_singular_poses_give_finite_torques(dtype, name):
    with precision(dtype):
        mj, arm, ctrl = _ur5e(name)
        mjp, armp, ctrlp = _panda(name)
        qp = np.zeros(mjp.nq)
        qp[:7] = models.PANDA_STRETCHED_QPOS
        for mj_, c, poses in ((mj, ctrl, list(models.UR5E_SINGULAR_QPOS.values())), (mjp, ctrlp, [qp])):
            m = put(mj_)
            # every pose at rest and moving, pushed towards and away from the singularity
            qpos = np.zeros((2 * len(poses), mj_.nq))
            for k, q in enumerate(poses):
                qpos[2 * k: 2 * k + 2, : len(q)] = q
            qvel = np.zeros((len(qpos), mj_.nv))
            qvel[1::2, : c.arm.n] = 0.2
            acts = np.tile(np.stack([np.ones(c.action_dim) * 0.5, -np.ones(c.action_dim)]), (len(poses), 1))
            tau = np.asarray(_eval(c, m, _batch(m, qpos, qvel), acts))
            assert np.all(np.isfinite(tau)), (c.name, tau)
            assert np.all(np.abs(tau) < 1e7)


def test_a_singular_arm_does_not_change_its_neighbours():
    mj, arm, ctrl = _ur5e("OSC_POSE")
    m = put(mj)
    good = np.asarray(models.UR5E_INIT_QPOS)
    bad = np.asarray(models.UR5E_SINGULAR_QPOS["wrist"])
    qv = np.full((3, mj.nv), 0.1)
    acts = np.full((3, 6), 0.7, np.float32)
    mixed = np.asarray(_eval(ctrl, m, _batch(m, np.stack([good, bad, good]), qv), acts))
    clean = np.asarray(_eval(ctrl, m, _batch(m, np.stack([good, good, good]), qv), acts))
    np.testing.assert_array_equal(mixed[0], clean[0])
    np.testing.assert_array_equal(mixed[2], clean[2])
    assert np.all(np.isfinite(mixed[1]))


@pytest.mark.parametrize("name", ["OSC_POSE", "OSC_POSITION", "JOINT_POSITION", "JOINT_VELOCITY", "JOINT_TORQUE",
                                  "IK_POSE"])
def test_nan_and_inf_actions_never_produce_nan_torques(name):
    mj, arm, ctrl = _panda(name)
    m = put(mj)
    q = np.zeros((3, mj.nq))
    q[:, :7] = models.PANDA_INIT_QPOS
    a = np.zeros((3, ctrl.action_dim), np.float32)
    a[0, 0] = np.nan
    a[1, :] = np.inf
    a[2, -1] = -np.inf
    tau = np.asarray(_eval(ctrl, m, _batch(m, q, np.zeros((3, mj.nv))), a))
    assert np.all(np.isfinite(tau))
    # A non-finite action is ignored: the arm holds its reset goal, as with a zero delta.
    if name not in ("JOINT_VELOCITY",):
        zero = np.asarray(_eval(ctrl, m, _batch(m, q[:1], np.zeros((1, mj.nv))), np.zeros((1, ctrl.action_dim),
                                                                                           np.float32)))
        np.testing.assert_allclose(tau[0], zero[0], atol=1e-4)


def test_wrong_action_shape_fails_at_trace_time():
    mj, arm, ctrl = _panda("OSC_POSE")
    m = put(mj)
    d = sim.prepare(m, mjx.make_data(m))
    s = ctrl.init(m, d)
    with pytest.raises(ValueError, match=r"OSC_POSE: action must have shape \(6,\)"):
        jax.jit(ctrl.set_goal).lower(s, m, d, jnp.zeros(7))
    stack = sim.Stack.of(ctrl)
    with pytest.raises(ValueError, match="action"):
        stack.split(jnp.zeros(5))


@pytest.mark.parametrize(
    "name, kwargs, field",
    [
        ("OSC_PUSE", {}, "name"),
        ("OSC_POSE", {"kp": [1, 2, 3]}, "kp"),
        ("OSC_POSE", {"kp": -5}, "kp"),
        ("OSC_POSE", {"kp": 400}, "kp"),
        ("OSC_POSE", {"damping_ratio": [1, 1]}, "damping_ratio"),
        ("OSC_POSE", {"damping_ratio": -1}, "damping_ratio"),
        ("OSC_POSE", {"output_max": [0.05] * 5}, "output_max"),
        ("OSC_POSE", {"impedance_mode": "stiff"}, "impedance_mode"),
        ("OSC_POSE", {"input_type": "relative"}, "input_type"),
        ("OSC_POSE", {"input_ref_frame": "tool"}, "input_ref_frame"),
        ("OSC_POSE", {"kp_limits": [300, 0]}, "kp_limits"),
        ("OSC_POSE", {"position_limits": [[0, 0], [1, 1]]}, "position_limits"),
        ("OSC_POSE", {"interpolation": "cubic"}, "interpolation"),
        ("OSC_POSE", {"ramp_ratio": 0}, "ramp_ratio"),
        ("OSC_POSE", {"kpp": 1}, "kpp"),
        ("OSC_POSE", {"pinv_rtol": -1e-6}, "pinv_rtol"),
        ("OSC_POSE", {"pinv_rtol": float("nan")}, "pinv_rtol"),
        ("JOINT_POSITION", {"kp": [50] * 6}, "kp"),
        ("JOINT_POSITION", {"qpos_limits": [[0] * 7]}, "qpos_limits"),
        ("JOINT_POSITION", {"input_type": "absolute", "impedance_mode": "variable"}, "input_type"),
        ("JOINT_VELOCITY", {"velocity_limits": [1, -1]}, "velocity_limits"),
        ("JOINT_TORQUE", {"input_max": [1] * 3}, "input_max"),
        ("IK_POSE", {"ik_pos_limit": -1}, "ik_pos_limit"),
    ],
)
def test_bad_configs_name_the_field(name, kwargs, field):
    mj, arm, _ = _panda()
    with pytest.raises(ValueError, match=field):
        mjx_ctrl.make(name, arm, **kwargs)


def test_bad_arm_names_are_reported():
    mj = models.panda()
    with pytest.raises(ValueError, match="site"):
        mjx_ctrl.Arm.from_model(mj, site="nope", joints=models.PANDA_ARM_JOINTS)
    with pytest.raises(ValueError, match="joints"):
        mjx_ctrl.Arm.from_model(mj, site=models.PANDA_SITE, joints=["robot0_joint1", "robot0_joint9"])
    with pytest.raises(ValueError, match="actuators"):
        mjx_ctrl.Arm.from_model(mj, site=models.PANDA_SITE, joints=models.PANDA_ARM_JOINTS, actuators=["x"] * 7)
    with pytest.raises(ValueError, match="base_site"):
        mjx_ctrl.Arm.from_model(mj, site=models.PANDA_SITE, joints=models.PANDA_ARM_JOINTS, base_site="nope")
    with pytest.raises(ValueError, match="type"):
        mjx_ctrl.from_config({"kp": 1}, mjx_ctrl.Arm.from_model(mj, models.PANDA_SITE, models.PANDA_ARM_JOINTS))
