"""MuJoCo Warp's kernels compiled in parallel, before a Warp program first runs.

Warp compiles a module (one CUDA or CPU compile unit) the first time one of its kernels launches. Under
MJX-Warp that happens inside the first execution of a jitted program, one module after the other: the
Panda + table + cube scene launched 40 of them with box-box by MuJoCo Warp's convex collider (33-35 s on a
2-core CPU with Warp's kernel cache empty, 18 s with :func:`precompile` in 2 threads; on an H100 host, Reach's
first PPO update came 95.5 s after ``mjx-ctrl train`` started, 30.6 s with it); 39 with the default box-box.
:func:`record` finds the modules a scene's physics launches by running MuJoCo Warp's ``forward`` /
``step1`` / ``step2`` once on a one-world data with the model's options and constraint capacity, with
module loading recorded instead of done, so no kernel runs.
:func:`load` then loads them in a thread pool (Warp's compiler, NVRTC or LLVM, runs outside Python's
GIL): each is compiled, or read from Warp's kernel cache, and the program's launches find it loaded; a
module name's loads run in one thread, one after the other (:func:`_groups`).
:func:`precompile` is the two in one call; :func:`without_mathdx` has Warp build chosen modules without
libmathdx, a shorter first compile for slower steps (:data:`NO_MATHDX_MODULES`).

Call it before the program first runs and not while one runs: two threads loading the same module would
both compile it. ``mjx_ctrl.train`` does so for a Warp env, in a thread beside XLA's compiles.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import os
import threading
import time
import warnings
from typing import Any, NamedTuple, Optional, Sequence

import mujoco

__all__ = ["MAX_WORKERS", "NO_MATHDX_MODULES", "Loads", "Report", "cached", "functions_for", "load",
           "no_mathdx_prefixes", "precompile", "record", "without_mathdx"]


class Loads(NamedTuple):
    """The module loads a scene's Warp physics makes: ``(module, device, block_dim)`` each."""

    items: tuple
    device: str


class Report(NamedTuple):
    """What :func:`load` did: ``modules`` loaded in ``seconds`` by ``workers`` threads, of which ``compiled``
    found no binary in Warp's kernel cache (the rest were read from it, or loaded already)."""

    modules: int
    seconds: float
    workers: int
    compiled: int = 0


def functions_for(m) -> tuple:
    """The MuJoCo Warp functions ``mjx_ctrl``'s loop calls for the MJX-Warp model ``m``: ``forward`` (a
    reset, :func:`mjx_ctrl.mjwarp.prepare`) and the substep's ``step1`` / ``step2`` (``"split"``) or
    ``step`` (``"forward"``; :func:`mjx_ctrl.mjwarp.step_mode`)."""
    from mjx_ctrl import mjwarp

    return ("forward", "step1", "step2") if mjwarp._split(m) else ("forward", "step")


def _device(d) -> str:
    import jax

    leaf = next(x for x in jax.tree.leaves(d) if hasattr(x, "devices"))
    dev = next(iter(leaf.devices()))
    return "cpu" if dev.platform == "cpu" else f"cuda:{getattr(dev, 'local_hardware_id', 0) or 0}"


def record(mj: mujoco.MjModel, m, d, functions: Optional[Sequence[str]] = None) -> Loads:
    """The module loads of ``functions`` (default :func:`functions_for`) on MJX-Warp model ``m`` and data
    ``d`` (``mjx_ctrl.mjwarp.put_model`` / ``make_data`` of ``mj``): MuJoCo Warp's functions run on a
    one-world copy with ``m``'s Warp options and ``d``'s constraint rows per world (kernels are specialised
    on both), every ``Module.load`` of this thread recorded and skipped (a launch without a loaded module
    returns without running), ``wp.capture_while`` / ``capture_if`` bodies run once, and
    ``wp.get_suggested_block_size`` on a GPU records its module's load and answers 256 threads on every SM
    (the answer sizes launches, not kernels). Other threads load as usual meanwhile. RuntimeWarning and the
    loads found so far if MuJoCo Warp fails on the way."""
    import warp as wp
    from warp._src import context as wctx

    from mujoco.mjx.third_party import mujoco_warp as mjw

    functions = tuple(functions or functions_for(m))
    device = _device(d)
    me = threading.get_ident()
    found: dict = {}
    orig_load, orig_while, orig_if = wctx.Module.load, wp.capture_while, wp.capture_if
    orig_suggest = wp.get_suggested_block_size

    def load_(self, dev, block_dim=None, *args, **kwargs):
        if threading.get_ident() != me:
            return orig_load(self, dev, block_dim, *args, **kwargs)
        found.setdefault((id(self), str(dev), block_dim), (self, str(dev), block_dim))
        return None

    def while_(condition, while_body, stream=None, **kwargs):
        if threading.get_ident() != me:
            return orig_while(condition, while_body, stream=stream, **kwargs)
        while_body(**kwargs)

    def if_(condition, on_true=None, on_false=None, stream=None, **kwargs):
        if threading.get_ident() != me:
            return orig_if(condition, on_true=on_true, on_false=on_false, stream=stream, **kwargs)
        for branch in (on_true, on_false):
            if callable(branch):
                branch(**kwargs)

    def suggest_(kernel, device=None, *args, **kwargs):
        if threading.get_ident() != me:
            return orig_suggest(kernel, device, *args, **kwargs)
        dev = wctx.runtime.get_device(device)
        if not dev.is_cuda:
            return orig_suggest(kernel, device, *args, **kwargs)  # (1, 1), no module loaded
        kernel.module.load(dev)  # what Warp's occupancy query loads (recorded)
        return 256, max(1, int(getattr(dev, "sm_count", 1) or 1))

    scope = wp.ScopedDevice(device) if str(wp.get_device()) != device else contextlib.nullcontext()
    wctx.Module.load, wp.capture_while, wp.capture_if = load_, while_, if_
    wp.get_suggested_block_size = suggest_
    try:
        with scope:
            mw = mjw.put_model(mj)
            mw.opt.disableflags = int(m.opt.disableflags)  # m's (mjwarp.put_model's box_box: NATIVECCD)
            for k, v in _fields(m.opt._impl).items():  # the options MJX hands MuJoCo Warp (its shim does alike)
                if hasattr(mw.opt, k):
                    setattr(mw.opt, k, v)
            impl = d._impl
            njmax = int(impl.njmax)
            naconmax = min(int(impl.naconmax), 4 * max(1, njmax))  # one world's worth: sizes, not kernels
            dw = mjw.put_data(mj, mujoco.MjData(mj), nworld=1, njmax=njmax, naconmax=naconmax,
                              naccdmax=min(int(getattr(impl, "naccdmax", naconmax)), naconmax))
            for name in functions:
                getattr(mjw, name)(mw, dw)
    except Exception as e:  # a MuJoCo Warp this recording does not fit: the program compiles lazily, as before
        warnings.warn(f"mjx_ctrl.mjwarp_precompile: recording stopped ({type(e).__name__}: {e}); "
                      f"{len(found)} module(s) found", RuntimeWarning, stacklevel=2)
    finally:
        wctx.Module.load, wp.capture_while, wp.capture_if = orig_load, orig_while, orig_if
        wp.get_suggested_block_size = orig_suggest
    return Loads(tuple(found.values()), device)


# Most threads :func:`load` starts by default. PickCube's 44 module loads, Warp's cache empty, hosts of 16 cores:
# one load a thread (before :func:`_groups`), 4 threads 22.8 s and 16 threads 38.0 s on an H100 host (every
# compile slowed: 89 s summed against 367 s), 2/3/6/8 threads 33.0/30.9/28.2/27.8 s on an H200 host; grouped,
# 8 threads 20.1 s and 16 threads 19.3 s on another H100 host (157 s summed against 281 s).
MAX_WORKERS = 8


def _groups(items) -> list:
    """``items`` grouped by module name, in first-seen order: MuJoCo Warp's kernel builders can make two
    module objects of one name and content hash, and loading both at once compiled the same source twice
    over, each 35-47 s instead of 2-5 s one after the other (two H100 hosts and one H200 host)."""
    groups: dict = {}
    for it in items:
        groups.setdefault(it[0].name, []).append(it)
    return list(groups.values())


def load(loads: Loads, workers: Optional[int] = None) -> Report:
    """Load (compile, or read from Warp's kernel cache) every module of ``loads`` in ``workers`` threads
    (default: the CPU count, at most :data:`MAX_WORKERS`); the loads of one module name run one after the
    other in one thread (:func:`_groups`)."""
    from warp._src import context as wctx

    n = int(workers) if workers is not None else min(MAX_WORKERS, os.cpu_count() or 1)
    if n < 1:
        raise ValueError(f"workers: expected at least 1, got {workers}")

    def group(items):
        compiled = 0
        for it in items:
            compiled += not cached(*it)
            wctx.Module.load(*it)
        return compiled

    t = time.time()
    with concurrent.futures.ThreadPoolExecutor(n) as pool:
        compiled = sum(pool.map(group, _groups(loads.items)))
    return Report(len(loads.items), time.time() - t, n, compiled)


def cached(module, device, block_dim) -> bool:
    """Whether a recorded load (``module``, ``device``, ``block_dim``) is loaded already or finds its binary in
    Warp's kernel cache (``warp.config.kernel_cache_dir``), so that loading it compiles nothing."""
    import warp
    from warp._src import context as wctx

    dev = wctx.runtime.get_device(device)
    bd = block_dim if block_dim is not None else module.options["block_dim"]
    if (dev.context, bd) in module.execs:
        return True
    folder = os.path.join(warp.config.kernel_cache_dir, module.get_module_identifier(bd))
    return os.path.exists(os.path.join(folder, module._get_compile_output_name(dev, block_dim=bd)))


# MuJoCo Warp's modules whose tile matmuls and Cholesky factorisations Warp can build from its own cooperative
# code instead of libmathdx's (cuBLASDx / cuSolverDx), by the name prefixes of their modules: ``mass_matrix``,
# the tile Cholesky factor and solve of M (smooth's factor_m, solve_m, factor_solve_i); ``newton``, the Newton
# solver's Hessian. A first run's libmathdx builds are most of Warp's serial code generation (PickCube, 4,096
# worlds, an H200 host, Warp's and CUDA's caches empty: the kernels 17.3 s without the mass matrix's against
# 23.6 s, every env step 1.5 % slower; without the solver's 20.5 s and 6.7 % slower;
# benchmarks/results/warp_mathdx_h200_1225).
NO_MATHDX_MODULES = {"mass_matrix": ("_tile_cholesky_",),
                     "newton": ("_update_gradient_cholesky", "_update_gradient_JTDAJ")}


def no_mathdx_prefixes(groups: Sequence[str], field: str = "groups") -> tuple:
    """The module-name prefixes of ``groups`` (keys of :data:`NO_MATHDX_MODULES`, or one key); ValueError
    naming ``field`` for an unknown group."""
    groups = (groups,) if isinstance(groups, str) else tuple(groups)
    bad = [g for g in groups if g not in NO_MATHDX_MODULES]
    if bad:
        raise ValueError(f"{field}: unknown {bad}; expected some of {sorted(NO_MATHDX_MODULES)}")
    return tuple(p for g in groups for p in NO_MATHDX_MODULES[g])


def without_mathdx(loads: Loads, groups: Sequence[str]) -> int:
    """Have Warp build the modules of ``loads`` in ``groups`` (keys of :data:`NO_MATHDX_MODULES`) without
    libmathdx: their ``enable_mathdx_gemm`` / ``enable_mathdx_solver`` module options off, so they hash anew
    and are compiled (or read from Warp's cache) as such, in this process, by :func:`load` or a lazy launch
    (call it before either). Returns how many modules changed; ValueError naming ``groups`` for an unknown
    group."""
    prefixes = no_mathdx_prefixes(groups)
    changed = {}
    for mod, _, _ in loads.items:
        if prefixes and mod.name.startswith(prefixes):
            mod.options["enable_mathdx_gemm"] = mod.options["enable_mathdx_solver"] = False
            mod.mark_modified()  # hashed anew on its next load (a module loaded already keeps its code)
            changed[id(mod)] = mod
    return len(changed)


def precompile(mj: mujoco.MjModel, m, d, functions: Optional[Sequence[str]] = None,
               workers: Optional[int] = None, no_mathdx: Sequence[str] = ()) -> Report:
    """:func:`record` then :func:`load`: compile the kernels ``m`` / ``d``'s physics will launch, in parallel;
    the modules of the ``no_mathdx`` groups without libmathdx (:func:`without_mathdx`)."""
    no_mathdx_prefixes(no_mathdx, "no_mathdx")  # a bad group fails before the recording
    loads = record(mj, m, d, functions)
    without_mathdx(loads, no_mathdx)
    return load(loads, workers)


def _fields(x) -> dict[str, Any]:
    names = getattr(type(x), "__dataclass_fields__", None) or getattr(x, "__dict__", {})
    return {k: getattr(x, k) for k in names}
