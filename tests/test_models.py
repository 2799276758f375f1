"""Tests for mjx_ctrl.models (Panda parity with robosuite, UR5e, MJX loading).

The reference ``tests/fixtures/panda_model_ref.npz`` is produced from
robosuite's own sim by ``tools/model_reference.py`` (robosuite venv).
"""

import os
import subprocess
import sys

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from mujoco import mjx  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if REPO not in sys.path:
    sys.path.insert(0, REPO)

from mjx_ctrl import models  # noqa: E402


@pytest.fixture(autouse=True)
def _float64_for_this_module():
    """These tests compare MJX with C MuJoCo in float64 (conftest's default is float32 per test)."""
    jax.config.update("jax_enable_x64", True)
    yield
    jax.config.update("jax_enable_x64", False)

FIXTURE = os.path.join(REPO, "tests", "fixtures", "panda_model_ref.npz")
RTOL, ATOL = 1e-6, 1e-9
KEYS = ("jacp", "jacr", "M", "bias", "rel_pos", "rel_mat")


def _id(m, objtype, name):
    i = mujoco.mj_name2id(m, objtype, name)
    assert i >= 0, name
    return i


def _dof_adr(m, joints):
    return np.array([m.jnt_dofadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in joints])


def _qpos_adr(m, joints):
    return np.array([m.jnt_qposadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in joints])


@pytest.fixture(scope="module")
def ref():
    z = np.load(FIXTURE)
    assert tuple(z["joints"]) == models.PANDA_ARM_JOINTS + models.PANDA_GRIPPER_JOINTS
    return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def panda_model():
    return models.panda()


def _full_m(m, d, dst):
    """mj_fullM across MuJoCo versions (3.3.x: (m, dst, d.qM); newer: (m, d, dst))."""
    if hasattr(d, "qM"):
        mujoco.mj_fullM(m, dst, d.qM)
    else:
        mujoco.mj_fullM(m, d, dst)


def _c_quantities(m, q, qd, joints, site, base_site):
    """Same quantities as tools/model_reference.py, from C MuJoCo."""
    d = mujoco.MjData(m)
    qadr, vadr = _qpos_adr(m, joints), _dof_adr(m, joints)
    sid = _id(m, mujoco.mjtObj.mjOBJ_SITE, site)
    bid = _id(m, mujoco.mjtObj.mjOBJ_SITE, base_site)
    out = {k: [] for k in KEYS}
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    full_m = np.zeros((m.nv, m.nv))
    for qk, qdk in zip(q, qd):
        mujoco.mj_resetData(m, d)
        d.qpos[qadr] = qk
        d.qvel[vadr] = qdk
        mujoco.mj_forward(m, d)
        mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        _full_m(m, d, full_m)
        rb = d.site_xmat[bid].reshape(3, 3)
        out["jacp"].append(jacp[:, vadr].copy())
        out["jacr"].append(jacr[:, vadr].copy())
        out["M"].append(full_m[np.ix_(vadr, vadr)].copy())
        out["bias"].append(d.qfrc_bias[vadr].copy())
        out["rel_pos"].append(rb.T @ (d.site_xpos[sid] - d.site_xpos[bid]))
        out["rel_mat"].append(rb.T @ d.site_xmat[sid].reshape(3, 3))
    return {k: np.array(v) for k, v in out.items()}


def _mjx_quantities(m, q, qd, joints, site, base_site):
    """Same quantities from MJX (float64), one jitted vmapped call."""
    mx = mjx.put_model(m)
    qadr, vadr = _qpos_adr(m, joints), _dof_adr(m, joints)
    sid = _id(m, mujoco.mjtObj.mjOBJ_SITE, site)
    bid = _id(m, mujoco.mjtObj.mjOBJ_SITE, base_site)
    d0 = mjx.make_data(mx)

    @jax.jit
    def fn(q, qd):
        def one(qk, qdk):
            d = d0.replace(qpos=d0.qpos.at[qadr].set(qk), qvel=d0.qvel.at[vadr].set(qdk))
            # The smooth-dynamics subset of mjx.fwd_position / mjx.fwd_velocity
            # (same functions, smaller graph: no collision/constraint/solver).
            d = mjx.kinematics(mx, d)
            d = mjx.com_pos(mx, d)
            d = mjx.crb(mx, d)
            d = mjx.com_vel(mx, d)
            d = mjx.rne(mx, d)
            jp, jr = mjx.jac(mx, d, d.site_xpos[sid], m.site_bodyid[sid])
            rb = d.site_xmat[bid]
            return {
                "jacp": jp[vadr].T,
                "jacr": jr[vadr].T,
                "M": mjx.full_m(mx, d)[jnp.ix_(vadr, vadr)],
                "bias": d.qfrc_bias[vadr],
                "rel_pos": rb.T @ (d.site_xpos[sid] - d.site_xpos[bid]),
                "rel_mat": rb.T @ d.site_xmat[sid],
            }

        return jax.vmap(one)(q, qd)

    out = fn(jnp.asarray(q), jnp.asarray(qd))
    return {k: np.asarray(v) for k, v in out.items()}


def _check(got, ref, label):
    for k in KEYS:
        a, b = np.asarray(got[k], np.float64), ref[k]
        assert a.dtype == np.float64
        err = np.abs(a - b)
        rel = err / np.maximum(np.abs(b), 1e-300)
        print(f"{label} {k:8s} max abs {err.max():.3e}  max rel(|ref|>1e-9) "
              f"{rel[np.abs(b) > 1e-9].max():.3e}")
        np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL, err_msg=f"{label} {k}")


PANDA_ARGS = (models.PANDA_ARM_JOINTS + models.PANDA_GRIPPER_JOINTS,
              models.PANDA_SITE, models.PANDA_BASE_SITE)


def test_panda_matches_robosuite_c(ref, panda_model):
    got = _c_quantities(panda_model, ref["q"], ref["qd"], *PANDA_ARGS)
    _check(got, ref, "C")


def test_panda_matches_robosuite_mjx(ref, panda_model):
    got = _mjx_quantities(panda_model, ref["q"], ref["qd"], *PANDA_ARGS)
    _check(got, ref, "MJX")


def test_panda_placed_base_keeps_relative_quantities(ref):
    # World-frame J / bias change with a rotated base; M and the base-relative
    # pose must not.
    quat = np.array([np.cos(0.4), 0.0, 0.0, np.sin(0.4)])
    m = models.panda(base_pos=[0.3, -0.2, 0.8], base_quat=quat)
    got = _c_quantities(m, ref["q"][:4], ref["qd"][:4], *PANDA_ARGS)
    for k in ("M", "rel_pos", "rel_mat"):
        np.testing.assert_allclose(got[k], ref[k][:4], rtol=RTOL, atol=ATOL, err_msg=k)


def _site_frame(m, site, qpos=None):
    d = mujoco.MjData(m)
    if qpos is not None:
        d.qpos[: len(qpos)] = qpos
    mujoco.mj_kinematics(m, d)
    sid = _id(m, mujoco.mjtObj.mjOBJ_SITE, site)
    return d.site_xpos[sid].copy(), d.site_xmat[sid].reshape(3, 3).copy()


@pytest.mark.parametrize("loader,site", [(models.panda, models.PANDA_BASE_SITE),
                                         (models.ur5e, models.UR5E_BASE_SITE)])
def test_base_placement(loader, site):
    pos0, mat0 = _site_frame(loader(), site)
    np.testing.assert_allclose(pos0, 0.0, atol=1e-15)
    np.testing.assert_allclose(mat0, np.eye(3), atol=1e-15)
    pos, quat = np.array([0.4, -0.3, 0.9]), np.array([0.9, 0.1, -0.3, 0.2])
    pos1, mat1 = _site_frame(loader(base_pos=pos, base_quat=quat), site)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat / np.linalg.norm(quat))
    np.testing.assert_allclose(pos1, pos, atol=1e-12)
    np.testing.assert_allclose(mat1, rot.reshape(3, 3), atol=1e-12)
    # Only the base is moved.
    pos2, _ = _site_frame(loader(base_pos=pos), site)
    np.testing.assert_allclose(pos2, pos, atol=1e-12)


def test_xml_strings_and_paths():
    assert os.path.isabs(models.PANDA_XML) and os.path.isfile(models.PANDA_XML)
    assert os.path.isabs(models.UR5E_XML) and os.path.isfile(models.UR5E_XML)
    with open(models.PANDA_XML) as f:
        assert models.panda_xml_string() == f.read()
    s = models.ur5e_xml_string(base_pos=(1, 2, 3))
    assert '<body name="ur5e_base" pos="1.0 2.0 3.0"' in s
    mujoco.MjModel.from_xml_string(s)


def test_panda_names_limits_and_keyframe(panda_model):
    m = panda_model
    assert (m.nq, m.nv, m.nu) == (9, 9, 9)
    for j in PANDA_ARGS[0]:
        _id(m, mujoco.mjtObj.mjOBJ_JOINT, j)
    for b in ("robot0_base", "robot0_right_hand", "gripper0_right_eef",
              *(f"robot0_link{i}" for i in range(8))):
        _id(m, mujoco.mjtObj.mjOBJ_BODY, b)
    sid = _id(m, mujoco.mjtObj.mjOBJ_SITE, models.PANDA_SITE)
    assert m.site_bodyid[sid] == _id(m, mujoco.mjtObj.mjOBJ_BODY, "gripper0_right_eef")
    # Arm joints occupy qpos/dof 0..6, fingers 7..8.
    np.testing.assert_array_equal(_dof_adr(m, PANDA_ARGS[0]), np.arange(9))
    arm = [_id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in models.PANDA_ARM_ACTUATORS]
    lim = models.PANDA_TORQUE_LIMITS
    np.testing.assert_array_equal(m.actuator_ctrlrange[arm], np.stack([-lim, lim], 1))
    np.testing.assert_array_equal(lim, [80, 80, 80, 80, 80, 12, 12])
    assert np.all(m.actuator_ctrllimited[arm] == 1)
    np.testing.assert_array_equal(m.actuator_gear[arm, 0], 1.0)
    grip = [_id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in models.PANDA_GRIPPER_ACTUATORS]
    np.testing.assert_array_equal(m.actuator_ctrlrange[grip], [[0.0, 0.04], [-0.04, 0.0]])
    np.testing.assert_array_equal(m.actuator_forcerange[grip], [[-20, 20], [-20, 20]])
    np.testing.assert_array_equal(m.actuator_gainprm[grip, 0], 1000.0)
    np.testing.assert_array_equal(m.dof_armature[:7], [5.0 / (i + 1) for i in range(7)])
    np.testing.assert_array_equal(m.dof_frictionloss[:7], 0.1)
    k = _id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    np.testing.assert_array_equal(
        m.key_qpos[k], np.concatenate([models.PANDA_INIT_QPOS, models.PANDA_GRIPPER_INIT_QPOS]))
    np.testing.assert_allclose(models.PANDA_INIT_QPOS,
                               [0, np.pi / 16, 0, -np.pi / 2 - np.pi / 3, 0, np.pi - 0.2, np.pi / 4])
    assert m.nmesh == 0


def test_ur5e_names_limits_and_keyframe():
    m = models.ur5e()
    assert (m.nq, m.nv, m.nu) == (6, 6, 6)
    np.testing.assert_array_equal(_dof_adr(m, models.UR5E_ARM_JOINTS), np.arange(6))
    act = [_id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in models.UR5E_ARM_ACTUATORS]
    lim = models.UR5E_TORQUE_LIMITS
    np.testing.assert_array_equal(lim, [150, 150, 150, 28, 28, 28])
    np.testing.assert_array_equal(m.actuator_ctrlrange[act], np.stack([-lim, lim], 1))
    assert np.all(m.actuator_ctrllimited[act] == 1)
    np.testing.assert_allclose(m.jnt_range[2], [-np.pi, np.pi])
    np.testing.assert_allclose(m.jnt_range[[0, 1, 3, 4, 5]], [[-2 * np.pi, 2 * np.pi]] * 5)
    np.testing.assert_allclose(m.body_mass[2:], [3.761, 8.058, 2.846, 1.37, 1.3, 0.365])
    k = _id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    np.testing.assert_array_equal(m.key_qpos[k], models.UR5E_INIT_QPOS)
    _id(m, mujoco.mjtObj.mjOBJ_SITE, models.UR5E_SITE)
    assert m.nmesh == 0


def _site_jac(m, qpos, site):
    d = mujoco.MjData(m)
    d.qpos[: len(qpos)] = qpos
    mujoco.mj_forward(m, d)
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, jacr, _id(m, mujoco.mjtObj.mjOBJ_SITE, site))
    return np.vstack([jacp, jacr])


def test_ur5e_dh_kinematics():
    # Flange position at q = 0 from the UR DH table: (a2 + a3, -(d4 + d6), d1 - d5).
    m = models.ur5e()
    p = models.UR5E_DH
    pos, _ = _site_frame(m, models.UR5E_FLANGE_SITE, np.zeros(6))
    np.testing.assert_allclose(pos, [p["a2"] + p["a3"], -(p["d4"] + p["d6"]), p["d1"] - p["d5"]],
                               atol=1e-12)


@pytest.mark.parametrize("name", sorted(models.UR5E_SINGULAR_QPOS))
def test_ur5e_singular_configurations(name):
    m = models.ur5e()
    q = models.UR5E_SINGULAR_QPOS[name]
    assert np.all(q >= m.jnt_range[:, 0]) and np.all(q <= m.jnt_range[:, 1])
    sv = np.linalg.svd(_site_jac(m, q, models.UR5E_SITE), compute_uv=False)
    assert sv[-1] < 1e-6, (name, sv)
    assert sv[-2] > 1e-3, (name, sv)  # a genuine rank-1 drop, not a degenerate model


def test_ur5e_home_well_conditioned():
    m = models.ur5e()
    sv = np.linalg.svd(_site_jac(m, models.UR5E_INIT_QPOS, models.UR5E_SITE), compute_uv=False)
    assert sv[-1] > 0.1 and sv[0] / sv[-1] < 20, sv


def test_panda_stretched_singular(panda_model):
    m = panda_model
    q = np.concatenate([models.PANDA_STRETCHED_QPOS, models.PANDA_GRIPPER_INIT_QPOS])
    jac = _site_jac(m, q, models.PANDA_SITE)[:, :7]
    sv = np.linalg.svd(jac, compute_uv=False)
    assert sv[-1] < 1e-6, sv  # 6x7 Jacobian rank-deficient (rank 5: joints 1, 3, 5 coaxial)
    home = np.concatenate([models.PANDA_INIT_QPOS, models.PANDA_GRIPPER_INIT_QPOS])
    sv_home = np.linalg.svd(_site_jac(m, home, models.PANDA_SITE)[:, :7], compute_uv=False)
    assert sv_home[-1] > 1e-2, sv_home


def _geoms(m, group):
    return [g for g in range(m.ngeom) if m.geom_group[g] == group]


@pytest.mark.parametrize("loader", [models.panda, models.ur5e])
def test_collision_bits_and_massless_geoms(loader):
    m = loader()
    coll, vis = _geoms(m, 3), _geoms(m, 1)
    assert coll and vis and len(coll) + len(vis) == m.ngeom
    assert np.all(m.geom_contype[coll] == 2) and np.all(m.geom_conaffinity[coll] == 1)
    assert np.all(m.geom_contype[vis] == 0) and np.all(m.geom_conaffinity[vis] == 0)
    allowed = {int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_BOX),
               int(mujoco.mjtGeom.mjGEOM_SPHERE)}
    assert {int(t) for t in m.geom_type[coll]} <= allowed
    # Inertia comes only from <inertial>: dropping every geom changes nothing.
    xml = {models.panda: models.panda_xml_string, models.ur5e: models.ur5e_xml_string}[loader]()
    bare = mujoco.MjModel.from_xml_string(
        "\n".join(line for line in xml.splitlines() if "<geom " not in line))
    assert bare.ngeom == 0 and bare.nbody == m.nbody
    for f in ("body_mass", "body_inertia", "body_ipos", "body_iquat"):
        np.testing.assert_array_equal(getattr(m, f), getattr(bare, f), err_msg=f)


def test_panda_collides_with_world_not_itself(panda_model, ref):
    m = panda_model
    d = mujoco.MjData(m)
    for q in ref["q"]:
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        assert d.ncon == 0  # no robot-robot contacts anywhere
    # Put a world box (default contype = conaffinity = 1) around the grip site.
    xml = models.panda_xml_string()
    xml = xml[: xml.index("<keyframe>")] + xml[xml.index("</keyframe>") + len("</keyframe>"):]
    xml = xml.replace(
        "<worldbody>",
        '<worldbody><body name="obj" pos="0 0 0"><freejoint/>'
        '<inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>'
        '<geom name="obj_geom" type="box" size="0.03 0.03 0.03"/></body>', 1)
    m2 = mujoco.MjModel.from_xml_string(xml)
    d2 = mujoco.MjData(m2)
    d2.qpos[7:16] = np.concatenate([models.PANDA_INIT_QPOS, models.PANDA_GRIPPER_INIT_QPOS])
    mujoco.mj_kinematics(m2, d2)
    site = d2.site_xpos[_id(m2, mujoco.mjtObj.mjOBJ_SITE, models.PANDA_SITE)].copy()
    d2.qpos[:3] = site
    d2.qpos[3:7] = [1, 0, 0, 0]
    mujoco.mj_forward(m2, d2)
    obj = _id(m2, mujoco.mjtObj.mjOBJ_GEOM, "obj_geom")
    pairs = {(int(c.geom1), int(c.geom2)) for c in d2.contact[: d2.ncon]}
    assert pairs and all(obj in p for p in pairs), pairs


@pytest.mark.parametrize("loader", [models.panda, models.ur5e])
def test_mjx_step_runs_and_matches_c(loader):
    m = loader()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.ctrl[: len(models.PANDA_ARM_ACTUATORS) if m.nu == 9 else m.nu] = 1.0
    mx = mjx.put_model(m)
    dx = mjx.put_data(m, d)
    step = jax.jit(mjx.step)
    for _ in range(5):
        dx = step(mx, dx)
        mujoco.mj_step(m, d)
    qpos, qvel = np.asarray(dx.qpos), np.asarray(dx.qvel)
    assert np.all(np.isfinite(qpos)) and np.all(np.isfinite(qvel))
    # float64 MJX vs C MuJoCo (frictionloss, joint limits, fluid drag, Euler
    # with implicit damping).
    np.testing.assert_allclose(qpos, d.qpos, rtol=0, atol=1e-10)
    np.testing.assert_allclose(qvel, d.qvel, rtol=0, atol=1e-8)


def test_models_module_does_not_import_jax():
    # loaded by file path as a package of its own, as tools/robosuite_fixtures.py does in robosuite's venv
    folder = os.path.join(REPO, "mjx_ctrl", "models")
    path = os.path.join(folder, "__init__.py")
    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('mjx_ctrl_models_standalone', {path!r}, "
        f"submodule_search_locations=[{folder!r}])\n"
        "mod = importlib.util.module_from_spec(spec)\n"
        "sys.modules['mjx_ctrl_models_standalone'] = mod\n"
        "spec.loader.exec_module(mod)\n"
        "mod.panda(); mod.ur5e(); mod.panda_cube(); mod.two_pandas(cube=True); mod.ur5e_scene()\n"
        "assert 'jax' not in sys.modules, 'jax was imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def _mobile_panda():
    """The Panda on a base that slides along x and turns about z (two dofs ahead of the arm's)."""
    spec = mujoco.MjSpec.from_string(models.panda_xml_string())
    base = spec.body(models.PANDA_BASE_BODY)
    base.add_joint(name="base_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    base.add_joint(name="base_yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    return spec.compile()


def _scene_arms():
    two = models.two_pandas(cube=True)
    a1 = models.panda_names(models.TWO_PANDAS_PREFIXES[1])
    wipe = models.wiping_scene()
    return [
        ("panda", models.panda(), models.PANDA_SITE, models.PANDA_ARM_JOINTS, models.PANDA_BASE_SITE),
        ("ur5e", models.ur5e(), models.UR5E_SITE, models.UR5E_ARM_JOINTS, models.UR5E_BASE_SITE),
        ("panda_cube", models.panda_cube(), models.PANDA_SITE, models.PANDA_ARM_JOINTS, models.PANDA_BASE_SITE),
        ("two_pandas_a1", two, a1.site, a1.arm_joints, a1.base_site),
        # the fingers' chain does not hold the grip site: columns outside the site's chain are zeros
        ("panda_fingers", models.panda(), models.PANDA_SITE, models.PANDA_GRIPPER_JOINTS, None),
        ("wiping", wipe, models.PANDA_SITE, models.PANDA_ARM_JOINTS, models.PANDA_BASE_SITE),
        ("mobile_base", _mobile_panda(), models.PANDA_SITE, models.PANDA_ARM_JOINTS, models.PANDA_BASE_SITE),
    ]


@pytest.mark.parametrize("case", _scene_arms(), ids=lambda c: c[0])
def test_arm_read_jacobian_matches_mj_jacsite(case):
    # arm.read computes the site Jacobian on the site's static chain of dofs; it must equal MuJoCo C's
    # mj_jacSite on the arm's columns, and the site velocity J_full qvel, at random states of every dof;
    # so must the base site's velocity (exact zeros where the base is welded to the world).
    from mjx_ctrl import arm as arm_lib

    _, m, site, joints, base_site = case
    arm = arm_lib.Arm.from_model(m, site=site, joints=joints, base_site=base_site)
    rng = np.random.default_rng(3)
    mx = mjx.put_model(m)
    d0 = mjx.make_data(mx)
    def read(q, v):
        dx = mjx.forward(mx, d0.replace(qpos=q, qvel=v))
        return arm_lib.read(arm, mx, dx), arm_lib.base_velocity(arm, mx, dx)

    read = jax.jit(read)
    d = mujoco.MjData(m)
    sid = _id(m, mujoco.mjtObj.mjOBJ_SITE, site)
    bsid = _id(m, mujoco.mjtObj.mjOBJ_SITE, base_site) if base_site else -1
    assert arm.base_moves == (case[0] == "mobile_base")
    for _ in range(3):
        mujoco.mj_resetData(m, d)
        for j in range(m.njnt):  # hinge and slide joints moved; free joints (cube, pad) left at qpos0
            if m.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                d.qpos[m.jnt_qposadr[j]] += 0.3 * rng.standard_normal()
        d.qvel[:] = rng.standard_normal(m.nv)
        mujoco.mj_forward(m, d)
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        got, (v_base, w_base) = read(jnp.asarray(d.qpos), jnp.asarray(d.qvel))
        dof = list(arm.dof_idx)
        if bsid >= 0:
            bp, br = np.zeros((3, m.nv)), np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, bp, br, bsid)
            np.testing.assert_allclose(v_base, bp @ d.qvel, atol=1e-10)
            np.testing.assert_allclose(w_base, br @ d.qvel, atol=1e-10)
        np.testing.assert_allclose(got.J_pos, jacp[:, dof], atol=1e-10)
        np.testing.assert_allclose(got.J_ori, jacr[:, dof], atol=1e-10)
        np.testing.assert_allclose(got.vel, jacp @ d.qvel, atol=1e-10)
        np.testing.assert_allclose(got.omega, jacr @ d.qvel, atol=1e-10)
        np.testing.assert_allclose(got.pos, d.site_xpos[sid], atol=1e-12)
