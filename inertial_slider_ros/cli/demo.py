"""``make demo``: both nodes as real processes over DDS, the paper's exponential drive.

Starts ``slider_sim`` and ``waveform_generator`` with their defaults, records
``slider/joint_states`` from this (third) process for a few seconds, stops both with
SIGINT, prints the step table over topics beside the offline core's result for the same
config and drive, and writes ``out/demo.png`` (slider and plate position against time).
Then closed loop: ``slider_sim`` and ``position_controller`` move the slider to +10 um and
back to -3.217 um; the moves beside the offline closed loop, ``out/closed_loop.png``.
"""

import argparse
import os
import random
import sys

import numpy as np

from ..physics.config import default_config_path, load_config
from ..physics.run import Progress, simulate
from .plots import plot_demo

#: Where the demo writes its plots, recordings and node logs (``make demo``: the
#: checkout's out/).
OUT = os.path.join(os.getcwd(), "out")


def main(argv=None):
    """Run the demo; exit status 0 when the topic result agrees with the offline one."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=8.0,
                        help="recording length (s of plant time)")
    parser.add_argument("--warmup", type=float, default=1.5,
                        help="plant seconds left out at the start (stream settling)")
    parser.add_argument("--out", default=OUT, help="folder for the plots, the recordings "
                        "(out/demo.mcap) and the node logs (default ./out)")
    parser.add_argument("--plot", help="the open-loop plot (default OUT/demo.png)")
    parser.add_argument("--skip-closed-loop", action="store_true",
                        help="only the open-loop part")
    parser.add_argument("--domain", type=int, choices=range(0, 232), metavar="ID",
                        help="ROS_DOMAIN_ID to run on (default: a random one of 100..199; "
                        "the closed-loop part uses the next)")
    args = parser.parse_args(argv)
    args.plot = args.plot or os.path.join(args.out, "demo.png")
    from ..harness.experiments import (LOCKSTEP_GEN_ARGS, LOCKSTEP_SIM_ARGS,
                                       run_topic_experiment)

    config_path = default_config_path()
    config = load_config(config_path)
    domain = random.randint(100, 199) if args.domain is None else args.domain
    print(f"demo: slider_sim + waveform_generator on ROS_DOMAIN_ID={domain} (localhost), "
          f"{config_path}, {config.waveform.shape} drive, recording {args.seconds:g} s of plant "
          "time")
    bar = Progress(100, "recording", enabled=sys.stdout.isatty())
    state = {"done": 0}

    def progress(frac):
        now = int(frac * 100)
        if now > state["done"]:
            bar.update(now - state["done"])
            state["done"] = now

    log_dir = args.out
    os.makedirs(log_dir, exist_ok=True)
    bag = os.path.join(log_dir, "demo.mcap")
    if os.path.exists(bag):
        os.remove(bag)
    # lock step: plant time waits for the stream rather than running on without it, so a
    # busy machine slows the demo down (the plant/wall line says by how much) but does
    # not change its physics
    recording, stopped = run_topic_experiment(args.seconds + args.warmup, domain,
                                              log_dir=log_dir, progress=progress, bag=bag,
                                              sim_args=LOCKSTEP_SIM_ARGS,
                                              gen_args=LOCKSTEP_GEN_ARGS, plant_time=True,
                                              timeout=600.0)
    data = recording.array()
    steps = recording.steps(skip_s=args.warmup)
    if steps.size < 3:
        print(f"demo: only {len(data)} joint states and {steps.size} steps recorded; "
              f"see {log_dir}/slider_sim.log", file=sys.stderr)
        return 1
    offline = simulate(config, max(3, min(int(steps.size) + 1, 40)))
    diag = recording.last_diagnostics()
    topic_mean = float(np.mean(steps))
    rel = topic_mean / offline.mean_step_m - 1.0
    wall = data[-1, 5] - data[0, 5]
    plant = data[-1, 0] - data[0, 0]
    print("")
    print(f"{'':28s} {'over topics':>14s} {'offline core':>14s}")
    print(f"{'periods':28s} {steps.size:14d} {len(offline.steps_m):14d}")
    print(f"{'mean step (nm)':28s} {topic_mean * 1e9:14.4f} {offline.mean_step_m * 1e9:14.4f}")
    print(f"{'min / max step (nm)':28s} {steps.min() * 1e9:6.2f} / {steps.max() * 1e9:6.2f}")
    print(f"{'difference':28s} {rel * 100:13.4f} %")
    print(f"{'plant time / wall time':28s} {plant / wall:14.4f}")
    print(f"{'late updates':28s} {diag.get('late_updates', '?'):>14s}")
    print(f"{'stream underruns':28s} {diag.get('underruns', '?'):>14s}")
    names = ("slider_sim", "waveform_generator")
    for name, (code, secs) in zip(names, stopped):
        print(f"{name + ' stop (SIGINT)':28s} {'exit %d in %.2f s' % (code, secs):>14s}")
    plot_demo(args.plot, data, f"{config.waveform.shape} drive over DDS: mean step "
              f"{topic_mean * 1e9:.2f} nm ({rel * 100:+.3f} % vs offline)")
    print(f"plot: {args.plot}")
    from ..harness.bag import bag_info
    info = bag_info(bag)
    print(f"bag: {bag} (rosbag2 MCAP): " + ", ".join(
        f"{topic} {c['count']}" for topic, c in sorted(info["channels"].items())))
    ok = abs(rel) < 0.01
    if not args.skip_closed_loop:
        ok = closed_loop(config, domain + 1, log_dir) and ok
    return 0 if ok else 1


def closed_loop(config, domain, log_dir):
    """+10 um then -3.217 um through slider_sim and position_controller, and offline."""
    from ..control.closed_loop import run_closed_loop
    from ..control.controller import ControllerSettings
    from ..control.recording import write_recording
    from ..harness.experiments import run_closed_loop_over_topics
    from .plots import plot_recording
    targets = (10e-6, -3.217e-6)
    print(f"\ndemo: closed loop, slider_sim + position_controller on ROS_DOMAIN_ID={domain}: "
          "+10 um, then -3.217 um")
    moves, rec, stopped = run_closed_loop_over_topics(targets, domain, hold_time=0.3,
                                                      log_dir=log_dir)
    offline, _ = run_closed_loop(config, targets, hold_time=0.3)
    tol = ControllerSettings.for_config(config).tolerance
    print(f"{'target':>12s} {'':4s}{'error (nm)':>12s} {'settling (s)':>14s}  (over topics | "
          "offline core)")
    ok = True
    for m, r in zip(moves, offline):
        if m["state"] != "on_target":
            print(f"{m['target'] * 1e6:+10.3f} um  {m['state']}: {m.get('reason', '')}")
            ok = False
            continue
        print(f"{m['target'] * 1e6:+10.3f} um  {m['final_error'] * 1e9:+7.3f} | "
              f"{r.final_error * 1e9:+7.3f}  {m['settling_time']:6.3f} | "
              f"{r.settling_time:6.3f}")
        ok = ok and abs(m["final_error"]) <= 2 * tol
    for name, (code, secs) in zip(("slider_sim", "position_controller"), stopped):
        print(f"{name + ' stop (SIGINT)':28s} {'exit %d in %.2f s' % (code, secs):>14s}")
    path = os.path.join(log_dir, "closed_loop.csv")
    write_recording(path, rec.rows(), {"title": "closed loop over DDS: +10 um, -3.217 um",
                                       "tolerance_m": tol, "origin_stamp_s": rec.origin()})
    png = plot_recording(path, os.path.join(log_dir, "closed_loop.png"))
    print(f"recording: {path}\nplot: {png}")
    return ok


if __name__ == "__main__":
    sys.exit(main())
