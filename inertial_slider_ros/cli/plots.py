"""Every plot of the command line, the demo and the benchmarks, in one place.

All write a PNG (matplotlib's Agg backend: no screen needed) and take SI values.
"""

import math
import os

import numpy as np

from ..control.controller import STATES
from ..control.recording import COLUMNS, read_recording


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return matplotlib, plt


def _save(fig, path):
    _, plt = _pyplot()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_steps(path, labels, steps_nm, title):
    """Bar chart of the step per period for each label (the paper's Fig. 14 style)."""
    _, plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    bars = ax.bar(labels, steps_nm, color="#4878a8")
    for bar, value in zip(bars, steps_nm):
        ax.annotate(f"{value:.2f}", (bar.get_x() + bar.get_width() / 2, value),
                    ha="center", va="bottom", fontsize=9)
    ax.set_ylabel("step per period (nm)")
    ax.set_ylim(min(steps_nm) * 0.95, max(steps_nm) * 1.03)
    ax.set_title(title, fontsize=10)
    _save(fig, path)


def plot_trace(path, result, config):
    """Slider and plate position, and the voltage, against time from a traced run."""
    _, plt = _pyplot()
    tr = result.trace
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True)
    ax1.plot(tr[:, 0] * 1e3, tr[:, 1] * 1e9, label="slider x_s")
    ax1.plot(tr[:, 0] * 1e3, tr[:, 2] * 1e9, label="plate x_a", lw=0.8)
    ax1.set_ylabel("position (nm)")
    ax1.legend(loc="upper left")
    ax2.plot(tr[:, 0] * 1e3, tr[:, 3], color="k", lw=0.8)
    ax2.set_ylabel("voltage (V)")
    ax2.set_xlabel("time (ms)")
    ax1.set_title(f"{config.waveform.shape} drive, {config.friction.model} friction: mean step "
                  f"{result.mean_step_m * 1e9:.2f} nm", fontsize=10)
    _save(fig, path)


def plot_target_sweep(path, results, tolerance, title, others=None, label="offline core",
                      others_label="over DDS"):
    """Final error and settling time against target distance, both directions.

    ``others``: a second set of results (the same targets over topics) drawn as markers.
    """
    _, plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.8, 6.4), sharex=True)
    sets = [(results, "-", label, 4)] + ([(others, "", others_label, 7)] if others else [])
    for rset, line, name, size in sets:
        for sign, colour, direction in ((1, "#1f5f9f", "+"), (-1, "#c0392b", "-")):
            rs = [r for r in rset if np.sign(r.target) == sign and r.state == "on_target"]
            d = np.array([abs(r.target) for r in rs])
            err = np.array([abs(r.final_error) for r in rs]) * 1e9
            settle = np.array([r.settling_time for r in rs])
            marker = ("o" if sign > 0 else "s") if line else ("x" if sign > 0 else "+")
            style = dict(color=colour, ls=line or "none", marker=marker, ms=size,
                         label=f"{name}, {direction}", lw=1.0)
            ax1.loglog(d * 1e6, np.maximum(err, 1e-3), **style)
            ax2.loglog(d * 1e6, settle, **style)
    ax1.axhline(tolerance * 1e9, color="#27ae60", ls=":", label="tolerance")
    ax1.set_ylabel("|final error| (nm)")
    ax1.legend(fontsize=7, ncol=2, loc="best")
    ax1.grid(alpha=0.3, which="both")
    ax2.set_ylabel("settling time (s)")
    ax2.set_xlabel("move distance (um)")
    ax2.grid(alpha=0.3, which="both")
    ax1.set_title(title, fontsize=10)
    _save(fig, path)


def plot_demo(path, data, title):
    """Slider and plate position against time: the whole run and a zoom on two periods."""
    _, plt = _pyplot()
    t = data[:, 0] - data[0, 0]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6))
    ax1.plot(t, data[:, 1] * 1e6, label="slider (slider/joint_states)")
    ax1.plot(t, data[:, 2] * 1e6, label="plate", lw=0.7)
    ax1.set_ylabel("position (um)")
    ax1.set_xlabel("plant time (s)")
    ax1.legend(loc="upper left")
    ax1.set_title(title, fontsize=10)
    zoom = (t > t[-1] - 0.032)
    ax2.plot(t[zoom] * 1e3, (data[zoom, 1] - data[zoom, 1][0]) * 1e9, ".-", ms=2,
             label="slider")
    ax2.plot(t[zoom] * 1e3, data[zoom, 2] * 1e9, ".-", ms=2, lw=0.7, label="plate")
    ax2.set_xlabel("plant time (ms)")
    ax2.set_ylabel("position (nm)")
    ax2.legend(loc="upper left")
    _save(fig, path)


def plot_recording(path, output, title=None):
    """Plot a recording file (see :func:`plot_rows`)."""
    cols, meta = read_recording(path)
    return plot_rows(np.column_stack([cols[c] for c in COLUMNS]), output, meta,
                     title or meta.get("title") or os.path.basename(path))


def plot_rows(rows, output, meta=None, title=""):
    """Position and target, error, voltage and state against time, one PNG."""
    _, plt = _pyplot()
    meta = meta or {}
    cols = {c: np.asarray(rows, dtype=float)[:, i] for i, c in enumerate(COLUMNS)}
    t = cols["t_s"]
    x, target, volts = cols["slider_position_m"], cols["target_m"], cols["voltage_V"]
    fig, axes = plt.subplots(3, 1, figsize=(7.0, 7.5), sharex=True,
                             gridspec_kw={"height_ratios": [3, 2, 2]})
    ax = axes[0]
    ax.plot(t, x * 1e6, color="#1f5f9f", lw=1.0, label="slider position")
    ax.plot(t, target * 1e6, color="#c0392b", lw=1.0, ls="--", label="target")
    ax.set_ylabel("position (um)")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1]
    err = (target - x) * 1e9
    ok = np.isfinite(err)
    ax.plot(t[ok], err[ok], color="#444444", lw=0.8)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylabel("target - position (nm)")
    ax.grid(alpha=0.3)
    tol = meta.get("tolerance_m")
    if isinstance(tol, (int, float)) and math.isfinite(tol):
        for sign in (1, -1):
            ax.axhline(sign * tol * 1e9, color="#27ae60", lw=0.8, ls=":")
    ax = axes[2]
    ax.plot(t, volts, color="#8e44ad", lw=0.6)
    ax.set_ylabel("voltage (V)")
    ax.set_xlabel("plant time (s)")
    ax.grid(alpha=0.3)
    states = cols["controller_state"]
    colours = {"stepping": "#f5cba7", "fine": "#aed6f1", "on_target": "#abebc6",
               "failed": "#f1948a"}
    for code, name in enumerate(STATES):
        if name not in colours:
            continue
        mask = states == code
        if mask.any():
            axes[0].fill_between(t, 0, 1, where=mask, color=colours[name], alpha=0.5,
                                 transform=axes[0].get_xaxis_transform(), lw=0,
                                 label=name)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(title or meta.get("title", ""), fontsize=10)
    _save(fig, output)
    return output
