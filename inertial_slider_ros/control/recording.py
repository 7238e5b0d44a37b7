"""Experiment recordings: one file format for offline runs and runs over topics.

A recording is a table with the columns of :data:`COLUMNS` (SI units) plus a few lines of
metadata. Written as CSV (``#`` header lines say what each column is, then a header
row; readable by numpy, pandas, spreadsheets) or NPZ (one array per column and a JSON
``meta`` entry); :func:`~inertial_slider_ros.cli.plots.plot_recording` draws one.
:func:`steps_from_positions` reads the steps out of recorded slider and plate positions.
No ROS in here.
"""

import json
import os

import numpy as np

from .controller import STATES

#: Columns of a closed-loop recording (offline and over topics).
COLUMNS = ("t_s", "slider_position_m", "piezo_position_m", "voltage_V", "target_m",
           "controller_state")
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


def drop_indices(x_a, fraction=0.2):
    """Indices i where the plate falls back between samples i and i+1 (the drive's drops).

    A drop is a fall of more than ``fraction`` of the plate's stroke in one sample (the sample
    before a drop may be up to one sample interval early, down the steep end of the rise).
    """
    x_a = np.asarray(x_a, dtype=float)
    if x_a.size < 3:
        return np.empty(0, dtype=int)
    stroke = np.max(np.abs(x_a - np.median(x_a))) or 1.0
    fall = x_a[:-1] - x_a[1:]
    forward = np.flatnonzero(fall > fraction * stroke)
    backward = np.flatnonzero(-fall > fraction * stroke)
    idx = forward if forward.size >= backward.size else backward
    # the ringing just after a drop can fall once more: keep the first of a cluster
    keep = np.concatenate(([True], np.diff(idx) > 3)) if idx.size else idx.astype(bool)
    return idx[keep]


def steps_from_positions(x_s, x_a, settle=2):
    """Step per period, from the slider's rest positions.

    The position ``settle`` samples after each drop lies inside the delay, where the
    slider stands still whatever the sampling phase; successive ones are differenced.
    """
    idx = drop_indices(x_a) + 1 + int(settle)
    x_s = np.asarray(x_s, dtype=float)
    idx = idx[idx < x_s.size]
    return np.diff(x_s[idx]) if idx.size >= 2 else np.empty(0)
