"""Keeps XLA:CPU fast for MJX on every jax version (see README, "CPU speed").

jax 0.7-0.10's XLA:CPU "fusion emitters" make vmapped MJX steps ~1000x slower than jax 0.6.2. The
default install pins jax 0.6.2; on a newer jax this module appends ``--xla_cpu_use_fusion_emitters=false``
to ``XLA_FLAGS`` before jax starts (GPU backends ignore the flag). jaxlib >= 0.11 removed the flag
and aborts on it, so it is set only for jaxlib 0.7-0.10. Set ``MJX_CTRL_KEEP_XLA_FLAGS=1`` to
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
    """jaxlib 0.7-0.10 only: jaxlib 0.11 no longer knows the flag (XLA aborts on an unknown XLA_FLAGS entry)."""
    return (0, 7) <= _version("jaxlib") < (0, 11)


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


def enable_compilation_cache(path: str | None = None) -> str:
    """Turns on jax's persistent compilation cache (compiled XLA programs saved on disk).

    MJX programs take 10-30 s to compile on a small CPU; with the cache a second run of the same
    program (same model, batch shape and jax version) loads it in a few seconds. ``path`` defaults to
    ``$MJX_CTRL_CACHE_DIR`` or ``~/.cache/mjx_ctrl/xla``. The CLI commands call this unless given
    ``--no-cache``. Returns the directory used.
    """
    import jax

    path = path or os.environ.get("MJX_CTRL_CACHE_DIR") or os.path.join(
        os.path.expanduser("~"), ".cache", "mjx_ctrl", "xla")
    os.makedirs(path, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    return path
