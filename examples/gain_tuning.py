"""Gain tuning by gradient: fit OSC_POSE's per-axis kp and damping ratio to a tracking + torque objective.

    python examples/gain_tuning.py                       # 1024 arms, 10 policy steps, 30 Adam steps
    python examples/gain_tuning.py --arms 64 --steps 4 --iters 10 --plot gains.png
    python examples/gain_tuning.py --float32 --steps 5 --iters 12     # 1024 arms, ~30 min on 2 CPU cores

Every arm of a batch (near robosuite's init pose) gets a random target pose within ±15 cm; the objective is
the mean squared position error after each policy step plus 1e-6 · mean |τ|² (see ``tracking.py``).
Adam on (log kp, log damping ratio), 12 parameters shared by all arms, against a grid search over
(kp, damping ratio) equal on every axis with the same number of objective calls (one call = one rollout
and its gradient, the same compiled function, so the same wall clock). Both are scored on held-out targets.
"""

from __future__ import annotations

import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)  # float64: see tracking.py
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402

import tracking  # noqa: E402

TORQUE_WEIGHT = 1e-6


def run(arms=1024, steps=10, substeps=25, iters=30, lr=0.1, seed=0, log=print) -> dict:
    vg, _ = tracking.problem(arms, steps, substeps)
    train = tracking.random_batch(arms, steps, seed)
    test = tracking.random_batch(arms, steps, seed + 1)
    w = jnp.asarray(np.array([1.0, TORQUE_WEIGHT, 0.0]))
    train["weights"], test["weights"] = w, w
    theta = tracking.nominal_theta()
    gains = ("log_kp", "log_damping_ratio")
    opt = optax.adam(lr)
    state = opt.init({k: theta[k] for k in gains})
    out = dict(adam=[], grid=[], arms=arms, steps=steps, substeps=substeps, iters=iters,
               dtype=str(jnp.result_type(float)), seconds=[])
    t0 = time.perf_counter()
    for i in range(iters):
        (loss, _), g = vg(theta, train)
        upd, state = opt.update({k: g[k] for k in gains}, state)
        theta = dict(theta, **optax.apply_updates({k: theta[k] for k in gains}, upd))
        out["adam"].append(float(loss))
        out["seconds"].append(time.perf_counter() - t0)
        kp, zeta = np.exp(np.asarray(theta["log_kp"], float)), np.exp(np.asarray(theta["log_damping_ratio"], float))
        log(f"adam {i:3d} loss {float(loss):.5f}  kp {np.round(kp, 1).tolist()}  ζ {np.round(zeta, 2).tolist()}  "
            f"({time.perf_counter() - t0:.0f} s)")
    out["adam_kp"] = np.exp(np.asarray(theta["log_kp"])).tolist()
    out["adam_damping_ratio"] = np.exp(np.asarray(theta["log_damping_ratio"])).tolist()
    out["adam_test"] = float(vg(theta, test)[0][0])
    n = max(1, int(np.floor(np.sqrt(iters))))
    best = (np.inf, None)
    for kp in np.geomspace(50, 1000, n):
        for dr in np.linspace(0.5, 2.0, max(1, iters // n)):
            th = tracking.nominal_theta(kp, dr)
            loss = float(vg(th, train)[0][0])
            best = min(best, (loss, (float(kp), float(dr))), key=lambda x: x[0])
            out["grid"].append(loss)
            log(f"grid kp {kp:7.1f} ζ {dr:4.2f} loss {loss:.5f}")
    out["grid_kp"], out["grid_damping_ratio"] = best[1]
    out["grid_test"] = float(vg(tracking.nominal_theta(*best[1]), test)[0][0])
    out["default_test"] = float(vg(tracking.nominal_theta(), test)[0][0])
    log(f"held-out loss: default gains {out['default_test']:.5f}, grid best {out['grid_test']:.5f} "
        f"(kp {best[1][0]:.0f}, ζ {best[1][1]:.2f}), gradient {out['adam_test']:.5f}")
    return out


def plot(out, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    ax[0].plot(out["adam"], label="Adam (gradient)")
    ax[0].plot(np.minimum.accumulate(out["grid"]), label="grid search, best so far")
    ax[0].set_xlabel("objective calls (rollout + gradient)")
    ax[0].set_ylabel("training objective")
    ax[0].set_yscale("log")
    ax[0].legend()
    x = np.arange(6)
    ax[1].bar(x - 0.2, out["adam_kp"], 0.4, label="kp, gradient")
    ax[1].bar(x + 0.2, [out["grid_kp"]] * 6, 0.4, label="kp, grid")
    ax[1].set_xticks(x, ["x", "y", "z", "rx", "ry", "rz"])
    ax[1].set_ylabel("kp")
    ax2 = ax[1].twinx()
    ax2.plot(x, out["adam_damping_ratio"], "k.-", label="ζ, gradient")
    ax2.set_ylabel("damping ratio")
    ax[1].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"OSC_POSE gain tuning, {out['arms']} Panda arms, {out['steps']} policy steps; held-out: "
                 f"default {out['default_test']:.4f}, grid {out['grid_test']:.4f}, gradient {out['adam_test']:.4f}",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    return tracking.example_main(argv, __doc__, run, plot, arms=1024, iters=30, plot_name="gain_tuning.png", lr=0.1)


if __name__ == "__main__":
    main()
