"""The benchmark scripts' bookkeeping: joining result files and reading kernel traces."""

import gzip
import json
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))
import kernels  # noqa: E402
import run  # noqa: E402


def _result(device="NVIDIA H100", jax="0.11.2", controller=(), loop=(), date="2026-12-15"):
    return {"device": {"platform": "gpu", "device": device, "jax": jax}, "date": date, "argv": [],
            "matmul_precision": "default", "controller": list(controller), "loop": list(loop), "robosuite": None}


CTRL = {"section": "controller", "robot": "ur5e", "distribution": "uniform", "controller": "OSC_POSE", "dtype": "float32", "batch": 4096, "compile_s": 2.0,
        "us_per_call": 400.0, "arm_evals_per_s": 4096 / 400e-6, "us_in_loop": 180.0}
LOOP = {"section": "loop", "scene": "arm", "batch": 4096, "substeps": 25, "compile_s": 16.0,
        "compile_physics_only_s": 15.0, "substeps_per_s": 2.0e6, "policy_steps_per_s": 8.0e4,
        "physics_only_substeps_per_s": 2.5e6, "controller_share": 0.2}


def test_merge_joins_sections(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(_result(controller=[CTRL])))
    b.write_text(json.dumps(_result(loop=[LOOP], date="2026-12-16")))
    run.merge([str(a), str(b)], str(tmp_path / "out"), "gpu")
    out = json.loads((tmp_path / "out" / "gpu.json").read_text())
    assert out["controller"] == [CTRL] and out["loop"] == [LOOP]
    assert out["date"] == "2026-12-16" and out["merged_from"] == ["a.json", "b.json"]
    md = (tmp_path / "out" / "gpu.md").read_text()
    assert "| OSC_POSE | ur5e | uniform | float32 | 4096 | 10,240,000 |" in md and "| Panda | jax | 4096 | 2,000,000 | 80,000 |" in md


def test_merge_refuses_other_devices(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(_result(controller=[CTRL])))
    b.write_text(json.dumps(_result(device="NVIDIA H200", loop=[LOOP])))
    with pytest.raises(SystemExit, match="differ in device"):
        run.merge([str(a), str(b)], str(tmp_path / "out"), "gpu")


def test_kernel_stats_reads_the_compute_stream(tmp_path):
    ev = [{"ph": "M", "name": "process_name", "pid": 1, "args": {"name": "/host:CPU"}},
          {"ph": "M", "name": "process_name", "pid": 2, "args": {"name": "/device:GPU:0"}},
          {"ph": "M", "name": "thread_name", "pid": 2, "tid": 7, "args": {"name": "Stream #7(Compute)"}},
          {"ph": "M", "name": "thread_name", "pid": 2, "tid": 9, "args": {"name": "XLA Modules"}},
          {"ph": "X", "pid": 1, "tid": 1, "ts": 0, "dur": 500, "name": "host work"},
          {"ph": "X", "pid": 2, "tid": 9, "ts": 0, "dur": 100, "name": "jit_loop"}]
    # two evaluations of three kernels each: 2 + 1 + 3 us busy per evaluation, over a 20 us span
    t = 0.0
    for _ in range(2):
        for name, dur in (("fusion_a", 2.0), ("fusion_b", 1.0), ("gemm", 3.0)):
            ev.append({"ph": "X", "pid": 2, "tid": 7, "ts": t, "dur": dur, "name": name})
            t += dur + 2.0
    path = tmp_path / "perfetto_trace.json.gz"
    with gzip.open(path, "wt") as f:
        json.dump({"traceEvents": ev}, f)
    k = kernels.kernel_stats(str(path), evals=2)
    assert k["row"] == "Stream #7(Compute)" and k["kernels"] == 6 and k["kernels_per_eval"] == 3
    assert k["busy_us_per_eval"] == pytest.approx(6.0)
    assert k["span_us_per_eval"] == pytest.approx((t - 2.0) / 2)
    assert k["top"][0]["name"] == "gemm" and k["top"][0]["us_per_eval"] == pytest.approx(3.0)
    cpu_only = tmp_path / "cpu.json.gz"
    with gzip.open(cpu_only, "wt") as f:
        json.dump({"traceEvents": ev[:1] + ev[4:5]}, f)
    assert kernels.kernel_stats(str(cpu_only), evals=2) == {"device_processes": ["/host:CPU"], "kernels": 0}
