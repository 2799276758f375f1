"""MuJoCo Warp's kernels compiled before a task's first step: wall time, per-module times, and the kernels' speed.

    WARP_CACHE_PATH=$(mktemp -d) python benchmarks/warp_precompile.py pick_cube --workers 8
    WARP_CACHE_PATH=$(mktemp -d) python benchmarks/warp_precompile.py reach --workers 16 --no-group

Builds the task's MJX-Warp env as ``mjx-ctrl train`` does (``--num-envs`` worlds, the task's own reset
states), records its module loads (``mjx_ctrl.mjwarp_precompile.record``) and loads them in ``--workers``
threads, each thread taking one job: a module name's loads in turn (``mjwarp_precompile``'s grouping, the
default) or, with ``--no-group``, one load. Point ``WARP_CACHE_PATH`` at an empty folder for a first run's
compile; run again on the same folder for the cached load. It prints

* ``env``: imports and the env's construction (s, from the interpreter's start); ``record`` (s), modules;
* ``load wall`` (s), the per-load times summed (s), how many loads found no binary in Warp's cache and
  compiled, and the six slowest loads (s, module name); the process's user and system CPU time, page
  faults and peak RSS over the loads, and the host's CPU time by state (``/proc/stat``: steal, iowait);
* ``first step``: the jitted reset and one env step, traced, compiled and run (s);
* ``step``: ``--reps`` times the mean of ``--steps`` env steps of every world, zero actions (ms, env steps/s);
  ``qpos after``: the mean (and mean magnitude) of every world's qpos after them, to compare variants.

``--box-box ccd`` resolves box-box contacts by MuJoCo Warp's convex collider (its module ``ccd_kernel``)
instead of the default primitive box-box (``mjx_ctrl.mjwarp.with_box_box``); ``--actions random`` times
steps under uniform random actions (arms and fingers moving) instead of zeros (the arm holding its reset
pose). ``--opt-level N`` sets ``warp.config.optimization_level`` (Warp's default: -O3 on CUDA, -O2 on CPUs);
``--no-pch`` turns off Warp's precompiled headers (``warp.config.use_precompiled_headers``); ``--first-alone``
loads the first job before the pool starts (tried to let NVRTC build its precompiled header once: no faster,
so ``mjwarp_precompile.load`` does not). ``cpu`` after the load wall: the process's CPU time over the loads
(s, all threads). ``--m-dense-max N`` sets MuJoCo Warp's ``M_BLOCK_DENSE_MAX`` before the model is built
(blocks of M above N dofs and above 6 are factored by its sparse LDL, not its tile Cholesky); ``--solver cg``
the CG constraint solver (both tried for a first run's compile and not kept:
``benchmarks/results/warp_mass_factor_h100_1225``). ``--no-mathdx WHERE`` has Warp build the tile
matmuls and Cholesky factorisations of MuJoCo Warp's kernels from its own cooperative code instead of
libmathdx's: ``all`` (``warp.config.enable_mathdx_gemm`` and ``enable_mathdx_solver`` off), ``gemm`` or
``solver`` (one of the two), ``mfactor`` or ``newton`` (both off, as module options, only in the modules of
the mass matrix's factor and solve, or of the Newton solver's Hessian: ``mjwarp_precompile.without_mathdx``;
tried for a first run's compile: ``benchmarks/results/warp_mathdx_h200_1225``). ``--phases`` times each
load's stages (Warp 1.18's internals, wrapped for the run), summed over loads with the slowest of each:
waiting for and holding Warp's process-wide codegen lock (``hash``, ``codegen``: generating the source,
serial across threads), ``lto`` (libmathdx code of tile kernels, built inside the codegen), ``nvrtc`` (the
CUDA compile, outside the lock), ``load_cuda``, and ``clang`` (a CPU device's compile).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import resource
import time

T0 = time.time()

# --no-mathdx mfactor / newton: mjx_ctrl.mjwarp_precompile.NO_MATHDX_MODULES's groups (the mass matrix's
# tile Cholesky factor and solve, the Newton solver's Hessian)
NO_MATHDX_GROUPS = {"mfactor": "mass_matrix", "newton": "newton"}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("task", choices=("reach", "pick_cube", "press"))
    p.add_argument("--workers", type=int, default=8)
    p.add_argument("--no-group", action="store_true", help="one job a load, not a module name's loads")
    p.add_argument("--num-envs", type=int, default=4096)
    p.add_argument("--opt-level", type=int, default=None)
    p.add_argument("--no-pch", action="store_true", help="Warp's precompiled headers off")
    p.add_argument("--first-alone", action="store_true", help="the first job alone before the pool")
    p.add_argument("--phases", action="store_true", help="time the stages of each load")
    p.add_argument("--m-dense-max", type=int, default=None,
                   help="MuJoCo Warp's largest M block factored by tile Cholesky (larger: sparse LDL)")
    p.add_argument("--solver", choices=("newton", "cg"), default=None, help="the constraint solver")
    p.add_argument("--no-mathdx", choices=("all", "gemm", "solver", *NO_MATHDX_GROUPS), default=None,
                   help="where tile matmuls and Cholesky come from Warp's own code, not libmathdx's")
    p.add_argument("--box-box", choices=("primitive", "ccd"), default=None,
                   help="box-box contacts (mjx_ctrl.mjwarp.BOX_BOX; default primitive)")
    p.add_argument("--actions", choices=("zero", "random"), default="zero",
                   help="the timed steps' actions: zeros, or uniform in [-1, 1] (a new draw every step)")
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--reps", type=int, default=2)
    a = p.parse_args()

    import jax
    import jax.numpy as jnp
    import warp as wp
    from warp._src import context as wctx

    from mjx_ctrl import mjwarp_precompile
    from mjx_ctrl.training import config as config_lib

    if a.opt_level is not None:
        wp.config.optimization_level = a.opt_level
    if a.no_pch:
        wp.config.use_precompiled_headers = False
    wp.config.quiet = True
    if a.no_mathdx in ("all", "gemm"):
        wp.config.enable_mathdx_gemm = False
    if a.no_mathdx in ("all", "solver"):
        wp.config.enable_mathdx_solver = False
    if a.m_dense_max is not None:
        from mujoco.mjx.third_party.mujoco_warp._src import types as mjw_types

        mjw_types.M_BLOCK_DENSE_MAX = a.m_dense_max
    if a.solver is not None:
        import mujoco
        from mujoco import mjx

        put, solver = mjx.put_model, getattr(mujoco.mjtSolver, f"mjSOL_{a.solver.upper()}")

        def put_model(mj, *args, **kwargs):
            mj.opt.solver = solver
            return put(mj, *args, **kwargs)

        mjx.put_model = put_model
    cfg = config_lib.build_config(a.task, num_envs=a.num_envs, impl="warp")
    if a.box_box is not None:
        cfg["env"]["box_box"] = a.box_box
    env = config_lib.make_env(cfg["task"], **cfg["env"])
    t1 = time.time()
    loads = mjwarp_precompile.record(env.mj_model, env.sys, env.warp_data)
    if a.no_mathdx in NO_MATHDX_GROUPS:
        mjwarp_precompile.without_mathdx(loads, NO_MATHDX_GROUPS[a.no_mathdx])
    t2 = time.time()
    print(f"env {t1 - T0:.1f} s  record {t2 - t1:.2f} s  modules {len(loads.items)}  device {loads.device}")

    phases = _time_phases() if a.phases else None
    times, compiled = [], []

    def job(items):
        for it in items:
            s = time.time()
            compiled.append(not mjwarp_precompile.cached(*it))
            wctx.Module.load(*it)
            times.append((time.time() - s, it[0].name))

    jobs = [[it] for it in loads.items] if a.no_group else mjwarp_precompile._groups(loads.items)
    r0, k0 = resource.getrusage(resource.RUSAGE_SELF), _host_cpu()
    if a.first_alone:
        job(jobs.pop(0))
        print(f"  first job alone {time.time() - t2:.1f} s")
    with concurrent.futures.ThreadPoolExecutor(a.workers) as pool:
        list(pool.map(job, jobs))
    t3 = time.time()
    r1, k1 = resource.getrusage(resource.RUSAGE_SELF), _host_cpu()
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    times.sort(reverse=True)
    top = ", ".join(f"{t:.1f} {n}" for t, n in times[:6])
    print(f"load wall {t3 - t2:.1f} s  cpu {cpu:.1f} s  summed {sum(t for t, _ in times):.1f} s  ({a.workers} threads, "
          f"{len(jobs)} jobs, {sum(compiled)} compiled)  slowest: {top}")
    print(f"  cpu: user {r1.ru_utime - r0.ru_utime:.1f} s, system {r1.ru_stime - r0.ru_stime:.1f} s; page faults "
          f"{r1.ru_minflt - r0.ru_minflt:,} minor, {r1.ru_majflt - r0.ru_majflt:,} major; "
          f"peak RSS {r1.ru_maxrss / 2**20:.1f} GiB")
    if k0 and k1:
        print("  host (all cores): " + ", ".join(f"{n} {b - a:.1f} s" for n, a, b in zip(_HOST_FIELDS, k0, k1)))
    if phases is not None:
        for phase in ("lock wait", "hash", "codegen", "snapshot", "lto", "nvrtc", "load_cuda", "clang"):
            got = sorted(((d, n) for ph, n, d in phases if ph == phase), reverse=True)
            top = ", ".join(f"{d:.1f} {n[-40:]}" for d, n in got[:4])
            print(f"  {phase:9s} {sum(d for d, _ in got):6.1f} s summed over {len(got):2d}  slowest: {top}")

    keys = jax.random.split(jax.random.PRNGKey(0), a.num_envs)
    reset, step = jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))
    state = reset(keys)
    act = jnp.zeros((a.num_envs, env.action_size))
    acts = [act] * a.steps
    if a.actions == "random":
        acts = list(jax.random.uniform(jax.random.PRNGKey(1), (a.steps, a.num_envs, env.action_size),
                                       minval=-1.0, maxval=1.0))
    state = step(state, act)
    jax.block_until_ready(state.obs)
    print(f"first step {time.time() - t3:.1f} s")
    for _ in range(a.reps):
        s = time.time()
        for act in acts:
            state = step(state, act)
        jax.block_until_ready(state.obs)
        dt = (time.time() - s) / a.steps
        print(f"  step {dt * 1e3:.2f} ms = {a.num_envs / dt:,.0f} env steps/s")
    q = jnp.asarray(state.pipeline_state.data.qpos, jnp.float64 if jax.config.jax_enable_x64 else jnp.float32)
    nacon = int(jnp.asarray(state.pipeline_state.data._impl.nacon).reshape(-1)[0])
    print(f"qpos after {1 + a.reps * a.steps} steps: mean {float(q.mean()):.6f}  "
          f"mean |.| {float(jnp.abs(q).mean()):.6f}  contacts {nacon} in {a.num_envs} worlds")
    print(f"total {time.time() - T0:.1f} s")


_HOST_FIELDS = ("user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal")


def _host_cpu() -> tuple:
    """The host's CPU time by state, all cores summed (s; /proc/stat), or () where there is none."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()[1:1 + len(_HOST_FIELDS)]
        return tuple(int(x) / os.sysconf("SC_CLK_TCK") for x in fields)
    except (OSError, ValueError):
        return ()


def _time_phases() -> list:
    """Wrap Warp's load stages (warp-lang 1.18 internals) to record ``(phase, module name, seconds)``."""
    import threading

    from warp._src import build as wbuild
    from warp._src import codegen as wcodegen
    from warp._src import context as wctx

    out, lock, local = [], wcodegen._codegen_lock, threading.local()
    Module = wctx.Module

    def locked(phase, inner):
        def run(self, *args, **kwargs):
            local.name = self.name  # the module a compile below it (lto, nvrtc) belongs to
            t0 = time.perf_counter()
            with lock:
                t1 = time.perf_counter()
                r = inner(self, *args, **kwargs)
                t2 = time.perf_counter()
            if t2 - t0 > 1e-3:
                out.append(("lock wait", self.name, t1 - t0))
                out.append((phase, self.name, t2 - t1))
            return r
        return run

    for attr, phase in (("get_module_hash", "hash"), ("_run_codegen", "codegen"),
                        ("_snapshot_deterministic_metadata", "snapshot")):
        fn = getattr(Module, attr)
        setattr(Module, attr, locked(phase, getattr(fn, "__wrapped__", fn)))

    def timed(phase, inner):
        def run(*args, **kwargs):
            t0 = time.perf_counter()
            r = inner(*args, **kwargs)
            out.append((phase, getattr(local, "name", "?"), time.perf_counter() - t0))
            return r
        return run

    wbuild.build_cuda = timed("nvrtc", wbuild.build_cuda)
    wbuild.load_cuda = timed("load_cuda", wbuild.load_cuda)
    wbuild.build_cpu = timed("clang", wbuild.build_cpu)
    wbuild._build_lto_base = timed("lto", wbuild._build_lto_base)
    return out


if __name__ == "__main__":
    main()
