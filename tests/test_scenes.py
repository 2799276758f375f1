"""MJX scenes of mjx_ctrl.models: panda_cube (robosuite Lift), two_pandas, ur5e_scene.

Float32 (jax's default) throughout; each jitted function is compiled once (small batches: the tests
run on a 2-core CPU). The grasp test drives OSC_POSE + GRIP through ``sim.policy_step`` with a
scripted closed-loop policy and checks the cube with real contact physics: it rises only when it is
held between the finger pads, and it rests on the table when left alone.
"""

import itertools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

import mjx_ctrl
from mjx_ctrl import models, rotations, sim
from mjx_ctrl.models import build_scenes
from conftest import precision

SUBSTEPS = 25  # robosuite: 20 Hz policy, 2 ms physics


@pytest.fixture(scope="module", autouse=True)
def float32():
    # tests/test_models.py turns x64 on at import; these tests are about the float32 default.
    with precision("float32"):
        yield


def _automatic_pairs(mj):
    """Geom pairs in different bodies that pass MuJoCo's contype/conaffinity filter."""
    out = []
    for g1, g2 in itertools.combinations(range(mj.ngeom), 2):
        if mj.geom_bodyid[g1] == mj.geom_bodyid[g2]:
            continue
        if (mj.geom_contype[g1] & mj.geom_conaffinity[g2]) or (mj.geom_contype[g2] & mj.geom_conaffinity[g1]):
            out.append((mj.geom(g1).name, mj.geom(g2).name))
    return out


def _key_data(m, mj, batch_qpos=None):
    """mjx.Data at the ``home`` keyframe (qpos, ctrl), optionally with a leading batch of qpos."""
    k = mj.key(models.SCENE_KEYFRAME)
    d = mjx.make_data(m)
    d = d.replace(ctrl=jnp.asarray(k.ctrl, d.ctrl.dtype))
    if batch_qpos is None:
        return d.replace(qpos=jnp.asarray(k.qpos, d.qpos.dtype))
    qpos = jnp.asarray(batch_qpos, d.qpos.dtype)
    return jax.tree.map(lambda x: jnp.broadcast_to(x, (qpos.shape[0],) + x.shape), d).replace(qpos=qpos)


# --------------------------------------------------------------------------- #
# panda_cube: structure (MuJoCo only, no jit)                                  #
# --------------------------------------------------------------------------- #


def test_panda_cube_layout_and_robot_parity():
    mj = models.panda_cube()
    assert (mj.nq, mj.nv, mj.nu) == (16, 15, 9)
    ref = models.panda(base_pos=models.PANDA_CUBE_BASE_POS)
    # robot: same names, same compiled dynamics as panda() at robosuite's Lift placement
    for j in models.PANDA_ARM_JOINTS + models.PANDA_GRIPPER_JOINTS:
        a, b = mj.joint(j), ref.joint(j)
        assert a.qposadr == b.qposadr and a.dofadr == b.dofadr
        np.testing.assert_array_equal(a.range, b.range)
        for f in ("damping", "armature", "frictionloss"):
            np.testing.assert_array_equal(getattr(mj, "dof_" + f)[a.dofadr], getattr(ref, "dof_" + f)[b.dofadr])
    for i in range(ref.nbody):
        name = ref.body(i).name
        for f in ("pos", "quat", "ipos", "iquat", "mass", "inertia"):
            np.testing.assert_array_equal(getattr(mj.body(name), f), getattr(ref.body(name), f), err_msg=f"{name}.{f}")
    for i in range(ref.nu):
        name = ref.actuator(i).name
        for f in ("gainprm", "biasprm", "ctrlrange", "forcerange", "gear", "trnid"):
            np.testing.assert_array_equal(getattr(mj.actuator(name), f), getattr(ref.actuator(name), f))
    for i in range(ref.ngeom):
        name = ref.geom(i).name
        for f in ("size", "pos", "quat", "type", "friction", "solref", "contype", "conaffinity"):
            np.testing.assert_array_equal(getattr(mj.geom(name), f), getattr(ref.geom(name), f))
    # the options are panda.xml's (MJX budget) but impratio 1; the file's panda.xml copies are current
    for f in ("timestep", "integrator", "density", "viscosity", "cone", "solver", "iterations",
              "ls_iterations", "tolerance"):
        assert getattr(mj.opt, f) == getattr(ref.opt, f), f
    assert mj.opt.impratio == 1 and mj.opt.cone == int(mujoco.mjtCone.mjCONE_PYRAMIDAL) and mj.opt.iterations <= 8
    assert build_scenes.panda_cube_xml_text() == open(models.PANDA_CUBE_XML, encoding="utf-8").read(), (
        "panda_cube.xml is out of date with panda.xml: run python -m mjx_ctrl.models.build_scenes")
    edited = open(models.PANDA_XML, encoding="utf-8").read().replace('damping="0.1"', 'damping="0.2"', 1)
    assert 'damping="0.2"' in build_scenes.panda_cube_xml_text(panda_text=edited)  # the check can fail
    # the scene
    cube_j = mj.joint(models.CUBE_JOINT).id
    assert mj.jnt_qposadr[cube_j] == 9 and mj.jnt_type[cube_j] == int(mujoco.mjtJoint.mjJNT_FREE)
    assert mj.body(models.CUBE_BODY).mass[0] == pytest.approx(1000 * (2 * models.CUBE_HALF_SIZE) ** 3)
    np.testing.assert_array_equal(mj.geom(models.CUBE_GEOM).size, [models.CUBE_HALF_SIZE] * 3)
    table = mj.geom(models.TABLE_GEOM)
    np.testing.assert_allclose(table.size, models.TABLE_FULL_SIZE / 2)
    np.testing.assert_allclose(mj.body(models.TABLE_BODY).pos[2] + table.size[2], models.TABLE_HEIGHT)
    np.testing.assert_array_equal(mj.key(models.SCENE_KEYFRAME).qpos, models.PANDA_CUBE_INIT_QPOS)
    np.testing.assert_array_equal(mj.key(models.SCENE_KEYFRAME).ctrl, models.PANDA_CUBE_INIT_CTRL)
    # file and function agree
    mf = mujoco.MjModel.from_xml_path(models.PANDA_CUBE_XML)
    np.testing.assert_array_equal(mf.body_mass, mj.body_mass)
    np.testing.assert_array_equal(mf.key_qpos, mj.key_qpos)
    # options of a modified scene
    m2 = models.panda_cube(base_pos=(-0.6, 0.1, 0.9), cube_pos=(0.05, -0.02, 0.9), cube_half_size=0.021)
    np.testing.assert_allclose(m2.key_qpos[0, 9:16], [0.05, -0.02, 0.9, 1, 0, 0, 0])
    np.testing.assert_allclose(m2.body(models.PANDA_BASE_BODY).pos, [-0.6, 0.1, 0.9])
    assert m2.body(models.CUBE_BODY).mass[0] == pytest.approx(1000 * 0.042**3)
    assert models.panda_cube(cube_half_size=0.022).key_qpos[0, 11] == pytest.approx(models.TABLE_HEIGHT + 0.022)
    with pytest.raises(ValueError, match="cube_half_size"):
        models.panda_cube(cube_half_size=-0.01)
    with pytest.raises(ValueError, match="base_pos"):
        models.panda_cube(base_pos=(0, 0))


def test_panda_cube_collides_only_through_pairs():
    mj = models.panda_cube()
    assert _automatic_pairs(mj) == []  # no arm self-collision, no automatic contact at all
    names = {mj.pair(i).name for i in range(mj.npair)}
    assert names == set(models.PANDA_CUBE_PAIRS)
    assert set(mj.pair_dim) == {3}
    pad = [i for i in range(mj.npair) if mj.pair(i).name.startswith("pad")]
    assert len(pad) == 2
    for i in pad:  # MuJoCo's mixing of robosuite's pad and cube parameters
        np.testing.assert_allclose(mj.pair_friction[i], [2, 2, 0.05, 1e-4, 1e-4])
        np.testing.assert_allclose(mj.pair_solref[i], [0.015, 0.75])
    # MuJoCo (C) from the keyframe, arm gravity-compensated: the only contacts are the cube's 4
    # corners on the table
    d = mujoco.MjData(mj)
    mujoco.mj_resetDataKeyframe(mj, d, mj.key(models.SCENE_KEYFRAME).id)
    for _ in range(50):
        mujoco.mj_forward(mj, d)
        d.ctrl[:7] = d.qfrc_bias[:7]
        mujoco.mj_step(mj, d)
    mujoco.mj_forward(mj, d)
    geoms = {tuple(sorted((mj.geom(c.geom1).name, mj.geom(c.geom2).name))) for c in d.contact[: d.ncon]}
    assert d.ncon == 4 and geoms == {tuple(sorted((models.CUBE_GEOM, models.TABLE_GEOM)))}
    # an arm pose that drives the gripper into the table: finger-table contacts, none for the hand
    d.qpos[1], d.qpos[3] = 1.0, -2.2
    mujoco.mj_forward(mj, d)
    assert d.site(models.PANDA_SITE).xpos[2] < models.TABLE_HEIGHT - 0.05
    hand = d.geom("gripper0_right_hand_collision").xpos[2]
    assert abs(hand - models.TABLE_HEIGHT) < 0.04  # the hand box overlaps the table top
    pairs = {tuple(sorted((mj.geom(c.geom1).name, mj.geom(c.geom2).name))) for c in d.contact[: d.ncon]}
    fingers = {tuple(sorted((f"gripper0_right_finger{i}_collision", models.TABLE_GEOM))) for i in (1, 2)}
    assert pairs == fingers | {tuple(sorted((models.CUBE_GEOM, models.TABLE_GEOM)))}


# --------------------------------------------------------------------------- #
# panda_cube in MJX                                                            #
# --------------------------------------------------------------------------- #


def test_panda_cube_mjx_steps():
    """Plain mjx.step (what a Brax env runs): finite, the cube rests, contact count is static."""
    mj = models.panda_cube()
    m = mjx.put_model(mj)
    d = _key_data(m, mj)
    assert d.qpos.dtype == jnp.float32
    assert d._impl.ncon == 4 * len(models.PANDA_CUBE_PAIRS)  # 4 points per box-box / plane-box pair
    cube_q = mj.jnt_qposadr[mj.joint(models.CUBE_JOINT).id]

    @jax.jit
    def step(d):
        d = d.replace(ctrl=d.ctrl.at[:7].set(d.qfrc_bias[:7]))  # gravity compensation (last step's bias)
        return mjx.step(m, d)

    for _ in range(100):  # a Python loop: a jitted loop around mjx.step compiles ~2x slower on CPU
        d = step(d)
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in (d.qpos, d.qvel, d.qacc))
    cube = np.asarray(d.qpos[cube_q : cube_q + 7])
    np.testing.assert_allclose(cube[:3], models.CUBE_INIT_POS, atol=1e-3)
    np.testing.assert_allclose(np.abs(cube[3]), 1.0, atol=1e-4)
    dist = np.asarray(d._impl.contact.dist)
    geom = np.asarray(d._impl.contact.geom)
    on_table = dist[(geom == [mj.geom(models.TABLE_GEOM).id, mj.geom(models.CUBE_GEOM).id]).all(1)]
    assert on_table.shape == (4,) and np.all(np.abs(on_table) < 1e-3)  # 4 corners touching, no sinking


def _pick_script():
    """Per-policy-step (target offset from the cube's initial centre [m], gripper action)."""
    phases = [
        (16, (0.0, 0.0, 0.10), -1.0),  # above the cube, open
        (16, (0.0, 0.0, 0.00), -1.0),  # down: grip site at the cube centre
        (10, (0.0, 0.0, 0.00), 1.0),  # close (GRIP: 0.2 per step, -1 -> +1)
        (20, (0.0, 0.0, 0.20), 1.0),  # lift
    ]
    off = np.concatenate([np.tile(o, (n, 1)) for n, o, _ in phases])
    grip = np.concatenate([np.full(n, g) for n, _, g in phases])
    return off, grip


def test_grasp_and_lift():
    mj = models.panda_cube()
    arm = mjx_ctrl.Arm.from_model(mj, site=models.PANDA_SITE, joints=models.PANDA_ARM_JOINTS,
                                  base_site=models.PANDA_BASE_SITE)
    garm = mjx_ctrl.Arm.from_model(mj, site=None, joints=models.PANDA_GRIPPER_JOINTS)
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm), mjx_ctrl.make("GRIP", garm))
    m = mjx.put_model(mj)
    cube_q = int(mj.jnt_qposadr[mj.joint(models.CUBE_JOINT).id])
    pads = [mj.geom(f"gripper0_right_finger{i}_pad_collision").id for i in (1, 2)]
    base_rot = np.eye(3)  # robot0_base has identity orientation: base-frame deltas are world deltas
    r_down = jnp.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # grip site z down, fingers along y

    # Worlds: 0, 1: pick at two cube positions; 2: same script, gripper never closes;
    # 3: the gripper hovers 10 cm above the cube and opens/closes (the cube is never touched).
    off, grip = _pick_script()
    T = len(grip)
    cube0 = np.array([[0.0, 0.0], [0.025, -0.02], [0.0, 0.0], [-0.02, 0.015]])
    qpos = np.tile(models.PANDA_CUBE_INIT_QPOS, (4, 1))
    qpos[:, cube_q : cube_q + 2] = cube0
    rest = np.concatenate([cube0, np.full((4, 1), models.CUBE_INIT_POS[2])], 1)
    targets = rest[:, None, :] + np.stack([off, off, off, np.tile([0.0, 0.0, 0.10], (T, 1))])
    grips = np.stack([grip, grip, -np.ones(T), np.where(np.arange(T) % 20 < 10, 1.0, -1.0)])

    def policy(d, target, g):
        pos, rot = d.site_xpos[arm.site_id], d.site_xmat[arm.site_id].reshape(3, 3)
        dp = jnp.clip(base_rot.T @ (target - pos) / 0.05, -1.0, 1.0)
        dr = jnp.clip(base_rot.T @ rotations.orientation_error(r_down, rot) / 0.5, -1.0, 1.0)
        return jnp.concatenate([dp, dr, g[None]])

    def step(d, st, target, g):
        d, st = sim.policy_step(m, d, stack, st, policy(d, target, g), SUBSTEPS)
        obs = (d.qpos[cube_q : cube_q + 7], d.site_xpos[arm.site_id], d.geom_xpos[pads[0]], d.geom_xpos[pads[1]])
        return d, st, obs

    d, st = jax.jit(jax.vmap(lambda d: sim.init(m, d, stack)))(_key_data(m, mj, qpos))
    step = jax.jit(jax.vmap(step))
    hist = []
    for t in range(T):
        d, st, obs = step(d, st, jnp.asarray(targets[:, t], jnp.float32), jnp.asarray(grips[:, t], jnp.float32))
        hist.append(jax.tree.map(np.asarray, obs))
    cube, eef, pad1, pad2 = (np.stack([h[i] for h in hist], 1) for i in range(4))  # (B, T, ...)
    assert np.all(np.isfinite(cube)) and np.all(np.isfinite(eef))
    z0 = models.CUBE_INIT_POS[2]
    lift = cube[:, -1, 2] - z0
    print(f"cube lift [m] per world: {np.round(lift, 4)}")

    # 0, 1: lifted >= 5 cm, held between the pads, next to the grip site
    for b in (0, 1):
        assert lift[b] >= 0.05, (b, lift)
        a, c = pad1[b, -1], pad2[b, -1]
        gap = np.linalg.norm(c - a)
        u = (c - a) / gap
        s = np.dot(cube[b, -1, :3] - a, u)
        perp = np.linalg.norm(cube[b, -1, :3] - a - s * u)
        assert 2 * models.CUBE_HALF_SIZE < gap < 2 * models.CUBE_HALF_SIZE + 0.015, gap  # closed on the cube
        assert 0.3 * gap < s < 0.7 * gap and perp < 0.5 * models.CUBE_HALF_SIZE, (s, perp)
        assert np.linalg.norm(cube[b, -1, :3] - eef[b, -1]) < 0.015
        # the cube followed the gripper up: no slip over the last 10 policy steps
        slip = (cube[b, -10:, 2] - eef[b, -10:, 2]) - (cube[b, -10, 2] - eef[b, -10, 2])
        assert np.abs(slip).max() < 2e-3
        # it rested on the table until the fingers closed (nothing pushed it around)
        np.testing.assert_allclose(cube[b, :32, :3], np.broadcast_to(rest[b], (32, 3)), atol=3e-3)
    # 2: the open gripper does not lift it; the cube is still on the table
    assert abs(lift[2]) < 5e-3, lift
    assert np.all(cube[2, :, 2] > z0 - 2e-3)
    # 3: untouched cube: at rest for the whole run (no sinking, drifting or spinning)
    np.testing.assert_allclose(cube[3, :, :3], np.broadcast_to(rest[3], (T, 3)), atol=1e-3)
    assert np.all(np.abs(cube[3, :, 3]) > 1 - 1e-5)
    assert np.all(eef[3, 20:, 2] - z0 > 0.08)


# --------------------------------------------------------------------------- #
# two_pandas, ur5e_scene                                                       #
# --------------------------------------------------------------------------- #


def test_two_pandas_reach_independent_targets():
    mj = models.two_pandas()
    assert (mj.nq, mj.nu, mj.npair) == (18, 18, 0) and _automatic_pairs(mj) == []
    names = [models.panda_names(p) for p in models.TWO_PANDAS_PREFIXES]
    arms = [mjx_ctrl.Arm.from_model(mj, site=n.site, joints=n.arm_joints, base_site=n.base_site) for n in names]
    grips = [mjx_ctrl.Arm.from_model(mj, site=None, joints=n.gripper_joints) for n in names]
    assert arms[0].qpos_idx == tuple(range(7)) and arms[1].qpos_idx == tuple(range(9, 16))
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arms[0]), mjx_ctrl.make("GRIP", grips[0]),
                         mjx_ctrl.make("OSC_POSE", arms[1]), mjx_ctrl.make("GRIP", grips[1]))
    m = mjx.put_model(mj)
    d, st = jax.jit(lambda d: sim.init(m, d, stack))(_key_data(m, mj))
    x0 = np.stack([np.asarray(d.site_xpos[a.site_id]) for a in arms])
    np.testing.assert_allclose(x0[0] * [-1, -1, 1], x0[1], atol=1e-5)  # mirrored across the table centre
    r0 = [d.site_xmat[a.site_id].reshape(3, 3) for a in arms]
    rb = [np.asarray(d.site_xmat[a.base_site_id]).reshape(3, 3) for a in arms]
    goal = x0 + np.array([[0.06, 0.04, -0.05], [0.03, -0.05, 0.06]])  # world frame, different per arm

    def step(d, st, goal):
        acts = []
        for a, r, b, g, gr in zip(arms, r0, rb, goal, (1.0, -1.0)):
            pos, rot = d.site_xpos[a.site_id], d.site_xmat[a.site_id].reshape(3, 3)
            dp = jnp.clip(b.T @ (g - pos) / 0.05, -1, 1)  # base-frame action (arm a1 is turned by pi)
            dr = jnp.clip(b.T @ rotations.orientation_error(r, rot) / 0.5, -1, 1)
            acts.append(jnp.concatenate([dp, dr, jnp.array([gr])]))
        return sim.policy_step(m, d, stack, st, jnp.concatenate(acts), SUBSTEPS)

    step = jax.jit(step)
    for _ in range(20):
        d, st = step(d, st, jnp.asarray(goal, jnp.float32))
    x = np.stack([np.asarray(d.site_xpos[a.site_id]) for a in arms])
    err = np.linalg.norm(x - goal, axis=1)
    assert np.all(err < 0.01), err
    assert np.all(np.linalg.norm(x - x0, axis=1) > 0.07)
    for a, r in zip(arms, r0):  # orientation held
        rot = np.asarray(d.site_xmat[a.site_id]).reshape(3, 3)
        assert np.linalg.norm(np.asarray(rotations.orientation_error(np.asarray(r), rot))) < 0.05
    q = np.asarray(d.qpos)
    assert q[7] < 0.01 and q[16] > 0.035  # a0's gripper closed (empty), a1's open


def test_two_pandas_with_cube_and_ur5e_scene_load_in_mjx():
    mj = models.two_pandas(cube=True)
    assert (mj.nq, mj.nv, mj.nu) == (25, 24, 18)
    assert mj.jnt_qposadr[mj.joint(models.CUBE_JOINT).id] == 18
    assert _automatic_pairs(mj) == []
    single = models.panda_cube()
    assert mj.npair == 2 * (single.npair - 2) + 2  # per-arm gripper pairs, one cube-table, one cube-floor
    for p in models.TWO_PANDAS_PREFIXES:
        for n in models.panda_names(p).arm_joints + models.panda_names(p).gripper_actuators:
            assert n.startswith(p)
        pad = mj.pair(f"{p}pad1_cube")
        assert mj.geom(mj.pair_geom1[pad.id]).name.startswith(p) or mj.geom(mj.pair_geom2[pad.id]).name.startswith(p)
        np.testing.assert_allclose(pad.friction, single.pair("pad1_cube").friction)
    np.testing.assert_array_equal(mj.key_qpos[0, 18:], models.PANDA_CUBE_INIT_QPOS[9:])
    d = mjx.make_data(mjx.put_model(mj))
    assert d._impl.ncon == 4 * mj.npair

    u = models.ur5e_scene()
    ref = models.ur5e(base_pos=models.UR5E_SCENE_BASE_POS, base_quat=models.UR5E_SCENE_BASE_QUAT)
    assert (u.nq, u.nu, u.npair) == (6, 6, 0) and _automatic_pairs(u) == []
    np.testing.assert_array_equal(u.body_mass[-ref.nbody + 1 :], ref.body_mass[1:])
    for j in models.UR5E_ARM_JOINTS:
        assert u.joint(j).qposadr == ref.joint(j).qposadr
    dd = mujoco.MjData(u)
    mujoco.mj_resetDataKeyframe(u, dd, u.key(models.SCENE_KEYFRAME).id)
    mujoco.mj_forward(u, dd)
    tool = dd.site(models.UR5E_SITE).xpos
    assert np.all(np.abs(tool[:2]) < models.TABLE_FULL_SIZE[:2] / 2) and tool[2] > models.TABLE_HEIGHT  # above the table
    for f in ("iterations", "ls_iterations", "impratio", "density", "cone"):
        assert getattr(u.opt, f) == getattr(single.opt, f) == getattr(mj.opt, f), f
    mjx.make_data(mjx.put_model(u))
