"""Linear goal interpolators (robosuite's ``LinearInterpolator``) as pure functions over a small state.

Two modes:

* ``"robosuite"``: robosuite 1.5.1's semantics, kept for parity. ``set_goal`` starts from the *previous
  goal* (not the value reached), and the position output after ``k`` substeps is
  ``start + (goal - start) / (total_steps - k)``, i.e. fractions 1/5, 1/4, 1/3, 1/2, 1, 1, ... with the
  default ``total_steps = ceil(ramp_ratio * controller_freq / policy_freq) = 5``.
* ``"corrected"``: ``set_goal`` starts from the value last commanded, and the output moves by equal
  fractions ``min((k + 1) / total_steps, 1)`` of the way: 1/5, 2/5, ..., 1.

Quaternion states (``(w, x, y, z)``) are interpolated by shortest-path slerp with the same fractions.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp

from mjx_ctrl import rotations

MODES = ("robosuite", "corrected")


class InterpState(NamedTuple):
    """One ramp. ``start``, ``goal`` and ``last`` have the interpolated value's shape: (3,) position (m) or
    orientation-error vector (rad), (4,) quaternion, (n,) joint goal."""

    start: jnp.ndarray
    goal: jnp.ndarray
    step: jnp.ndarray  # int32 scalar: substeps since set_goal (capped at total_steps - 1)
    last: jnp.ndarray  # the value returned last (the corrected mode starts from it)


def total_steps(ramp_ratio: float, controller_freq: float, policy_freq: float) -> float:
    """robosuite's ``np.ceil(ramp_ratio * controller_freq / policy_freq)`` (a ceil, not the documented floor)."""
    return float(math.ceil(ramp_ratio * controller_freq / policy_freq))


def init(x: jnp.ndarray) -> InterpState:
    """A ramp at rest at ``x``: start = goal = last = ``x``, step 0."""
    x = jnp.asarray(x)
    return InterpState(start=x, goal=x, step=jnp.zeros((), jnp.int32), last=x)


def set_goal(s: InterpState, goal: jnp.ndarray, mode: str) -> InterpState:
    """Starts a new ramp towards ``goal``."""
    start = s.goal if mode == "robosuite" else s.last
    return InterpState(start=start, goal=goal, step=jnp.zeros((), jnp.int32), last=s.last)


def reset(s: InterpState, x: jnp.ndarray, mode: str) -> InterpState:
    """robosuite's ``reset_goal`` path: a ``set_goal(x)``; the corrected mode jumps straight to ``x``."""
    if mode == "robosuite":
        return set_goal(s, x, mode)
    return init(x)


def _advance(s: InterpState, total: float) -> jnp.ndarray:
    return jnp.where(s.step < total - 1, s.step + 1, s.step)


def linear(s: InterpState, total: float, mode: str) -> tuple[jnp.ndarray, InterpState]:
    """One substep of a linear (vector) ramp: returns ``(value, new_state)``."""
    stepf = s.step.astype(s.goal.dtype)
    if mode == "robosuite":
        x = s.start + (s.goal - s.start) / (total - stepf)
    else:
        x = s.start + (s.goal - s.start) * jnp.minimum((stepf + 1) / total, 1.0)
    return x, s._replace(step=_advance(s, total), last=x)


def fraction(s: InterpState, total: float) -> jnp.ndarray:
    """robosuite's orientation fraction ``(step + 1) / total_steps``."""
    return jnp.minimum((s.step.astype(s.goal.dtype) + 1) / total, 1.0)


def slerp(s: InterpState, total: float) -> tuple[jnp.ndarray, InterpState]:
    """One substep of a quaternion ramp (corrected mode): returns ``(quat, new_state)``."""
    q = rotations.quat_slerp(s.start, s.goal, fraction(s, total))
    return q, s._replace(step=_advance(s, total), last=q)
