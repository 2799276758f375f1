"""Keeps XLA:CPU fast for MJX on every jax version (see README, "CPU speed", and docs/xla_cpu.md).

Up to three flags are appended to ``XLA_FLAGS`` before jax starts:

* ``--xla_cpu_multi_thread_eigen=false`` (jaxlib 0.6-0.12): XLA:CPU runs a batched matmul of tiny
  matrices (MJX's 3x3 / nv x nv / nefc x nv products under ``vmap``) as one multi-threaded Eigen call
  per matrix; the thread hand-off dominates. Single-threaded Eigen made a vmapped (6, 7) @ (7, 6) at
  B=4096 7.5x faster and the MJX constraint solve 1.3x faster; fusions still run on all cores. Large
  matmuls (e.g. a policy network on CPU) then use one core.
* ``--xla_cpu_use_fusion_emitters=false`` (jaxlib 0.7-0.10 only): jax 0.7-0.10's "fusion emitters" make
  vmapped MJX steps ~1000x slower than jax 0.6.2 (the default install pins 0.6.2). jaxlib 0.11
  removed the flag and aborts on it.
* ``--xla_disable_hlo_passes=gather_expander`` (every jaxlib, CPU-only installs): XLA's gather expander
  rewrites each single-slice gather as a one-trip while loop, which ``simplify-while-loops`` then inlines
  again, one loop at a time over the whole module. MJX's kinematics (``scan._take``) makes 52 such gathers
  per Panda substep; inside the policy step's ``lax.scan`` that pass alone took 8.8 of its 21 s compile.
  Without the expander the gathers stay gathers: the same results, the same run time, compile 2.4x
  shorter (docs/xla_cpu.md, "Compile time"); on jaxlib 0.12 the loops also survive into the program and the
  policy step ran 2x slower without it. This flag is not CPU-specific, so it is only added when no
  GPU plugin for jax is installed, or ``JAX_PLATFORMS`` is ``cpu``.

The Eigen and fusion-emitter flags are XLA:CPU's own; GPU backends ignore them. A flag already present in ``XLA_FLAGS`` is left as the user set it. ``MJX_CTRL_KEEP_XLA_FLAGS=1``
leaves ``XLA_FLAGS`` untouched.
"""

from __future__ import annotations

import os
import sys
import warnings
from importlib import metadata

FLAG = "--xla_cpu_use_fusion_emitters=false"
EIGEN_FLAG = "--xla_cpu_multi_thread_eigen=false"
GATHER_FLAG = "--xla_disable_hlo_passes=gather_expander"


def _version(pkg: str) -> tuple[int, ...]:
    try:
        return tuple(int(p) for p in metadata.version(pkg).split(".")[:2])
    except (metadata.PackageNotFoundError, ValueError):
        return (0, 0)


def needs_flag() -> bool:
    """jaxlib 0.7-0.10 only: jaxlib 0.11 no longer knows the flag (XLA aborts on an unknown XLA_FLAGS entry)."""
    return (0, 7) <= _version("jaxlib") < (0, 11)


def gpu_plugin_installed() -> bool:
    """Whether a jax GPU plugin (jax-cuda*/jax-rocm* plugin or a ``jax_plugins`` entry point) is installed."""
    try:
        names = {(d.metadata["Name"] or "").lower().replace("_", "-") for d in metadata.distributions()}
    except Exception:  # pragma: no cover - broken metadata: assume a GPU may be used
        return True
    if any(n.startswith(("jax-cuda", "jax-rocm", "jaxlib-cuda")) for n in names):
        return True
    try:
        return bool(list(metadata.entry_points(group="jax_plugins")))
    except Exception:  # pragma: no cover
        return True


def cpu_only() -> bool:
    """True where jax can only run on the CPU here: ``JAX_PLATFORMS=cpu`` or no GPU plugin installed."""
    platforms = os.environ.get("JAX_PLATFORMS", "").lower().replace(" ", "")
    if platforms:
        return platforms == "cpu"
    return not gpu_plugin_installed()


def flags_to_add() -> list[str]:
    """The flags this jaxlib gets (the names were checked against jaxlib 0.6.2, 0.10.2, 0.11.2 and 0.12.0)."""
    v = _version("jaxlib")
    out = []
    if (0, 6) <= v < (0, 13):
        out.append(EIGEN_FLAG)
    if needs_flag():
        out.append(FLAG)
    if v >= (0, 6) and cpu_only():
        out.append(GATHER_FLAG)
    return out


def disable_passes(flags: str, *passes: str) -> str:
    """``flags`` (an ``XLA_FLAGS`` string) with ``passes`` added to its ``--xla_disable_hlo_passes`` list
    (one entry: XLA keeps only the last of repeated flags), or that entry appended."""
    parts = flags.split()
    key = "--xla_disable_hlo_passes="
    i = next((j for j, f in enumerate(parts) if f.startswith(key)), None)
    have = [x for x in parts[i][len(key):].split(",") if x] if i is not None else []
    entry = key + ",".join(have + [x for x in passes if x not in have])
    if i is None:
        parts.append(entry)
    else:
        parts[i] = entry
    return " ".join(parts)


def configure() -> None:
    if os.environ.get("MJX_CTRL_KEEP_XLA_FLAGS"):
        return
    flags = os.environ.get("XLA_FLAGS", "")
    add = [f for f in flags_to_add() if f.split("=")[0] not in flags]
    if not add:
        return
    if "jax" in sys.modules:
        try:
            from jax._src import xla_bridge

            backends = set(getattr(xla_bridge, "_backends", {}))
        except Exception:  # pragma: no cover - private API moved
            backends = {"cpu"}
        if backends - {"cpu"}:  # jax runs on a GPU here: these XLA:CPU flags do not matter
            return
        if backends:
            warnings.warn(
                "jax was initialised before mjx_ctrl: XLA:CPU may be slow for MJX; set "
                f"XLA_FLAGS='{' '.join(add)}'",
                stacklevel=3,
            )
            return
    os.environ["XLA_FLAGS"] = " ".join([flags] + add).strip()


def enable_compilation_cache(path: str | None = None) -> str:
    """Turns on jax's persistent compilation cache (compiled XLA programs saved on disk).

    MJX programs take 10-30 s to compile on a small CPU; with the cache a second run of the same
    program (same model, batch shape and jax version) loads it in a few seconds. ``path`` defaults to
    ``$MJX_CTRL_CACHE_DIR`` or ``~/.cache/mjx_ctrl/xla``. The CLI commands call this unless given
    ``--no-cache``. Programs that compile in under a second are not kept, except where jax has a CUDA
    plugin: there every program is, since the one-op programs run outside ``jit`` (Brax's network init,
    key splits) take 40-170 ms each to compile for a GPU (115 of them, ~4 s, before PPO's first training
    step) and a few ms to load. Returns the directory used.
    """
    import importlib.util

    import jax

    path = path or os.environ.get("MJX_CTRL_CACHE_DIR") or os.path.join(
        os.path.expanduser("~"), ".cache", "mjx_ctrl", "xla")
    os.makedirs(path, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", path)
    cuda = any(importlib.util.find_spec(f"jax_cuda{v}_plugin") is not None for v in (12, 13))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0 if cuda else 1.0)
    return path
