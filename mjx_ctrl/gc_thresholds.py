"""Python's cyclic garbage collector while jax traces: fewer collections, shorter traces.

Tracing a gradient program through MJX (jax's batching, JVP, partial evaluation and transpose of a
rollout) creates millions of Python objects that live until the jaxpr is built. At Python's default
thresholds ``(700, 10, 10)`` the collector walks the young ones every 700 net allocations, and tracing
pays for it. Raising the thresholds (``gc.set_threshold``) changes nothing else: unreachable cycles are
collected later, objects without cycles are still freed at once.

Measured on the 2-core x86-64 CPU (jax 0.6.2, float64, 2026-12-24; one process per run, alternated):
tracing ``jax.value_and_grad`` of ``examples/tracking.py``'s objective (4 Panda arms about robosuite's init
pose, σ 0.1 rad, 3 policy steps of 10 substeps) 22.8, 23.9, 24.1 s at the defaults against 15.9, 16.4, 17.3,
17.7 s at :data:`TRACING`, the peak memory unchanged (1.54 GB); the Panda + table + cube gradient program of
``tests/test_differentiable.py`` (a regular and the stretched, singular pose) 31.2 → 24.4 s. XLA's compile is
not Python and does not change.

``mjx-ctrl`` raises them for its own run; in a script or notebook call :func:`raise_thresholds` once, or
wrap the tracing in :func:`fewer_collections`.
"""

from __future__ import annotations

import contextlib
import gc
from typing import Iterator, Tuple

# (young, middle, old): a young pass every 100,000 net allocations; a full pass after 50 · 100 of them
TRACING: Tuple[int, int, int] = (100_000, 50, 100)


def raise_thresholds(thresholds: Tuple[int, int, int] = TRACING) -> Tuple[int, int, int]:
    """Sets each of ``gc``'s three thresholds to at least ``thresholds`` (none is lowered; a collector
    switched off with threshold 0 stays off). Returns the previous thresholds."""
    if len(thresholds) != 3 or any(int(t) < 1 for t in thresholds):
        raise ValueError(f"thresholds: expected three positive integers, got {thresholds!r}")
    old = gc.get_threshold()
    if old[0] == 0:
        return old
    gc.set_threshold(*(max(int(a), int(b)) for a, b in zip(old, thresholds)))
    return old


@contextlib.contextmanager
def fewer_collections(thresholds: Tuple[int, int, int] = TRACING) -> Iterator[None]:
    """:func:`raise_thresholds` for the enclosed block, the previous thresholds restored after it."""
    old = raise_thresholds(thresholds)
    try:
        yield
    finally:
        gc.set_threshold(*old)
