"""MuJoCo Warp's split step (``step1`` / ``step2``) as JAX functions over MJX-Warp data.

MJX 3.17 exposes MuJoCo Warp only through ``mjx.forward`` and ``mjx.step``. Each is a generated FFI wrapper
(``mujoco.mjx.warp.forward``): a Warp "shim" that marshals every Model and Data field into MuJoCo Warp's
structures and calls ``mjwarp.forward`` / ``mjwarp.step``, a JAX function that declares the Data fields it
may write (every one of them in-out, so a field the call does not touch comes back as it went in) and a
``custom_vmap`` rule. MuJoCo Warp itself has robosuite's split step: ``step1`` (position and velocity
stages with their sensors: a subset of what ``forward`` writes) and ``step2`` (actuation, acceleration,
constraint solve, acceleration sensors, integration: a subset of what ``step`` writes).

This module builds the two JAX functions by re-binding MJX's own wrappers of ``forward`` / ``step`` to call
``step1`` / ``step2`` instead: the same field lists, marshalling and batching rule, no copied code. A
controlled substep is then ``step1 -> controllers -> step2`` with the smooth dynamics and the constraint
solve once, instead of ``forward -> controllers -> step`` (both twice). The trajectories are the same
(tests/test_mjwarp.py).

Two differences to ``mjx.forward`` that callers see (:func:`mjx_ctrl.mjwarp.prepare_stepped` handles the first):
MuJoCo Warp's ``step1`` zeroes all of ``sensordata`` before its position sensors (MuJoCo C and MJX-JAX
keep the acceleration-stage values), and it computes no ``qacc`` / ``actuator_force`` for the new state.

The re-binding depends on the generated module's private names (``_forward_shim``, ``_forward_jax_impl``,
``_step_shim``, ``_step_jax_impl``, its ``mjwarp`` global); :func:`available` says whether this MJX has
them (checked for mujoco-mjx 3.17).
"""

from __future__ import annotations

import functools
import types

__all__ = ["available", "step1", "step2"]

_NAMES = ("_forward_shim", "_forward_jax_impl", "_step_shim", "_step_jax_impl")


def available() -> bool:
    """Whether this MJX's Warp wrappers have the structure the re-binding needs (warp-lang installed)."""
    try:
        from mujoco.mjx.warp import forward as wf
    except ImportError:
        return False
    return all(callable(getattr(wf, n, None)) for n in _NAMES) and hasattr(wf, "mjwarp") and all(
        hasattr(getattr(wf, n), "__wrapped__") for n in ("_forward_shim", "_step_shim"))


class _Redirect:
    """Stands in for the ``mjwarp`` module inside a re-bound wrapper: one attribute replaced."""

    def __init__(self, module, **replace):
        self._module, self._replace = module, replace

    def __getattr__(self, name):
        return self._replace[name] if name in self._replace else getattr(self._module, name)


@functools.lru_cache(maxsize=None)
def _rebind(shim: str, impl: str, call: str, target: str):
    """MJX's wrapper pair (``shim``, ``impl``) with its ``mjwarp.<call>`` replaced by ``mjwarp.<target>``,
    as a ``(m, d) -> d`` function with MJX's marshalling and batching rule."""
    import jax
    from mujoco.mjx.warp import ffi
    from mujoco.mjx.warp import forward as wf

    if not available():
        raise RuntimeError("this mujoco-mjx's Warp wrappers differ from 3.17's: use mjx.forward / mjx.step")
    module = wf.mjwarp
    scope = dict(vars(wf), mjwarp=_Redirect(module, **{call: getattr(module, target)}))
    raw = getattr(wf, shim).__wrapped__
    new_shim = types.FunctionType(raw.__code__, scope, f"{raw.__name__}_{target}")
    new_shim.__annotations__ = dict(raw.__annotations__)  # Warp derives the FFI signature from them
    scope[shim] = ffi.format_args_for_warp(new_shim)
    src = getattr(wf, impl)
    new_impl = types.FunctionType(src.__code__, scope, f"{src.__name__}_{target}")
    scope[impl] = new_impl

    @jax.custom_batching.custom_vmap
    @ffi.marshal_jax_warp_callable
    def fn(m, d):
        return new_impl(m, d)

    @fn.def_vmap
    @ffi.marshal_custom_vmap
    def _fn_vmap(axis_size, is_batched, m, d):
        return fn(m, d), is_batched[1]

    return fn


def step1(m, d):
    """MuJoCo Warp's ``step1`` on MJX-Warp data: position and velocity stages and their sensors
    (``sensordata`` zeroed first). ``m``, ``d``: ``mjx.Model`` / ``mjx.Data`` of ``impl="warp"``."""
    return _rebind("_forward_shim", "_forward_jax_impl", "forward", "step1")(m, d)


def step2(m, d):
    """MuJoCo Warp's ``step2`` on data after :func:`step1` and a new ``ctrl``: actuation, acceleration,
    constraint solve, acceleration sensors, integration (Euler or implicitfast, as the model says)."""
    return _rebind("_step_shim", "_step_jax_impl", "step", "step2")(m, d)
