"""System identification by gradient: recover the link masses and joint damping of a perturbed Panda from
recorded controlled trajectories.

    python examples/system_id.py                          # 16 arms, 10 policy steps, up to 20 Levenberg-Marquardt steps
    python examples/system_id.py --arms 4 --steps 3 --iters 20 --plot sysid.png

The "true" arm: the shipped Panda with its 7 link masses scaled by U(0.8, 1.25) and its 7 joint dampings by
U(0.5, 2). It runs OSC_POSE to random targets (``tracking.py``) and we record the joint positions, velocities and
applied torques after every policy step (noiseless). Link 1's mass is not identifiable (see IDENTIFIABLE).
Starting from the nominal model,
Levenberg-Marquardt on the 14 log-scales minimises the mismatch of joints, velocities and torques of the
same controlled rollouts; its Jacobian (residuals × 14) comes from forward mode through the rollout
(``jax.jacfwd``: 14 tangents, cheaper than 14 reverse passes).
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

import tracking  # noqa: E402

PARAMS = ("log_mass_scale", "log_damping_scale")
# Link 1's centre of mass lies on joint 1's axis (the Panda model: ipos (0, 0, -0.07), axis z) and the link
# is hinged to the fixed base: its mass moves nothing the joints see (it enters neither M nor gravity
# torques), so no joint data can recover it: the fit leaves it where it starts and the errors cover
# links 2-7 (its Jacobian column is zero, which Levenberg-Marquardt's damping handles).
IDENTIFIABLE = "masses of links 2-7, damping of joints 1-7"


def run(arms=16, steps=10, substeps=25, iters=20, seed=0, log=print) -> dict:
    vg, h = tracking.problem(arms, steps, substeps)
    rng = np.random.default_rng(seed)
    true = tracking.nominal_theta()
    true["log_mass_scale"] = jnp.asarray(np.log(rng.uniform(0.8, 1.25, 7)))
    true["log_damping_scale"] = jnp.asarray(np.log(rng.uniform(0.5, 2.0, 7)))
    batch = tracking.random_batch(arms, steps, seed)
    (_, (_, q_rec, qd_rec, tau_rec)), _ = vg(true, batch)
    batch = dict(batch, q_rec=q_rec, qd_rec=qd_rec, tau_rec=tau_rec, weights=jnp.asarray(np.array([0.0, 0.0, 1.0])))
    theta = tracking.nominal_theta()

    jac = h["model_jacobian"]
    split = lambda v: dict(log_mass_scale=jnp.asarray(v[:7]), log_damping_scale=jnp.asarray(v[7:]))  # noqa: E731
    def err(v, k):  # relative errors; link 1's mass is left out (IDENTIFIABLE)
        e = np.abs(np.exp(np.asarray(split(v)[k]) - np.asarray(true[k])) - 1.0)
        return e[1:] if k == "log_mass_scale" else e

    out = dict(loss=[], mass_err=[], damping_err=[], arms=arms, steps=steps, substeps=substeps)
    t0 = time.perf_counter()
    x, lam = np.zeros(14), 1e-3
    r, J = (np.asarray(a) for a in jac(dict(theta, **split(x)), batch))
    for i in range(iters):
        cost = float(r @ r)
        out["loss"].append(cost)
        out["mass_err"].append(float(err(x, "log_mass_scale").max()))
        out["damping_err"].append(float(err(x, "log_damping_scale").max()))
        log(f"LM {i:3d} fit {cost:.3e}  max error: mass (links 2-7) {out['mass_err'][-1]:.3%}, "
            f"damping {out['damping_err'][-1]:.3%}  ({time.perf_counter() - t0:.0f} s)")
        if cost < 1e-24:
            break
        A, b = J.T @ J, J.T @ r
        converged = False
        for _ in range(10):  # Levenberg-Marquardt: raise the damping until the fit improves
            step = -np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), b)
            if np.linalg.norm(step) < 1e-10 * (1.0 + np.linalg.norm(x)):  # at the fit's floor: stop
                converged = True
                break
            rn, Jn = (np.asarray(a) for a in jac(dict(theta, **split(x + step)), batch))
            if np.all(np.isfinite(rn)) and float(rn @ rn) < cost:
                x, r, J, lam = x + step, rn, Jn, max(lam / 10, 1e-9)
                break
            lam *= 10
        else:
            break
        if converged:
            break
    x = split(x)
    m0 = h["m0"]
    out["true_mass"] = (np.asarray(m0.body_mass)[h["links"]] * np.exp(np.asarray(true["log_mass_scale"]))).tolist()
    out["fit_mass"] = (np.asarray(m0.body_mass)[h["links"]] * np.exp(np.asarray(x["log_mass_scale"]))).tolist()
    out["true_damping"] = (np.asarray(m0.dof_damping)[h["dof_idx"]] * np.exp(np.asarray(true["log_damping_scale"]))).tolist()
    out["fit_damping"] = (np.asarray(m0.dof_damping)[h["dof_idx"]] * np.exp(np.asarray(x["log_damping_scale"]))).tolist()
    rel = lambda k: np.abs(np.exp(np.asarray(x[k]) - np.asarray(true[k])) - 1.0).tolist()  # noqa: E731
    out["final_mass_err"], out["final_damping_err"] = rel("log_mass_scale"), rel("log_damping_scale")
    log("link masses (kg) true " + str(np.round(out["true_mass"], 3).tolist()) + " fit " + str(np.round(out["fit_mass"], 3).tolist()))
    log("joint damping true " + str(np.round(out["true_damping"], 4).tolist()) + " fit " + str(np.round(out["fit_damping"], 4).tolist()))
    return out


def plot(out, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    ax[0].semilogy(out["mass_err"], label="masses, links 2-7")
    ax[0].semilogy(out["damping_err"], label="joint damping")
    ax[0].axhline(0.02, color="gray", ls=":", label="2 %")
    ax[0].set_xlabel("Levenberg-Marquardt iteration")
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
    return tracking.example_main(argv, __doc__, run, plot, arms=16, iters=20, plot_name="system_id.png")


if __name__ == "__main__":
    main()
