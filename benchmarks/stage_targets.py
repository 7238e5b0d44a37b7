"""Random target campaigns on every axis of a stage: does the controller cope with the device?

    .venv/bin/python benchmarks/stage_targets.py [--stage config/lab_stage.yaml]
        [--axis x] [--count 50] [--seed 0] [--out docs/stage_targets.txt]
        [--json FILE] [--plot docs/stage_targets.png] [--from-json A.json B.json ...]
        [--over-dds --count 8 --longest 20e-6 --domain 60]

Offline (default): for each axis (or ``--axis``), ``--count`` seeded random targets
(:func:`~inertial_slider_ros.control.targets.draw_targets`: log-uniform lengths from
``--shortest`` to ``--longest``, both directions, in travel) reached in turn by the
closed loop of the core (the controller reads the sensor's measurement and steps with
drive commands the rig plays as slider_sim does); the tolerance is what the sensor allows
(three times its noise). Prints the distribution of |true final error|, |measured final
error|, settling time and steps, all moves and up versus down, with the failures and
their reasons. ``--json`` writes every move; ``--from-json`` reports (and plots) campaigns
written earlier, e.g. by one process per axis.

``--over-dds``: the same targets through real nodes in a private ROS domain: slider_sim
serving the stage (lock step on /clock) and one position_controller per axis in its
namespace (``/x``, ...), each move a ``move_to`` goal; compared move by move with the
offline campaign of the same targets.
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from inertial_slider_ros.control.closed_loop import MoveResult  # noqa: E402
from inertial_slider_ros.control.controller import ControllerSettings  # noqa: E402
from inertial_slider_ros.control.targets import (LONGEST, SHORTEST, draw_targets,  # noqa: E402
                                                 run_campaign, summarise)
from inertial_slider_ros.physics.config import ConfigError  # noqa: E402
from inertial_slider_ros.physics.stage import load_stage  # noqa: E402

DEFAULT_STAGE = os.path.join(HERE, "..", "config", "lab_stage.yaml")


def _progress(name, t0):
    def report(done, total):
        wall = time.monotonic() - t0
        eta = wall / done * (total - done)
        print(f"  [{name}] {done}/{total} targets, {wall:.0f} s wall, ~{eta:.0f} s to go",
              file=sys.stderr, flush=True)
    return report


def offline_axis(axis, count, seed, shortest, longest, hold_time=0.05):
    """One axis's offline campaign: a JSON-ready dict (targets, moves, tolerance, costs)."""
    name = axis.name or "(device)"
    t0 = time.monotonic()
    cpu0 = time.process_time()
    targets = draw_targets(count, seed, axis.config.travel, shortest, longest)
    settings = ControllerSettings.for_config(axis.config)
    _, results, band = run_campaign(axis.config, count, seed, settings=settings,
                                    progress=_progress(name, t0), hold_time=hold_time,
                                    targets=targets)
    wall = time.monotonic() - t0
    return {"axis": axis.name, "incline_deg": _incline(axis.config), "seed": seed,
            "count": count, "shortest_m": shortest, "longest_m": longest,
            "tolerance_m": band, "stroke_per_volt": settings.stroke_per_volt,
            "drift_m_per_s": float(axis.config.environment["drift"]), "targets": targets,
            "moves": [r.to_dict() for r in results],
            "wall_s": wall, "cpu_s": time.process_time() - cpu0,
            "plant_s": _plant_time(results, hold_time), "load": os.getloadavg()[0]}


def _incline(config):
    return float(getattr(config, "incline", 0.0) or 0.0)


def _plant_time(results, hold_time):
    last = [r for r in results if math.isfinite(r.start_time)]
    if not last:
        return 0.0
    r = last[-1]
    return r.start_time + (r.settling_time if math.isfinite(r.settling_time) else 0.0) \
        + hold_time


def _results(campaign):
    out = []
    for m in campaign["moves"]:
        m = {k: (math.nan if v is None else v) for k, v in m.items()}
        out.append(MoveResult(**m))
    return out


def _fmt(stats, scale, unit, digits=3):
    if not stats.get("n"):
        return "(none)"
    return (f"median {stats['median'] * scale:.{digits}f}, p95 {stats['p95'] * scale:.{digits}f}"
            f", max {stats['max'] * scale:.{digits}f} {unit}")


def _settled(r):
    return r.state != "failed" and math.isfinite(r.settling_time)


def _measured_stats(results):
    from inertial_slider_ros.control.targets import _stats
    return _stats([abs(r.measured_error) for r in results if _settled(r)])


def campaign_lines(campaign):
    """Text lines of one axis's campaign: the distribution, all moves and up versus down."""
    targets, results = campaign["targets"], _results(campaign)
    summary = summarise(targets, results, tolerance=campaign["tolerance_m"])
    name = campaign["axis"] or "(device)"
    lines = [f"axis {name} (incline {campaign['incline_deg']:g} deg): {campaign['count']} "
             f"targets, seed {campaign['seed']}, lengths {campaign['shortest_m'] * 1e9:g} nm "
             f".. {campaign['longest_m'] * 1e6:g} um; tolerance "
             f"{campaign['tolerance_m'] * 1e9:.2f} nm (3 x sensor noise); stroke "
             f"{campaign['stroke_per_volt'] * 1e12:.1f} pm/V"]
    if "wall_s" in campaign:
        lines.append(f"  cost: {campaign['plant_s']:.1f} s of plant time in "
                     f"{campaign['wall_s']:.1f} s wall ({campaign['cpu_s']:.1f} s CPU), "
                     f"{campaign['plant_s'] / max(campaign['wall_s'], 1e-9):.2f}x real time; "
                     f"load {campaign['load']:.2f}")
    previous = [0.0] + list(targets[:-1])
    for key in ("all", "up", "down"):
        s = summary[key]
        if key == "all":
            sel = results
        else:
            sign = 1 if key == "up" else -1
            sel = [r for r, t, b in zip(results, targets, previous)
                   if (1 if t > b else -1) == sign]
        lines.append(f"  {key:4s}: {s['on_target']}/{s['moves']} on target (settled; "
                     f"{s['recorrecting']} re-correcting on noise at the hold's end)")
        lines.append(f"    |true error|     {_fmt(s['abs_error_m'], 1e9, 'nm')}")
        lines.append(f"    |measured error| {_fmt(_measured_stats(sel), 1e9, 'nm')}")
        lines.append(f"    settling time    {_fmt(s['settling_s'], 1.0, 's')}")
        lines.append(f"    steps            {_fmt(s['steps'], 1.0, '', 0)}")
        for reason in s["failed"]:
            lines.append(f"    failed: {reason or '(no reason given)'}")
    band = campaign["tolerance_m"]
    on = [r for r in results if _settled(r)]
    beyond = [r for r in on if abs(r.final_error) > band]
    lines.append(f"  on target by the sensor but truly outside the tolerance: {len(beyond)}"
                 + (" (max |error| "
                    f"{max(abs(r.final_error) for r in beyond) * 1e9:.3f} nm)" if beyond else ""))
    drift = campaign.get("drift_m_per_s")
    timed = [r for r in on if math.isfinite(r.start_time) and math.isfinite(r.settling_time)]
    if drift and timed:
        # the sensor's frame drifts from the slider's at ``drift`` m/s (lab_axis.yaml): the
        # true error is the measured one plus drift x plant time, which no controller sees
        rest = [abs(r.final_error - drift * (r.start_time + r.settling_time)) for r in timed]
        from inertial_slider_ros.control.targets import _stats
        lines.append(f"  |true error - drift x plant time| ({drift:.2g} m/s, the sensor frame's "
                     f"thermal drift): {_fmt(_stats(rest), 1e9, 'nm')}; beyond tolerance + "
                     f"3 x noise: {sum(v > 2 * band for v in rest)}")
    return lines


def plot_campaigns(campaigns, path):
    """Histograms of |error|, settling time and steps per axis (up and down apart)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(campaigns), 3, figsize=(12, 3.0 * len(campaigns)),
                             squeeze=False)
    for row, c in zip(axes, campaigns):
        targets, results = c["targets"], _results(c)
        previous = [0.0] + list(targets[:-1])
        up = [t > b for t, b in zip(targets, previous)]
        name = c["axis"] or "(device)"
        for ax, (label, get, scale, log) in zip(row, (
                ("|true final error| (nm)", lambda r: abs(r.final_error), 1e9, False),
                ("settling time (s)", lambda r: r.settling_time, 1.0, True),
                ("steps (0 drawn at 0.5)", lambda r: abs(r.steps) or 0.5, 1.0, True))):
            # errors and settling times of the settled moves (as in the text), steps of all
            vals = {k: [get(r) * scale for r, u in zip(results, up)
                        if u == (k == "up") and math.isfinite(get(r))
                        and (_settled(r) or label.startswith("steps"))]
                    for k in ("up", "down")}
            every = vals["up"] + vals["down"]
            if not every:
                continue
            if log:
                lo, hi = max(min(every), 1e-6), max(every)
                bins = np.geomspace(lo, hi * 1.001 if hi > lo else lo * 10, 16)
                ax.set_xscale("log")
            else:
                bins = np.linspace(0.0, max(max(every), c["tolerance_m"] * 1e9) * 1.05, 16)
                ax.axvline(c["tolerance_m"] * 1e9, color="k", ls="--", lw=1,
                           label="tolerance")
            ax.hist([vals["up"], vals["down"]], bins=bins, stacked=True,
                    label=["up (+)", "down (-)"], color=["tab:red", "tab:blue"])
            ax.set_xlabel(label)
            ax.set_title(f"axis {name}: {label.split(' (')[0]}", fontsize=9)
        row[0].set_ylabel("moves")
        row[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_over_dds(args, stage, axes, longest):
    """The campaign through real nodes; returns (campaign dicts with lines, header lines).

    slider_sim serves the stage in lock step (publish_clock, underrun wait) at
    ``--time-scale``; one position_controller per axis runs in ``/<axis>`` on use_sim_time
    with the axis's device file. Round k sends target k of every axis at once (move_to
    goals) and waits for all results; the true final position is the axis's last
    ``<axis>/slider/monitor`` row (its true-position column; the controller reads the
    sensor's, as offline). The offline campaign of the same targets runs after.
    """
    import subprocess

    from rclpy.action import ActionClient
    from std_msgs.msg import Float64MultiArray

    from inertial_slider_interfaces.action import MoveTo
    from inertial_slider_ros.harness.experiments import LOCKSTEP_SIM_ARGS
    from inertial_slider_ros.harness.processes import (executable, ros_environment,
                                                       stop_nodes)
    from inertial_slider_ros.harness.recorder import Graph
    from inertial_slider_ros.nodes import interface as api

    stage_path = os.path.abspath(args.stage)
    env = ros_environment(args.domain)
    targets = {a.name: draw_targets(args.count, args.seed, a.config.travel, args.shortest,
                                    longest) for a in axes}
    procs = [subprocess.Popen(
        [executable("slider_sim"), "--ros-args", *LOCKSTEP_SIM_ARGS,
         "-p", f"config_file:={stage_path}", "-p", f"time_scale:={args.time_scale}"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)]
    for a in axes:
        # the stage file and the axis: the controller sees the axis's overrides (payload,
        # incline, preload) and seed, as slider_sim simulates it (the axis quoted: a bare
        # y is YAML for true)
        cmd = [executable("position_controller"), "--ros-args", "-r", f"__ns:=/{a.name}",
               "-p", "use_sim_time:=true", "-p", f"config_file:={stage_path}",
               "-p", f"axis:='{a.name}'"]
        procs.append(subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.STDOUT))
    graph = Graph("stage_targets_dds", None, args.domain)
    last = {}
    for a in axes:
        graph.node.create_subscription(
            Float64MultiArray, f"/{a.name}/{api.TOPIC_MONITOR}",
            lambda msg, n=a.name: last.__setitem__(n, api.decode_monitor(msg)[-1]),
            api.RECORDER_QOS)
    clients = {a.name: ActionClient(graph.node, MoveTo, f"/{a.name}/{api.ACTION_MOVE_TO}")
               for a in axes}
    moves = {a.name: [] for a in axes}
    t0 = time.monotonic()
    try:
        if not graph.spin_for(90.0, lambda: all(c.server_is_ready() for c in clients.values())
                              and len(last) == len(axes)) \
                or any(p.poll() is not None for p in procs):
            raise SystemExit("--over-dds: slider_sim or a position_controller did not come up")
        for k in range(args.count):
            handles = {}
            for name, c in clients.items():
                handles[name] = c.send_goal_async(MoveTo.Goal(target=float(targets[name][k])))
            graph.spin_for(30.0, lambda: all(h.done() for h in handles.values()))
            results = {n: h.result().get_result_async() for n, h in handles.items()
                       if h.done() and h.result().accepted}
            graph.spin_for(300.0, lambda: all(r.done() for r in results.values()))
            for name in clients:
                got = results.get(name)
                r = got.result().result if got is not None and got.done() else None
                true = float(last[name][api.M_TRUE_SLIDER])    # M_SLIDER: the reading
                t = targets[name][k]
                moves[name].append({
                    "target": t, "start_time": math.nan,
                    "state": r.outcome if r else "no result",
                    "final_position": true, "final_error": t - true,
                    "settling_time": r.settling_time if r else math.nan,
                    "steps": int(r.steps) if r else 0, "fine_moves": 0,
                    "reason": "" if r and r.outcome == "on_target" else
                    (r.outcome if r else "no result over DDS"),
                    "measured_error": r.error if r else math.nan})
            print(f"  [dds] round {k + 1}/{args.count}, {time.monotonic() - t0:.0f} s wall",
                  file=sys.stderr, flush=True)
    finally:
        wall = time.monotonic() - t0
        stopped = stop_nodes(procs)
        for c in clients.values():
            c.destroy()
        graph.close()
    header = [f"Over DDS: `benchmarks/stage_targets.py --over-dds --count {args.count} --seed "
              f"{args.seed} --longest {longest:g} --time-scale {args.time_scale:g} --domain "
              f"{args.domain}`; slider_sim serving the stage (lock step), one "
              "position_controller per axis in /<axis>; "
              f"{wall:.0f} s wall for all; exit codes {[c for c, _ in stopped]}; "
              f"load {os.getloadavg()[0]:.2f}"]
    campaigns = []
    for a in axes:
        dds = {"axis": a.name, "incline_deg": _incline(a.config), "seed": args.seed,
               "count": args.count, "shortest_m": args.shortest, "longest_m": longest,
               "tolerance_m": ControllerSettings.for_config(a.config).tolerance,
               "stroke_per_volt": ControllerSettings.for_config(a.config).stroke_per_volt,
               "targets": targets[a.name], "moves": moves[a.name]}
        off = offline_axis(a, args.count, args.seed, args.shortest, longest)
        lines = ["over DDS:"] + campaign_lines(dds) + ["offline, same targets:"] \
            + campaign_lines(off) + ["  move by move (DDS | offline): target, state, "
                                     "true error nm, steps"]
        for m, r in zip(dds["moves"], off["moves"]):
            lines.append(f"    {m['target'] * 1e6:+10.4f} um  {m['state']:10s} "
                         f"{m['final_error'] * 1e9:+7.3f} {m['steps']:+6d}  |  "
                         f"{r['state']:10s} {(r['final_error'] or math.nan) * 1e9:+7.3f} "
                         f"{r['steps']:+6d}")
        dds["lines"], dds["offline"] = lines, off
        campaigns.append(dds)
    return campaigns, header


def main(argv=None):
    """Command line: offline campaigns per axis, or ``--over-dds`` through real nodes."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("--stage", default=DEFAULT_STAGE,
                    help="stage (or device) file (default config/lab_stage.yaml)")
    ap.add_argument("--axis", action="append",
                    help="only this axis (repeatable; default every axis)")
    ap.add_argument("--count", type=int, default=50, help="targets per axis (default 50)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the targets (default 0)")
    ap.add_argument("--shortest", type=float, default=SHORTEST,
                    help="shortest move, m (default 2e-8)")
    ap.add_argument("--longest", type=float, default=None,
                    help="longest move, m (default 2e-4 offline, 2e-5 with --over-dds)")
    ap.add_argument("--out", help="also write the report to this text file")
    ap.add_argument("--json", help="write every move of the campaigns to this JSON file")
    ap.add_argument("--plot", help="PNG of histograms per axis")
    ap.add_argument("--from-json", nargs="+", metavar="FILE",
                    help="report campaigns written earlier with --json instead of running")
    ap.add_argument("--over-dds", action="store_true",
                    help="run through slider_sim and position_controller nodes")
    ap.add_argument("--domain", type=int, default=60,
                    help="ROS domain of --over-dds (0..232, default 60)")
    ap.add_argument("--time-scale", type=float, default=5.0,
                    help="slider_sim's time_scale with --over-dds (default 5)")
    args = ap.parse_args(argv)
    if args.count < 1:
        ap.error("--count must be at least 1")
    if not 0 <= args.domain <= 232:
        ap.error("--domain must be within 0..232 (Fast DDS)")
    longest = args.longest if args.longest is not None else (
        20e-6 if args.over_dds else LONGEST)
    if not 0.0 < args.shortest <= longest:
        ap.error("--shortest and --longest must satisfy 0 < shortest <= longest (m)")
    if args.time_scale <= 0:
        ap.error("--time-scale must be positive")

    if args.from_json:
        campaigns, header = [], []
        for path in args.from_json:
            with open(path) as f:
                data = json.load(f)
            campaigns += data["campaigns"]
            header += data.get("header", [])
        header = list(dict.fromkeys(header))
    else:
        try:
            stage = load_stage(args.stage)
        except ConfigError as exc:
            sys.exit(str(exc))
        names = [a.name for a in stage.axes]
        wanted = args.axis or names
        for n in wanted:
            if n not in names:
                sys.exit(f"--axis: {n!r} is not an axis of {args.stage} (axes: "
                         f"{', '.join(names)})")
        axes = [a for a in stage.axes if a.name in wanted]
        if args.over_dds:
            campaigns, header = run_over_dds(args, stage, axes, longest)
        else:
            header = [f"Offline campaigns: `benchmarks/stage_targets.py --stage "
                      f"{os.path.relpath(args.stage, os.path.join(HERE, '..'))} --count "
                      f"{args.count} --seed {args.seed}`; closed loop of the core, drive "
                      "commands played analytically (parametric), the controller reading "
                      "the sensor"]
            campaigns = []
            for axis in axes:
                campaigns.append(offline_axis(axis, args.count, args.seed, args.shortest,
                                              longest))
    lines = list(header)
    for c in campaigns:
        lines += [""] + (c["lines"] if "lines" in c else campaign_lines(c))
    text = "\n".join(lines)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"header": header, "campaigns": campaigns}, f, indent=1)
    if args.plot:
        plot_campaigns(campaigns, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
