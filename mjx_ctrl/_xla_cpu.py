"""Keeps XLA:CPU fast for MJX on every jax version (see README, "CPU speed").

jax 0.7-0.10's XLA:CPU "fusion emitters" make vmapped MJX steps ~1000x slower than jax 0.6.2. The
default install pins jax 0.6.2; on a newer jax this module appends ``--xla_cpu_use_fusion_emitters=false``
to ``XLA_FLAGS`` before jax starts (GPU backends ignore the flag). Set ``MJX_CTRL_KEEP_XLA_FLAGS=1`` to
leave ``XLA_FLAGS`` untouched.
"""

from __future__ import annotations

import os
import sys
import warnings
from importlib import metadata

FLAG = "--xla_cpu_use_fusion_emitters=false"


def _version(pkg: str) -> tuple[int, ...]:
    try:
        return tuple(int(p) for p in metadata.version(pkg).split(".")[:2])
    except (metadata.PackageNotFoundError, ValueError):
        return (0, 0)


def needs_flag() -> bool:
    return _version("jaxlib") >= (0, 7)


def configure() -> None:
    if os.environ.get("MJX_CTRL_KEEP_XLA_FLAGS") or not needs_flag():
        return
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_cpu_use_fusion_emitters" in flags:
        return
    if "jax" in sys.modules:
        try:
            from jax._src import xla_bridge

            started = bool(getattr(xla_bridge, "_backends", {}))
        except Exception:  # pragma: no cover - private API moved
            started = True
        if started:
            warnings.warn(
                f"jax was initialised before mjx_ctrl: XLA:CPU may be ~1000x slow for MJX; set XLA_FLAGS={FLAG}",
                stacklevel=3,
            )
            return
    os.environ["XLA_FLAGS"] = (flags + " " + FLAG).strip()
