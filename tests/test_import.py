"""What a newcomer sees when importing the package."""

import importlib.util
import subprocess
import sys

import pytest


@pytest.mark.skipif(importlib.util.find_spec("warp") is not None, reason="warp-lang is installed")
def test_import_prints_nothing_without_warp():
    """MJX's "Failed to import warp" lines (harmless without impl="warp") are not shown; MJX still imports."""
    out = subprocess.run([sys.executable, "-c", "import mjx_ctrl; from mujoco import mjx; print(mjx.put_model)"],
                         capture_output=True, text=True, check=True)
    assert "Failed to import" not in out.stdout + out.stderr
    assert "put_model" in out.stdout
