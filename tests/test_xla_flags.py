"""The XLA:CPU flags ``import mjx_ctrl`` sets (mjx_ctrl/_xla_cpu.py), checked in fresh interpreters."""

import os
import subprocess
import sys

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


def test_import_adds_the_flags_for_this_jaxlib():
    want = _xla_cpu.flags_to_add()
    assert _xla_cpu.EIGEN_FLAG in want  # every supported jaxlib (0.6-0.11) gets it
    assert _flags_after_import() == want


def test_user_flags_win_and_opt_out_is_respected():
    mine = "--xla_cpu_multi_thread_eigen=true"
    got = _flags_after_import(XLA_FLAGS=mine)
    assert mine in got and _xla_cpu.EIGEN_FLAG not in got
    assert _flags_after_import(XLA_FLAGS="--xla_cpu_enable_fast_math=false", MJX_CTRL_KEEP_XLA_FLAGS="1") == [
        "--xla_cpu_enable_fast_math=false"]


@pytest.mark.parametrize("version, expect", [((0, 6), ["eigen"]), ((0, 10), ["eigen", "fusion"]),
                                             ((0, 11), ["eigen"]), ((0, 12), []), ((0, 5), [])])
def test_flag_choice_per_jaxlib_version(monkeypatch, version, expect):
    monkeypatch.setattr(_xla_cpu, "_version", lambda pkg: version)
    names = {"eigen": _xla_cpu.EIGEN_FLAG, "fusion": _xla_cpu.FLAG}
    assert _xla_cpu.flags_to_add() == [names[e] for e in expect]
