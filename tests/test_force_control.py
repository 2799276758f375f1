"""OSC_HYBRID (hybrid force/motion OSC) and the wrist wrench (mjx_ctrl.wrench).

States come from MuJoCo C (``mj_forward``, moved into MJX with ``mjx.put_data``), so no MJX physics is
compiled here: only the controllers, through one jitted function per dtype. The contact state is the Panda
of ``models.panda_cube`` pressing its fingertips on the table (a short C simulation under a Cartesian PD).
"""

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

import mjx_ctrl
from mjx_ctrl import models, wrench
from conftest import precision

PERM = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # frame x = world y, y = world z, z = world x
TILT = np.array([0.9, 0.3, -0.2, 0.25])  # quaternion (normalised by MuJoCo) of a tilted frame on the table


def _quat(r):
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(r, float).reshape(-1))
    return q


@functools.lru_cache(maxsize=None)
def _model():
    spec = models.panda_cube_spec(cube_pos=(0.25, 0.3, 0.82))
    table = spec.body(models.TABLE_BODY)
    table.add_site(name="tilted", pos=[0.05, -0.1, 0.025], quat=TILT)
    table.add_site(name="permuted", pos=[-0.1, 0.05, 0.025], quat=_quat(PERM))
    return spec.compile()


@functools.lru_cache(maxsize=None)
def _states():
    """``{"free", "still", "contact", "singular"}`` -> (qpos, qvel, ctrl) of the scene."""
    mj = _model()
    d = mujoco.MjData(mj)
    rng = np.random.default_rng(0)
    out = {}
    mujoco.mj_resetDataKeyframe(mj, d, 0)
    d.qpos[:7] += rng.normal(0, 0.2, 7)
    d.qvel[:7] = rng.normal(0, 0.3, 7)
    out["free"] = (d.qpos.copy(), d.qvel.copy(), d.ctrl.copy())
    mujoco.mj_resetDataKeyframe(mj, d, 0)
    mujoco.mj_forward(mj, d)
    d.ctrl[:7] = d.qfrc_bias[:7]  # gravity held: no acceleration, no contact
    out["still"] = (d.qpos.copy(), d.qvel.copy(), d.ctrl.copy())
    # press: Cartesian PD of the grip site towards 1 cm below the fingertips' contact height
    sid = mj.site(models.PANDA_SITE).id
    mujoco.mj_resetDataKeyframe(mj, d, 0)
    mujoco.mj_forward(mj, d)
    x0 = d.site_xpos[sid].copy()
    jp, jr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    for _ in range(1500):
        mujoco.mj_jacSite(mj, d, jp, jr, sid)
        f = np.clip(300 * (np.array([x0[0], x0[1], 0.80]) - d.site_xpos[sid]) - 30 * (jp @ d.qvel), -20, 20)
        d.ctrl[:7] = d.qfrc_bias[:7] + jp[:, :7].T @ f - jr[:, :7].T @ (5 * (jr @ d.qvel)) - d.qvel[:7]
        mujoco.mj_step(mj, d)
    out["contact"] = (d.qpos.copy(), d.qvel.copy(), d.ctrl.copy())
    mujoco.mj_resetDataKeyframe(mj, d, 0)
    d.qpos[:7] = models.PANDA_STRETCHED_QPOS
    out["singular"] = (d.qpos.copy(), d.qvel.copy(), d.ctrl.copy())
    return out


def _c_data(name):
    mj = _model()
    d = mujoco.MjData(mj)
    d.qpos[:], d.qvel[:], d.ctrl[:] = _states()[name]
    mujoco.mj_forward(mj, d)
    return d


def _mjx(names):
    """(mjx.Model, mjx.Data stacked over ``names``) in the current precision."""
    mj = _model()
    ds = [mjx.put_data(mj, _c_data(n)) for n in names]
    return mjx.put_model(mj), jax.tree.map(lambda *x: jnp.stack(x), *ds)


def _ctrl(name="OSC_HYBRID", **kw):
    mj = _model()
    arm, _ = models.panda_arms(mj)
    if name == "OSC_HYBRID":
        kw.setdefault("model", mj)
    return mjx_ctrl.make(name, arm, **kw)


@functools.partial(jax.jit, static_argnums=0)
def _run(ctrl, m, d, action, init_kw):
    """Batched init -> set_goal -> torque: ``(tau (B, n), state after torque)``."""
    def one(d, a, kw):
        s = ctrl.set_goal(ctrl.init(m, d, **kw), m, d, a)
        return ctrl.torque(s, m, d)

    return jax.vmap(one)(d, action, init_kw)


# The frame controllers shared by the selection, frame and feedback tests (one compile each): absolute
# targets, full decoupling, no nullspace torque; selection and gains set per call through init overrides.
_SHARED = dict(input_type="absolute", decoupling="full", nullspace="none")


def _framed(frame, **kw):
    return _ctrl(task_frame=frame, **_SHARED, **kw)


def _kw(force_axes, kp=(150.0,) * 6):
    """Init overrides for one arm (always the same structure: one compile per controller)."""
    return {"force_axes": _tile(np.asarray(force_axes, float), 1), "kp": _tile(np.asarray(kp, float), 1)}


def _tile(x, b):
    return jnp.broadcast_to(jnp.asarray(x), (b,) + np.shape(x))


def _jac(mj, d, site):
    jp, jr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    mujoco.mj_jacSite(mj, d, jp, jr, mj.site(site).id)
    return np.concatenate([jp, jr])[:, :7]


def _mass(mj, d):
    M = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, M, d.qM) if hasattr(d, "qM") else mujoco.mj_fullM(mj, d, M)
    return M[:7, :7]


def _blk(r):
    return np.kron(np.eye(2), r)


# -- selection semantics -------------------------------------------------------------------------------
def test_pure_motion_selection_is_osc_pose():
    """Every axis in motion control (the default): OSC_HYBRID's torques are OSC_POSE's to float64 rounding
    with robosuite's defaults (delta action, base frame, block decoupling, nullspace to the initial joints)
    at a free and a contact state; the wrench part of the action is unused."""
    with precision("float64"):
        m, d = _mjx(["free", "contact"])
        pose = np.random.default_rng(1).uniform(-1, 1, 6)
        tau_o, _ = _run(_ctrl("OSC_POSE"), m, d, _tile(pose, 2), {})
        tau_h, _ = _run(_ctrl(), m, d, _tile(np.concatenate([pose, [5.0, -3.0, -10.0, 0.5, 0.2, -0.1]]), 2), {})
        assert np.abs(tau_o).max() > 1.0
        np.testing.assert_allclose(tau_h, tau_o, rtol=1e-12, atol=1e-11)


def test_pure_force_free_space_and_dynamic_decoupling():
    """All axes in force control, no nullspace: τ = Jᵀ R̄ w + qfrc_bias exactly (C's Jacobian and bias, a
    tilted task frame). Mixed selection (z force, the rest motion; full decoupling): the motion command gives
    the force axis no task acceleration (J M⁻¹ (τ - bias) has no z component beyond Λ⁻¹'s response to the
    wrench), while the motion axes do accelerate."""
    with precision("float64"):
        mj = _model()
        m, d = _mjx(["free"])
        dc = _c_data("free")
        R = dc.site_xmat[mj.site("tilted").id].reshape(3, 3)
        J, M, bias = _jac(mj, dc, models.PANDA_SITE), _mass(mj, dc), dc.qfrc_bias[:7]
        w = np.array([3.0, -4.0, -10.0, 0.3, -0.2, 0.4])
        pose = np.concatenate([[0.05, 0.02, 0.3], [0.3, -0.2, 0.1]])
        tau, _ = _run(_framed("site:tilted"), m, d, _tile(np.concatenate([pose, w]), 1),
                      _kw(np.ones(6)))
        np.testing.assert_allclose(tau[0], J.T @ _blk(R) @ w + bias, rtol=1e-12, atol=1e-10)

        goal = np.asarray(dc.site_xpos[mj.site(models.PANDA_SITE).id]) + np.array([0.05, -0.04, 0.03])
        for wz in (0.0, -10.0):
            wr = np.array([0, 0, wz, 0, 0, 0.0])
            tau, _ = _run(_framed("world"), m, d, _tile(np.concatenate([goal, [0.2, 0.1, -0.1], wr]), 1),
                          _kw(np.array([0, 0, 1.0, 0, 0, 0])))
            Minv = np.linalg.inv(M)
            acc = J @ Minv @ (np.asarray(tau[0]) - bias)  # task acceleration of the commanded torque (q̇ = 0 part)
            acc_w = J @ Minv @ J.T @ wr  # Λ⁻¹ F_c: what the wrench alone does
            assert np.abs(acc - acc_w)[[0, 1, 3, 4, 5]].max() > 0.1
            assert abs(acc[2] - acc_w[2]) < 1e-9 * np.abs(acc).max()


def test_task_frame_equivariance():
    """Targets, gains and selection expressed in a task frame: (1) a tilted frame with isotropic gains gives
    the world frame's torques for all-force (wrench rotated) and all-motion (goal pose rotated) control;
    (2) an axis-permuting frame with anisotropic kp, mixed selection and a wrench permuted to match gives
    the world frame's torques. A frame that does not match (selection left unpermuted) differs."""
    with precision("float64"):
        mj = _model()
        m, d = _mjx(["free"])
        dc = _c_data("free")
        x = np.asarray(dc.site_xpos[mj.site(models.PANDA_SITE).id])
        world = _framed("world")
        rng = np.random.default_rng(3)
        p_w = x + np.array([0.04, -0.03, 0.05])
        R_w = np.asarray(mjx_ctrl.rotations.axis_angle_to_mat(jnp.asarray([0.4, -0.2, 0.3])))
        w_w = np.array([2.0, -1.0, -8.0, 0.2, 0.1, -0.3])

        def pose_in(site):
            pf, rf = dc.site_xpos[mj.site(site).id], dc.site_xmat[mj.site(site).id].reshape(3, 3)
            aa = np.asarray(mjx_ctrl.rotations.mat_to_axis_angle(jnp.asarray(rf.T @ R_w)))
            return np.concatenate([rf.T @ (p_w - pf), aa]), rf

        pose_w = np.concatenate([p_w, np.asarray(mjx_ctrl.rotations.mat_to_axis_angle(jnp.asarray(R_w)))])
        pose_t, rf = pose_in("tilted")
        tilted = _framed("site:tilted")
        for sel in (np.zeros(6), np.ones(6)):
            tw, _ = _run(world, m, d, _tile(np.concatenate([pose_w, w_w]), 1), _kw(sel))
            tt, _ = _run(tilted, m, d, _tile(np.concatenate([pose_t, _blk(rf).T @ w_w]), 1),
                         _kw(sel))
            assert np.abs(tw).max() > 1.0
            np.testing.assert_allclose(tt, tw, rtol=1e-10, atol=1e-9)

        pose_p, rp = pose_in("permuted")
        np.testing.assert_allclose(rp, PERM, atol=1e-12)
        perm = _framed("site:permuted")
        idx = np.array([1, 2, 0, 4, 5, 3])  # v_F = PERMᵀ v_W
        kp = rng.uniform(50, 300, 6)
        sel = np.array([0, 0, 1.0, 0, 1, 0])
        tw, _ = _run(world, m, d, _tile(np.concatenate([pose_w, w_w]), 1),
                     _kw(sel, kp))
        tp, _ = _run(perm, m, d, _tile(np.concatenate([pose_p, w_w[idx]]), 1),
                     _kw(sel[idx], kp[idx]))
        np.testing.assert_allclose(tp, tw, rtol=1e-10, atol=1e-9)
        tbad, _ = _run(perm, m, d, _tile(np.concatenate([pose_p, w_w[idx]]), 1),
                       _kw(sel, kp[idx]))
        assert np.abs(tbad - tw).max() > 1e-2


# -- the measured wrench ----------------------------------------------------------------------------------
def _c_contact_wrench(mj, d, point):
    """Contact wrench on the gripper subtree (world, about ``point``) from C's mj_contactForce."""
    root = mj.body("gripper0_right_right_gripper").id
    inside = np.zeros(mj.nbody, bool)
    inside[root] = True
    for b in range(root + 1, mj.nbody):
        inside[b] = inside[mj.body_parentid[b]]
    out, f = np.zeros(6), np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        mujoco.mj_contactForce(mj, d, i, f)
        s = float(inside[mj.geom_bodyid[c.geom2]]) - float(inside[mj.geom_bodyid[c.geom1]])
        fw = c.frame.reshape(3, 3).T @ f[:3] * s
        out[:3] += fw
        out[3:] += np.cross(c.pos - point, fw) + c.frame.reshape(3, 3).T @ f[3:] * s
    return out


def test_wrench_matches_mujoco_c():
    """On C's states: MJX's force/torque sensors (sensor_acc) equal C's sensordata; the contact wrench summed
    from MJX's contact forces equals C's mj_contactForce sum (fingers pressing the table: > 1 N, pushing
    down); the gravity-tared sensor wrench agrees with it (the gripper's inertia aside) and reads ~0 for a
    still arm in free space; MuJoCo's sign: a held arm's sensor reads +m g upwards (parent on subtree)."""
    with precision("float64"):
        mj = _model()
        m = mjx.put_model(mj)
        src_c = wrench.WrenchSource.from_model(mj, "contact")
        src_s = wrench.WrenchSource.from_model(mj, "sensor")
        sid = mj.site(models.PANDA_SITE).id
        sensors = jax.jit(lambda dx: mjx.sensor_acc(m, dx).sensordata)
        ee = jax.jit(wrench.ee_wrench, static_argnums=0)
        for name in ("contact", "still", "free"):
            dc = _c_data(name)
            dx = mjx.put_data(mj, dc)
            np.testing.assert_allclose(np.asarray(sensors(dx)), dc.sensordata, rtol=1e-10, atol=1e-10)
            p = dc.site_xpos[sid]
            wc = np.asarray(ee(src_c, m, dx, jnp.asarray(p)))
            np.testing.assert_allclose(wc, -_c_contact_wrench(mj, dc, p), rtol=1e-10, atol=1e-10)
            ws = np.asarray(ee(src_s, m, dx, jnp.asarray(p)))
            if name == "contact":
                assert wc[2] < -1.0 and dc.ncon > 0
                np.testing.assert_allclose(ws, wc, atol=0.05)
            if name == "still":
                assert np.abs(wc).max() == 0.0
                np.testing.assert_allclose(ws, 0.0, atol=1e-5)  # residual qacc of the held arm
                R = dc.site_xmat[src_s.site_id].reshape(3, 3)
                np.testing.assert_allclose(R @ dc.sensordata[:3], [0, 0, 9.81 * src_s.subtree_mass], atol=1e-5)
    with pytest.raises(ValueError, match="force_sensor"):
        wrench.WrenchSource.from_model(models.ur5e(), "sensor", site=models.UR5E_SITE)


def test_closed_loop_force_feedback():
    """Closed loop adds Jᵀ R̄ S_f (force_kp (w_d - w_m) + force_ki ∫) to the open-loop torque, w_m the measured
    wrench at the control point (contact or sensor source, task frame); the integral advances by
    S_f (w_d - w_m) dt per torque call."""
    with precision("float64"):
        mj = _model()
        m, d = _mjx(["contact"])
        dc = _c_data("contact")
        J = _jac(mj, dc, models.PANDA_SITE)
        R = dc.site_xmat[mj.site("tilted").id].reshape(3, 3)
        w = np.array([0, 0, -10.0, 0, 0, 0.2])
        act = _tile(np.concatenate([np.zeros(3), [0.1, 0.0, 0.0], w]), 1)
        sel = np.array([0, 0, 1.0, 0, 0, 1])
        tau_o, _ = _run(_framed("site:tilted"), m, d, act, _kw(sel))
        p = jnp.asarray(dc.site_xpos[mj.site(models.PANDA_SITE).id])
        fkp, fki = np.array([0, 0, 0.5, 0, 0, 0.3]), np.array([0, 0, 4.0, 0, 0, 2.0])
        for source in ("contact", "sensor"):
            ctrl = _framed("site:tilted", force_control="closed_loop", force_kp=fkp, force_ki=fki, force_source=source)
            tau_c, s = _run(ctrl, m, d, act, _kw(sel))
            w_m = _blk(R).T @ np.asarray(wrench.ee_wrench(ctrl.force_source, m, mjx.put_data(mj, dc), p))
            assert abs(w_m[2]) > 1.0
            integral = sel * (w - w_m) * mj.opt.timestep
            np.testing.assert_allclose(s.force_integral[0], integral, rtol=1e-10, atol=1e-14)
            expect = J.T @ _blk(R) @ (sel * (fkp * (w - w_m) + fki * integral))
            np.testing.assert_allclose(tau_c[0] - tau_o[0], expect, rtol=1e-9, atol=1e-10)


@functools.partial(jax.jit, static_argnums=(0, 4))
def _ramp(ctrl, m, d, action, n, init_kw):
    """init -> set_goal -> ``n`` torque calls at a fixed state: the torques (n, B, nj) and the final state."""
    def one(d, a, kw):
        s = ctrl.set_goal(ctrl.init(m, d, **kw), m, d, a)
        taus = []
        for _ in range(n):
            tau, s = ctrl.torque(s, m, d)
            taus.append(tau)
        return jnp.stack(taus), s

    taus, s = jax.vmap(one)(d, action, init_kw)
    return jnp.swapaxes(taus, 0, 1), s


def test_interpolation_ramps_pose_and_wrench():
    """``interpolation="linear"``: over ``total_steps`` substeps (5 at robosuite's ramp_ratio 0.2, 500 Hz
    control, 20 Hz policy) the position and the wrench targets move by equal fractions from the values
    commanded last, the orientation by slerp; substep k's torque is the torque of the same controller
    without interpolation given the k-th intermediate target (a tilted task frame, z force + the rest motion)."""
    from mjx_ctrl import rotations

    with precision("float64"):
        m, d = _mjx(["free"])
        mj = _model()
        sel = np.array([0, 0, 1.0, 0, 0, 0])
        plain = _framed("site:tilted")
        ramped = _framed("site:tilted", interpolation="linear")
        total = int(ramped.total_steps)
        assert total == 5
        s0 = jax.jit(jax.vmap(lambda d: plain.init(m, d, **{k: v[0] for k, v in _kw(sel).items()})))(d)
        p0, r0 = np.asarray(s0.goal_pos[0]), np.asarray(s0.goal_ori[0])
        goal_p = p0 + np.array([0.04, -0.03, 0.02])
        goal_r = np.asarray(rotations.axis_angle_to_mat(jnp.asarray([0.2, -0.1, 0.3]))) @ r0
        w = np.array([0.0, 0.0, -8.0, 0.0, 0.0, 0.0])
        act = np.concatenate([goal_p, np.asarray(rotations.mat_to_axis_angle(jnp.asarray(goal_r))), w])
        taus, s = _ramp(ramped, m, d, _tile(act, 1), total + 1, _kw(sel))
        q0, q1 = rotations.mat_to_quat(jnp.asarray(r0)), rotations.mat_to_quat(jnp.asarray(goal_r))
        for k in range(1, total + 2):
            f = min(k / total, 1.0)
            r_k = np.asarray(rotations.quat_to_mat(rotations.quat_slerp(q0, q1, f)))
            a_k = np.concatenate([p0 + f * (goal_p - p0), np.asarray(rotations.mat_to_axis_angle(jnp.asarray(r_k))),
                                  f * w])
            tau_k, _ = _run(plain, m, d, _tile(a_k, 1), _kw(sel))
            np.testing.assert_allclose(taus[k - 1], tau_k, rtol=1e-9, atol=1e-9)
        tau_goal, _ = _run(plain, m, d, _tile(act, 1), _kw(sel))
        assert np.abs(taus[0] - tau_goal).max() > 1.0  # the ramp matters at the first substep
        np.testing.assert_allclose(s.interp_wrench.last[0], w, atol=1e-12)
        # a new goal ramps from the wrench commanded last (here the previous goal, reached)
        s2 = jax.jit(jax.vmap(lambda s, d, a: ramped.set_goal(s, m, d, a)))(s, d, _tile(np.concatenate([act[:6], 0 * w]), 1))
        np.testing.assert_allclose(s2.interp_wrench.start[0], w, atol=1e-12)


# -- robustness and gradients ----------------------------------------------------------------------------
def test_singular_pose_and_nan_targets_stay_finite():
    """Float32 (the default path): a batch of a free, a singular (stretched) and a contact arm under closed-loop
    force control on z and the wrist torque: torques finite for finite, zero and NaN wrench targets; a NaN
    action leaves the state as it was; the free and contact arms get the same torques beside the singular
    arm as beside a regular one (a singular arm never touches its neighbours)."""
    with precision("float32"):
        m, d = _mjx(["free", "singular", "contact"])
        _, d_reg = _mjx(["free", "free", "contact"])
        ctrl = _ctrl(force_axes=(0, 0, 1, 0, 0, 1), force_control="closed_loop", force_kp=(0, 0, 0.5, 0, 0, 0.5),
                     force_ki=(0, 0, 5, 0, 0, 5), decoupling="full")
        acts = np.zeros((3, 12), np.float32)
        acts[:, 8] = -10.0
        acts[1, 6:] = 0.0
        acts[2, 6:] = np.nan
        tau, s = _run(ctrl, m, d, jnp.asarray(acts), {})
        assert np.all(np.isfinite(np.asarray(tau))) and np.all(np.isfinite(np.asarray(s.force_integral)))
        assert np.asarray(s.wrench[2]).tolist() == [0.0] * 6  # NaN action ignored: the initial (zero) wrench
        assert np.abs(np.asarray(tau[1])).max() > 0.1
        tau_reg, _ = _run(ctrl, m, d_reg, jnp.asarray(acts), {})
        np.testing.assert_array_equal(np.asarray(tau)[[0, 2]], np.asarray(tau_reg)[[0, 2]])


def test_gradients_match_finite_differences():
    """d τ / d (action, kp, force_kp, force_ki) by reverse mode equals central differences (float64, the
    contact state, closed-loop on the task-frame z and x torque); jax.grad is finite at the singular pose."""
    with precision("float64"):
        m, d = _mjx(["contact", "singular"])
        ctrl = _ctrl(task_frame="site:tilted", force_axes=(0, 0, 1, 1, 0, 0), force_control="closed_loop",
                     force_kp=(0, 0, 0.5, 0.5, 0, 0), force_ki=(0, 0, 3, 3, 0, 0), impedance_mode="variable_kp",
                     nullspace="center", nullspace_damping_ratio=0.7, body_offset=(0.0, 0.0, 0.01), quirks="corrected")
        rng = np.random.default_rng(5)
        x0 = np.concatenate([rng.uniform(100, 200, 6), rng.uniform(-0.5, 0.5, 6), [1, -2, -8, 0.1, 0, 0],
                             [0, 0, 0.6, 0.4, 0, 0], [0, 0, 2, 1, 0, 0]])
        wt = jnp.asarray(rng.normal(size=7))

        def f(x, d1):
            kw = {"force_kp": x[None, 18:24], "force_ki": x[None, 24:30]}
            tau, _ = _run.__wrapped__(ctrl, m, jax.tree.map(lambda v: v[None], d1), x[None, :18], kw)
            return jnp.sum(wt * tau[0])

        d0 = jax.tree.map(lambda v: v[0], d)
        grad = jax.jit(jax.grad(f))
        g = np.asarray(grad(jnp.asarray(x0), d0))
        fj = jax.jit(f)
        h = 1e-6
        fd = np.array([(fj(jnp.asarray(x0).at[i].add(h), d0) - fj(jnp.asarray(x0).at[i].add(-h), d0)) / (2 * h)
                       for i in range(x0.size)])
        assert np.abs(g).max() > 0
        np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max())
        gs = np.asarray(grad(jnp.asarray(x0), jax.tree.map(lambda v: v[1], d)))
        assert np.all(np.isfinite(gs))


# -- configuration ---------------------------------------------------------------------------------------
def test_action_layout_and_defaults():
    """action_dim / action_limits: [gains, pose (6), wrench (6)]; robosuite's OSC defaults stay."""
    c = _ctrl()
    assert c.action_dim == 12 and c.decoupling == "block" and c.nullspace == "initial"
    assert c.force_control == "open_loop" and c.force_source is None and c.task_frame.kind == "base"
    lo, hi = c.action_limits
    np.testing.assert_array_equal(hi, [1] * 6 + [50] * 3 + [5] * 3)
    assert _ctrl(impedance_mode="variable_kp").action_dim == 18
    v = _ctrl(impedance_mode="variable", wrench_limits=(-20, 20))
    assert v.action_dim == 24
    np.testing.assert_array_equal(v.action_limits[1], [100] * 6 + [300] * 6 + [1] * 6 + [20] * 6)
    cfg = {"type": "OSC_HYBRID", "task_frame": "site:tilted", "force_axes": [0, 0, 1, 0, 0, 0],
           "force_control": "closed_loop", "force_ki": [0, 0, 5, 0, 0, 0], "uncouple_pos_ori": False}
    arm, _ = models.panda_arms(_model())
    c = mjx_ctrl.from_config(cfg, arm, model=_model())
    assert c.task_frame.kind == "site" and c.decoupling == "full" and c.force_source.kind == "contact"


@pytest.mark.parametrize("kw, field", [
    (dict(force_axes=(0, 0, 0.5, 0, 0, 0)), "force_axes"),
    (dict(force_axes=(0, 0, 1)), "force_axes"),
    (dict(task_frame="table_top"), "task_frame"),
    (dict(task_frame="site:nope"), "task_frame"),
    (dict(task_frame="site:table_top", model=None), "model"),
    (dict(input_ref_frame="world", task_frame="base"), "input_ref_frame"),
    (dict(force_kp=(0, 0, 1, 0, 0, 0)), "force_kp"),
    (dict(force_control="closed_loop"), "force_kp"),
    (dict(force_control="closed_loop", force_ki=1, model=None), "model"),
    (dict(force_control="closed_loop", force_ki=1, force_source="sensor", force_sensor="nope"), "force_sensor"),
    (dict(force_control="closed_loop", force_ki=1, force_source="strain"), "force_source"),
    (dict(force_control="pid"), "force_control"),
    (dict(force_ki=-1.0, force_control="closed_loop"), "force_ki"),
    (dict(decoupling="partial"), "decoupling"),
    (dict(decoupling="full", uncouple_pos_ori=True), "uncouple_pos_ori"),
    (dict(nullspace="posture"), "nullspace_posture"),
    (dict(nullspace="posture", nullspace_posture=[0.0] * 6), "nullspace_posture"),
    (dict(nullspace_posture=[0.0] * 7), "nullspace_posture"),
    (dict(nullspace="joint"), "nullspace"),
    (dict(nullspace_damping_ratio=-1), "nullspace_damping_ratio"),
    (dict(body_offset=(0.0, 0.1)), "body_offset"),
    (dict(body_offset=(0, 0, 0, 0, 0, 0, 0)), "body_offset"),
    (dict(wrench_limits=(10, -10)), "wrench_limits"),
    (dict(interpolation="cubic"), "interpolation"),
    (dict(interpolation="linear", ramp_ratio=0.0), "ramp_ratio"),
    (dict(interpolation="linear", policy_freq=-20), "policy_freq"),
    (dict(kp=400), "kp"),
])
def test_bad_options_name_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        _ctrl(**kw)


def test_press_task_is_solvable_by_force_control():
    """The Brax press task (envs.Press): a scripted policy that moves toward the target and commands the
    target force through the hybrid controller's wrench action holds the table-normal force within 0.1 N
    of each arm's target (5-15 N) after 2 s, and most arms end within the 1 cm / 1 N success region; the
    wiping pad is the only contact. Bad settings raise naming the field."""
    from mjx_ctrl import envs

    env = envs.Press()
    assert env.action_size == 12 and env.observation_size == 22
    B = 8
    st = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), B))
    assert np.all(np.asarray(st.obs)[:, 16] > 0.02)  # pad 2.5 cm above the table (table frame z, m)

    def scripted(s):
        ps = s.pipeline_state
        pad, _, _, _ = env._quantities(ps)
        dxy = jnp.clip(ps.task["target"] - pad[:2], -0.05, 0.05)
        return envs.controller_to_policy_action(env.stack, jnp.zeros(12).at[0:2].set(dxy).at[8].set(-ps.task["force"]))

    def run(st):
        def body(s, _):
            s = env.step(s, scripted(s))
            return s, (s.metrics["force_error"], s.metrics["success"], s.reward)

        return jax.lax.scan(body, st, None, length=envs.press.EPISODE_LENGTH)[1]

    ferr, succ, reward = (np.asarray(x) for x in jax.jit(jax.vmap(run))(st))
    assert np.all(np.isfinite(reward))
    assert ferr[:, 40:].max() < 0.1, ferr[:, 40:].max()
    assert succ[:, -1].mean() >= 0.5 and succ[:, :10].max() == 0.0
    with pytest.raises(ValueError, match="impl"):
        envs.Press(impl="warp")
    with pytest.raises(ValueError, match="force_low"):
        envs.Press(force_low=20.0, force_high=10.0)
