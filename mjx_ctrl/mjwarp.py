"""MJX-Warp physics for the controlled loop (``mjx.put_model(mj, impl="warp")``).

MJX 3.17 hands only ``mjx.forward`` and ``mjx.step`` to MuJoCo Warp; the split stages :mod:`mjx_ctrl.sim`
uses on MJX-JAX (``fwd_position``, ``fwd_velocity``, ``fwd_actuation``, ...) are JAX-only. A controlled
substep on Warp is, by :func:`step_mode`::

    "split" (default)                                  "forward"
    controllers -> ctrl   (the controller code of impl="jax", unchanged)
    step2(d)          actuation, solve, integrate      step(d)      forward again with the new ctrl, integrate
    step1(d)          position, velocity, sensors      forward(d)   everything at qpos / qvel, solve included

on data prepared by :func:`prepare` (``mjx.forward``: a reset) or by the previous substep
(:func:`prepare_stepped`).
robosuite's order (the controllers read the state the step starts from) either way, with the same
trajectory; ``"split"`` (MuJoCo Warp's own ``step1`` / ``step2``, :mod:`mjx_ctrl.mjwarp_split`) runs the
smooth dynamics and the constraint solve once per substep, ``"forward"`` twice. :func:`mjx_ctrl.sim.physics`
picks these functions for a Warp model, so ``sim.init``, ``sim.policy_step`` and ``sim.rollout`` run on
either backend. (:mod:`mjx_ctrl.sharding` gives each device contact buffers of its own: make the data for
one device's worlds.)

Limits: gradients do not pass Warp's FFI (differentiate on ``impl="jax"``, :mod:`mjx_ctrl.differentiable`);
the mass matrix comes back in MuJoCo's compressed row format with a dense Jacobian model, which
:func:`mjx_ctrl.arm.read` expands (:func:`dense_mass_matrix`). Warp compiles its kernels on first use
(~35-60 s on a 2-core CPU, then cached by Warp on disk), one module after the other;
:mod:`mjx_ctrl.mjwarp_precompile` compiles them in parallel before a program first runs.
"""

from __future__ import annotations

import contextlib
import copy
import warnings
from typing import Optional

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from mjx_ctrl import mjwarp_split

__all__ = ["BOX_BOX", "GRAPH_MODES", "STEP_MODES", "all_worlds_field", "dense_mass_matrix", "installed", "is_warp",
           "key_name", "make_data", "prepare", "prepare_stepped", "finish", "put_model", "step_mode", "tree_where",
           "with_box_box"]


def installed() -> bool:
    """Whether ``warp-lang`` is importable (``pip install 'mjx_ctrl[warp]'``)."""
    import importlib.util

    return importlib.util.find_spec("warp") is not None


def _require() -> None:
    if not installed():
        raise ModuleNotFoundError("impl='warp' needs warp-lang: pip install 'mjx_ctrl[warp]'")


def is_warp(m) -> bool:
    """Whether ``m`` (an ``mjx.Model``) or data is of MJX's Warp implementation."""
    impl = getattr(m, "impl", None)
    return getattr(impl, "value", impl) == "warp"


GRAPH_MODES = ("none", "jax", "warp", "warp_staged", "warp_staged_ex")

# Box-box contacts on Warp: "primitive", MuJoCo Warp's port of MuJoCo C's mjc_BoxBox (what MuJoCo C, and so
# robosuite, runs for box-box pairs); "ccd", MuJoCo Warp's own default, its GJK / EPA convex collider.
BOX_BOX = ("primitive", "ccd")


def with_box_box(mj, box_box: str = "primitive"):
    """``mj`` (a ``mujoco.MjModel``), or a copy of it, set for ``box_box`` (one of :data:`BOX_BOX`).

    MuJoCo Warp resolves box-box pairs with its convex collider unless ``mjDSBL_NATIVECCD`` is set (the only
    use MuJoCo Warp makes of that flag); ``"primitive"`` sets it, ``"ccd"`` clears it. MuJoCo C runs
    ``mjc_BoxBox`` for box-box either way, so a copy set for ``"primitive"`` steps alike in MuJoCo C for a
    scene without mesh, cylinder or ellipsoid pairs (for those, the flag selects libccd in MuJoCo C).
    Measured at 20 states of PickCube's Warp scene (the cube between open and closing fingers, and tilted
    into the table; 2-core CPU, Warp's CPU device, float32): "primitive" gave MuJoCo C's contacts pair by pair
    (count; depths within 1.4e-7 m, mean positions within 2.6e-7 m), "ccd" another count for 9 pairs (2 of a
    face's 4 points) and depths 2.2e-5 m, mean positions 1.7e-4 m apart where the counts matched. "primitive"
    also leaves out MuJoCo Warp's convex-collider module: on an H100, PickCube's kernels compiled in 21.6 s
    instead of 45.5 s as a first run, and its env step took 5 % less (README, "Physics backends").
    """
    from mujoco.mjx.third_party.mujoco_warp._src.types import DisableBit

    _check_box_box(box_box)
    bit, flags = int(DisableBit.NATIVECCD), int(mj.opt.disableflags)
    want = flags | bit if box_box == "primitive" else flags & ~bit
    if want == flags:
        return mj
    out = copy.deepcopy(mj)
    out.opt.disableflags = want
    return out


def _check_box_box(box_box: str) -> None:
    if box_box not in BOX_BOX:
        raise ValueError(f"box_box: must be one of {BOX_BOX}, got {box_box!r}")


def put_model(mj, device=None, solver_warnings: bool = False, graph_mode: Optional[str] = None,
              box_box: str = "primitive") -> mjx.Model:
    """``mjx.put_model(mj, impl="warp")``, with a clear error where ``warp-lang`` is missing.

    ``box_box`` (one of :data:`BOX_BOX`): how Warp resolves box-box contacts (:func:`with_box_box`);
    pass the same to :func:`make_data`.

    MuJoCo Warp prints "solver/linesearch iterations limit reached" whenever a world's constraint solve
    uses all of ``opt.iterations`` / ``opt.ls_iterations``; MJX-JAX and MuJoCo C stop there silently, and
    the shipped models' 5 / 4 iterations are chosen to (robosuite's settings). Those two warnings are off
    unless ``solver_warnings``; capacity overflows (contacts, constraint rows) are always reported.

    ``graph_mode`` (CUDA only; one of ``GRAPH_MODES``, None: MJX's default, ``"warp"`` on a GPU): who
    captures the CUDA graph of each Warp call. ``"warp"`` replays a graph only for the buffer addresses it
    was captured with; ``"warp_staged"`` / ``"warp_staged_ex"`` copy through fixed staging buffers;
    ``"jax"`` leaves the capture to XLA. See README, "Physics backends", for what was measured.
    """
    _require()
    kw = {}
    if graph_mode is not None:
        if graph_mode not in GRAPH_MODES:
            raise ValueError(f"graph_mode: must be one of {GRAPH_MODES}, got {graph_mode!r}")
        import warp

        kw["graph_mode"] = getattr(warp.JaxCallableGraphMode, graph_mode.upper())
    m = mjx.put_model(with_box_box(mj, box_box), device=device, impl="warp", **kw)
    if not solver_warnings:
        from mujoco.mjx.third_party.mujoco_warp._src.types import OverflowType

        o = m.opt._impl
        keep = int(o.warn_overflow) & ~int(OverflowType.ITERATIONS | OverflowType.LS_ITERATIONS)
        m = m.replace(opt=m.opt.replace(_impl=o.replace(warn_overflow=keep)))
    return m


def make_data(mj, worlds: int, contacts_per_world: Optional[int] = None,
              constraints_per_world: Optional[int] = None, ccd_per_world: Optional[int] = None,
              box_box: str = "primitive") -> mjx.Data:
    """``mjx.make_data`` of the ``mujoco.MjModel`` ``mj`` on Warp, with room for ``worlds`` batched worlds.

    MuJoCo Warp allocates contacts for all worlds together (``naconmax``) and constraint rows per world
    (``njmax``). Defaults: 4 contacts per geom pair that may collide (contype / conaffinity, different
    bodies, explicit pairs; at least 4), and room for every joint limit and friction-loss row plus 4 rows
    per contact (pyramidal cone, condim 3) and 8 spare. Warp drops contacts past ``naconmax``: give larger
    capacities for contact-rich scenes. The data is one world: ``jax.vmap`` a ``replace`` over it.

    ``ccd_per_world`` (``naccdmax / worlds``): pairs resolved by Warp's convex collider (GJK / EPA, e.g.
    box-box with ``box_box="ccd"``) at once in one world; default: every such pair of the model (at least 1).
    Warp allocates EPA scratch for ``naccdmax`` pairs on every call (~2 KB each: 2 GB at MJX's default,
    ``naconmax``, for the Panda + cube at 32768 worlds with ``box_box="ccd"``; 0.5 GB with this default).
    ``box_box``: as given to :func:`put_model`.
    """
    _require()
    _check_box_box(box_box)  # it sizes naccdmax only: Warp's data does not read the model's disable flags
    pairs = _collision_pairs(mj)
    if contacts_per_world is None:
        contacts_per_world = max(4, 4 * len(pairs))
    if ccd_per_world is None:
        ccd_per_world = max(1, sum(_convex(mj, g1, g2, box_box) for g1, g2 in pairs))
    naconmax = int(worlds) * int(contacts_per_world)
    if constraints_per_world is None:
        nlim = int(np.sum(mj.jnt_limited)) + int(np.sum(mj.dof_frictionloss > 0))
        constraints_per_world = nlim + 4 * contacts_per_world + 8
    return mjx.make_data(mj, impl="warp", naconmax=naconmax, njmax=int(constraints_per_world),
                         naccdmax=min(naconmax, int(worlds) * int(ccd_per_world)))


def _collision_pairs(mj) -> list[tuple[int, int]]:
    """Geom pairs of different bodies whose contype/conaffinity allow contact, and the explicit pairs
    (an upper bound: excluded body pairs are kept)."""
    ct, ca, body = np.asarray(mj.geom_contype), np.asarray(mj.geom_conaffinity), np.asarray(mj.geom_bodyid)
    ok = ((ct[:, None] & ca[None, :]) | (ca[:, None] & ct[None, :])) != 0
    ok &= body[:, None] != body[None, :]
    i, j = np.nonzero(np.triu(ok, 1))
    return [(int(a), int(b)) for a, b in zip(i, j)] + [(int(a), int(b)) for a, b in zip(mj.pair_geom1,
                                                                                      mj.pair_geom2)]


def _convex(mj, g1: int, g2: int, box_box: str) -> bool:
    """Whether MuJoCo Warp resolves the geom pair with its convex collider (its collision table; box-box
    pairs by ``box_box``, :func:`with_box_box`)."""
    from mujoco.mjx.third_party.mujoco_warp._src import collision_driver as cd
    from mujoco.mjx.third_party.mujoco_warp._src.types import CollisionType, GeomType

    t = tuple(sorted((int(mj.geom_type[g1]), int(mj.geom_type[g2]))))
    key = (GeomType(t[0]), GeomType(t[1]))
    if key == (GeomType.BOX, GeomType.BOX) and box_box == "primitive":
        return False
    return cd.MJ_COLLISION_TABLE.get(key) == CollisionType.CONVEX


def key_name(key) -> str:
    """The field or dict-key name of one ``jax.tree_util`` path entry ("" for a sequence index)."""
    return str(getattr(key, "name", getattr(key, "key", "")))


def all_worlds_field(path) -> bool:
    """Whether the pytree leaf at ``path`` (a ``jax.tree_util`` key path) is one of MJX-Warp data's buffers
    shared by all worlds (contacts, ``nacon``, ...: MJX's ``DATA_NON_VMAP``), which carry no batch axis."""
    from mujoco.mjx.warp import types as warp_types

    return bool({key_name(k) for k in path} & warp_types.DATA_NON_VMAP)


def tree_where(done, new, old):
    """``jnp.where(done, new, old)`` per leaf of two batched pytrees (leading axis B, ``done`` (B,)) that may
    hold MJX-Warp data: its all-worlds buffers (:func:`all_worlds_field`) are taken from ``old``, as MJX's
    ``Data.where`` does inside ``vmap`` (Warp recomputes them on the next ``forward``); so are leaves without
    the batch axis (scalars, leading size other than B)."""
    done = jnp.asarray(done)

    def leaf(path, x, y):
        if all_worlds_field(path) or jnp.ndim(x) == 0 or jnp.shape(x)[0] != done.shape[0]:
            return y
        return jnp.where(done.reshape(done.shape + (1,) * (jnp.ndim(x) - done.ndim)) > 0, x, y)

    return jax.tree_util.tree_map_with_path(leaf, new, old)


def dense_mass_matrix(m: mjx.Model, M: jnp.ndarray) -> jnp.ndarray:
    """MuJoCo's compressed lower-triangular M (rows ``M_rownnz`` long at ``M_rowadr``, columns ``M_colind``)
    -> the dense symmetric (nv, nv) matrix; a dense M is returned as it is."""
    if M.ndim == 2:
        return M
    rownnz, colind = np.asarray(m.M_rownnz), np.asarray(m.M_colind)
    if M.shape[-1] != colind.shape[0]:
        raise ValueError(f"mass matrix: {M.shape[-1]} values, the model's sparsity has {colind.shape[0]}")
    i = np.repeat(np.arange(m.nv), rownnz)
    low = jnp.zeros((m.nv, m.nv), M.dtype).at[i, colind].set(M)
    return low + jnp.tril(low, -1).T


STEP_MODES = ("split", "forward")
_mode = ["split"]
_MJ_STAGE_ACC = 3  # mujoco.mjtStage.mjSTAGE_ACC


@contextlib.contextmanager
def step_mode(mode: str):
    """Within the block, trace Warp substeps as ``mode`` (one of ``STEP_MODES``; module doc): read when a
    function is traced, so jit a new function (or clear its cache) to switch. Default ``"split"``."""
    if mode not in STEP_MODES:
        raise ValueError(f"mode: must be one of {STEP_MODES}, got {mode!r}")
    old = _mode[0]
    _mode[0] = mode
    try:
        yield
    finally:
        _mode[0] = old


def _split(m: mjx.Model) -> bool:
    """Whether to trace the split step for ``m``: the mode says so, MJX's wrappers allow it, and the
    integrator is one ``step2`` runs (MuJoCo Warp's ``step2`` would run RK4 as Euler: RK4 takes forward)."""
    if _mode[0] != "split" or int(m.opt.integrator) == int(mjx.IntegratorType.RK4):
        return False
    if not mjwarp_split.available():
        warnings.warn("mjx_ctrl.mjwarp: this mujoco-mjx's Warp wrappers cannot be re-bound to step1/step2; "
                      "substeps run mjx.forward + mjx.step", RuntimeWarning, stacklevel=3)
        return False
    return True


def _acc_sensor_mask(m: mjx.Model) -> np.ndarray:
    """(nsensordata,) bool: the entries of acceleration-stage sensors (force, torque, touch, contact, ...)."""
    mask = np.zeros(int(m.nsensordata), bool)
    for adr, dim, stage in zip(np.asarray(m.sensor_adr), np.asarray(m.sensor_dim), np.asarray(m.sensor_needstage)):
        if int(stage) == _MJ_STAGE_ACC:
            mask[int(adr) : int(adr) + int(dim)] = True
    return mask


def prepare(m: mjx.Model, d: mjx.Data, sensors: bool = False) -> mjx.Data:
    """Everything the controllers read at ``d``'s qpos / qvel, for a state written from outside the loop (a
    reset, a replay): ``mjx.forward``, so every sensor, acceleration stage included, is of this state."""
    return mjx.forward(m, d)


def prepare_stepped(m: mjx.Model, d: mjx.Data, sensors: bool = False) -> mjx.Data:
    """:func:`prepare` for the state :func:`finish` just produced (inside the substep loop).

    ``"split"``: MuJoCo Warp's ``step1``; acceleration-stage sensors (force, torque, touch, contact, ...)
    keep the values ``step2`` computed before integrating, as after MuJoCo C's ``mj_step`` and on MJX-JAX
    (Warp's ``step1`` zeroes them): they lag the position sensors by one substep. ``"forward"``:
    ``mjx.forward``, acceleration sensors recomputed at the new state with the last ``ctrl``."""
    if not _split(m):
        return mjx.forward(m, d)
    out = mjwarp_split.step1(m, d)
    mask = _acc_sensor_mask(m)
    if mask.any():
        out = out.replace(sensordata=jnp.where(mask, d.sensordata, out.sensordata))
    return out


def finish(m: mjx.Model, d: mjx.Data, sensors: bool = False) -> mjx.Data:
    """The step from a prepared ``d`` with its ``ctrl`` to the next ``qpos`` / ``qvel`` (not prepared):
    MuJoCo Warp's ``step2`` (``"split"``) or ``mjx.step`` (``"forward"``)."""
    return mjwarp_split.step2(m, d) if _split(m) else mjx.step(m, d)
