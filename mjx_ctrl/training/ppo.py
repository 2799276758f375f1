"""PPO on a task preset, with this package's evals, checkpoints after every eval, time limit and resume.

The PPO is Brax's: on one device its algorithm run as :mod:`mjx_ctrl.training.ppo_jit`'s jitted programs
(shorter compiles), else (several devices, domain randomization, a Brax-only setting) ``ppo.train`` itself.

jax >= 0.10 removed ``jax.device_put_replicated``, which brax 0.14.2's ``ppo.train`` calls; importing this
module installs the stand-in from :mod:`mjx_ctrl.envs._brax_compat` only when jax lacks it.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Dict, Optional, Sequence

import jax
import numpy as np

from mjx_ctrl import envs, progress as progress_lib
from mjx_ctrl.envs import _brax_compat
from mjx_ctrl.training import background, config as config_lib, evaluation, ppo_jit, runs

_brax_compat.install()


class _TimeUp(Exception):
    """Raised from the eval callback to end ``ppo.train`` at ``time_limit_s``."""


def _scalar_metrics(metrics: Dict[str, Any]) -> Dict[str, float]:
    out = {}
    for k, v in metrics.items():
        try:
            out[k] = float(np.asarray(v))
        except (TypeError, ValueError):
            pass
    return out


def _printer(t0: float):
    def show(step: int, m: Dict[str, float]) -> None:
        sps = m.get("training/sps", float("nan"))
        print(f"[{time.time() - t0:7.1f} s] step {step:>10,}  return {m['eval/episode_reward']:9.3f}"
              f" ± {m['eval/episode_reward_std']:.3f}  success {m['eval/episode_solved']:6.1%}"
              f" (last step {m['eval/final_success']:6.1%})  final dist {m['eval/final_distance']:.4f}"
              f"  train sps {sps:,.0f}", flush=True)

    return show


def uses_jit_trainer(cfg: Dict[str, Any], trainer: str = "auto") -> bool:
    """Whether :func:`train` runs ``cfg`` on :mod:`~mjx_ctrl.training.ppo_jit` (else Brax's ``ppo.train``) for
    ``trainer`` ``"auto"``, ``"jit"`` or ``"brax"``; ValueError naming the field for another ``trainer`` or
    for ``"jit"`` where it cannot run (``ppo_jit.supports``)."""
    if trainer not in ("auto", "jit", "brax"):
        raise ValueError(f"trainer: must be 'auto', 'jit' or 'brax', got {trainer!r}")
    ppo_kw = {k: v for k, v in cfg["ppo"].items() if k != "num_eval_envs"}
    n_devices = len(config_lib.local_devices(cfg.get("devices")))
    why_not = ppo_jit.supports(ppo_kw, n_devices, randomized=bool(cfg.get("randomize")))
    if trainer == "jit" and why_not:
        raise ValueError(f"trainer: 'jit' cannot run this configuration ({why_not})")
    return trainer == "jit" or (trainer == "auto" and why_not is None)


def compile_label(use_jit: bool, overlap: bool, warp: bool) -> str:
    """The status line shown while a training run compiles: what compiles, and beside what. ``warp``: MuJoCo
    Warp's kernels compile too (:mod:`mjx_ctrl.mjwarp_precompile`; a machine's first run compiles them,
    ~45 s for PickCube on an H200, later runs read Warp's cache)."""
    if use_jit:
        xla = "the PPO update, the env reset" + ((", " if warp else " and ") + "the evaluation" if overlap else "")
        return (f"compiling {xla} (XLA) and MuJoCo Warp's kernels (Warp), in parallel" if warp
                else f"compiling {xla} (XLA, in parallel)")
    xla = "the environment reset" + (" (XLA, first call)" if overlap else " and the evaluation (XLA, first call)")
    return f"compiling MuJoCo Warp's kernels (Warp), then {xla}" if warp else f"compiling {xla}"


def train(
    task_or_preset: str = "reach",
    out_dir: Optional[str] = None,
    *,
    config: Optional[Dict[str, Any]] = None,
    progress: Optional[Callable[[int, Dict[str, float]], None]] = "print",
    video: bool = True,
    time_limit_s: Optional[float] = None,
    resume: Optional[str] = None,
    overlap_compile: bool = True,
    trainer: str = "auto",
    warp_precompile: bool = True,
    warp_no_mathdx: Sequence[str] = (),
    **config_kwargs,
) -> runs.TrainResult:
    """Trains PPO on a task preset (``"reach"``, ``"reach_tiny"``, ``"pick_cube"``, ``"press"``).

    ``config_kwargs`` go to :func:`~mjx_ctrl.training.config.build_config` (``controller``, ``impedance``,
    ``robot``, ``num_envs``, ``num_timesteps``, ``num_evals``, ``seed``, ``randomize``, ``env_overrides``,
    ``ppo_overrides``, ``devices``), or pass a complete ``config``. Brax pmaps the training over the first
    ``config["devices"]`` local devices (all of them for None) and the evals are split over the same devices
    (see docs/multi_gpu.md). With ``out_dir`` the run is saved there (:mod:`mjx_ctrl.training.runs`).
    ``progress``: ``"print"`` (default), None, or ``fn(step, metrics)``, called after every eval.

    Evals (``num_evals`` of them, the first at step 0) run here, not in Brax's evaluator (``ppo.train`` gets
    ``run_evals=False``): ``num_eval_envs`` fresh episodes of the deterministic policy, one compiled
    function for all evals (Brax's evaluator compiles twice: its normaliser's ``std_eps`` changes weak type
    after the first update). Metrics: ``eval/episode_reward`` (+ ``_std``), ``eval/episode_solved`` (success
    rate), ``eval/final_success``, ``eval/final_distance``.

    With ``out_dir`` the latest params, config and metrics are also written after every eval, so a run
    that is killed keeps its last evaluated policy. ``time_limit_s``: stop at the first eval after this
    many seconds (wall clock, compilation included) and return that eval's policy (``notes`` says so).

    ``resume``: a run directory to continue from: PPO starts from its params (normaliser, policy, value),
    and the eval history continues its steps and wall clock (``config["resumed_from"]``). Its task, env,
    network, episode length and observation normalisation must equal this run's (ValueError naming the
    field); the other PPO settings (``num_envs``, ``num_timesteps``, ...) may differ, e.g. a CPU run
    continued on a GPU with more envs. ``num_timesteps`` counts the new steps only.

    ``overlap_compile``: the evaluation compiles in a thread while the PPO training step compiles (XLA releases
    the GIL), so the first training chunk starts one compile earlier; the step-0 eval then runs after that
    chunk, on the step-0 params, and is shown and recorded with the step-0 wall clock. The jit trainer runs
    the env only once every compile has finished (:func:`~mjx_ctrl.training.ppo_jit.train`); Brax's trainer
    compiles its step on its first call, so with MJX-Warp on a GPU it gets no overlap.

    ``trainer``: ``"jit"`` (:mod:`~mjx_ctrl.training.ppo_jit`: one device, no domain randomization, the PPO
    settings of its ``SUPPORTED``; ValueError naming the field otherwise), ``"brax"`` (``ppo.train``), or
    ``"auto"`` (jit where it can run, else brax). Both give the same updates up to float rounding.

    ``warp_precompile``: on an MJX-Warp env, compile MuJoCo Warp's kernels in parallel before the env first
    runs (:mod:`mjx_ctrl.mjwarp_precompile`; in a thread beside XLA's compiles with the jit trainer, before
    Brax's), instead of one module after the other inside the first step; ``warp_no_mathdx``: its groups of
    modules built without libmathdx, a shorter first compile for slower steps
    (:func:`mjx_ctrl.mjwarp_precompile.without_mathdx`; ValueError without the precompile).
    """
    evaluation.check_no_mathdx(warp_precompile, warp_no_mathdx)
    cfg = config if config is not None else config_lib.build_config(task_or_preset, **config_kwargs)
    devices = config_lib.local_devices(cfg.get("devices"))
    config_lib.check_devices(cfg, len(devices))
    use_jit = uses_jit_trainer(cfg, trainer)
    restore, step0, time0, history = None, 0, 0.0, []
    if resume is not None:
        cfg = dict(cfg)
        restore, prev_history, cfg["resumed_from"] = runs.resume_state(resume, cfg)
        step0, time0 = cfg["resumed_from"]["steps"], cfg["resumed_from"]["time_s"]
        history = list(prev_history)
    env = config_lib.make_env(cfg["task"], **cfg["env"])
    # Brax's trainer would run MJX-Warp on a GPU while the evaluation compiles beside it (see overlap_compile)
    overlap = overlap_compile and (use_jit or getattr(env, "impl", "jax") != "warp"
                                   or all(d.platform == "cpu" for d in devices))
    ppo_kw = dict(cfg["ppo"])
    num_eval_envs = int(ppo_kw.pop("num_eval_envs", 128))
    randomization_fn = envs.make_randomization_fn() if cfg.get("randomize") else None
    t0 = time.time()
    shower = _printer(t0 - time0) if progress == "print" else progress
    evaluator: Dict[str, Any] = {}
    eval_key = [jax.random.PRNGKey(int(ppo_kw.get("seed", 0)) + 12345)]

    latest: Dict[str, Any] = {}
    status: Dict[str, Any] = {}  # the status line shown while XLA compiles (progress="print")

    pending: Dict[str, Any] = {}  # the step-0 eval while its program compiles in a thread (overlap_compile)

    def begin(what):  # replace the status line (progress="print")
        if progress == "print":
            status.get("s") and status["s"].stop()
            status["s"] = progress_lib.Status(what)
            status["s"].__enter__()

    def record(step, params, k, when):
        stats = evaluator["fn"](params, k)
        entry = {"step": step0 + int(step), "time": when,
                 **{f"eval/{k_}": v for k_, v in evaluation.eval_metrics(stats).items()}}
        if step > 0 or not resume:  # a resumed run's step 0 is the previous run's last eval
            history.append(entry)
        return entry

    def show_first(entry):
        status.get("s") and status["s"].stop()
        if shower is not None:
            shower(step0, entry)

    def resolve_pending():  # join the eval's compile, run the step-0 eval
        if pending.get("job") is not None:
            pending["job"].join()
        entry = record(0, pending["params"], pending["key"], pending["time"])
        pending.clear()
        show_first(entry)

    def evaluator_for(make_policy):
        if "fn" not in evaluator:
            evaluator["fn"] = evaluation.make_evaluator(env, make_policy, num_eval_envs, cfg["episode_length"],
                                             devices=devices)
        return evaluator["fn"]

    def eval_compile_fn(make_policy, params):  # ppo_jit, in a thread beside its compiles; params abstract
        evaluator_for(make_policy).precompile(params, jax.random.PRNGKey(0))

    def policy_params_fn(step, make_policy, params):  # called at step 0 and after every training chunk
        evaluator_for(make_policy)
        eval_key[0], k = jax.random.split(eval_key[0])
        p = evaluation.strong(params)
        latest.update(make_policy=make_policy, params=params, step=int(step))
        if step == 0 and overlap:
            pending.update(params=p, key=k, time=time0 + time.time() - t0)
            if use_jit:  # compiled beside the update (eval_compile_fn); runs after the first training chunk
                begin("the first training update")
                return
            pending["job"] = background.Job(lambda: evaluator["fn"].precompile(p, k), name="mjx_ctrl-eval-compile")
            begin("compiling the evaluation and the PPO training step (in parallel), then the first training "
                  "chunk")
            return
        if pending:
            resolve_pending()
        entry = record(step, p, k, time0 + time.time() - t0)
        if step == 0:  # later entries are shown with their training metrics
            show_first(entry)
            begin("compiling the PPO training step, then the first training chunk")
        if out_dir is not None:
            runs.save_checkpoint(out_dir, cfg, params, history)
        if time_limit_s is not None and step > 0 and time.time() - t0 > time_limit_s:
            status.get("s") and status["s"].stop()
            if shower is not None:
                shower(step0 + int(step), history[-1])
            raise _TimeUp()

    def progress_fn(step, metrics):  # right after policy_params_fn for the same step (run_evals=False)
        entry = history[-1] if step > 0 and history and history[-1]["step"] == step0 + int(step) else None
        if entry is None:
            return
        entry.update({k: v for k, v in _scalar_metrics(metrics).items() if not k.startswith("eval/")})
        status.get("s") and status["s"].stop()
        if shower is not None:
            shower(step0 + int(step), entry)

    if progress == "print":
        physics = {"jax": "MJX-JAX", "warp": "MJX-Warp"}.get(getattr(env, "impl", "jax"), "MJX")
        print(f"training {cfg['preset']}: {type(env).__name__} on {physics}, controller {env.arm_controller.name}"
              f" ({getattr(env.arm_controller, 'impedance_mode', 'fixed')}), action {env.action_size}, "
              f"obs {env.observation_size}, {env.substeps} substeps/step, {ppo_kw['num_envs']} envs, "
              f"{ppo_kw['num_timesteps']:,} steps, {len(devices)} device(s) {devices}"
              + (f", resuming at step {step0:,}" if resume else ""), flush=True)
    notes = [f"trainer: {'jit (mjx_ctrl.training.ppo_jit)' if use_jit else 'brax (ppo.train)'}"]

    def first_update(times):  # ppo_jit: the first PPO update has run
        phases = ", ".join(f"{k[:-2].replace('_', ' ')} at {v:.1f} s"
                           for k, v in sorted(times.items(), key=lambda kv: kv[1]))
        notes.append("first PPO update: " + phases)
        if progress == "print":
            status.get("s") and status["s"].stop()
            print(f"[{time.time() - t0 + time0:7.1f} s] first PPO update done ({phases} after training began)",
                  flush=True)
            begin("training to the first eval")

    warp_kernels = {}
    if warp_precompile and getattr(env, "impl", "jax") == "warp":
        def warp_kernels_fn():
            rep = evaluation.warp_kernels(env, warp_no_mathdx)
            notes.append(f"MuJoCo Warp's kernels: {rep.modules} modules loaded in {rep.seconds:.1f} s "
                         f"({rep.workers} threads, {rep.compiled} compiled)")
            shown = status.get("s")
            if progress == "print" and shown is not None:  # the status line says Warp's part is done
                shown.update(f"{shown.what}; Warp's kernels ready in {rep.seconds:.1f} s "
                             f"({rep.compiled} of {rep.modules} compiled)")

        warp_kernels["warp"] = warp_kernels_fn
    common = dict(environment=env, episode_length=cfg["episode_length"], wrap_env_fn=envs.wrap_for_training,
                  network_factory=config_lib.network_factory(cfg["network"]), progress_fn=progress_fn,
                  policy_params_fn=policy_params_fn, restore_params=restore, **ppo_kw)
    begin(compile_label(use_jit, overlap, warp=bool(warp_kernels)))
    try:
        if use_jit:
            make_policy, params, _ = ppo_jit.train(**common, on_first_update=first_update,
                                                   eval_compile_fn=eval_compile_fn if overlap else None,
                                                   compile_fns=warp_kernels)
        else:
            from brax.training.agents.ppo import train as ppo

            for fn in warp_kernels.values():  # Brax's trainer compiles its programs on their first call
                fn()
            make_policy, params, _ = ppo.train(
                **common,
                randomization_fn=randomization_fn,
                run_evals=False,
                num_eval_envs=1,
                max_devices_per_host=len(devices),  # brax pmaps over jax.local_devices()[:len(devices)]
            )
        if pending:  # no eval after step 0 (num_evals == 1)
            resolve_pending()
    except _TimeUp:
        make_policy, params = latest["make_policy"], latest["params"]
        notes.append(f"stopped by time_limit_s={time_limit_s} at step {latest['step']:,} "
                     f"(of {ppo_kw['num_timesteps']:,})")
        print(notes[-1], flush=True)
    finally:
        status.get("s") and status["s"].stop("stopped")
    train_time = time.time() - t0
    result = runs.TrainResult(env=env, config=cfg, params=params, make_policy=make_policy, history=history,
                         train_time=train_time, out_dir=out_dir, notes=notes, devices=[str(d) for d in devices])
    if out_dir is not None:
        runs.save_run(result, out_dir, video=video)
    return result
