"""The CLI's status line while XLA compiles: elapsed time shown, then a final "done in" line."""

import io
import time

from mjx_ctrl import progress


def test_status_prints_elapsed_and_done():
    out = io.StringIO()
    with progress.Status("compiling the policy step", stream=out, every_s=0.05) as s:
        time.sleep(0.2)
        s.update("running")
        time.sleep(0.1)
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("compiling the policy step ... ")
    assert len(lines) >= 3 and any(line.startswith("running ... ") for line in lines)
    assert lines[-1].startswith("running ... done in ")
    s.stop()  # idempotent
    assert out.getvalue().splitlines() == lines


def test_status_reports_a_failure_as_stopped():
    out = io.StringIO()
    try:
        with progress.Status("compiling", stream=out, every_s=10):
            raise RuntimeError("x")
    except RuntimeError:
        pass
    assert out.getvalue().splitlines()[-1].startswith("compiling ... stopped in ")
