"""System identification by gradient: recover the link masses and joint damping of a perturbed Panda from
recorded controlled trajectories.

    python examples/system_id.py                          # 16 arms, 10 policy steps, up to 60 L-BFGS steps
    python examples/system_id.py --arms 4 --steps 3 --iters 20 --plot sysid.png

The "true" arm: the shipped Panda with its 7 link masses scaled by U(0.8, 1.25) and its 7 joint dampings by
U(0.5, 2). It runs OSC_POSE to random targets (``tracking.py``) and we record the joint positions and the
applied torques after every policy step (noiseless). Starting from the nominal model, L-BFGS (optax) on
the 14 log-scales minimises the mismatch of joints and torques of the same controlled rollouts.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402

import tracking  # noqa: E402

PARAMS = ("log_mass_scale", "log_damping_scale")


def run(arms=16, steps=10, substeps=25, iters=60, seed=0, log=print) -> dict:
    vg, h = tracking.problem(arms, steps, substeps)
    rng = np.random.default_rng(seed)
    true = tracking.nominal_theta()
    true["log_mass_scale"] = jnp.asarray(np.log(rng.uniform(0.8, 1.25, 7)), jnp.float32)
    true["log_damping_scale"] = jnp.asarray(np.log(rng.uniform(0.5, 2.0, 7)), jnp.float32)
    batch = tracking.random_batch(arms, steps, seed)
    (_, (_, q_rec, tau_rec)), _ = vg(true, batch)
    batch = dict(batch, q_rec=q_rec, tau_rec=tau_rec, weights=jnp.asarray([0.0, 0.0, 1.0], jnp.float32))
    theta = tracking.nominal_theta()
    fixed = {k: v for k, v in theta.items() if k not in PARAMS}

    def value(x):
        return vg(dict(fixed, **x), batch)[0][0]

    opt = optax.lbfgs()
    x = {k: theta[k] for k in PARAMS}
    state = opt.init(x)
    err = lambda x, k: np.abs(np.exp(np.asarray(x[k]) - np.asarray(true[k])) - 1.0)  # noqa: E731
    out = dict(loss=[], mass_err=[], damping_err=[], arms=arms, steps=steps, substeps=substeps)
    t0 = time.perf_counter()
    for i in range(iters):
        (loss, _), g = vg(dict(fixed, **x), batch)
        out["loss"].append(float(loss))
        out["mass_err"].append(float(err(x, "log_mass_scale").max()))
        out["damping_err"].append(float(err(x, "log_damping_scale").max()))
        log(f"lbfgs {i:3d} loss {float(loss):.3e}  max error: mass {out['mass_err'][-1]:.2%}, "
            f"damping {out['damping_err'][-1]:.2%}  ({time.perf_counter() - t0:.0f} s)")
        if float(loss) < 1e-12:
            break
        upd, state = opt.update({k: g[k] for k in PARAMS}, state, x, value=loss, grad={k: g[k] for k in PARAMS},
                                value_fn=value)
        x = optax.apply_updates(x, upd)
    m0 = h["m0"]
    out["true_mass"] = (np.asarray(m0.body_mass)[h["links"]] * np.exp(np.asarray(true["log_mass_scale"]))).tolist()
    out["fit_mass"] = (np.asarray(m0.body_mass)[h["links"]] * np.exp(np.asarray(x["log_mass_scale"]))).tolist()
    out["true_damping"] = (np.asarray(m0.dof_damping)[h["dof_idx"]] * np.exp(np.asarray(true["log_damping_scale"]))).tolist()
    out["fit_damping"] = (np.asarray(m0.dof_damping)[h["dof_idx"]] * np.exp(np.asarray(x["log_damping_scale"]))).tolist()
    out["final_mass_err"] = err(x, "log_mass_scale").tolist()
    out["final_damping_err"] = err(x, "log_damping_scale").tolist()
    log("link masses (kg) true " + str(np.round(out["true_mass"], 3).tolist()) + " fit " + str(np.round(out["fit_mass"], 3).tolist()))
    log("joint damping true " + str(np.round(out["true_damping"], 4).tolist()) + " fit " + str(np.round(out["fit_damping"], 4).tolist()))
    return out


def plot(out, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    ax[0].semilogy(out["mass_err"], label="link masses")
    ax[0].semilogy(out["damping_err"], label="joint damping")
    ax[0].axhline(0.02, color="gray", ls=":", label="2 %")
    ax[0].set_xlabel("L-BFGS iteration")
    ax[0].set_ylabel("max relative error")
    ax[0].legend()
    x = np.arange(7)
    ax[1].bar(x - 0.2, out["true_mass"], 0.4, label="true")
    ax[1].bar(x + 0.2, out["fit_mass"], 0.4, label="recovered")
    ax[1].set_xticks(x, [f"link{i + 1}" for i in x])
    ax[1].set_ylabel("mass (kg)")
    ax[1].legend()
    fig.suptitle(f"Panda system identification from {out['arms']} controlled rollouts of {out['steps']} policy steps",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--arms", type=int, default=16)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--substeps", type=int, default=25)
    p.add_argument("--iters", type=int, default=60)
    p.add_argument("--plot", default="system_id.png")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    out = run(a.arms, a.steps, a.substeps, a.iters)
    plot(out, a.plot)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return out


if __name__ == "__main__":
    main()
