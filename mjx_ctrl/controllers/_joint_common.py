"""Pieces shared by the joint-space controllers: validated config parsing and the optional interpolator."""

from __future__ import annotations

from typing import Optional

import numpy as np

from mjx_ctrl import base, compat, interpolators


def io_ranges(kw: dict, n: int, out_default: float):
    """Pops and validates ``input_min/max`` (default ±1) and ``output_min/max`` (default ±``out_default``),
    each a scalar or n values, into the ``Controller`` fields."""
    in_max = base.nums2array(kw.pop("input_max", 1), n, "input_max")
    in_min = base.nums2array(kw.pop("input_min", -1), n, "input_min")
    base.check_range(in_min, in_max, "input_min/input_max")
    if np.any(in_max == in_min):
        raise ValueError("input_min/input_max: the input range must not be empty")
    out_max = base.nums2array(kw.pop("output_max", out_default), n, "output_max")
    out_min = base.nums2array(kw.pop("output_min", -out_default), n, "output_min")
    return dict(
        input_min=base.as_tuple(in_min),
        input_max=base.as_tuple(in_max),
        output_min=base.as_tuple(out_min),
        output_max=base.as_tuple(out_max),
    )


def interpolation(kw: dict) -> dict:
    """Pops and validates ``interpolation``, ``ramp_ratio``, ``policy_freq`` (Hz) and ``quirks``."""
    interp: Optional[str] = kw.pop("interpolation", None)
    base.check_choice(interp, (None, "linear"), "interpolation")
    ramp_ratio = float(kw.pop("ramp_ratio", 0.2))
    if not 0 < ramp_ratio <= 1:
        raise ValueError(f"ramp_ratio: must be in (0, 1], got {ramp_ratio}")
    policy_freq = float(kw.pop("policy_freq", 20))
    if policy_freq <= 0:
        raise ValueError(f"policy_freq: must be > 0, got {policy_freq}")
    return dict(
        interpolation=interp,
        ramp_ratio=ramp_ratio,
        policy_freq=policy_freq,
        quirks=compat.resolve(kw.pop("quirks", "robosuite")),
    )


def total_steps(ctrl) -> float:
    """The controller's interpolation ramp length in substeps."""
    return interpolators.total_steps(ctrl.ramp_ratio, 1.0 / ctrl.arm.timestep, ctrl.policy_freq)


def interp_next(ctrl, s_interp, goal):
    """``(value, interp_state)``: the interpolated goal, or ``goal`` itself without interpolation."""
    if ctrl.interpolation is None:
        return goal, s_interp
    return interpolators.linear(s_interp, total_steps(ctrl), ctrl.quirks.interpolator)


def interp_set(ctrl, s_interp, goal):
    """Starts a ramp towards ``goal`` (no-op without interpolation)."""
    if ctrl.interpolation is None:
        return s_interp
    return interpolators.set_goal(s_interp, goal, ctrl.quirks.interpolator)


def interp_reset(ctrl, s_interp, goal):
    """The interpolator's reset to ``goal`` (no-op without interpolation)."""
    if ctrl.interpolation is None:
        return s_interp
    return interpolators.reset(s_interp, goal, ctrl.quirks.interpolator)
