"""Imports ``mujoco.mjx`` without the two lines it prints when the optional Warp backend is absent.

MJX 3.17 prints "Failed to import warp: No module named 'warp'" and "Failed to import mujoco_warp: ..."
at import on every machine without ``warp-lang``, although nothing is wrong: only ``impl="warp"`` needs it.
Where ``warp`` is not installed, :func:`import_mjx` imports MJX with its standard output captured and
passes on everything except those two lines; with ``warp`` installed it imports MJX unchanged, so a real
Warp import failure is still printed. Importing ``mujoco.mjx`` before ``mjx_ctrl`` keeps MJX's output.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import sys

_NOISE = ("Failed to import warp: No module named 'warp'", "Failed to import mujoco_warp: No module named 'warp'")


def import_mjx() -> None:
    """Imports ``mujoco.mjx`` once (see the module doc)."""
    if "mujoco.mjx" in sys.modules or importlib.util.find_spec("warp") is not None:
        import mujoco.mjx  # noqa: F401

        return
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        import mujoco.mjx  # noqa: F401
    rest = [line for line in buf.getvalue().splitlines() if line.strip() not in _NOISE]
    if rest:
        print("\n".join(rest))
