"""Batched controlled rollouts split over local devices (GPUs, or forced CPU host devices).

The batch (world) axis of every array is split across a 1-D device mesh with axis name ``"batch"``; each
device then steps its own ``B / N`` worlds (``shard_map`` over the vmapped step: no cross-device
communication inside a step). With one device everything runs as before. ::

    from mjx_ctrl import sharding, sim
    msh = sharding.mesh()                                   # all of jax.local_devices()
    step = sharding.policy_step(m, stack, msh, substeps=25)
    d, states = step(d, states, actions)                    # (B, ...) trees, (B, action_dim) actions
    run = sharding.rollout(m, stack, msh, substeps=25)
    d, states, trace = run(d, states, action_seq)           # (B, T, action_dim) actions

``d``/``states`` are batched (a leading ``B`` axis on every leaf, e.g. from ``jax.vmap(sim.init)``);
``B`` must be divisible by the number of devices. The model ``m`` is shared by all worlds (replicated).
Inputs are placed with :func:`shard` before the call (a no-op when they already are); outputs come back
sharded the same way, so consecutive calls stay on their devices.

MJX-Warp data (``impl="warp"``) holds its contacts for all of its worlds in shared buffers (``naconmax``
long, a contact count ``nacon`` of shape (1,): :func:`mjx_ctrl.mjwarp.all_worlds_field`), which no world
axis can split. Over N devices each device therefore gets buffers of its own: make the data for one
device's worlds (``mjwarp.make_data(mj, worlds=B // N)``); that template's shared buffers go whole to
every device on the first call, each device's come back stacked along their leading axis (``nacon`` then
has shape (N,)), and later calls hand each device its own block again.
"""

from __future__ import annotations

import functools
import inspect
from typing import Any, Callable, Optional, Sequence

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from mjx_ctrl import mjwarp, sim

AXIS = "batch"
__all__ = ["AXIS", "batch_size", "batched", "mesh", "policy_step", "replicate", "rollout", "shard", "size"]


def mesh(devices: Optional[Sequence[Any]] = None) -> Mesh:
    """A 1-D mesh with axis ``"batch"`` over ``devices`` (default ``jax.local_devices()``)."""
    devices = list(jax.local_devices() if devices is None else devices)
    if not devices:
        raise ValueError("devices: need at least one device")
    if len({d.id for d in devices}) != len(devices):
        raise ValueError(f"devices: each device may appear once, got {devices}")
    return Mesh(np.asarray(devices, dtype=object), (AXIS,))


def size(msh: Mesh) -> int:
    """Number of devices in the mesh."""
    return int(msh.devices.size)


def batch_size(tree: Any, field: str = "batch") -> int:
    """The common leading-axis size ``B`` of every array leaf of ``tree`` (MJX-Warp's shared buffers
    excepted); ValueError if they differ."""
    sizes = set()
    paths, treedef = jax.tree_util.tree_flatten_with_path(tree)
    for (path, leaf), shared in zip(paths, _warp_leaves(treedef)[0]):
        if shared:
            continue
        shape = np.shape(leaf)
        if not shape:
            raise ValueError(f"{field}: leaf {jax.tree_util.keystr(path)} is a scalar, it has no batch axis")
        sizes.add(shape[0])
    if not sizes:
        raise ValueError(f"{field}: no array leaves")
    if len(sizes) > 1:
        raise ValueError(f"{field}: leaves have different leading (batch) sizes {sorted(sizes)}")
    return sizes.pop()


def _check_divisible(tree: Any, msh: Mesh, field: str) -> int:
    b, n = batch_size(tree, field), size(msh)
    if b % n:
        raise ValueError(f"{field}: batch size {b} is not divisible by the {n} devices of the mesh; "
                         f"use a multiple of {n}")
    return b


@functools.lru_cache(maxsize=256)
def _warp_leaves(treedef) -> tuple[tuple[bool, ...], tuple[int, ...]]:
    """For a tree structure: which leaves are MJX-Warp's shared buffers, and the indices of its ``nacon`` leaves."""
    paths = [p for p, _ in jax.tree_util.tree_flatten_with_path(jax.tree_util.tree_unflatten(
        treedef, [0] * treedef.num_leaves))[0]]
    shared = tuple(mjwarp.all_worlds_field(p) for p in paths)
    nacon = tuple(i for i, p in enumerate(paths) if shared[i] and mjwarp.key_name(p[-1]) == "nacon")
    return shared, nacon


def _specs(tree: Any, msh: Mesh, field: str) -> Any:
    """The ``PartitionSpec`` of every leaf of ``tree``: its leading axis split over the mesh, except MJX-Warp's
    shared buffers of a one-device template (whole to every device; module doc)."""
    n = size(msh)
    leaves, treedef = jax.tree_util.tree_flatten(tree)
    shared, nacon = _warp_leaves(treedef)
    counts = {np.shape(leaves[i])[0] for i in nacon}
    if counts - {1, n} or len(counts) > 1:
        raise ValueError(f"{field}: MJX-Warp contact counts (nacon) of leading sizes {sorted(counts)}: expected "
                         f"the data of one device (1) or of the {n} devices of the mesh ({n}), not a mix")
    template = counts == {1} and n > 1
    if template:
        live = sum(int(np.asarray(leaves[i]).sum()) for i in nacon)
        if live:
            raise ValueError(f"{field}: MJX-Warp data of one device holding {live} contacts of its worlds cannot be "
                             f"split over {n} devices; prepare it on the mesh from the start (sim.init through "
                             f"sharding.batched, with mjwarp.make_data(mj, worlds=B // {n}))")
    specs = [PartitionSpec() if template and w else PartitionSpec(AXIS) for w in shared]
    return jax.tree_util.tree_unflatten(treedef, specs)


def _is_spec(x) -> bool:
    return isinstance(x, PartitionSpec)


def _place(tree: Any, msh: Mesh, specs: Any) -> Any:
    return jax.device_put(tree, jax.tree_util.tree_map(lambda s: NamedSharding(msh, s), specs, is_leaf=_is_spec))


def shard(tree: Any, msh: Mesh, field: str = "batch") -> Any:
    """``tree`` with the leading (B,) axis of every leaf split over the mesh (B/N rows per device); MJX-Warp's
    shared buffers as the module doc says."""
    _check_divisible(tree, msh, field)
    return _place(tree, msh, _specs(tree, msh, field))


def replicate(tree: Any, msh: Mesh) -> Any:
    """``tree`` copied whole onto every device of the mesh (``ShapeDtypeStruct`` leaves: given that sharding,
    for compiling ahead of the arrays)."""
    s = NamedSharding(msh, PartitionSpec())
    if not any(isinstance(x, jax.ShapeDtypeStruct) for x in jax.tree.leaves(tree)):
        return jax.device_put(tree, s)
    return jax.tree.map(lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=s, weak_type=x.weak_type)
                        if isinstance(x, jax.ShapeDtypeStruct) else jax.device_put(x, s), tree)


def _shard_map(fn: Callable, msh: Mesh, in_specs: tuple) -> Callable:
    """``fn`` on per-device slices (``shard_map``); every output split along its leading axis."""
    sm = getattr(jax, "shard_map", None)
    if sm is None:  # jax < 0.6.1
        from jax.experimental.shard_map import shard_map as sm
    params = inspect.signature(sm).parameters
    check = {"check_vma": False} if "check_vma" in params else {"check_rep": False}
    return sm(fn, mesh=msh, in_specs=in_specs, out_specs=PartitionSpec(AXIS), **check)


def batched(fn: Callable, msh: Mesh, field: str = "batch", replicated: Sequence[int] = ()) -> Callable:
    """``fn(*args)`` over batched pytrees (leading B axis), jitted, each device running ``fn`` on its B/N slice.

    ``fn`` itself must be batched (e.g. a ``jax.vmap``) and act on every row independently; arguments at
    the positions in ``replicated`` (e.g. policy parameters) are passed whole to every device. The result
    checks ``B % N`` (ValueError naming ``field``), places its inputs (:func:`shard`, :func:`replicate`) and
    returns batch-sharded outputs. ``.precompile(*args)`` compiles ahead of the first call. ``.jitted(n_args,
    specs=None)`` is the underlying ``jax.jit`` object for per-argument ``PartitionSpec`` trees ``specs``
    (default: each argument's leading axis split; ``.lower(*args)`` shows the compiled program).
    """
    replicated = frozenset(int(i) for i in replicated)
    cache: dict = {}

    def compiled(n_args: int, specs: Optional[tuple] = None):
        if specs is None:
            specs = tuple(PartitionSpec() if i in replicated else PartitionSpec(AXIS) for i in range(n_args))
        flat, treedef = jax.tree_util.tree_flatten(specs, is_leaf=_is_spec)
        key = (n_args, treedef, tuple(flat))
        if key not in cache:
            if msh.size == 1:  # one device: the plain jit (shard_map's tracing costs ~1 s per policy step)
                cache[key] = jax.jit(fn)
            else:
                cache[key] = jax.jit(_shard_map(fn, msh, specs))
        return cache[key]

    executables: dict = {}  # ahead-of-time compiled programs (precompile), by the placed arguments' types

    def place(args):
        _check_divisible(tuple(a for i, a in enumerate(args) if i not in replicated), msh, field)
        specs = tuple(PartitionSpec() if i in replicated else _specs(a, msh, field) for i, a in enumerate(args))
        placed = [replicate(a, msh) if i in replicated else _place(a, msh, s) for i, (a, s) in
                  enumerate(zip(args, specs))]
        return compiled(len(args), None if msh.size == 1 else specs), placed

    def signature(f, placed):
        leaves, treedef = jax.tree_util.tree_flatten(placed)
        return id(f), treedef, tuple((x.shape, x.dtype, getattr(x, "weak_type", False)) for x in leaves)

    def call(*args):
        f, placed = place(args)
        if executables:  # only after precompile: no per-call cost otherwise
            f = executables.get(signature(f, placed), f)
        return f(*placed)

    def precompile(*args) -> None:
        """Traces and compiles for arguments like ``args`` without running; later calls with such arguments
        use that program. XLA releases the GIL while it compiles, so this may run in a thread."""
        f, placed = place(args)
        executables[signature(f, placed)] = f.lower(*placed).compile()

    call.jitted = compiled
    call.precompile = precompile
    return call


def policy_step(m, stack: sim.Stack, msh: Mesh, substeps: int = 25, sensors: bool = False) -> Callable:
    """``fn(d, states, action) -> (d, states)``: :func:`mjx_ctrl.sim.policy_step` for B worlds over the mesh.

    ``d``: prepared ``mjx.Data`` (B, ...); ``states``: controller states (B, ...); ``action``: (B, action_dim).
    """
    step = jax.vmap(lambda d, s, a: sim.policy_step(m, d, stack, s, a, substeps, sensors))
    return batched(step, msh)


def rollout(m, stack: sim.Stack, msh: Mesh, substeps: int = 25, sensors: bool = False,
            observe: Optional[Callable] = None) -> Callable:
    """``fn(d, states, actions) -> (d, states, trace)``: :func:`mjx_ctrl.sim.rollout` for B worlds over the mesh.

    ``actions``: (B, T, action_dim); ``trace``: ``observe(m, d)`` after each policy step, (B, T, ...), or None.
    """
    def one(d, s, a):
        return sim.rollout(m, d, stack, s, a, substeps, sensors, observe)

    return batched(jax.vmap(one), msh)
