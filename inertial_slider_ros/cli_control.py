"""Commands of ``inertial-slider`` for closed-loop experiments: move, target-sweep, record, plot.

``move`` and ``target-sweep`` run the closed loop through the core alone (no ROS);
``record`` records the topics of a running ROS experiment to a file; ``plot`` draws any
recording (offline or over topics: the format is the same).
"""

import json
import math
import os
import re
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .control import ControllerSettings, run_closed_loop

_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "nm": 1e-9, "pm": 1e-12}
_LENGTH = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(m|mm|um|nm|pm)?\s*$")


def parse_length(text):
    """A length in metres from '1e-5', '10um', '-3.217 um', '5nm' (argparse type)."""
    import argparse
    match = _LENGTH.match(str(text))
    if not match:
        raise argparse.ArgumentTypeError(
            f"{text.strip()!r} is not a length (a number in metres, or with a unit: "
            "mm, um, nm, pm)")
    value = float(match.group(1)) * _UNITS[match.group(2) or "m"]
    return value


def protect_negative_numbers(argv):
    """Let '-3.217e-6' and '-3.217um' be values, not options (argparse takes them for flags)."""
    return [" " + a if a.startswith("-") and _LENGTH.match(a) else a for a in argv]


def _settings(args, config):
    changes = {}
    for name in ("tolerance", "step_frequency", "amplitude", "sensor_resolution"):
        value = getattr(args, name, None)
        if value is not None:
            changes[name] = value
    return ControllerSettings.for_config(config, **changes)


def _move_line(r):
    err = "" if not math.isfinite(r.final_error) else f"{r.final_error * 1e9:+9.3f}"
    settle = "" if not math.isfinite(r.settling_time) else f"{r.settling_time:8.3f}"
    reason = f"  ({r.reason})" if r.reason else ""
    return (f"  {r.target * 1e6:+12.6f} um  {r.state:10s} {err:>10s} nm  {settle:>8s} s  "
            f"{r.steps:+6d} steps  {r.fine_moves:3d} fine{reason}")


def cmd_move(args):
    """Closed-loop moves to the targets, in turn, through the core."""
    from .physics.config import load_config
    from .recording import plot_rows, write_recording
    config = load_config(args.config)
    settings = _settings(args, config)
    results, rows = run_closed_loop(
        config, args.targets, settings, hold_time=args.hold,
        progress=(lambda i, n: print(f"[move] {i}/{n} targets done", file=sys.stderr))
        if sys.stderr.isatty() else None)
    meta = {"title": f"closed-loop moves on {os.path.basename(config.path)} (offline core)",
            "source": "inertial-slider move (offline core)", "config": config.path,
            "tolerance_m": settings.tolerance, "step_frequency_hz": settings.step_frequency,
            "amplitude_V": settings.amplitude}
    if args.output:
        write_recording(args.output, rows, meta)
    if args.plot:
        plot_rows(rows, args.plot, meta)
    if args.json:
        print(json.dumps({"moves": [r.to_dict() for r in results],
                          "tolerance_m": settings.tolerance, "sim_time_s": float(rows[-1, 0])
                          if rows.size else 0.0}))
    else:
        print(f"{config.path}: closed loop, tolerance {settings.tolerance * 1e9:g} nm, steps at "
              f"{settings.step_frequency:.4g} Hz, {settings.amplitude:g} V")
        print("        target      state          error      settling   steps       fine")
        for r in results:
            print(_move_line(r))
    return 0 if all(r.state == "on_target" for r in results) else 1


def sweep_targets(points=11, low=10e-9, high=100e-6):
    """Targets from ``low`` to ``high`` (log-spaced), both directions."""
    mags = np.geomspace(low, high, points)
    return [float(v) for v in np.concatenate([mags, -mags])]


def _one_move(job):
    config, target, settings = job
    results, _ = run_closed_loop(config, [target], settings, hold_time=0.05)
    return results[0]


def run_target_sweep(config, targets, settings, workers=None, progress=None):
    """Each target from rest (a fresh plant each), in parallel processes."""
    jobs = [(config, t, settings) for t in targets]
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    out = []
    if workers <= 1:
        for job in jobs:
            out.append(_one_move(job))
            if progress:
                progress(len(out), len(jobs))
        return out
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for r in pool.map(_one_move, jobs):
            out.append(r)
            if progress:
                progress(len(out), len(jobs))
    return out


def plot_sweep(path, results, tolerance, title, others=None, label="offline core",
               others_label="over DDS"):
    """Final error and settling time against target distance, both directions.

    ``others``: a second set of results (the same targets over topics) drawn as markers.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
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
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def sweep_table(results):
    """Text table of a target sweep, one line per target, and a summary."""
    lines = ["        target      state          error      settling   steps       fine"]
    lines += [_move_line(r) for r in results]
    ok = [r for r in results if r.state == "on_target"]
    if ok:
        err = np.abs([r.final_error for r in ok]) * 1e9
        settle = np.array([r.settling_time for r in ok])
        lines.append(f"{len(ok)}/{len(results)} on target; |error| median {np.median(err):.3f} "
                     f"nm, max {err.max():.3f} nm; settling median {np.median(settle):.3f} s, "
                     f"max {settle.max():.3f} s")
    return "\n".join(lines)


def cmd_target_sweep(args):
    """Closed-loop moves from rest to targets spanning low..high, both directions."""
    from .physics.config import load_config
    config = load_config(args.config)
    settings = _settings(args, config)
    if not 0 < args.min < args.max:
        raise ValueError(f"--min {args.min:g} and --max {args.max:g}: need 0 < min < max")
    targets = sweep_targets(args.points, args.min, args.max)

    def progress(i, n):
        print(f"\r[target-sweep] {i}/{n}", end="\n" if i == n else "", file=sys.stderr,
              flush=True)
    results = run_target_sweep(config, targets, settings, args.workers,
                               progress if sys.stderr.isatty() else None)
    if args.plot:
        plot_sweep(args.plot, results, settings.tolerance,
                   f"closed-loop moves from rest, {os.path.basename(config.path)}: "
                   f"tolerance {settings.tolerance * 1e9:g} nm")
    if args.json:
        print(json.dumps({"moves": [r.to_dict() for r in results],
                          "tolerance_m": settings.tolerance}))
    else:
        print(f"{config.path}: {len(targets)} closed-loop moves from rest, tolerance "
              f"{settings.tolerance * 1e9:g} nm")
        print(sweep_table(results))
    return 0 if all(r.state == "on_target" for r in results) else 1


def cmd_record(args):
    """Record the topics of a running experiment to a file."""
    try:
        from .experiment import Recording, record_topics
    except ImportError as exc:
        raise ValueError(f"recording needs rclpy (pip install .[ros]): {exc}") from None
    from .recording import write_recording
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    print(f"[record] waiting for slider/joint_states, then recording {args.duration:g} s "
          "(Ctrl-C stops early) ...", file=sys.stderr, flush=True)
    recording = Recording()
    try:
        record_topics(args.duration, recording=recording)
    except KeyboardInterrupt:
        pass                                   # keep what was recorded
    if not recording.states:
        raise ValueError("nothing recorded: no message on slider/joint_states (is slider_sim "
                         f"running on ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}?)")
    rows = recording.rows()
    write_recording(args.output, rows, {"title": "recorded over ROS 2 topics",
                                        "source": "inertial-slider record",
                                        "origin_stamp_s": recording.origin(),
                                        "messages": len(recording.states)})
    print(f"{args.output}: {rows.shape[0]} rows, {rows[-1, 0] - rows[0, 0]:.3f} s of plant time")
    return 0


def cmd_plot(args):
    """Plot a recording (position and target, error, voltage, state)."""
    from .recording import plot_recording
    output = args.output or os.path.splitext(args.recording)[0] + ".png"
    plot_recording(args.recording, output)
    print(output)
    return 0


def add_commands(sub, finite_float, positive_int):
    """Register the closed-loop commands on the CLI's subparsers."""
    def settings_options(p):
        p.add_argument("--tolerance", type=parse_length, help="on-target band (default 1 nm)")
        p.add_argument("--step-frequency", dest="step_frequency", type=finite_float,
                       help="maximum step frequency, Hz (default the paper's 66.65 Hz)")
        p.add_argument("--amplitude", type=finite_float, help="step amplitude, V")
        p.add_argument("--sensor-resolution", dest="sensor_resolution", type=parse_length,
                       help="quantise the measured position (default 0: ideal)")

    p = sub.add_parser("move", help="closed-loop moves to targets, offline (no ROS)",
                       description="Move to each target in turn (lengths in m or with a unit: "
                       "10um, -3.217um, 50nm), closed loop: stepping, then fine positioning "
                       "with the plate's stroke.")
    p.add_argument("config", help="device YAML (e.g. config/paper.yaml)")
    p.add_argument("targets", nargs="+", type=parse_length, metavar="TARGET",
                   help="target positions, in turn")
    settings_options(p)
    p.add_argument("--hold", type=finite_float, default=0.2,
                   help="seconds on target before the next target (default 0.2)")
    p.add_argument("--output", metavar="FILE.csv|FILE.npz", help="write the recording")
    p.add_argument("--plot", metavar="FILE.png", help="plot position, error and voltage")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_move)

    p = sub.add_parser("target-sweep", help="closed-loop moves from rest over a range of "
                       "distances, both directions (offline)")
    p.add_argument("config", help="device YAML")
    p.add_argument("--points", type=positive_int, default=11,
                   help="distances per direction, log-spaced (default 11)")
    p.add_argument("--min", type=parse_length, default=10e-9, help="shortest (default 10nm)")
    p.add_argument("--max", type=parse_length, default=100e-6, help="longest (default 100um)")
    p.add_argument("--workers", type=positive_int, help="parallel processes (default: cores)")
    settings_options(p)
    p.add_argument("--plot", metavar="FILE.png", help="error and settling time against distance")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_target_sweep)

    p = sub.add_parser("record", help="record the topics of a running ROS experiment")
    p.add_argument("output", metavar="FILE.csv|FILE.npz")
    p.add_argument("--duration", type=finite_float, default=10.0,
                   help="seconds to record from the first joint state (default 10)")
    p.add_argument("--domain-id", dest="domain_id", type=int, help="ROS_DOMAIN_ID to join")
    p.set_defaults(func=cmd_record)

    p = sub.add_parser("plot", help="plot a recording (from move --output or record)")
    p.add_argument("recording", metavar="FILE.csv|FILE.npz")
    p.add_argument("--output", metavar="FILE.png", help="default: next to the recording")
    p.set_defaults(func=cmd_plot)
