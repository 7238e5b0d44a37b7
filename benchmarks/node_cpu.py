"""CPU of the nodes (issue 11's table): slider_sim, waveform_generator, position_controller.

    .venv/bin/python benchmarks/node_cpu.py [--base /tmp/base-drivers] [--seconds 20]
        [--repeats 3] [--out docs/node_cpu.txt]

Scenarios, each the installed executables on a private ROS domain (51-59) with a probe in
this process that reads slider_sim's plant time from /diagnostics:

- ``fem``: slider_sim on config/paper_fem.yaml driven by waveform_generator, continuous;
- ``lumped``: the same on config/paper.yaml;
- ``moves``: slider_sim (paper_fem.yaml) and position_controller sent alternately to
  +40 um and -40 um every 10 s (80 um moves: stepping most of the time);
- ``goals``: the same moves as ``move_to`` action goals (a goal under way used to keep
  the controller's executor spinning: compare with ``--base`` at 0dbf07c).

Each scenario runs with the code of ``--base`` (a checkout of the baseline, e.g. ``git
worktree add /tmp/base-drivers c0bb850``, put first on PYTHONPATH) and with this tree,
alternately, ``--repeats`` times; the table gives the medians of each process's CPU (a
fraction of one core, over the run less its first ``--warmup`` seconds) and the plant /
wall ratio. The new drivers send DriveCommands, which this tree's slider_sim plays. The
load (``uptime``) is printed before and after.
"""

import argparse
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from inertial_slider_ros.harness.processes import (cpu_seconds,  # noqa: E402
                                                   ros_environment, start_nodes,
                                                   stop_nodes)

SCENARIOS = {
    "fem": ("paper_fem.yaml", "waveform_generator"),
    "lumped": ("paper.yaml", "waveform_generator"),
    "moves": ("paper_fem.yaml", "position_controller"),
    "goals": ("paper_fem.yaml", "position_controller"),
}


def run_once(tree, scenario, seconds, warmup, domain):
    """One run: {sim, driver: CPU fraction of one core; ratio: plant / wall time}."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64
    config, second = SCENARIOS[scenario]
    path = os.path.join(tree, "config", config)
    env = ros_environment(domain)
    env["PYTHONPATH"] = tree + os.pathsep + env.get("PYTHONPATH", "")
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    procs = start_nodes(env, ["-p", f"config_file:={path}"], ["-p", f"config_file:={path}"],
                        second=second)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("cpu_probe", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    target_pub = node.create_publisher(Float64, "slider/target", 10)
    goals = None
    if scenario == "goals":
        from rclpy.action import ActionClient
        from inertial_slider_interfaces.action import MoveTo
        goals = ActionClient(node, MoveTo, "move_to")     # nodes/interface.py

    def send_target(target):
        if goals is not None:
            goals.send_goal_async(MoveTo.Goal(target=target))
        else:
            target_pub.publish(Float64(data=target))

    def driver_ready():
        if goals is not None:
            return goals.server_is_ready()
        return target_pub.get_subscription_count() > 0
    latest = {}

    def on_diag(msg):
        for st in msg.status:
            if st.name.startswith("slider_sim"):
                latest.update({kv.key: kv.value for kv in st.values})
                latest["_wall"] = time.monotonic()
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)

    def spin_until(t_end):
        while time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.05)
    try:
        t0 = time.monotonic()
        while "plant_time_s" not in latest or not driver_ready() \
                and second == "position_controller":
            executor.spin_once(timeout_sec=0.1)
            if time.monotonic() - t0 > 60.0 or any(p.poll() is not None for p in procs):
                raise RuntimeError(f"{scenario} with {tree}: the nodes did not come up")
        start = time.monotonic()
        sign, next_target = 1, start
        mark = None
        while time.monotonic() - start < warmup + seconds:
            if second == "position_controller" and time.monotonic() >= next_target:
                send_target(sign * 40e-6)
                sign, next_target = -sign, next_target + 10.0
            if mark is None and time.monotonic() - start >= warmup:
                mark = (time.monotonic(), cpu_seconds(procs[0].pid),
                        cpu_seconds(procs[1].pid), float(latest["plant_time_s"]),
                        latest["_wall"])
            spin_until(min(time.monotonic() + 0.5, start + warmup + seconds))
        now = time.monotonic()
        wall = now - mark[0]
        return {"sim": (cpu_seconds(procs[0].pid) - mark[1]) / wall,
                "driver": (cpu_seconds(procs[1].pid) - mark[2]) / wall,
                "ratio": (float(latest["plant_time_s"]) - mark[3]) / (latest["_wall"] - mark[4])}
    finally:
        stop_nodes(procs)
        if goals is not None:
            goals.destroy()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def uptime():
    """The machine's load line."""
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def main():
    """Run base and new alternately per scenario; print and write the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="/tmp/base-drivers",
                        help="checkout of the baseline code (default %(default)s)")
    parser.add_argument("--seconds", type=float, default=20.0, help="measured s per run")
    parser.add_argument("--warmup", type=float, default=5.0, help="s not measured")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scenarios", default="fem,lumped,moves")
    parser.add_argument("--out", default=None, help="also write the table here")
    args = parser.parse_args()
    scenarios = [s for s in args.scenarios.split(",") if s]
    for s in scenarios:
        if s not in SCENARIOS:
            parser.error(f"--scenarios: {s!r} is not one of {', '.join(SCENARIOS)}")
    if args.repeats < 1 or args.seconds <= 0:
        parser.error("--repeats must be >= 1 and --seconds > 0")
    if not os.path.isdir(os.path.join(args.base, "inertial_slider_ros")):
        parser.error(f"--base: {args.base} is no checkout (git worktree add {args.base} "
                     "c0bb850)")
    import rclpy.executors  # noqa: F401  (rclpy.executors used in run_once)
    lines = [f"# benchmarks/node_cpu.py --seconds {args.seconds:g} --repeats {args.repeats}"
             f" (base {args.base}: {git_head(args.base)}; new {git_head(ROOT)})",
             f"# load before: {uptime()}"]
    print("\n".join(lines), flush=True)
    runs = {}
    domain = 54
    for r in range(args.repeats):
        for s in scenarios:
            for version, tree in (("base", args.base), ("new", ROOT)):
                res = run_once(tree, s, args.seconds, args.warmup, domain)
                domain = 54 + (domain - 53) % 5
                runs.setdefault((s, version), []).append(res)
                lines.append(f"  repeat {r + 1}/{args.repeats} {s:6s} {version:4s}: "
                             f"slider_sim {res['sim']:.3f}, driver {res['driver']:.3f}, "
                             f"plant/wall {res['ratio']:.4f}")
                print(lines[-1], flush=True)
    table = [f"{'scenario':34s} {'version':7s} {'slider_sim CPU':>14s} {'driver CPU':>11s}"
             f" {'plant/wall':>10s}"]
    names = {"fem": "slider_sim FEM + generator", "lumped": "slider_sim lumped + generator",
             "moves": "slider_sim FEM + controller 80 um",
             "goals": "same, as move_to goals"}
    for s in scenarios:
        for version in ("base", "new"):
            rs = runs[(s, version)]
            med = {k: statistics.median(x[k] for x in rs) for k in ("sim", "driver", "ratio")}
            table.append(f"{names[s]:34s} {version:7s} {med['sim']:14.3f} "
                         f"{med['driver']:11.3f} {med['ratio']:10.4f}")
    table.append("(CPU: fraction of one core, median of the repeats; driver = "
                 "waveform_generator or position_controller)")
    table.append(f"# load after: {uptime()}")
    print("\n".join(table))
    if args.out:
        with open(args.out, "w", encoding="utf-8") as handle:
            handle.write("\n".join(lines + table) + "\n")


def git_head(tree):
    """Short commit of a checkout (or '?')."""
    out = subprocess.run(["git", "-C", tree, "rev-parse", "--short", "HEAD"],
                         capture_output=True, text=True)
    return out.stdout.strip() or "?"


if __name__ == "__main__":
    main()
