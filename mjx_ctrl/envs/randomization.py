"""Domain randomization as a Brax ``randomization_fn(sys, rng) -> (sys, in_axes)``.

Per world (one per env), multiplicative and uniform:

* masses: ``body_mass`` and ``body_inertia`` of every body scaled by one factor per body in
  ``mass_scale`` (the body's density changes, its shape does not); ``body_subtreemass`` is recomputed;
* joint damping: ``dof_damping`` scaled per dof in ``damping_scale``;
* controller stiffness: ``ctrl_kp_scale`` per gain in ``kp_scale`` (only for a
  :class:`~mjx_ctrl.envs.base.CtrlModel`, which every ``ControlledEnv.sys`` is). The env multiplies the
  controllers' ``kp`` by it (``kd`` by its square root: the damping ratio is kept) when it initialises them
  on reset (fixed impedance), or multiplies the commanded ``kp`` action entries (variable impedance).

Usage::

    fn = make_randomization_fn(mass_scale=(0.8, 1.2), damping_scale=(0.5, 2.0), kp_scale=(0.7, 1.3))
    ppo.train(env, ..., randomization_fn=fn, wrap_env_fn=wrap_for_training)
    # or directly:  sys_v, in_axes = fn(env.sys, jax.random.split(key, num_envs))

Pass ``None`` for a range to leave that field alone.
"""

from __future__ import annotations

from typing import Callable, Optional, Sequence, Tuple

import jax
import jax.numpy as jnp
import numpy as np

from mjx_ctrl.envs.base import CtrlModel

Range = Optional[Tuple[float, float]]


def _subtree_matrix(parent: np.ndarray) -> np.ndarray:
    """A[i, j] = 1 if body j is in the subtree of body i (itself included)."""
    n = len(parent)
    a = np.zeros((n, n))
    for j in range(n):
        i = j
        while True:  # body j and all its ancestors
            a[i, j] = 1.0
            if i == 0:
                break
            i = int(parent[i])
    return a


def make_randomization_fn(
    mass_scale: Range = (0.8, 1.2),
    damping_scale: Range = (0.5, 2.0),
    kp_scale: Range = (0.7, 1.3),
    bodies: Optional[Sequence[int]] = None,
) -> Callable:
    """Builds ``randomization_fn(sys, rng) -> (sys_v, in_axes)``; ``rng`` is a batch of keys ``(B, 2)``.

    ``bodies``: body ids whose mass is randomized (default: all bodies with nonzero mass).
    """
    for name, r in (("mass_scale", mass_scale), ("damping_scale", damping_scale), ("kp_scale", kp_scale)):
        if r is not None and not (len(r) == 2 and 0 < r[0] <= r[1]):
            raise ValueError(f"{name}: expected (low, high) with 0 < low <= high, got {r!r}")

    def randomize(sys, rng):
        rng = jnp.asarray(rng)
        if rng.ndim == 1:
            rng = rng[None]
        updates = {}
        if mass_scale is not None:
            mass0 = np.asarray(sys.body_mass)
            sel = np.zeros(mass0.shape[0], bool)
            if bodies is None:
                sel[mass0 > 0] = True
            else:
                sel[np.asarray(bodies, int)] = True
            sub = jnp.asarray(_subtree_matrix(np.asarray(sys.body_parentid)), mass0.dtype)

            def masses(key):
                s = jax.random.uniform(jax.random.fold_in(key, 1), mass0.shape, minval=mass_scale[0], maxval=mass_scale[1])
                s = jnp.where(jnp.asarray(sel), s, 1.0)
                mass = sys.body_mass * s
                return mass, sys.body_inertia * s[:, None], sub @ mass

            updates["body_mass"], updates["body_inertia"], updates["body_subtreemass"] = jax.vmap(masses)(rng)
        if damping_scale is not None:
            updates["dof_damping"] = jax.vmap(lambda k: sys.dof_damping * jax.random.uniform(
                jax.random.fold_in(k, 2), sys.dof_damping.shape, minval=damping_scale[0], maxval=damping_scale[1]))(rng)
        if kp_scale is not None and isinstance(sys, CtrlModel):
            updates["ctrl_kp_scale"] = jax.vmap(lambda k: jax.random.uniform(
                jax.random.fold_in(k, 3), sys.ctrl_kp_scale.shape, minval=kp_scale[0], maxval=kp_scale[1]))(rng)
        sys_v = sys.tree_replace(updates)
        in_axes = jax.tree.map(lambda _: None, sys).tree_replace({k: 0 for k in updates})
        return sys_v, in_axes

    return randomize
