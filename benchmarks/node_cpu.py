"""CPU and memory of slider_sim at the paper's drive, and plant time against wall time.

    .venv/bin/python benchmarks/node_cpu.py [--seconds 120] [--window 10]

Starts slider_sim and waveform_generator (installed executables) on a private domain,
subscribes to /diagnostics from this process (no joint-state recorder, so the figures
are the simulator's own), and every ``window`` seconds reports: slider_sim's CPU as a
fraction of one core, its resident memory, the plant-time / wall-time ratio over the
window (from the node's plant time), late updates and stream underruns.

With ``--closed-loop`` the second node is position_controller instead, sent alternately
to +40 um and -40 um at the start of every window (80 um moves: stepping most of the
time), and its CPU is reported beside slider_sim's.
"""

import argparse
import os
import random
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from inertial_slider_ros.harness.processes import (cpu_seconds,  # noqa: E402
                                                   ros_environment, rss_bytes,
                                                   start_nodes, stop_nodes)


def main():
    """Run and print one row per window."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--window", type=float, default=10.0)
    parser.add_argument("--closed-loop", action="store_true",
                        help="position_controller moving +-40 um instead of the stream")
    args = parser.parse_args()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64
    env = ros_environment(random.randint(100, 199))
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    second = "position_controller" if args.closed_loop else "waveform_generator"
    procs = start_nodes(env, second=second)
    sim_pid, other_pid = procs[0].pid, procs[1].pid
    rclpy.init()
    node = rclpy.create_node("cpu_probe")
    target_pub = node.create_publisher(Float64, "slider/target", 10)
    latest = {}

    def on_diag(msg):
        for st in msg.status:
            if st.name.startswith("slider_sim"):
                latest.update({kv.key: kv.value for kv in st.values})
                latest["_wall"] = time.monotonic()
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    try:
        while "plant_time_s" not in latest:
            rclpy.spin_once(node, timeout_sec=0.1)
        time.sleep(0.0)
        print(f"{'t (s)':>6s} {'CPU (1 core)':>12s} {'RSS (MB)':>9s} {'plant/wall':>11s} "
              f"{'late':>6s} {'underruns':>9s} {second + ' CPU':>24s}")
        t_start = time.monotonic()
        prev = (t_start, cpu_seconds(sim_pid), float(latest["plant_time_s"]),
                latest["_wall"], cpu_seconds(other_pid))
        rows = []
        sign = 1
        while time.monotonic() - t_start < args.seconds:
            if args.closed_loop:
                target_pub.publish(Float64(data=sign * 40e-6))
                sign = -sign
            end = time.monotonic() + args.window
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.1)
            now, cpu, other = time.monotonic(), cpu_seconds(sim_pid), cpu_seconds(other_pid)
            plant, wall = float(latest["plant_time_s"]), latest["_wall"]
            row = ((now - t_start), (cpu - prev[1]) / (now - prev[0]), rss_bytes(sim_pid) / 1e6,
                   (plant - prev[2]) / (wall - prev[3]), latest.get("late_updates"),
                   latest.get("underruns"), (other - prev[4]) / (now - prev[0]))
            rows.append(row)
            print(f"{row[0]:6.0f} {row[1]:12.3f} {row[2]:9.1f} {row[3]:11.4f} {row[4]:>6s} "
                  f"{row[5]:>9s} {row[6]:24.3f}", flush=True)
            prev = (now, cpu, plant, wall, other)
        if rows:
            print(f"mean CPU {sum(r[1] for r in rows) / len(rows):.3f} of one core "
                  f"({second}: {sum(r[6] for r in rows) / len(rows):.3f}); RSS "
                  f"{rows[0][2]:.1f} -> {rows[-1][2]:.1f} MB; plant/wall "
                  f"{min(r[3] for r in rows):.4f} .. {max(r[3] for r in rows):.4f}")
    finally:
        print("stop:", stop_nodes(procs))
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
