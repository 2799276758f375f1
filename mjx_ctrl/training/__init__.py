"""Brax PPO on the controller-action tasks, one job a module (:mod:`mjx_ctrl.train` is their face):

* :mod:`~mjx_ctrl.training.config`: presets, the task env, PPO settings fitted to the devices;
* :mod:`~mjx_ctrl.training.ppo`: training (evals, checkpoints, time limit, resume);
* :mod:`~mjx_ctrl.training.evaluation`: success rate and return of a policy;
* :mod:`~mjx_ctrl.training.runs`: run directories written and read back;
* :mod:`~mjx_ctrl.training.plots` / :mod:`~mjx_ctrl.training.rendering`: reward curve, rollout GIF;
* :mod:`~mjx_ctrl.training.background`: compiles in threads beside the caller's, errors raised in it.
"""
