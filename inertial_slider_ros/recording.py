"""Experiment recordings: one file format for offline runs and runs over topics.

A recording is a table with the columns of :data:`COLUMNS` (SI units) plus a few lines of
metadata. Written as CSV (``#`` header lines say what each column is, then a header
row; readable by numpy, pandas, spreadsheets) or NPZ (one array per column and a JSON
``meta`` entry). :func:`plot_recording` draws position and target, error, voltage and
controller state against time. No ROS in here.
"""

import json
import math
import os

import numpy as np

from .control import RECORD_COLUMNS, STATES

COLUMNS = RECORD_COLUMNS
#: What each column is (written into the file's header).
COLUMN_HELP = {
    "t_s": "plant time (s; over ROS: joint-state stamp - origin_stamp_s)",
    "slider_position_m": "slider position x_s (m)",
    "piezo_position_m": "plate top (contact) position x_a (m)",
    "voltage_V": "plate voltage (V)",
    "target_m": "closed-loop target the controller accepted (m; NaN before the first)",
    "controller_state": "position_controller state: " + ", ".join(
        f"{i} {s}" for i, s in enumerate(STATES)) + ", -1 unknown",
}


def write_recording(path, rows, meta=None):
    """Write rows (n x len(COLUMNS)) to ``path`` (.csv or .npz); returns the path."""
    rows = np.asarray(rows, dtype=float).reshape(-1, len(COLUMNS))
    meta = dict(meta or {})
    meta.setdefault("columns", list(COLUMNS))
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    if path.endswith(".npz"):
        np.savez_compressed(path, meta=json.dumps(meta),
                            **{c: rows[:, i] for i, c in enumerate(COLUMNS)})
        return path
    with open(path, "w", encoding="utf-8") as handle:
        handle.write("# inertial_slider_ros experiment recording\n")
        for key, value in meta.items():
            if key != "columns":
                handle.write(f"# {key}: {json.dumps(value)}\n")
        for name in COLUMNS:
            handle.write(f"# column {name}: {COLUMN_HELP[name]}\n")
        handle.write(",".join(COLUMNS) + "\n")
        np.savetxt(handle, rows, delimiter=",", fmt="%.12g")
    return path


def read_recording(path):
    """(dict column -> array, meta dict) of a file written by :func:`write_recording`."""
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    if path.endswith(".npz"):
        with np.load(path) as data:
            missing = [c for c in COLUMNS if c not in data]
            if missing:
                raise ValueError(f"{path}: not a recording (missing {', '.join(missing)})")
            return {c: data[c] for c in COLUMNS}, json.loads(str(data["meta"]))
    meta = {}
    header = None
    with open(path, encoding="utf-8") as handle:
        for number, line in enumerate(handle):
            if line.startswith("# ") and ": " in line and not line.startswith("# column"):
                key, _, value = line[2:].partition(": ")
                try:
                    meta[key] = json.loads(value)
                except json.JSONDecodeError:
                    meta[key] = value.strip()
            elif not line.startswith("#"):
                header = line.strip().split(",")
                break
    if header != list(COLUMNS):
        raise ValueError(f"{path}: not a recording (header row should be "
                         f"{','.join(COLUMNS)})")
    data = np.loadtxt(path, delimiter=",", skiprows=number + 1, ndmin=2)
    return {c: data[:, i] for i, c in enumerate(COLUMNS)}, meta


def plot_recording(path, output, title=None):
    """Plot a recording file (see :func:`plot_rows`)."""
    cols, meta = read_recording(path)
    return plot_rows(np.column_stack([cols[c] for c in COLUMNS]), output, meta,
                     title or meta.get("title") or os.path.basename(path))


def plot_rows(rows, output, meta=None, title=""):
    """Position and target, error, voltage and state against time, one PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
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
    fig.tight_layout()
    fig.savefig(output, dpi=120)
    plt.close(fig)
    return output
