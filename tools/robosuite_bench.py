#!/usr/bin/env python
"""robosuite 1.5.1's own speed, for benchmarks/run.py's side-by-side table.

Run with the robosuite venv's interpreter (robosuite==1.5.1, mujoco==3.3.7; no jax)::

    .venv-robosuite/bin/python tools/robosuite_bench.py [--steps 200]

For each arm controller it builds robosuite's Lift env (Panda, its default BASIC composite controller
with that part controller for the arm), runs random actions, and prints one JSON object:
``run_controller`` µs per call (timed around robosuite's own method, every substep) and env.step
rate (policy steps/s and physics substeps/s), single process, single env.
"""

import argparse
import json
import platform
import time

import numpy as np


def bench(controller: str, steps: int, seed: int = 0) -> dict:
    import robosuite
    from robosuite.controllers import load_composite_controller_config
    from robosuite.controllers.parts.controller_factory import load_part_controller_config

    cfg = load_composite_controller_config(controller="BASIC", robot="Panda")
    part = load_part_controller_config(default_controller=controller)
    part["gripper"] = cfg["body_parts"]["right"].get("gripper", {"type": "GRIP"})
    cfg["body_parts"]["right"] = part
    env = robosuite.make("Lift", robots="Panda", controller_configs=cfg, has_renderer=False,
                         has_offscreen_renderer=False, use_camera_obs=False, control_freq=20,
                         horizon=10 ** 6, ignore_done=True)
    env.reset()
    pc = env.robots[0].composite_controller.part_controllers["right"]
    calls, spent = [0], [0.0]
    inner = pc.run_controller

    def timed():
        t = time.perf_counter()
        out = inner()
        spent[0] += time.perf_counter() - t
        calls[0] += 1
        return out

    pc.run_controller = timed
    rng = np.random.default_rng(seed)
    lo, hi = env.action_spec
    for _ in range(10):  # warm-up
        env.step(rng.uniform(lo, hi) * 0.3)
    calls[0], spent[0] = 0, 0.0
    t = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(lo, hi) * 0.3)
    wall = time.perf_counter() - t
    substeps = int(env.control_timestep / env.model_timestep)
    return {
        "controller": controller,
        "run_controller_us": 1e6 * spent[0] / max(calls[0], 1),
        "env_steps_per_s": steps / wall,
        "substeps_per_s": steps * substeps / wall,
        "substeps_per_policy_step": substeps,
        "robosuite": robosuite.__version__,
    }


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--controllers", nargs="+", default=["OSC_POSE", "OSC_POSITION", "JOINT_POSITION"])
    args = p.parse_args()
    import mujoco

    rows = [bench(c, args.steps) for c in args.controllers]
    print(json.dumps({"mujoco": mujoco.__version__, "python": platform.python_version(),
                      "processor": platform.processor() or platform.machine(), "rows": rows}))


if __name__ == "__main__":
    main()
