"""Reading steps out of recorded slider and plate positions (topics or offline traces)."""

import numpy as np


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
