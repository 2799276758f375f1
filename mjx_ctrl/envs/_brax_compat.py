"""Brax 0.14.2 on jax >= 0.10: a stand-in for the removed ``jax.device_put_replicated``.

brax 0.14.2's ``ppo.train`` (also sac, apg and ``brax.training.pmap``) replicates its training state over
the local devices with ``jax.device_put_replicated(x, devices)``. jax deprecated it and removed it in
0.10.0 (``AttributeError``); brax fixed it only after 0.14.2. :func:`install` puts the functions below on
the ``jax`` module **only when jax lacks them**, so on jax < 0.10 (this package's default pin, 0.6.2)
nothing changes. Nothing in site-packages is edited.

What ``jax.device_put_replicated(x, devices)`` did, and what :func:`device_put_replicated` does: for
every leaf of ``x``, an array of shape ``(len(devices),) + leaf.shape`` whose i-th slice is a copy of the
leaf on ``devices[i]``. Here it is built with ``jax.device_put`` onto a ``NamedSharding`` over a 1-D mesh
of ``devices``, split along the new leading axis: one slice per device, which is what ``jax.pmap`` (brax's
training loop) consumes. jax's own version returned a ``PmapSharding``; values, shapes, dtypes and the
per-device placement are the same (tests/test_envs.py compares them on jax 0.6.2).

:func:`device_put_sharded` (``jax.device_put_sharded(shards, devices)``, removed at the same time) is
provided the same way: ``shards[i]`` goes to ``devices[i]``.
"""

from __future__ import annotations

from typing import Any, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec


def _leading_axis_sharding(devices: Sequence[Any]) -> NamedSharding:
    devices = list(devices)
    if not devices:
        raise ValueError("devices: need at least one device")
    return NamedSharding(Mesh(np.asarray(devices, dtype=object), ("replica",)), PartitionSpec("replica"))


def device_put_replicated(x: Any, devices: Sequence[Any]) -> Any:
    """Every leaf of ``x`` stacked ``len(devices)`` times on a new leading axis, slice i on ``devices[i]``."""
    sharding = _leading_axis_sharding(devices)
    n = len(list(devices))

    def one(leaf):
        leaf = jnp.asarray(leaf)
        return jax.device_put(jnp.broadcast_to(leaf[None], (n,) + leaf.shape), sharding)

    return jax.tree.map(one, x)


def device_put_sharded(shards: Sequence[Any], devices: Sequence[Any]) -> Any:
    """``shards`` (a list of pytrees of equal structure) stacked on a new leading axis, shard i on ``devices[i]``."""
    shards, devices = list(shards), list(devices)
    if len(shards) != len(devices):
        raise ValueError(f"shards: expected one per device ({len(devices)}), got {len(shards)}")
    sharding = _leading_axis_sharding(devices)
    return jax.tree.map(lambda *xs: jax.device_put(jnp.stack([jnp.asarray(v) for v in xs]), sharding), *shards)


def missing() -> list[str]:
    """Names brax 0.14.2 uses that this jax lacks."""
    return [n for n in ("device_put_replicated", "device_put_sharded") if not hasattr(jax, n)]


def install() -> list[str]:
    """Adds the missing functions to the ``jax`` module; returns the names added (empty on jax < 0.10)."""
    added = []
    for name in missing():
        setattr(jax, name, globals()[name])
        added.append(name)
    return added
