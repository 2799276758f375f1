"""Torque parity with robosuite 1.5.1, replaying the committed fixtures (tools/robosuite_fixtures.py).

Every fixture records robosuite's own controllers stepping real physics on the project's Panda
(base moved and yawed by 30 deg, so base and world frames differ). The replay feeds the same states
and actions to mjx_ctrl (MJX fwd_position + fwd_velocity, then set_goal on substep 0 and torque every
substep) and compares the torques substep by substep.

Tolerances held (max |Δτ| over all substeps of both recorded episodes):
* float64: 1e-5 N·m for every case. OSC_POSE with interpolation in robosuite mode needs robosuite's
  float32 orientation ramp bit for bit (quirk ``euler_ramp_exact``, a host callback); without it
  (the ramp in JAX float64) those cases are 5e-5 .. 8e-4 N·m off, which the last test shows.
* float32 (the default path): |Δτ| <= 2e-3 (1 + |τ|) for OSC, 1e-4 (1 + |τ|) for joint-space
  controllers (measured 1.4e-3 and 4e-5).
"""

import dataclasses

import numpy as np
import pytest

import mjx_ctrl
from conftest import build, case_names, load_case, precision, replay

ALL = case_names()
PARITY = [n for n in ALL if load_case(n)[0]["robosuite_bug"] is None]
ARM_LIMIT = np.array([80.0] * 5 + [12.0] * 2)


def _is_osc(meta):
    return meta["controller"].startswith("OSC")


def _float32_ori_ramp(meta):
    return meta["controller"] == "OSC_POSE" and meta["config"].get("interpolation") == "linear"


def test_fixtures_cover_every_mode():
    metas = [load_case(n)[0] for n in PARITY]
    names = {m["controller"] for m in metas}
    assert names >= {"OSC_POSE", "OSC_POSITION", "JOINT_POSITION", "JOINT_VELOCITY", "JOINT_TORQUE"}
    osc = [m for m in metas if _is_osc(m)]
    defaults = {"impedance_mode": "fixed", "input_type": "delta", "input_ref_frame": "base",
                "uncouple_pos_ori": True, "interpolation": None}
    for key, values in (("impedance_mode", {"fixed", "variable", "variable_kp"}),
                        ("input_type", {"delta", "absolute"}), ("input_ref_frame", {"base", "world"}),
                        ("uncouple_pos_ori", {True, False}), ("interpolation", {None, "linear"})):
        assert {m["config"].get(key, defaults[key]) for m in osc} == values, key
    assert {m["goal_update_mode"] for m in osc} == {"achieved", "desired"}
    assert any(m["gripper"] for m in metas)
    assert any(m["config"].get("qpos_limits") for m in metas)


@pytest.mark.parametrize("name", PARITY)
def test_float64(name):
    meta, data = load_case(name, ramp=_float32_ori_ramp(load_case(name)[0]))
    with precision("float64"):
        ctrl, m, grip = build(meta)
        tau, g = replay(ctrl, m, data, meta["substeps"], meta["goal_update_mode"], grip)
    tol = 1e-5
    err = np.abs(tau - data["tau"]).max()
    assert err <= tol, f"max |dtau| = {err:.3e} N·m"
    # What reaches the physics: the arm ctrl after robosuite's clip to ctrlrange.
    ctrl_err = np.abs(np.clip(tau, -ARM_LIMIT, ARM_LIMIT) - data["ctrl"][..., :7]).max()
    assert ctrl_err <= tol
    if grip is not None:
        assert np.abs(g - data["ctrl"][..., 7:9]).max() <= 1e-12


@pytest.mark.parametrize("name", PARITY)
def test_float32(name):
    meta, data = load_case(name)
    with precision("float32"):
        ctrl, m, grip = build(meta)
        tau, g = replay(ctrl, m, data, meta["substeps"], meta["goal_update_mode"], grip)
    assert tau.dtype == np.float32
    rel = 2e-3 if _is_osc(meta) else 1e-4
    bound = rel * (1 + np.abs(data["tau"]))
    worst = np.max(np.abs(tau - data["tau"]) - bound)
    assert worst <= 0, f"float32 error exceeds {rel}(1+|tau|) by {worst:.3e}"
    if grip is not None:
        assert np.abs(g - data["ctrl"][..., 7:9]).max() <= 1e-6


def test_bug_c_absolute_with_variable_impedance_reads_the_pose_after_the_gains():
    """robosuite 1.5.1 takes the absolute pose from action[0:6] (the gains); mjx_ctrl from action[12:18]."""
    meta, data = load_case("osc_pose__variable__absolute__bugC.npz")
    with precision("float64"):
        ctrl, m, _ = build(meta)
        from conftest import prepared

        d = jax_tree_index(prepared(m, data["qpos"][:1, :1], data["qvel"][:1, :1]), 0, 0)
        s = ctrl.init(m, d)
        a = data["action"][0, 0]
        s = ctrl.set_goal(s, m, d, a)
        np.testing.assert_allclose(np.asarray(s.goal_pos), a[12:15], atol=1e-12)
        np.testing.assert_allclose(np.asarray(s.goal_ori), np.asarray(mjx_ctrl.rotations.axis_angle_to_mat(a[15:18])),
                                   atol=1e-12)
        np.testing.assert_allclose(np.asarray(s.kp), np.clip(a[6:12], 0, 300), atol=1e-12)
        tau, _ = replay(ctrl, m, data, meta["substeps"])
    # robosuite's torques are the bug's: they must differ from ours.
    assert np.abs(tau - data["tau"]).max() > 1.0


def test_bug_e_base_frame_interpolation_targets_the_base_frame_goal():
    """robosuite uses the interpolated base-frame goal as a world position; mjx_ctrl maps it to the world."""
    meta, data = load_case("osc_pose__fixed__delta__base__interp_base__bugE.npz")
    with precision("float64"):
        ctrl, m, _ = build(meta)
        from conftest import prepared

        d = jax_tree_index(prepared(m, data["qpos"][:1, :1], data["qvel"][:1, :1]), 0, 0)
        s = ctrl.init(m, d)
        s = ctrl.set_goal(s, m, d, data["action"][0, 0])
        world_goal = np.asarray(s.origin_pos + s.origin_ori @ s.goal_pos)
        for _ in range(int(ctrl.total_steps)):
            _, s = ctrl.torque(s, m, d)
        np.testing.assert_allclose(np.asarray(s.origin_pos + s.origin_ori @ s.interp_pos.last), world_goal, atol=1e-12)
        # The world target is within one action step (5 cm) of the end effector, not metres away as in robosuite.
        assert np.linalg.norm(world_goal - np.asarray(d.site_xpos[ctrl.arm.site_id])) < 0.1


def jax_tree_index(tree, *idx):
    import jax

    return jax.tree.map(lambda x: x[idx], tree)


RAMP_CASES = [n for n in PARITY if _float32_ori_ramp(load_case(n)[0])]


def test_the_ramp_cases_need_the_exact_float32_ramp():
    """The JAX float64 Euler ramp (euler_ramp_exact=False) misses robosuite by more than 1e-5 N·m."""
    assert RAMP_CASES
    meta, data = load_case(RAMP_CASES[0], ramp=True)
    with precision("float64"):
        ctrl, m, grip = build(meta)
        ctrl = dataclasses.replace(ctrl, quirks=mjx_ctrl.compat.Quirks(euler_ramp_exact=False))
        tau, _ = replay(ctrl, m, data, meta["substeps"], meta["goal_update_mode"], grip)
    err = np.abs(tau - data["tau"]).max()
    assert 1e-5 < err < 2e-3, f"max |dtau| = {err:.3e} N·m"


def test_euler_ramp_matches_robosuite_bit_for_bit():
    """compat.euler_ramp (exact) equals robosuite's float32 ramp on 600 recorded random ramps, also jitted."""
    import os

    import jax
    import jax.numpy as jnp

    from conftest import ramp_fixture_dir

    z = np.load(os.path.join(ramp_fixture_dir(), "euler_ramp.npz"))
    host = mjx_ctrl.compat.euler_ramp_host(z["start"], z["goal"], z["fraction"])
    assert np.array_equal(host, z["out"].astype(host.dtype))
    with precision("float64"):
        f = jax.jit(jax.vmap(lambda a, b, c: mjx_ctrl.compat.euler_ramp(a, b, c, exact=True)))
        got = np.asarray(f(jnp.asarray(z["start"]), jnp.asarray(z["goal"]), jnp.asarray(z["fraction"])))
        assert np.array_equal(got, z["out"])
        approx = np.asarray(jax.jit(jax.vmap(lambda a, b, c: mjx_ctrl.compat.euler_ramp(a, b, c, exact=False)))(
            jnp.asarray(z["start"]), jnp.asarray(z["goal"]), jnp.asarray(z["fraction"])))
    assert np.abs(approx - z["out"]).max() < 1e-5  # the JAX path is close, but not bit-exact
