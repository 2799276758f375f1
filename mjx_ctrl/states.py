"""Arm configurations drawn from the distributions the benchmarks and accuracy checks report.

A controller's cost or accuracy measured near one pose says little about the states users reach, so
every figure is labelled with one of these:

* ``"home_0.2"`` / ``"home_0.5"``: joints normal about the home pose with σ = 0.2 / 0.5 rad, clipped to
  the joint ranges;
* ``"uniform"``: joints uniform over the central 80 % of each range (unlimited joints: ±π);
* ``"singular"``: within 1e-3 rad (uniform per joint) of an exactly singular pose, the poses taken in turn.

Joint velocities are normal with σ = 0.2 rad/s in every distribution.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from mjx_ctrl import models

DISTRIBUTIONS = ("home_0.2", "home_0.5", "uniform", "singular")


def sample(kind: str, B: int, home: Sequence[float], joint_min: Sequence[float], joint_max: Sequence[float],
           singular: Sequence[Sequence[float]] = (), seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(q (B, n) rad, qd (B, n) rad/s)`` for the arm's n joints from the distribution ``kind``.

    ``home`` (n,), ``joint_min`` / ``joint_max`` (n,) (±inf where unlimited), ``singular``: exactly singular
    poses (each (n,)), needed for ``"singular"``. Raises ``ValueError`` naming ``kind`` or ``singular``.
    """
    if kind not in DISTRIBUTIONS:
        raise ValueError(f"kind: expected one of {DISTRIBUTIONS}, got {kind!r}")
    rng = np.random.default_rng(seed)
    home = np.asarray(home, np.float64)
    n = home.shape[0]
    lo = np.where(np.isfinite(joint_min), joint_min, -np.pi)
    hi = np.where(np.isfinite(joint_max), joint_max, np.pi)
    if kind.startswith("home_"):
        q = np.clip(home + rng.normal(0.0, float(kind[5:]), (B, n)), lo, hi)
    elif kind == "uniform":
        c, h = 0.5 * (lo + hi), 0.4 * (hi - lo)
        q = rng.uniform(c - h, c + h, (B, n))
    else:
        poses = np.asarray(singular, np.float64).reshape(-1, n)
        if poses.shape[0] == 0:
            raise ValueError("singular: the 'singular' distribution needs at least one singular pose")
        q = poses[np.arange(B) % poses.shape[0]] + rng.uniform(-1e-3, 1e-3, (B, n))
    return q, rng.normal(0.0, 0.2, (B, n))


def for_robot(robot: str, kind: str, B: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`sample` for a shipped arm: ``"panda"`` (home ``PANDA_INIT_QPOS``, singular
    ``PANDA_STRETCHED_QPOS``) or ``"ur5e"`` (home ``UR5E_INIT_QPOS``, singular ``UR5E_SINGULAR_QPOS``)."""
    if robot == "panda":
        mj, home, sing = models.panda(), models.PANDA_INIT_QPOS, [models.PANDA_STRETCHED_QPOS]
        joints = models.PANDA_ARM_JOINTS
    elif robot == "ur5e":
        mj, home, sing = models.ur5e(), models.UR5E_INIT_QPOS, list(models.UR5E_SINGULAR_QPOS.values())
        joints = models.UR5E_ARM_JOINTS
    else:
        raise ValueError(f"robot: expected 'panda' or 'ur5e', got {robot!r}")
    ids = [mj.joint(j).id for j in joints]
    lo = np.where(mj.jnt_limited[ids] > 0, mj.jnt_range[ids, 0], -np.inf)
    hi = np.where(mj.jnt_limited[ids] > 0, mj.jnt_range[ids, 1], np.inf)
    return sample(kind, B, home, lo, hi, sing, seed)
