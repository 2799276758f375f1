"""The examples a new user runs, at a small size: what each prints and draws comes out, and it is sane.

``examples/gain_tuning.py`` and ``examples/system_id.py`` run in ``notebooks/05_differentiable_control.ipynb``
(tests/test_notebooks.py); ``examples/apg_reach.py`` runs here.
"""

import json
import math
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_apg_reach_small(tmp_path):
    """Brax's analytic policy gradient through the controlled loop (4 envs, horizon 2 env steps of 2 substeps,
    4 updates): two evals recorded, the policy gradient's norm Brax reports with the second finite and
    non-zero, the JSON and the plot written."""
    js, png = tmp_path / "apg.json", tmp_path / "apg.png"
    cmd = [sys.executable, os.path.join(ROOT, "examples", "apg_reach.py"), "--envs", "4", "--horizon", "2",
           "--updates", "4", "--evals", "2", "--eval-envs", "4", "--substeps", "2", "--episode-length", "6",
           "--json", str(js), "--plot", str(png)]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    out = json.loads(js.read_text())
    h = out["history"]
    assert len(h) == 2 and h[0]["step"] == 0 and h[1]["updates"] == 4, h
    assert h[-1]["step"] == 4 * 4 * 2  # updates x envs x horizon env steps
    assert all(math.isfinite(row["episode_reward"]) and 0.0 <= row["final_success"] <= 1.0 for row in h), h
    assert math.isfinite(h[-1]["grad_norm"]) and h[-1]["grad_norm"] > 0, h
    assert out["substeps"] == 2 and out["episode_length"] == 6
    assert png.stat().st_size > 10_000
    assert r.stdout.count("final success") == 2, r.stdout
