"""The XLA:CPU flags ``import mjx_ctrl`` sets (mjx_ctrl/_xla_cpu.py), checked in fresh interpreters."""

import os
import subprocess
import sys

import numpy as np
import pytest

from mjx_ctrl import _xla_cpu

_PROBE = "import os, mjx_ctrl, jax; jax.devices(); print('FLAGS=' + os.environ.get('XLA_FLAGS', ''))"


def _flags_after_import(**env):
    e = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "MJX_CTRL_KEEP_XLA_FLAGS")}
    e.update(env, JAX_PLATFORMS="cpu")
    out = subprocess.run([sys.executable, "-c", _PROBE], env=e, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("FLAGS=")][-1]
    return line[len("FLAGS="):].split()


def test_import_adds_the_flags_for_this_jaxlib(monkeypatch):
    monkeypatch.setenv("JAX_PLATFORMS", "cpu")  # as in the probe
    want = _xla_cpu.flags_to_add()
    assert _xla_cpu.EIGEN_FLAG in want  # every supported jaxlib (0.6-0.12) gets it
    assert _xla_cpu.GATHER_FLAG in want  # a CPU-only process
    assert _flags_after_import() == want


def test_user_flags_win_and_opt_out_is_respected():
    mine = "--xla_cpu_multi_thread_eigen=true"
    got = _flags_after_import(XLA_FLAGS=mine)
    assert mine in got and _xla_cpu.EIGEN_FLAG not in got
    assert _flags_after_import(XLA_FLAGS="--xla_cpu_enable_fast_math=false", MJX_CTRL_KEEP_XLA_FLAGS="1") == [
        "--xla_cpu_enable_fast_math=false"]


@pytest.mark.parametrize("version, expect", [((0, 6), ["eigen"]), ((0, 10), ["eigen", "fusion"]),
                                             ((0, 11), ["eigen"]), ((0, 12), ["eigen"]), ((0, 13), []),
                                             ((0, 5), [])])
@pytest.mark.parametrize("cpu_only", [True, False])
def test_flag_choice_per_jaxlib_version(monkeypatch, version, expect, cpu_only):
    monkeypatch.setattr(_xla_cpu, "_version", lambda pkg: version)
    monkeypatch.setattr(_xla_cpu, "cpu_only", lambda: cpu_only)
    names = {"eigen": _xla_cpu.EIGEN_FLAG, "fusion": _xla_cpu.FLAG, "gather": _xla_cpu.GATHER_FLAG}
    if cpu_only and version >= (0, 6):
        expect = expect + ["gather"]
    assert _xla_cpu.flags_to_add() == [names[e] for e in expect]


@pytest.mark.parametrize("platforms, plugin, expect", [("cpu", True, True), ("cuda", False, False),
                                                       ("", False, True), ("", True, False),
                                                       ("cuda,cpu", False, False)])
def test_gather_flag_only_where_jax_runs_on_cpu_alone(monkeypatch, platforms, plugin, expect):
    monkeypatch.setenv("JAX_PLATFORMS", platforms)
    monkeypatch.setattr(_xla_cpu, "gpu_plugin_installed", lambda: plugin)
    assert _xla_cpu.cpu_only() is expect


_KINEMATICS = """
import sys, numpy as np, mjx_ctrl, jax, jax.numpy as jnp
from mujoco import mjx
from mjx_ctrl import models
mj = models.panda(); m = mjx.put_model(mj); d = mjx.make_data(m)
q = jnp.asarray(np.random.default_rng(0).normal(0, 0.3, (8, mj.nq)), d.qpos.dtype) + d.qpos
f = jax.jit(jax.vmap(lambda q: mjx.fwd_position(m, d.replace(qpos=q))))
txt = f.lower(q).compile().as_text()
out = f(q)
np.savez(sys.argv[1], xpos=out.xpos, site_xmat=out.site_xmat, whiles=txt.count(" while("),
         gathers=txt.count(" gather("))
"""


def test_gather_flag_keeps_mjx_results_and_its_gathers(tmp_path):
    # The same vmapped MJX position pass compiled with and without the flag, each in a fresh interpreter:
    # equal results; with the flag MJX's single-slice gathers stay gathers (the expander would have made
    # each a one-trip while loop for simplify-while-loops to inline), and no loop is left in the program.
    res = {}
    for name, flags in (("with", _xla_cpu.GATHER_FLAG), ("without", "")):
        e = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
        e.update(XLA_FLAGS=flags, MJX_CTRL_KEEP_XLA_FLAGS="1", JAX_PLATFORMS="cpu")
        out = subprocess.run([sys.executable, "-c", _KINEMATICS, str(tmp_path / name)], env=e,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        res[name] = dict(np.load(tmp_path / f"{name}.npz"))
    for k in ("xpos", "site_xmat"):
        np.testing.assert_allclose(res["with"][k], res["without"][k], atol=1e-6)
    assert int(res["with"]["whiles"]) == 0
    assert int(res["with"]["gathers"]) > int(res["without"]["gathers"])


def test_disable_passes_merges_into_one_entry():
    f = _xla_cpu.disable_passes
    assert f("", "simplify-while-loops") == "--xla_disable_hlo_passes=simplify-while-loops"
    assert f("--a=1 --xla_disable_hlo_passes=gather_expander --b=2", "simplify-while-loops", "gather_expander") == (
        "--a=1 --xla_disable_hlo_passes=gather_expander,simplify-while-loops --b=2")
    assert f("--xla_disable_hlo_passes=", "x") == "--xla_disable_hlo_passes=x"


def test_cli_fast_compile_disables_simplify_while_loops(monkeypatch):
    from mjx_ctrl import cli

    monkeypatch.setenv("XLA_FLAGS", _xla_cpu.GATHER_FLAG)
    cli._fast_compile()
    flags = os.environ["XLA_FLAGS"].split()
    assert "--xla_disable_hlo_passes=gather_expander,simplify-while-loops" in flags
    assert "--xla_llvm_disable_expensive_passes=true" in flags and len(flags) == 2


@pytest.mark.parametrize("flags, triton, expect", [
    ("", False, "--xla_gpu_enable_triton_gemm=false"),
    ("--a=1", False, "--a=1 --xla_gpu_enable_triton_gemm=false"),
    ("--xla_gpu_enable_triton_gemm=true", False, "--xla_gpu_enable_triton_gemm=true"),  # the user's choice
    ("--a=1", True, "--a=1"),  # --triton-gemm
])
def test_cli_gpu_matmuls_on_cublas_unless_asked(monkeypatch, capsys, flags, triton, expect):
    import argparse

    from mjx_ctrl import cli

    monkeypatch.setenv("XLA_FLAGS", flags)
    cli._gpu_compile(argparse.Namespace(triton_gemm=triton))
    assert os.environ["XLA_FLAGS"] == expect
    for cmd in ("train", "evaluate"):  # both commands have the option (evaluate reuses train's cached programs)
        with pytest.raises(SystemExit):
            cli.main([cmd, "--help"])
        assert "--triton-gemm" in capsys.readouterr().out


@pytest.mark.parametrize("backends, warns", [({"cpu"}, True), ({"cpu", "cuda"}, False)])
def test_late_import_warns_only_where_jax_runs_on_the_cpu(monkeypatch, backends, warns):
    import warnings

    from jax._src import xla_bridge

    monkeypatch.setenv("JAX_PLATFORMS", "cpu")
    monkeypatch.setenv("XLA_FLAGS", "")
    monkeypatch.delenv("MJX_CTRL_KEEP_XLA_FLAGS", raising=False)
    monkeypatch.setattr(xla_bridge, "_backends", {b: object() for b in backends})
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        _xla_cpu.configure()
    assert any("initialised before mjx_ctrl" in str(w.message) for w in seen) == warns, seen
    assert os.environ["XLA_FLAGS"] == ""  # too late to take effect: not set
