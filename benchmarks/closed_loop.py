"""Closed-loop positioning: the issue's moves and a sweep of targets, offline and over DDS.

    .venv/bin/python benchmarks/closed_loop.py [--config config/paper_fem.yaml]
        [--points 11] [--skip-topics] [--docs docs]

1. From rest, +10 um then -3.217 um: offline through the core, and through the real
   slider_sim and position_controller processes over DDS (private ROS domain); final
   error, settling time and steps side by side; plots of both recordings.
2. A sweep of targets from rest (log-spaced 10 nm .. 100 um, both directions): offline
   (parallel processes) and over DDS (slider/reset between moves); table and plot.
3. Faster than real time: slider_sim on the lumped plant (config/paper.yaml) at
   ``--time-scale`` (20) on /clock, in lock step, position_controller on use_sim_time
   sending DriveCommands, moves as ``move_to`` goals: wall time, plant time per wall
   time, steps and final errors beside the offline loop's.
Writes docs/closed_loop.txt, docs/closed_loop_moves.png, docs/closed_loop_moves_topics.png
and docs/closed_loop_sweep.png; ``--fast-only`` runs only part 3 and writes
docs/closed_loop_fast.txt.
"""

import argparse
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from inertial_slider_ros.cli.plots import plot_rows, plot_target_sweep  # noqa: E402
from inertial_slider_ros.control.closed_loop import (MoveResult, run_closed_loop,  # noqa: E402
                                                     run_target_sweep, sweep_table,
                                                     sweep_targets)
from inertial_slider_ros.control.controller import ControllerSettings  # noqa: E402
from inertial_slider_ros.physics.config import load_config  # noqa: E402

MOVES = (10e-6, -3.217e-6)
FAST_MOVES = (10e-6, -3.217e-6, 40e-6, -40e-6, 50e-9)


def fast_loop(time_scale, domain, repeats=1, joint_state_rate=50.0, update_rate=1000.0):
    """Part 3: the lumped plant at ``time_scale`` over DDS against the offline loop; lines.

    slider_sim publishes joint states at ``joint_state_rate`` (Hz of plant time): nothing
    in this loop reads them (the controller reads slider/monitor, the step counts come
    from its goals), and at 1 kHz they are 20,000 messages per wall second at 20x.
    """
    from inertial_slider_ros.harness.experiments import (LOCKSTEP_SIM_ARGS,
                                                         run_moves_over_action)
    paper = os.path.join(HERE, "..", "config", "paper.yaml")
    paper = os.path.abspath(paper)
    offline, _ = run_closed_loop(load_config(paper), FAST_MOVES, hold_time=0.3,
                                 parametric=True)
    lines = [f"3. Faster than real time: paper.yaml (lumped) at time_scale {time_scale:g} on "
             "/clock, lock step (underrun wait), slider_sim updating at "
             f"{update_rate:g} Hz of wall time;",
             "   position_controller on use_sim_time sending DriveCommands, moves as move_to "
             f"goals; joint states at {joint_state_rate:g} Hz of plant time",
             f"   `benchmarks/closed_loop.py --fast-only --time-scale {time_scale:g} "
             f"--joint-state-rate {joint_state_rate:g} --update-rate {update_rate:g} "
             f"--repeats {repeats}`; "
             f"load: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f}", ""]
    lines.append("        target   outcome     steps (offline)   error nm (offline)   "
                 "plant s    wall s   plant/wall")
    for r in range(repeats):
        results, rec, stopped = run_moves_over_action(
            FAST_MOVES, domain + r,
            sim_args=[*LOCKSTEP_SIM_ARGS, "-p", f"time_scale:={float(time_scale)}",
                      "-p", f"update_rate:={float(update_rate)}",
                      "-p", f"config_file:={paper}",
                      "-p", f"joint_state_rate:={float(joint_state_rate)}"],
            ctrl_args=["-p", f"config_file:={paper}", "-p", "use_sim_time:=true"])
        plant = wall = 0.0
        same = excluded = 0
        for m, core in zip(results, offline):
            err = (m["target"] - m.get("position", math.nan)) * 1e9
            # plant time: the move's settling time, measured by the controller in plant
            # time (the recorder's latest slider/monitor stamp lags by its backlog: at
            # 40x one move read 168x); wall time: goal sent to result received, so
            # plant/wall is a lower bound of the rate
            settled = m.get("settling_time", math.nan)
            if math.isfinite(settled):
                plant += settled
                wall += m["wall_s"]
            else:
                excluded += 1
            same += m.get("steps") == core.steps
            lines.append(f"  {m['target'] * 1e6:+11.3f} um {m.get('outcome', ''):10s} "
                         f"{m.get('steps', 0):+6d} ({core.steps:+6d})   {err:+8.4f} "
                         f"({core.final_error * 1e9:+8.4f})   {settled:7.3f}  "
                         f"{m['wall_s']:7.3f}   {settled / m['wall_s']:8.2f}")
        diag = rec.last_diagnostics()
        lines.append(f"  run {r + 1}: {same}/{len(offline)} step counts equal offline; "
                     f"{plant:.2f} s of plant time (settling) in {wall:.2f} s wall = "
                     f"{plant / wall if wall else math.nan:.2f}x"
                     + (f" ({excluded} moves without a settling time left out)"
                        if excluded else "") + " (slider_sim late updates "
                     f"{diag.get('late_updates')}, underruns {diag.get('underruns')}, exit "
                     f"codes {[c for c, _ in stopped]})")
    return lines


def topic_result(m):
    """A move dict of run_closed_loop_over_topics as a MoveResult."""
    return MoveResult(m["target"], m.get("start_time", math.nan), m["state"],
                      m.get("final_position", math.nan), m.get("final_error", math.nan),
                      m.get("controller_settling_time", math.nan), m.get("steps", 0),
                      m.get("fine_moves", 0), m.get("reason", ""))


def main():
    """Run everything, print and write the tables and plots."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=os.path.join(HERE, "..", "config",
                                                         "paper_fem.yaml"))
    parser.add_argument("--points", type=int, default=11, help="targets per direction")
    parser.add_argument("--skip-topics", action="store_true", help="offline only")
    parser.add_argument("--docs", default=os.path.join(HERE, "..", "docs"))
    parser.add_argument("--domain", type=int, default=77, help="ROS_DOMAIN_ID for DDS runs")
    parser.add_argument("--fast-only", action="store_true",
                        help="only part 3 (faster than real time); writes closed_loop_fast.txt")
    parser.add_argument("--time-scale", type=float, default=20.0,
                        help="part 3: plant seconds per wall second (default %(default)s)")
    parser.add_argument("--repeats", type=int, default=1, help="part 3: runs")
    parser.add_argument("--update-rate", type=float, default=1000.0,
                        help="part 3: slider_sim's update_rate (Hz of wall time; default "
                        "%(default)s)")
    parser.add_argument("--joint-state-rate", type=float, default=50.0,
                        help="part 3: slider_sim's joint_state_rate (Hz of plant time; "
                        "default %(default)s: nothing in the loop reads them)")
    args = parser.parse_args()
    if not 0.01 <= args.time_scale <= 1000.0:
        parser.error(f"--time-scale: {args.time_scale:g} is outside [0.01, 1000]")
    if args.fast_only:
        lines = fast_loop(args.time_scale, 51, args.repeats, args.joint_state_rate,
                          args.update_rate)
        text = "\n".join(lines) + "\n"
        print(text)
        with open(os.path.join(args.docs, "closed_loop_fast.txt"), "w",
                  encoding="utf-8") as handle:
            handle.write(text)
        return
    config = load_config(args.config)
    settings = ControllerSettings.for_config(config)
    name = os.path.basename(config.path)
    lines = [f"Closed-loop positioning on {name} (tolerance {settings.tolerance * 1e9:g} nm, "
             f"steps {settings.shape} {settings.amplitude:g} V at "
             f"{settings.step_frequency:.4g} Hz, fine mode within +-{settings.fine_voltage:g} "
             "V, ideal sensor)", ""]

    t0 = time.perf_counter()
    offline, rows = run_closed_loop(config, MOVES, settings, hold_time=0.5)
    wall = time.perf_counter() - t0
    plot_rows(rows, os.path.join(args.docs, "closed_loop_moves.png"),
              {"tolerance_m": settings.tolerance},
              f"+10 um then -3.217 um on {name}, offline core")
    lines += [f"1. From rest: +10 um, then -3.217 um (offline: {rows[-1, 0]:.2f} s of plant "
              f"time in {wall:.1f} s)", "", "offline core:"]
    lines += sweep_table(offline).splitlines()[:len(MOVES) + 1]
    if not args.skip_topics:
        from inertial_slider_ros.harness.experiments import run_closed_loop_over_topics
        moves, rec, stopped = run_closed_loop_over_topics(
            MOVES, args.domain, hold_time=0.5, sim_args=["-p", f"config_file:={config.path}"],
            ctrl_args=["-p", f"config_file:={config.path}", "-p", "diagnostics_rate:=10.0"])
        topics = [topic_result(m) for m in moves]
        plot_rows(rec.rows(), os.path.join(args.docs, "closed_loop_moves_topics.png"),
                  {"tolerance_m": settings.tolerance}, f"+10 um then -3.217 um on {name}, "
                  "slider_sim + position_controller over DDS")
        lines += ["", "over DDS (slider_sim and position_controller processes):"]
        lines += sweep_table(topics).splitlines()[:len(MOVES) + 1]
        lines += [f"(exit codes {[c for c, _ in stopped]}; final error = target - mean "
                  "position over the last 50 ms of a 0.5 s hold)"]

    lines += ["", "what limits the final error (offline, the same two moves):"]
    for label, change in (("tolerance 10 pm, ideal sensor", {"tolerance": 1e-11}),
                          ("tolerance 1 nm, sensor quantised to 1 nm",
                           {"sensor_resolution": 1e-9}),
                          ("tolerance 5 nm, sensor quantised to 5 nm",
                           {"tolerance": 5e-9, "sensor_resolution": 5e-9})):
        res, _ = run_closed_loop(config, MOVES, ControllerSettings.for_config(config, **change),
                                 hold_time=0.5)
        lines.append(f"  {label:42s}: " + ", ".join(
            f"{r.final_error * 1e9:+.4f} nm in {r.settling_time:.3f} s" for r in res))

    targets = sweep_targets(args.points, 10e-9, 100e-6)
    t0 = time.perf_counter()
    sweep = run_target_sweep(config, targets, settings)
    wall = time.perf_counter() - t0
    lines += ["", f"2. Sweep: {len(targets)} moves from rest, 10 nm .. 100 um, both "
              f"directions; offline core ({wall:.1f} s wall, 2 processes):"]
    lines += sweep_table(sweep).splitlines()
    title = f"closed-loop moves from rest on {name}, tolerance {settings.tolerance * 1e9:g} nm"
    topics = None
    if not args.skip_topics:
        t0 = time.perf_counter()
        moves, _, stopped = run_closed_loop_over_topics(
            targets, args.domain + 1, hold_time=0.1, reset_between=True,
            sim_args=["-p", f"config_file:={config.path}"],
            ctrl_args=["-p", f"config_file:={config.path}", "-p", "diagnostics_rate:=10.0"])
        wall = time.perf_counter() - t0
        topics = [topic_result(m) for m in moves]
        lines += ["", f"over DDS, slider/reset between moves ({wall:.1f} s wall):"]
        lines += sweep_table(topics).splitlines()
        agree = [(a, b) for a, b in zip(sweep, topics)
                 if a.state == b.state == "on_target"]
        if agree:
            ds = [abs(a.steps - b.steps) for a, b in agree]
            rt = [b.settling_time / a.settling_time for a, b in agree]
            lines += [f"agreement offline vs DDS over {len(agree)} moves: steps differ by "
                      f"<= {max(ds)}, settling-time ratio {min(rt):.2f} .. {max(rt):.2f} "
                      f"(median {np.median(rt):.2f})"]
    plot_target_sweep(os.path.join(args.docs, "closed_loop_sweep.png"), sweep,
                      settings.tolerance, title, others=topics)
    if not args.skip_topics:
        lines += [""] + fast_loop(args.time_scale, args.domain + 2, args.repeats,
                                  args.joint_state_rate, args.update_rate)
    text = "\n".join(lines) + "\n"
    print(text)
    with open(os.path.join(args.docs, "closed_loop.txt"), "w", encoding="utf-8") as handle:
        handle.write(text)


if __name__ == "__main__":
    main()
