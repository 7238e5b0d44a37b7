"""Commands of ``inertial-slider`` for closed-loop experiments: move, target-sweep, record, plot.

``move`` and ``target-sweep`` run the closed loop through the core alone (no ROS, see
:mod:`inertial_slider_ros.control.closed_loop`);
``record`` records the topics of a running ROS experiment to a file; ``plot`` draws any
recording (offline or over topics: the format is the same).
"""

import json
import os
import re
import sys

from ..control.closed_loop import (MOVE_TABLE_HEADER, move_line, run_closed_loop,
                                   run_target_sweep, sweep_table, sweep_targets)
from ..control.controller import ControllerSettings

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


def cmd_move(args):
    """Closed-loop moves to the targets, in turn, through the core."""
    from ..control.recording import write_recording
    from ..physics.config import load_config
    from .plots import plot_rows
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
        print(MOVE_TABLE_HEADER)
        for r in results:
            print(move_line(r))
    return 0 if all(r.state == "on_target" for r in results) else 1


def cmd_target_sweep(args):
    """Closed-loop moves from rest to targets spanning low..high, both directions."""
    from ..physics.config import load_config
    from .plots import plot_target_sweep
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
        plot_target_sweep(args.plot, results, settings.tolerance,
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
        from ..harness.experiments import record_topics
        from ..harness.recorder import Recording
    except ImportError as exc:
        raise ValueError(f"recording needs rclpy (pip install .[ros]): {exc}") from None
    from ..control.recording import write_recording
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    print(f"[record] waiting for slider/joint_states, then recording {args.duration:g} s "
          "(Ctrl-C stops early) ...", file=sys.stderr, flush=True)
    recording = Recording()
    bag = args.output if args.output.endswith(".mcap") else None
    try:
        record_topics(args.duration, recording=recording, bag=bag)
    except KeyboardInterrupt:
        pass                                   # keep what was recorded
    if not recording.states:
        raise ValueError("nothing recorded: no message on slider/joint_states (is slider_sim "
                         f"running on ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}?)")
    if bag:
        from ..harness.bag import bag_info
        info = bag_info(bag)
        print(f"{bag} (rosbag2 MCAP): " + ", ".join(
            f"{topic} {c['count']}" for topic, c in sorted(info["channels"].items())))
        return 0
    rows = recording.rows()
    write_recording(args.output, rows, {"title": "recorded over ROS 2 topics",
                                        "source": "inertial-slider record",
                                        "origin_stamp_s": recording.origin(),
                                        "messages": len(recording.states)})
    print(f"{args.output}: {rows.shape[0]} rows, {rows[-1, 0] - rows[0, 0]:.3f} s of plant time")
    return 0


def cmd_plot(args):
    """Plot a recording (position and target, error, voltage, state)."""
    from .plots import plot_recording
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
    p.add_argument("output", metavar="FILE.mcap|FILE.csv|FILE.npz",
                   help=".mcap: a rosbag2 MCAP bag of the topics (ros2 bag reads it); "
                   ".csv/.npz: the recording table")
    p.add_argument("--duration", type=finite_float, default=10.0,
                   help="seconds to record from the first joint state (default 10)")
    p.add_argument("--domain-id", dest="domain_id", type=int, help="ROS_DOMAIN_ID to join")
    p.set_defaults(func=cmd_record)

    p = sub.add_parser("plot", help="plot a recording (from move --output or record)")
    p.add_argument("recording", metavar="FILE.csv|FILE.npz")
    p.add_argument("--output", metavar="FILE.png", help="default: next to the recording")
    p.set_defaults(func=cmd_plot)
