"""The controllers and the controlled loop on MJX-Warp (``impl="warp"``), against MJX-JAX on the same states.

MJX lets the Warp implementation run on a CPU device (warp-lang's CPU code generator), so these run
here, float32, small batches; Warp compiles its kernels once per machine (~1 min on the 2-core CPU, then
cached on disk by Warp). Without warp-lang (``pip install 'mjx_ctrl[warp]'``) only the mass-matrix test runs.
"""

import json
import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

import mjx_ctrl
from mjx_ctrl import mjwarp, models, sim, states
from conftest import host_devices_flags, precision, render_rollout_frames

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
needs_warp = pytest.mark.skipif(not mjwarp.installed(), reason="warp-lang not installed: pip install 'mjx_ctrl[warp]'")
B = 8
# torques of both backends: |Δτ| <= TAU_TOL (1 + |τ|) per joint (float32; the two compute M, bias and the
# Jacobians with different kernels and summation orders)
TAU_TOL = 1e-4


def test_dense_mass_matrix_expands_mujocos_compressed_rows():
    """MuJoCo's CSR M (what MJX-Warp's ``full_m`` returns for a dense-Jacobian model) -> mj_fullM's matrix."""
    mj = models.panda()
    d = mujoco.MjData(mj)
    d.qpos[:7] = models.PANDA_INIT_QPOS
    mujoco.mj_forward(mj, d)
    full = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, full)
    with precision("float64"):
        got = np.asarray(mjwarp.dense_mass_matrix(mj, jnp.asarray(d.M)))
    np.testing.assert_allclose(got, full, rtol=1e-12, atol=1e-14)
    assert np.count_nonzero(full[7:, :7]) > 0  # the fingers couple to the arm: off-diagonal rows are used
    with pytest.raises(ValueError, match="mass matrix"):
        mjwarp.dense_mass_matrix(mj, jnp.zeros(3))


def _panda(jacobian):
    mj = models.panda()
    mj.opt.jacobian = jacobian
    return mj


@pytest.fixture(scope="module")
def arm_states():
    q, qd = states.for_robot("panda", "home_0.5", B, seed=3)
    return q.astype(np.float32), qd.astype(np.float32)


NAMES = ["OSC_POSE", "OSC_POSITION", "IK_POSE", "JOINT_POSITION", "JOINT_VELOCITY", "OSC_HYBRID"]


@needs_warp
@pytest.mark.parametrize("jacobian", [mujoco.mjtJacobian.mjJAC_DENSE, mujoco.mjtJacobian.mjJAC_SPARSE],
                         ids=["dense", "sparse"])
def test_torques_on_warp_data_equal_jax_data(jacobian, arm_states):
    """Every arm controller's torque (goal from a random action) on Warp data equals it on MJX-JAX data at
    the same states (joints about home, σ 0.5 rad); the dense-Jacobian model's compressed M included."""
    mj = _panda(jacobian)
    arm, _ = models.panda_arms(mj)
    q, qd = arm_states
    qpos = np.tile(mj.qpos0, (B, 1)).astype(np.float32)
    qpos[:, :7] = q
    qvel = np.zeros((B, mj.nv), np.float32)
    qvel[:, :7] = qd
    acts = {n: np.random.default_rng(0).uniform(-1, 1, (B, mjx_ctrl.make(n, arm).action_dim)).astype(np.float32)
            for n in NAMES}
    out = {}
    for impl in ("jax", "warp"):
        m = mjx.put_model(mj) if impl == "jax" else mjwarp.put_model(mj)
        d0 = mjx.make_data(m) if impl == "jax" else mjwarp.make_data(mj, B)

        def taus(qp, qv, a):
            d = sim.prepare(m, d0.replace(qpos=qp, qvel=qv))
            res = {}
            for n in NAMES:
                c = mjx_ctrl.make(n, arm)
                res[n] = c.torque(c.set_goal(c.init(m, d), m, d, a[n]), m, d)[0]
            return res

        out[impl] = jax.jit(jax.vmap(taus))(jnp.asarray(qpos), jnp.asarray(qvel), {k: jnp.asarray(v) for k, v in acts.items()})
    for n in NAMES:
        ref, got = np.asarray(out["jax"][n]), np.asarray(out["warp"][n])
        assert np.all(np.isfinite(got)), n
        err = np.abs(got - ref) / (1.0 + np.abs(ref))
        assert err.max() <= TAU_TOL, (n, float(err.max()), float(np.abs(ref).max()))


def _loop(mj, impl, q0, actions, substeps):
    """``sim.rollout`` of B worlds on one backend: end-effector positions (B, T, 3) and qpos (B, T, nq)."""
    arm, grip = models.panda_arms(mj)
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm), mjx_ctrl.make("GRIP", grip))
    m = mjx.put_model(mj) if impl == "jax" else mjwarp.put_model(mj)
    d0 = mjx.make_data(m) if impl == "jax" else mjwarp.make_data(mj, len(q0))

    def one(q, a):
        d, st = sim.init(m, d0.replace(qpos=q), stack)
        obs = lambda m_, d_: (d_.site_xpos[arm.site_id], d_.qpos)  # noqa: E731
        return sim.rollout(m, d, stack, st, a, substeps, observe=obs)[2]

    x, q = jax.jit(jax.vmap(one))(jnp.asarray(q0, jnp.float32), jnp.asarray(actions, jnp.float32))
    return np.asarray(x), np.asarray(q)


@needs_warp
@pytest.mark.parametrize("scene, T, S, ee_tol, q_tol", [("panda", 100, 2, 1e-5, 1e-5), ("cube", 20, 5, 1e-5, 1e-5)])
def test_closed_loop_on_warp_follows_jax(scene, T, S, ee_tol, q_tol):
    """OSC_POSE + GRIP closed loops from the same states and random actions (4 worlds, float32) on both
    backends: the Panda over 100 policy steps (2 substeps each), the Panda + table + cube scene over 20 (5
    substeps, the cube resting in contact). Measured (2-core CPU): largest end-effector gap 5.7e-4 mm /
    4.2e-4 mm, largest qpos gap 7.2e-7 / 2.4e-7 (1.4e-4 with box_box="ccd": MuJoCo Warp's convex collider
    puts the resting cube's contacts elsewhere); tolerances ee_tol m, q_tol."""
    mj = models.panda() if scene == "panda" else models.panda_cube()
    rng = np.random.default_rng(0)
    key = mj.qpos0 if scene == "panda" else mj.key_qpos[mj.key(models.SCENE_KEYFRAME).id]
    q0 = np.tile(key, (4, 1))
    q0[:, :7] = np.asarray(models.PANDA_INIT_QPOS) + rng.normal(0, 0.2, (4, 7))
    stack_dim = 7  # OSC_POSE (6) + GRIP (1)
    actions = rng.uniform(-1, 1, (4, T, stack_dim))
    xj, qj = _loop(mj, "jax", q0, actions, S)
    xw, qw = _loop(mj, "warp", q0, actions, S)
    assert np.all(np.isfinite(xw)) and np.abs(xj[:, -1] - xj[:, 0]).max() > 0.01  # the arms moved
    assert np.linalg.norm(xw - xj, axis=-1).max() <= ee_tol
    assert np.abs(qw - qj).max() <= q_tol


@needs_warp
def test_precompile_loads_every_module_the_first_step_needs():
    """``mjwarp_precompile`` on the Panda + table + cube scene with an unusual constraint capacity (MuJoCo
    Warp specialises a solver kernel on it, so at least one module is new to this process): the recording
    finds the scene's modules and loads none of them; ``load`` then loads them in 2 threads (a module name's
    loads in one, in turn) and counts those it compiled (not ``cached`` before; all are after); the first
    run of a jitted OSC_POSE + GRIP policy step (2 worlds, 2 substeps) loads no module that was not loaded
    already (MJX's own FFI module aside, which its lowering loads)."""
    import warp as wp
    from warp._src import context as wctx

    from mjx_ctrl import mjwarp_precompile

    mj = models.panda_cube()
    arm, grip = models.panda_arms(mj)
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm), mjx_ctrl.make("GRIP", grip))
    m, d0 = mjwarp.put_model(mj), mjwarp.make_data(mj, 2, constraints_per_world=77)

    def is_loaded(module, device, block_dim):
        dev = wp.get_device(device)
        return (dev.context, block_dim if block_dim is not None else module.options["block_dim"]) in module.execs

    loads = mjwarp_precompile.record(mj, m, d0)
    names = {mod.name for mod, _, _ in loads.items}
    assert loads.device == "cpu" and len(names) >= 20, names
    assert any("solver" in n for n in names) and any("narrowphase" in n for n in names), names
    groups = mjwarp_precompile._groups(loads.items)  # one thread loads a module name's loads in turn
    assert sorted(id(it) for g in groups for it in g) == sorted(map(id, loads.items))
    assert len(groups) == len(names) and all(len({it[0].name for it in g}) == 1 for g in groups)
    new = [it for it in loads.items if not is_loaded(*it)]
    assert new, "every module was loaded before: the check below would pass without the precompile"
    to_compile = sum(not mjwarp_precompile.cached(*it) for it in loads.items)  # none in Warp's disk cache
    rep = mjwarp_precompile.load(loads, workers=2)
    assert rep.modules == len(loads.items) and rep.workers == 2 and rep.compiled == to_compile
    assert all(is_loaded(*it) and mjwarp_precompile.cached(*it) for it in loads.items)

    def loaded():  # every (module, device, block_dim) this process has loaded (unique-module kernels too)
        return {(mod.name, k) for mod in list(wctx.user_modules.values()) for k in list(mod.execs)
                if not mod.name.startswith("mujoco.mjx.warp")}

    def one(q):
        d, st = sim.init(m, d0.replace(qpos=q), stack)
        return sim.policy_step(m, d, stack, st, jnp.zeros(stack.action_dim), 2)[0].qpos

    key = jnp.asarray(np.tile(mj.key_qpos[mj.key(models.SCENE_KEYFRAME).id], (2, 1)), jnp.float32)
    compiled = jax.jit(jax.vmap(one)).lower(key).compile()
    before = loaded()
    q = compiled(key)
    assert np.all(np.isfinite(np.asarray(q)))
    assert loaded() == before, sorted(loaded() - before)
    with pytest.raises(ValueError, match="workers"):
        mjwarp_precompile.load(loads, workers=0)


@needs_warp
def test_without_mathdx_rehashes_only_its_groups_modules():
    """``mjwarp_precompile.without_mathdx`` on the Panda's recorded loads: ``mass_matrix`` changes the tile
    Cholesky modules of M (their libmathdx options off, their identifiers new) and no other module; an
    unknown group, or the option without the precompile, is a ValueError naming the field. The options are
    put back afterwards (MuJoCo Warp's modules are shared by the process)."""
    from mjx_ctrl import mjwarp_precompile, train

    mj = models.panda()
    m, d0 = mjwarp.put_model(mj), mjwarp.make_data(mj, 2)
    loads = mjwarp_precompile.record(mj, m, d0)
    ident = {id(mod): mod.get_module_identifier(bd) for mod, _, bd in loads.items}
    mods = {id(mod): mod for mod, _, _ in loads.items}
    saved = {k: (mod.options["enable_mathdx_gemm"], mod.options["enable_mathdx_solver"]) for k, mod in mods.items()}
    try:
        n = mjwarp_precompile.without_mathdx(loads, ["mass_matrix"])
        hit = {id(mod) for mod, _, _ in loads.items if mod.name.startswith("_tile_cholesky_")}
        assert n == len(hit) >= 1, (n, sorted(mod.name for mod in mods.values()))
        for mod, _, bd in loads.items:
            off = mod.options["enable_mathdx_gemm"] is False and mod.options["enable_mathdx_solver"] is False
            assert off == (id(mod) in hit), mod.name
            assert (mod.get_module_identifier(bd) != ident[id(mod)]) == (id(mod) in hit), mod.name
        assert mjwarp_precompile.without_mathdx(loads, ()) == 0
    finally:
        for k, mod in mods.items():
            mod.options["enable_mathdx_gemm"], mod.options["enable_mathdx_solver"] = saved[k]
            mod.mark_modified()
    assert all(mod.get_module_identifier(bd) == ident[id(mod)] for mod, _, bd in loads.items)
    with pytest.raises(ValueError, match="groups: unknown"):
        mjwarp_precompile.without_mathdx(loads, ["gemm"])
    with pytest.raises(ValueError, match="no_mathdx: unknown"):
        mjwarp_precompile.precompile(mj, m, d0, no_mathdx="solver")
    with pytest.raises(ValueError, match="warp_no_mathdx.*needs warp_precompile"):
        train.train("reach_tiny", impl="warp", warp_precompile=False, warp_no_mathdx=["mass_matrix"])
    with pytest.raises(ValueError, match="warp_no_mathdx: unknown"):
        train.evaluate("no-such-run", warp_no_mathdx=["gemm"])


@needs_warp
def test_split_step_follows_forward_then_step():
    """The default Warp substep (MuJoCo Warp's step1 / step2, smooth dynamics and solve once) and
    ``mjwarp.step_mode("forward")`` (mjx.forward + mjx.step, twice) give the same closed loop: Panda + table
    + cube, 4 worlds, 4 policy steps of 5 substeps, qpos and ctrl equal (measured: identical). Inside the
    loop the wrist F/T sensor (acceleration stage) carries step2's reading through step1, which zeroes it."""
    mj = models.panda_cube()
    arm, grip = models.panda_arms(mj)
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm), mjx_ctrl.make("GRIP", grip))
    m, d0 = mjwarp.put_model(mj), mjwarp.make_data(mj, 4)
    rng = np.random.default_rng(1)
    q0 = np.tile(mj.key_qpos[mj.key(models.SCENE_KEYFRAME).id], (4, 1))
    q0[:, :7] = np.asarray(models.PANDA_INIT_QPOS) + rng.normal(0, 0.2, (4, 7))
    acts = jnp.asarray(rng.uniform(-1, 1, (4, 4, 7)), jnp.float32)

    def one(q, a):
        d, st = sim.init(m, d0.replace(qpos=q), stack)
        d, st, tr = sim.rollout(m, d, stack, st, a, 5, observe=lambda m_, d_: (d_.qpos, d_.ctrl, d_.sensordata))
        d, _ = sim.apply_torques(m, d, stack, st)
        stepped = mjwarp.finish(m, d)
        return tr, stepped.sensordata, mjwarp.prepare_stepped(m, stepped).sensordata

    out = {}
    for mode in mjwarp.STEP_MODES:
        with mjwarp.step_mode(mode):
            out[mode] = jax.tree.map(np.asarray, jax.jit(jax.vmap(one))(jnp.asarray(q0, jnp.float32), acts))
    (qs, cs, ss), after2, prepared = out["split"]
    (qf, cf, sf), _, _ = out["forward"]
    assert np.abs(qs[:, -1] - qs[:, 0]).max() > 1e-3  # the arms moved
    np.testing.assert_array_equal(qs, qf)
    np.testing.assert_array_equal(cs, cf)
    np.testing.assert_array_equal(prepared, after2)  # step1 keeps step2's F/T reading
    assert np.linalg.norm(ss[..., :3], axis=-1).min() > 1.0  # it holds the gripper's weight (5.1 N at rest)
    # forward's re-reading at the new state differs by one substep's motion (more where a contact starts)
    assert np.median(np.abs(ss - sf)) < 0.1, np.median(np.abs(ss - sf))
    with pytest.raises(ValueError, match="mode"):
        with mjwarp.step_mode("twice"):
            pass


def test_without_warp_the_error_names_the_extra(monkeypatch):
    monkeypatch.setattr(mjwarp, "installed", lambda: False)
    with pytest.raises(ModuleNotFoundError, match=r"mjx_ctrl\[warp\]"):
        mjwarp.put_model(models.panda())
    with pytest.raises(ModuleNotFoundError, match=r"mjx_ctrl\[warp\]"):
        mjwarp.make_data(models.panda(), 4)


def _grasp_states(n=12, seed=0):
    """qpos of the grasp-sensor scene with the cube at the grip site and random finger openings: some
    states with both fingers in the cube, some with one, some with none."""
    from mjx_ctrl.envs import pick_cube

    mj = pick_cube.grasp_sensor_scene()
    d = mujoco.MjData(mj)
    key = mj.key(models.SCENE_KEYFRAME).id
    site = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, models.PANDA_SITE)
    c = mj.jnt_qposadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, models.CUBE_JOINT)]
    fingers = [mj.jnt_qposadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in models.PANDA_GRIPPER_JOINTS]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        mujoco.mj_resetDataKeyframe(mj, d, key)
        mujoco.mj_kinematics(mj, d)
        d.qpos[c : c + 3] = d.site_xpos[site] + rng.normal(0, 0.01, 3)
        g = rng.uniform(0.0, 0.03)
        d.qpos[fingers[0]], d.qpos[fingers[1]] = g, -g
        out.append(d.qpos.copy())
    return mj, np.asarray(out)


def test_grasp_sensors_count_the_contacts_mujoco_finds():
    """The Warp PickCube's contact sensors (MuJoCo C): each counts its finger geom's contacts with the cube
    that have dist < 0, the rule ``PickCube.grasping`` applies to the contact list."""
    from mjx_ctrl.envs import pick_cube

    mj, qs = _grasp_states()
    d = mujoco.MjData(mj)
    cube = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, models.CUBE_GEOM)
    seen = set()
    for q in qs:
        d.qpos[:] = q
        mujoco.mj_forward(mj, d)
        for name, geom in pick_cube._GRASP_GEOMS:
            g = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, geom)
            want = sum(1 for k in d.contact[: d.ncon] if {k.geom1, k.geom2} == {g, cube} and k.dist < 0)
            got = d.sensordata[mj.sensor_adr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SENSOR, name)]]
            assert got == want, (name, got, want)
            seen.add(want > 0)
    assert seen == {True, False}


@needs_warp
def test_box_box_contacts_on_warp_equal_mujocos():
    """Warp's default box-box contacts (``box_box="primitive"``) at 20 states of the grasp-sensor scene
    (the cube at the grip site between open and closing fingers, and tilted into the table): per geom pair,
    MuJoCo C's contacts (count, depths, mean position; measured gaps 1.4e-7 m and 2.6e-7 m, float32; with
    ``box_box="ccd"`` 9 pairs had another count and matching ones 2.2e-5 m / 1.7e-4 m). The default model
    launches no convex-collider module, the ``"ccd"`` one does (recorded, not compiled)."""
    from mjx_ctrl import mjwarp_precompile

    mj, qs = _grasp_states()
    key = mj.key(models.SCENE_KEYFRAME).id
    c = mj.jnt_qposadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, models.CUBE_JOINT)]
    rng = np.random.default_rng(1)
    tilted = []
    for _ in range(8):  # the resting cube turned 0.05-0.3 rad about a random axis, 0-4 mm into the table
        q = mj.key_qpos[key].copy()
        axis = rng.normal(size=3)
        mujoco.mju_axisAngle2Quat(q[c + 3 : c + 7], axis / np.linalg.norm(axis), rng.uniform(0.05, 0.3))
        q[c + 2] -= rng.uniform(0.0, 0.004)
        tilted.append(q)
    qs = np.concatenate([qs, tilted])
    m, d0 = mjwarp.put_model(mj), mjwarp.make_data(mj, len(qs))
    d = jax.jit(jax.vmap(lambda q: sim.prepare(m, d0.replace(qpos=q))))(jnp.asarray(qs, jnp.float32))
    n = int(np.asarray(d._impl.nacon)[0])
    world, geom, dist, pos = (np.asarray(x)[:n] for x in (d._impl.contact__worldid, d._impl.contact__geom,
                                                           d._impl.contact__dist, d._impl.contact__pos))
    dc, sizes = mujoco.MjData(mj), []
    for w, q in enumerate(qs):
        dc.qpos[:] = q
        mujoco.mj_forward(mj, dc)
        want, got = {}, {}
        for k in dc.contact[: dc.ncon]:
            want.setdefault(tuple(sorted((int(k.geom1), int(k.geom2)))), []).append((k.dist, np.array(k.pos)))
        for i in np.nonzero(world == w)[0]:
            got.setdefault(tuple(sorted(int(g) for g in geom[i])), []).append((dist[i], pos[i]))
        assert set(got) == set(want), (w, sorted(got), sorted(want))
        for pair, ref in want.items():
            out = got[pair]
            assert len(out) == len(ref), (w, pair, len(out), len(ref))
            np.testing.assert_allclose(np.sort([x[0] for x in out]), np.sort([x[0] for x in ref]), atol=1e-6)
            np.testing.assert_allclose(np.mean([x[1] for x in out], 0), np.mean([x[1] for x in ref], 0), atol=1e-6)
            sizes.append(len(ref))
    assert len(sizes) >= 30 and {2, 4} <= set(sizes), sizes  # face contacts of 4 points and clipped ones

    def modules(box_box):
        mw = mjwarp.put_model(mj, box_box=box_box)
        return {it[0].name for it in mjwarp_precompile.record(mj, mw, mjwarp.make_data(mj, 1, box_box=box_box)).items}

    assert not any("ccd" in n for n in modules("primitive")) and any("ccd" in n for n in modules("ccd"))
    with pytest.raises(ValueError, match="box_box"):
        mjwarp.put_model(mj, box_box="gjk")


@needs_warp
def test_pick_cube_grasp_on_warp_equals_jax():
    """``PickCube.grasping`` from the sensors on Warp data equals it from the contact list on MJX-JAX data
    at the same states (both fingers in the cube, one, none)."""
    from mjx_ctrl.envs import PickCube

    _, qs = _grasp_states()
    got = {}
    for impl in ("jax", "warp"):
        env = PickCube(impl=impl, **({"worlds": len(qs)} if impl == "warp" else {}))
        d0 = env._data0 if impl == "warp" else mjx.make_data(env.sys)
        fn = jax.jit(jax.vmap(lambda q: env.grasping(sim.prepare(env.sys, d0.replace(qpos=q)))))
        got[impl] = np.asarray(fn(jnp.asarray(qs, jnp.float32)))
    np.testing.assert_array_equal(got["warp"], got["jax"])
    assert got["jax"].any() and not got["jax"].all()


@needs_warp
def test_reach_through_brax_training_wrappers_on_warp_follows_jax():
    """Reach on both backends through ``wrap_for_training`` (vmap, episode limit, fresh auto-reset): the
    same observations, rewards and dones over 5 steps of 3-step episodes (a reset of every env at step 3,
    where Warp's all-worlds contact buffers are kept, not merged)."""
    from mjx_ctrl import envs

    rng = jax.random.split(jax.random.PRNGKey(0), 4)
    acts = jnp.asarray(np.random.default_rng(0).uniform(-1, 1, (5, 4, 6)), jnp.float32)
    out = {}
    for impl in ("jax", "warp"):
        env = envs.Reach(impl=impl, substeps=2, **({"worlds": 4} if impl == "warp" else {}))
        w = envs.wrap_for_training(env, episode_length=3)

        def run(rng, acts):
            def body(s, a):
                s = w.step(s, a)
                return s, (s.obs, s.reward, s.done)

            return jax.lax.scan(body, w.reset(rng), acts)[1]

        out[impl] = [np.asarray(x) for x in jax.jit(run)(rng, acts)]
    (oj, rj, dj), (ow, rw, dw) = out["jax"], out["warp"]
    np.testing.assert_array_equal(dw, dj)
    assert dj[2].all() and not dj[:2].any()  # every env reset after its third step
    np.testing.assert_allclose(ow, oj, atol=1e-4)
    np.testing.assert_allclose(rw, rj, atol=1e-4)


def test_train_config_sizes_warp_for_the_batch():
    """``build_config(impl="warp")``: the env's ``worlds`` is the largest per-device batch; randomization
    is refused by name; impl="jax" drops Warp capacities and options (``--box-box``)."""
    from mjx_ctrl import train

    cfg = train.build_config("reach_tiny", impl="warp", num_envs=32)
    assert cfg["env"]["impl"] == "warp"
    assert cfg["env"]["worlds"] == max(cfg["ppo"]["num_envs"], cfg["ppo"]["num_eval_envs"])
    with pytest.raises(ValueError, match="randomize"):
        train.build_config("reach_tiny", impl="warp", randomize=True)
    with pytest.raises(ValueError, match="impl"):
        train.build_config("reach_tiny", impl="torch")
    back = train.build_config("reach_tiny", impl="jax", env_overrides={"worlds": 64})
    assert "worlds" not in back["env"] and back["env"]["impl"] == "jax"
    assert train.build_config("reach_tiny", impl="warp", env_overrides={"worlds": 1000})["env"]["worlds"] == 1000
    # mjx-ctrl train --box-box reaches a Warp env's config and is dropped on impl="jax"
    from mjx_ctrl import cli

    args = cli._parser().parse_args(["train", "pick_cube", "--out", "runs/y", "--box-box", "ccd"])
    over = cli._env_overrides(args)
    assert over == {"box_box": "ccd"}
    assert train.build_config("pick_cube", impl="warp", num_envs=8, env_overrides=over)["env"]["box_box"] == "ccd"
    assert "box_box" not in train.build_config("pick_cube", impl="jax", env_overrides=over)["env"]


@pytest.mark.parametrize("backend, installed, extra, expect", [
    ("cpu", True, [], None), ("gpu", True, [], "warp"), ("gpu", False, [], None),
    ("gpu", True, ["--randomize"], None), ("gpu", True, ["--x64"], None), ("gpu", True, ["--impl", "jax"], "jax"),
    ("cpu", True, ["--impl", "warp"], "warp"), ("gpu", True, ["--resume", "runs/x"], None)])
def test_cli_trains_on_warp_by_default_on_a_gpu(monkeypatch, backend, installed, extra, expect):
    """``mjx-ctrl train``'s physics when ``--impl`` is not given: MJX-Warp on a GPU with warp installed,
    except with --randomize / --x64 (JAX only) or --resume (the run's own); what --impl says otherwise.
    The backend and the installation are what varies here (this machine has one of each)."""
    from mjx_ctrl import cli

    monkeypatch.setattr(jax, "default_backend", lambda: backend)
    monkeypatch.setattr(mjwarp, "installed", lambda: installed)
    args = cli._parser().parse_args(["train", "reach", "--out", "runs/y", *extra])
    assert cli._default_impl(args) == expect


def test_a_warp_run_loads_on_jax_where_warp_is_missing(tmp_path, monkeypatch):
    """A run trained on MJX-Warp (the CLI's default on a GPU) loads where warp-lang is not installed: on
    MJX-JAX, without the Warp capacities, with a warning naming the run; with warp installed it keeps Warp."""
    from mjx_ctrl import train
    from mjx_ctrl.training import runs

    cfg = train.build_config("reach_tiny", impl="warp", num_envs=8)
    env = train.make_env(cfg["task"], **{k: v for k, v in cfg["env"].items() if k not in ("impl", "worlds")})
    nets = train.network_factory(cfg["network"])(env.observation_size, env.action_size)
    keys = jax.random.split(jax.random.PRNGKey(0))
    params = (None, nets.policy_network.init(keys[0]), nets.value_network.init(keys[1]))
    runs.save_checkpoint(str(tmp_path), cfg, params, [])
    monkeypatch.setattr(mjwarp, "installed", lambda: False)
    with pytest.warns(UserWarning, match="trained on MJX-Warp; warp-lang is not installed"):
        env2, cfg2, _, _ = runs.load_run(str(tmp_path))
    assert env2.impl == "jax" and "worlds" not in cfg2["env"] and getattr(env2, "worlds", None) is None
    monkeypatch.setattr(mjwarp, "installed", lambda: True)
    assert runs.load_run(str(tmp_path))[0].impl == "warp"


@needs_warp
def test_evaluate_on_warp_precompiles_beside_the_eval_compile(tmp_path, monkeypatch):
    """``train.evaluate`` of a Warp run compiles MuJoCo Warp's kernels (mjwarp_precompile, the real one) in
    another thread while XLA compiles the evaluation, then runs it; its error reaches the caller;
    ``warp_precompile=False`` skips it; ``warp_no_mathdx`` reaches it and changes the mass matrix's modules
    (their options put back afterwards: the process shares MuJoCo Warp's modules)."""
    import threading

    from mjx_ctrl import mjwarp_precompile, train
    from mjx_ctrl.training import runs

    cfg = train.build_config("reach_tiny", impl="warp", num_envs=2, env_overrides={"substeps": 2})
    env = train.make_env(cfg["task"], **cfg["env"])
    nets = train.network_factory(cfg["network"])(env.observation_size, env.action_size)
    from brax.training import acme

    keys = jax.random.split(jax.random.PRNGKey(0))
    norm = acme.running_statistics.init_state(acme.specs.Array((env.observation_size,), jnp.float32))
    runs.save_checkpoint(str(tmp_path), cfg, (norm, nets.policy_network.init(keys[0]),
                                              nets.value_network.init(keys[1])), [])
    calls, real = [], mjwarp_precompile.precompile

    def spy(mj, m, d, *args, **kwargs):
        calls.append((threading.current_thread() is threading.main_thread(), int(d._impl.njmax),
                      tuple(kwargs.get("no_mathdx", ()))))
        return real(mj, m, d, *args, **kwargs)

    monkeypatch.setattr(mjwarp_precompile, "precompile", spy)
    stats = train.evaluate(str(tmp_path), num_episodes=2, episode_length=2)
    assert calls == [(False, int(env.warp_data._impl.njmax), ())], calls
    assert stats["episodes"] == 2 and np.isfinite(stats["return_mean"]) and stats["eval_time_s"] > 0
    train.evaluate(str(tmp_path), num_episodes=2, episode_length=2, warp_precompile=False)
    assert len(calls) == 1
    loads = mjwarp_precompile.record(env.mj_model, env.sys, env.warp_data)
    chol = [mod for mod, _, _ in loads.items if mod.name.startswith("_tile_cholesky_")]
    assert chol and all(mod.options["enable_mathdx_solver"] is None for mod in chol)
    try:
        stats = train.evaluate(str(tmp_path), num_episodes=2, episode_length=2, warp_no_mathdx=["mass_matrix"])
        assert calls[1][2] == ("mass_matrix",) and np.isfinite(stats["return_mean"]), calls
        assert all(mod.options["enable_mathdx_solver"] is False for mod in chol)
    finally:
        for mod in chol:
            mod.options["enable_mathdx_gemm"] = mod.options["enable_mathdx_solver"] = None
            mod.mark_modified()

    def broken(*args, **kwargs):
        raise RuntimeError("kernel compile failed")

    monkeypatch.setattr(mjwarp_precompile, "precompile", broken)
    with pytest.raises(RuntimeError, match="kernel compile failed"):
        train.evaluate(str(tmp_path), num_episodes=2, episode_length=2)


def test_tree_where_keeps_all_world_buffers():
    """``mjwarp.tree_where``: per-env ``where`` on leaves with the batch axis; Warp's all-worlds fields (by
    name), scalars and leaves of another leading size come from ``old``."""
    from mujoco.mjx.warp import types as warp_types

    name = sorted(warp_types.DATA_NON_VMAP)[0]
    done = jnp.asarray([1.0, 0.0, 1.0])
    new = {"q": jnp.ones((3, 2)), name: jnp.ones(12), "t": jnp.ones(()), "other": jnp.ones((5,))}
    old = jax.tree.map(jnp.zeros_like, new)
    out = mjwarp.tree_where(done, new, old)
    np.testing.assert_array_equal(out["q"], [[1, 1], [0, 0], [1, 1]])
    for k in (name, "t", "other"):
        np.testing.assert_array_equal(out[k], old[k])
    assert mjwarp.all_worlds_field((jax.tree_util.GetAttrKey("_impl"), jax.tree_util.GetAttrKey(name)))
    assert not mjwarp.all_worlds_field((jax.tree_util.GetAttrKey("qpos"),))


@needs_warp
def test_make_data_capacities_per_scene():
    # naccdmax: one convex-collider slot per pair Warp resolves by GJK / EPA (with box_box="ccd", the cube
    # scene's seven box-box pairs; by default none, so the minimum of one), not MJX's default naconmax: Warp
    # allocates EPA scratch for naccdmax pairs on every call.
    cube = models.panda_cube()
    d = mjwarp.make_data(cube, 16)
    assert (d._impl.naconmax, d._impl.naccdmax, d._impl.njmax) == (16 * 32, 16, 154)
    assert mjwarp.make_data(cube, 16, box_box="ccd")._impl.naccdmax == 16 * 7
    d = mjwarp.make_data(models.panda(), 16)  # no contact pair at all: the minimum of one slot per world
    assert (d._impl.naconmax, d._impl.naccdmax) == (16 * 4, 16)
    d = mjwarp.make_data(cube, 8, contacts_per_world=10, ccd_per_world=3, constraints_per_world=60)
    assert (d._impl.naconmax, d._impl.naccdmax, d._impl.njmax) == (80, 24, 60)
    assert mjwarp.make_data(cube, 4, contacts_per_world=2, box_box="ccd")._impl.naccdmax == 8  # <= naconmax


@needs_warp
def test_render_rollout_on_warp(tmp_path):
    """``train.render_rollout`` (what ``--video`` writes) on a Warp Reach env: one world, unbatched reset and
    step, a GIF with one frame per step and the red target overlay drawn (MUJOCO_GL=egl, in a subprocess:
    the GL backend is fixed at import)."""
    frames, red, out = render_rollout_frames(tmp_path / "r.gif", "reach", timeout=900, impl="warp", worlds=1,
                                             substeps=2)
    assert frames == 3 and red >= 4, out[-2000:]


def _sharded_check() -> dict:  # runs in a subprocess with 2 forced host devices (test below)
    from mjx_ctrl import sharding

    B, T, S = 4, 3, 3
    mj = models.panda_cube()
    arm, grip = models.panda_arms(mj)
    stack = sim.Stack.of(mjx_ctrl.make("OSC_POSE", arm), mjx_ctrl.make("GRIP", grip))
    m = mjwarp.put_model(mj)
    rng = np.random.default_rng(0)
    q0 = np.tile(mj.key_qpos[mj.key(models.SCENE_KEYFRAME).id], (B, 1))
    q0[:, :7] = np.asarray(models.PANDA_INIT_QPOS) + rng.normal(0, 0.2, (B, 7))
    q0 = jnp.asarray(q0, jnp.float32)
    acts = jnp.asarray(rng.uniform(-1, 1, (B, T, stack.action_dim)), jnp.float32)
    out = {"devices": jax.local_device_count()}

    d_all = mjwarp.make_data(mj, worlds=B)  # one device, all B worlds: the reference
    d, st = jax.jit(jax.vmap(lambda q: sim.init(m, d_all.replace(qpos=q), stack)))(q0)
    step1 = jax.jit(jax.vmap(lambda d_, s_, a_: sim.policy_step(m, d_, stack, s_, a_, S)))
    ref = [d.qpos]
    for t in range(T):
        d, st = step1(d, st, acts[:, t])
        ref.append(d.qpos)
    live = (d, st)  # prepared on one device, with the cube's contacts of all B worlds in its buffers
    out["ref_nacon"] = np.asarray(d._impl.nacon).tolist()

    msh = sharding.mesh()
    d_dev = mjwarp.make_data(mj, worlds=B // 2)  # one device's worlds
    init = sharding.batched(jax.vmap(lambda q: sim.init(m, d_dev.replace(qpos=q), stack)), msh)
    d2, st2 = init(q0)
    step = sharding.policy_step(m, stack, msh, substeps=S)
    got = [d2.qpos]
    for t in range(T):
        d2, st2 = step(d2, st2, acts[:, t])
        got.append(d2.qpos)
    out["nacon"] = np.asarray(d2._impl.nacon).tolist()
    out["contact_rows"] = [s.data.shape[0] for s in d2._impl.contact__pos.addressable_shards]
    out["qpos_gap"] = max(float(jnp.max(jnp.abs(r - g))) for r, g in zip(ref, got))
    out["qpos_moved"] = float(jnp.max(jnp.abs(ref[-1] - ref[0])))
    d3, _, _ = sharding.rollout(m, stack, msh, substeps=S)(*init(q0), acts)
    out["rollout_gap"] = float(jnp.max(jnp.abs(d3.qpos - got[-1])))
    try:
        step(*live, acts[:, 0])
        out["live_error"] = None
    except ValueError as e:
        out["live_error"] = str(e)

    # a tiny PPO run on Warp over both devices (Brax's pmap path; its evals through sharding.batched)
    from mjx_ctrl import train

    cfg = train.build_config("reach_tiny", num_envs=8, num_timesteps=2000, num_evals=2, devices=2, impl="warp",
                             env_overrides={"substeps": 2},
                             ppo_overrides={"batch_size": 8, "num_minibatches": 2, "num_eval_envs": 8})
    cfg["episode_length"] = 20
    res = train.train(config=cfg, progress=None, video=False)
    out["ppo"] = {"worlds": cfg["env"]["worlds"], "devices": res.devices,
                  "steps": [h["step"] for h in res.history],
                  "finite": all(np.isfinite(v) for h in res.history for v in h.values())}
    return out


@needs_warp
def test_sharded_loop_on_warp_equals_one_device():
    """``sharding.policy_step`` / ``rollout`` of MJX-Warp data over 2 host devices (the Panda + table + cube,
    4 worlds, 3 x 3 substeps from the keyframe with the cube in contact) give one device's trajectory: each
    device holds the shared contact buffers of its own 2 worlds (``nacon`` (2,), half of them each). Data
    prepared on one device with live contacts is refused naming them. A tiny PPO run on Warp over both
    devices trains (finite losses and evals)."""
    code = textwrap.dedent("""
        import json, sys
        sys.path.insert(0, "tests")
        from tests.test_mjwarp import _sharded_check
        print("RESULT " + json.dumps(_sharded_check()))
    """)
    env = dict(os.environ, JAX_PLATFORMS="cpu", XLA_FLAGS=host_devices_flags(2))
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    lines = [x for x in r.stdout.splitlines() if x.startswith("RESULT ")]
    assert r.returncode == 0 and lines, r.stdout[-2000:] + r.stderr[-3000:]
    out = json.loads(lines[-1][len("RESULT "):])
    assert out["devices"] == 2
    assert out["qpos_moved"] > 1e-3 and out["qpos_gap"] <= 1e-5 and out["rollout_gap"] <= 1e-6, out
    assert len(out["nacon"]) == 2 and min(out["nacon"]) > 0 and sum(out["nacon"]) == sum(out["ref_nacon"]), out
    assert out["contact_rows"] == [2 * 32, 2 * 32]  # 32 contacts per world (make_data's default for this scene)
    assert out["live_error"] and "contacts" in out["live_error"] and "make_data" in out["live_error"], out
    ppo = out["ppo"]
    assert len(set(ppo["devices"])) == 2 and ppo["worlds"] == 4, ppo  # each device steps its 4 of the 8 envs
    assert ppo["steps"][0] == 0 and ppo["steps"][-1] >= 2000 and ppo["finite"], ppo
