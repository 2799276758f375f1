"""A wiping stroke with OSC_HYBRID: B Pandas press the table with 10 N and slide 10 cm while holding it.

Scene (:func:`mjx_ctrl.models.wiping_scene`): ``models.panda_cube`` without the cube, the arm carrying a compliant wiping
pad: a 1 cm ball on a sprung slide along the gripper axis (0.1 kg, 10 kN/m, critically damped; 10 N
compresses it 1 mm), fixed to the hand 12 mm beyond the grip site, so the fingertips stay ~11 mm clear
of the table while pressing. The only contact is pad-table (friction 1, pyramidal cone, MJX's Newton
solve with at most 5 iterations); 500 Hz physics, 20 Hz policy. ``--tool fingers`` presses the fingertips instead (the
finger-table box-box pairs of ``panda_cube``), which chatters while sliding (below).

Why the pad. Pressed by a light force, a heavy contact chatters while it slides in MuJoCo's soft contact
model (MuJoCo C as well as MJX, pyramidal or elliptic cone, any timestep): the sliding speed enters the
contact's velocity term (pyramid edge rows see ``v_n - mu v_t``), the contact kicks the body off the
surface with ~30 N and it falls back ~12 ms later. The kick scales with the contact's apparent mass, and
robosuite's Panda weighs ~24 kg along z at the gripper (12 kg of it the joints' armature), which 10 N
cannot hold down; a 25 kg slider pushed at 25 mm/s with 10 N does the same without any arm or
controller. The sprung pad puts 0.1 kg at the contact and passes the force to the arm through its
spring, as a real compliant wiping pad or a tool with a compliant wrist does.

Controller: ``OSC_HYBRID`` in the table-top frame (site ``table_top``, z up), absolute pose targets,
closed-loop PI force control of the table-normal force on the contact wrench (``force_source="contact"``),
every other axis in motion control. Per arm (each from its own perturbed start, uniform ±``--noise`` rad
on the joints, and its own stroke start, uniform ±``--spread`` m in x and y):

    0.0 - 1.0 s  move (motion control on all axes) 1 cm above the stroke start, gripper pointing down
    1.0 - 2.0 s  z in force control: push with 10 N (the target ramps up over 0.25 s)
    2.0 - 6.0 s  slide 10 cm along the table's y axis at 2.5 cm/s, still pressing 10 N
    6.0 - 7.0 s  hold at the end of the stroke

Measured (printed, ``--json``): the normal force (the contact force of the table on the end-effector,
summed, ground truth from the solver; an instantaneous value, sampled at the end of every 50 ms policy
step, not averaged) against 10 N and the lateral (x, y) error of the grip site against the stroke
reference, over the sliding and holding phases after 0.25 s of settling (t >= 2.25 s): mean, 95th
percentile and maximum over arms and time, plus the fraction of arm-steps within ±0.5 N and 5 mm.
Plot (``--plot``): force and position over time (median and 5-95 % band over arms). B = 1024, float32:
force error mean 0.079 N, p95 0.20 N, max 0.59 N (99.997 % within ±0.5 N); lateral error mean 0.89 mm,
max 1.36 mm (README, "Force control").

    python examples/wiping.py                 # 1024 arms (float32); --batch 16 for a quick look
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

import mjx_ctrl  # before mujoco.mjx: keeps MJX's optional-backend import notices quiet
from mjx_ctrl import models, rotations, sim, wrench
from mujoco import mjx

DT_POLICY = 0.05  # s (20 Hz); 25 substeps of 2 ms
T_PRESS, T_SLIDE, T_HOLD, T_END = 1.0, 2.0, 6.0, 7.0
FORCE = 10.0  # N, normal force on the table
STROKE = 0.10  # m along the table's y axis
HOVER = 0.01  # m above contact before pressing
SETTLE = 0.25  # s of the slide excluded from the statistics
TIPS = {"pad": models.WIPE_PAD_TIP, "fingers": 0.0095}  # m: grip site above the table at first touch
START = np.array([-0.12, -0.05])  # stroke start (x, y) in the table frame (m)

CONTROLLER = dict(
    input_type="absolute", task_frame="site:table_top", impedance_mode="fixed",
    kp=(1500.0, 1500.0, 1500.0, 300.0, 300.0, 300.0), kp_limits=(0, 2000), damping_ratio=1.0,
    force_control="closed_loop", force_kp=(0, 0, 0.5, 0, 0, 0), force_ki=(0, 0, 20.0, 0, 0, 0),
    force_kd=(0, 0, 20.0, 0, 0, 0), force_source="contact",
    force_integral_limit=(10.0, 10.0, 0.25, 1.0, 1.0, 1.0),  # N·s: bounds the windup while approaching (5 N)
)


def down_axis_angle() -> np.ndarray:
    """Axis-angle (3,) of the gripper pointing straight down (EE z = -table z, EE x = table y)."""
    r = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, r.reshape(-1))
    return np.asarray(rotations.quat_to_axis_angle(jnp.asarray(q)))


def build(force_source: str = "contact", cone: str = "pyramidal", friction=None, iterations=None, tool="pad"):
    if tool not in TIPS:
        raise ValueError(f"tool: expected one of {list(TIPS)}, got {tool!r}")
    mj = models.wiping_scene() if tool == "pad" else models.panda_cube(cube_pos=(0.25, 0.3, 0.82))
    if cone == "elliptic":
        mj.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    if iterations is not None:
        mj.opt.iterations = iterations
    if friction is not None:  # tool-table sliding friction
        for name in (("pad_table",) if tool == "pad" else ("finger1_table", "finger2_table")):
            mj.pair(name).friction[:2] = friction
    arm, grip = models.panda_arms(mj)
    ctrl = mjx_ctrl.make("OSC_HYBRID", arm, model=mj, **dict(CONTROLLER, force_source=force_source))
    stack = sim.Stack.of(ctrl, mjx_ctrl.make("GRIP", grip))
    truth = wrench.WrenchSource.from_model(mj, "contact")
    sensor = wrench.WrenchSource.from_model(mj, "sensor")
    return mj, arm, ctrl, stack, truth, sensor


def reference(t, start, p_init, tip=TIPS["pad"]):
    """Pose target (table frame) and normal-force target at time t (s) for a stroke start (2,) and the arm's
    initial grip-site position ``p_init`` (3,) (table frame): a smooth move to the hover point (``tip`` m:
    the grip-site height at first touch, + ``HOVER``) over 0.8 s, then the stroke."""
    y = start[1] + STROKE * jnp.clip((t - T_SLIDE) / (T_HOLD - T_SLIDE), 0.0, 1.0)
    hover = jnp.stack([start[0], start[1], tip + HOVER])
    u = jnp.clip(t / 0.8, 0.0, 1.0)
    approach = p_init + (hover - p_init) * u * u * (3.0 - 2.0 * u)  # smoothstep
    pos = jnp.where(t < T_PRESS, approach, jnp.stack([start[0], y, jnp.asarray(tip, y.dtype)]))
    force = FORCE * jnp.clip((t - T_PRESS) / 0.25, 0.0, 1.0)
    return pos, force


def run(batch: int, noise: float = 0.05, spread: float = 0.03, seed: int = 0, force_source: str = "contact",
        t_end: float = T_END, gains=None, cone: str = "pyramidal", friction=None, iterations=None, tool: str = "pad"):
    """Runs the stroke; ``gains``: optional per-arm overrides of the controller state (``kp``, ``force_kp``,
    ``force_ki``, ``force_kd``: (batch, 6) arrays) for gain studies. Returns ``(results, trace)``."""
    mj, arm, ctrl, stack, truth, sensor = build(force_source, cone, friction, iterations, tool)
    tip = TIPS[tool]
    m = mjx.put_model(mj)
    qi = np.asarray(arm.qpos_idx)
    rng = np.random.default_rng(seed)
    qpos = np.tile(np.asarray(mj.key_qpos[0]), (batch, 1))
    qpos[:, qi] += rng.uniform(-noise, noise, (batch, 7))
    starts = START + rng.uniform(-spread, spread, (batch, 2))
    aa = jnp.asarray(down_axis_angle())
    d0 = mjx.make_data(m).replace(ctrl=jnp.asarray(mj.key_ctrl[0]))
    grip_action = jnp.asarray([-1.0])  # fingers open (robosuite GRIP: -1 open)
    steps = int(round(t_end / DT_POLICY))
    substeps = int(round(DT_POLICY / mj.opt.timestep))

    gains = {} if gains is None else {k: jnp.asarray(v, d0.qpos.dtype) for k, v in gains.items()}

    def init(q, g):
        d, states = sim.init(m, d0.replace(qpos=q), stack)
        if g:
            states = (ctrl.init(m, d, **g),) + states[1:]
        return d, states

    def step(d, states, t, start, p_init):
        pos, f = reference(t + DT_POLICY, start, p_init, tip)
        sel = jnp.where(t >= T_PRESS, 1.0, 0.0)
        s_arm = ctrl.set_force_axes(states[0], jnp.zeros(6).at[2].set(sel))
        action = jnp.concatenate([pos, aa, jnp.zeros(6).at[2].set(-f), grip_action]).astype(d.qpos.dtype)
        d, states = sim.policy_step(m, d, stack, (s_arm,) + states[1:], action, substeps, sensors=True)
        x = ctrl.current_pose(states[0], ctrl.control_point(m, d))[0]
        fn = wrench.contact_wrench(truth, m, d, d.site_xpos[arm.site_id])[2]  # table on the tool, world z
        fs = -wrench.ee_wrench(sensor, m, d, d.site_xpos[arm.site_id])[2]  # the same from the wrist sensor
        return d, states, (x, jnp.stack([fn, fs]), pos)

    init_b = jax.jit(jax.vmap(init))
    step_b = jax.jit(jax.vmap(step, in_axes=(0, 0, None, 0, 0)))
    t0 = time.time()
    d, states = init_b(jnp.asarray(qpos, d0.qpos.dtype), gains)
    p_init = states[0].goal_pos  # the initial grip-site position, table frame (init's goal)
    xs, fs, refs, times = [], [], [], []
    t_compile = None
    for k in range(steps):
        t = k * DT_POLICY
        d, states, (x, fn, pos) = step_b(d, states, jnp.asarray(t, d.qpos.dtype), jnp.asarray(starts, d.qpos.dtype),
                                         p_init)
        if k == 0:
            jax.block_until_ready(x)
            t_compile = time.time() - t0
        xs.append(np.asarray(x)), fs.append(np.asarray(fn)), refs.append(np.asarray(pos))
        times.append(t + DT_POLICY)
    wall = time.time() - t0
    x, f2, ref, times = np.stack(xs, 1), np.stack(fs, 1), np.stack(refs, 1), np.asarray(times)
    fn, f_sensor = f2[..., 0], f2[..., 1]
    steady = times >= T_SLIDE + SETTLE
    f_err = np.abs(fn[:, steady] - FORCE)
    lat = np.linalg.norm(x[:, steady, :2] - ref[:, steady, :2], axis=-1)
    out = {
        "batch": batch, "dtype": str(d.qpos.dtype), "jax": jax.__version__, "tool": tool, "force_source": force_source,
        "noise_rad": noise, "spread_m": spread, "sim_s": t_end,
        "force_err_mean_N": float(f_err.mean()), "force_err_p95_N": float(np.percentile(f_err, 95)),
        "force_err_max_N": float(f_err.max()), "force_within_0.5N": float(np.mean(f_err <= 0.5)),
        "lateral_err_mean_mm": float(1e3 * lat.mean()), "lateral_err_p95_mm": float(1e3 * np.percentile(lat, 95)),
        "lateral_err_max_mm": float(1e3 * lat.max()), "lateral_within_5mm": float(np.mean(lat <= 0.005)),
        "finite": bool(np.all(np.isfinite(x)) and np.all(np.isfinite(fn))),
        "wall_s": wall, "first_step_incl_compile_s": t_compile,
    }
    return out, {"t": times, "x": x, "force": fn, "force_sensor": f_sensor, "ref": ref}


def plot(trace, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = trace["t"]
    fig, ax = plt.subplots(3, 1, figsize=(7, 7), sharex=True)

    def band(a, y, label, color):
        lo, med, hi = np.percentile(y, [5, 50, 95], axis=0)
        a.fill_between(t, lo, hi, color=color, alpha=0.3, lw=0)
        a.plot(t, med, color=color, label=label)

    band(ax[0], trace["force"], "normal force (median, 5-95 %)", "C0")
    ax[0].axhline(FORCE, color="k", lw=0.8, ls="--", label="target")
    ax[0].set_ylabel("N")
    ax[0].set_ylim(-1, 2.5 * FORCE)
    ax[0].legend(loc="lower right")
    band(ax[1], trace["x"][:, :, 1] - trace["ref"][:, :, 1] + trace["ref"][:1, :, 1], "y (median, 5-95 %)", "C1")
    ax[1].plot(t, trace["ref"][0, :, 1], "k--", lw=0.8, label="y reference (arm 0)")
    ax[1].set_ylabel("m (table frame)")
    ax[1].legend(loc="lower right")
    lat = np.linalg.norm(trace["x"][:, :, :2] - trace["ref"][:, :, :2], axis=-1) * 1e3
    band(ax[2], lat, "lateral error |xy - ref| (median, 5-95 %)", "C2")
    ax[2].axhline(5.0, color="k", lw=0.8, ls="--", label="5 mm")
    ax[2].set_ylim(0, 20)
    ax[2].set_ylabel("mm")
    ax[2].set_xlabel("time (s)")
    ax[2].legend(loc="upper right")
    for a in ax:
        for tt in (T_PRESS, T_SLIDE, T_HOLD):
            a.axvline(tt, color="0.7", lw=0.6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batch", type=int, default=1024)
    p.add_argument("--noise", type=float, default=0.05, help="joint noise at reset (rad)")
    p.add_argument("--spread", type=float, default=0.03, help="stroke start spread in x and y (m)")
    p.add_argument("--force-source", default="contact", choices=wrench.SOURCES)
    p.add_argument("--time", type=float, default=T_END, help="simulated seconds")
    p.add_argument("--tool", default="pad", choices=list(TIPS), help="pad: the sprung wiping pad; fingers: the fingertips")
    p.add_argument("--float64", action="store_true")
    p.add_argument("--plot", default="wiping.png")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    if a.float64:
        jax.config.update("jax_enable_x64", True)
    out, trace = run(a.batch, a.noise, a.spread, force_source=a.force_source, t_end=a.time, tool=a.tool)
    for k, v in out.items():
        print(f"{k:28s} {v}")
    med = np.median(trace["force"], 0)
    print("median normal force (N) every 0.25 s:", np.round(med[4::5], 2).tolist())
    if a.plot:
        plot(trace, a.plot)
        print("plot", a.plot)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return out


if __name__ == "__main__":
    main()
