#!/usr/bin/env python
"""robosuite 1.5.1's float32 "euler" orientation ramp on random inputs, for tests/test_parity.py.

Run with the robosuite venv's interpreter (robosuite 1.5.1, mujoco 3.3.7; no jax needed)::

    .venv-robosuite/bin/python tools/robosuite_ramp_fixture.py [--out tests/fixtures/robosuite/euler_ramp.npz]

Each row is one ``LinearInterpolator(ori_interpolate="euler").get_interpolated_goal()`` step, i.e.
``mat2euler(quat2mat(quat_slerp(mat2quat(euler2mat(start)), mat2quat(euler2mat(goal)), fraction)))``,
computed by robosuite's own transform_utils at run time: random, equal, nearly equal, large and zero
inputs, robosuite's ramp fractions (k / total_steps).
"""

import argparse
import os

import numpy as np
import robosuite.utils.transform_utils as T

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default=os.path.join(HERE, "..", "tests", "fixtures", "robosuite", "euler_ramp.npz"))
    p.add_argument("--n", type=int, default=600)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    rng = np.random.default_rng(args.seed)
    n, q = args.n, args.n // 6
    start = rng.uniform(-1.5, 1.5, (n, 3))
    goal = rng.uniform(-1.5, 1.5, (n, 3))
    start[:q] *= 1e-3                                             # small angles
    goal[q:2 * q] = start[q:2 * q]                                # start == goal
    goal[2 * q:3 * q] = start[2 * q:3 * q] + rng.normal(0, 1e-7, (q, 3))  # nearly equal
    goal[3 * q:4 * q] = rng.uniform(-3, 3, (q, 3))                # large
    start[4 * q:5 * q] = 0.0                                      # from zero
    fraction = np.concatenate([rng.integers(1, 6, n // 2) / 5.0, rng.integers(1, 26, n - n // 2) / 25.0])
    out = np.array([T.mat2euler(T.quat2mat(T.quat_slerp(T.mat2quat(T.euler2mat(s)), T.mat2quat(T.euler2mat(g)),
                                                        fraction=f))) for s, g, f in zip(start, goal, fraction)])
    np.savez_compressed(args.out, start=start, goal=goal, fraction=fraction, out=out)
    print(f"wrote {args.out}: {n} ramps")


if __name__ == "__main__":
    main()
