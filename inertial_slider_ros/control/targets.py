"""Random target campaigns on the axes of a stage: how the controller copes with a device.

A campaign draws ``count`` targets per axis from a seed (step lengths log-uniform between
``shortest`` and ``longest``, both directions, kept inside the travel), moves to them in
turn with the closed loop of :func:`~inertial_slider_ros.control.closed_loop.run_closed_loop`
(the controller reads the axis's *measured* position, as on a real stage), and summarises
the final errors (true and measured), settling times and steps, up versus down.

The tolerance is what the sensor allows
(:func:`~inertial_slider_ros.control.controller.sensor_tolerance`): three times its noise,
never below its resolution or the ideal 1 nm.
"""

import math
from dataclasses import replace

import numpy as np

from .closed_loop import run_closed_loop
from .controller import ControllerSettings

#: Campaign defaults of docs/interfaces.md: 20 nm .. 200 um, both directions.
SHORTEST, LONGEST = 20e-9, 200e-6


def draw_targets(count, seed, travel, shortest=SHORTEST, longest=LONGEST, start=0.0):
    """``count`` absolute targets (m): moves of log-uniform length, random signs, in travel.

    A move that would leave 90 % of the travel goes the other way. Deterministic in
    ``seed``.
    """
    if count < 1 or not 0.0 < shortest <= longest:
        raise ValueError("need count >= 1 and 0 < shortest <= longest")
    rng = np.random.default_rng(seed)
    lengths = np.exp(rng.uniform(math.log(shortest), math.log(longest), count))
    signs = np.where(rng.random(count) < 0.5, -1.0, 1.0)
    half = 0.45 * travel
    targets, x = [], float(start)
    for length, sign in zip(lengths, signs):
        if abs(x + sign * length) > half:
            sign = -sign
        x += sign * length
        targets.append(float(x))
    return targets


def run_campaign(config, count=50, seed=0, tolerance=None, settings=None, progress=None,
                 hold_time=0.05, parametric=True, targets=None):
    """Move to ``count`` random targets on one axis; returns (targets, MoveResults, band).

    ``band`` is the on-target tolerance used (m): ``tolerance``, else the sensor's.
    ``parametric``: the controller steps with drive commands the rig plays analytically,
    as slider_sim does (far faster than sample bursts, the same physics). ``targets``:
    these instead of drawing ``count`` from ``seed``.
    """
    settings = settings or ControllerSettings.for_config(config)
    if tolerance is not None:
        settings = replace(settings, tolerance=float(tolerance))
    if targets is None:
        targets = draw_targets(count, seed, config.travel)
    results, _ = run_closed_loop(config, targets, settings, hold_time=hold_time,
                                 progress=progress, parametric=parametric)
    return targets, results, settings.tolerance


def _stats(values):
    values = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if values.size == 0:
        return {"n": 0}
    return {"n": int(values.size), "median": float(np.median(values)),
            "p95": float(np.percentile(values, 95)), "max": float(values.max()),
            "mean": float(values.mean())}


def summarise(targets, results, start=0.0, tolerance=None):
    """Distribution of a campaign's outcomes, all moves and split into up and down."""
    previous = [start] + list(targets[:-1])
    rows = []
    for target, before, r in zip(targets, previous, results):
        rows.append({"direction": 1 if target > before else -1,
                     "length": abs(target - before), "state": r.state,
                     "error": r.final_error, "settling": r.settling_time,
                     "steps": abs(r.steps), "reason": r.reason})

    def part(sel):
        # settled: found on target (a settling time) and not failed since; a move whose
        # noisy reading left the band during the hold is re-correcting at its end, still
        # settled (its final error is the true one all the same)
        on = [r for r in sel if r["state"] != "failed" and math.isfinite(r["settling"])]
        return {"moves": len(sel), "on_target": len(on),
                "recorrecting": sum(r["state"] != "on_target" for r in on),
                "abs_error_m": _stats([abs(r["error"]) for r in on]),
                "settling_s": _stats([r["settling"] for r in on]),
                "steps": _stats([r["steps"] for r in sel]),
                "failed": [r["reason"] or f"ended {r['state']}" for r in sel
                           if r["state"] == "failed" or not math.isfinite(r["settling"])]}

    return {"tolerance_m": tolerance, "all": part(rows),
            "up": part([r for r in rows if r["direction"] > 0]),
            "down": part([r for r in rows if r["direction"] < 0])}
