"""Soak test of the nodes: a long run of the stream, and many start/stop cycles.

    .venv/bin/python benchmarks/soak.py [--minutes 60] [--window 600]   # (a) only
    .venv/bin/python benchmarks/soak.py --cycles 100 --minutes 0         # (b) only

(a) slider_sim and waveform_generator (the installed executables, started with
``harness.processes.start_nodes`` on a private, machine-local domain) run for
``--minutes``. This process subscribes to /diagnostics and slider/joint_states and prints
one row per ``--window`` seconds: slider_sim's resident memory (/proc/<pid>/status), its
CPU over the window as a fraction of one core (/proc/<pid>/stat), the late updates and
stream underruns it reports in /diagnostics (added in the window, and in total), the
plant-time / wall-time ratio (plant time restarts at a reset: the time before it is
taken from a status just before the reset), the resets (slider/reset is called when the
slider is 60 % of the way to an end stop, every ~2.5 min of stepping), the joint states
received and missed by this process (by their stamps), and the mean / min / max step
of the window read from the joint states (the rest positions after each drop, as
control.recording.steps_from_positions, counted only between drops one period apart).
The last two columns: the window's actual length and the longest time this process went
without spinning (a starved probe misses joint states; the node's own figures do not
depend on it). At the end: RSS growth from the first window to the last, and both
nodes' exit codes after SIGINT.

(b) ``--cycles`` start/stop cycles of each of slider_sim, waveform_generator and
position_controller, alternating SIGINT and SIGTERM. Each process is signalled only once
it is up: its first /diagnostics status (slider_sim, position_controller) or its first
stream chunk (waveform_generator, which has no diagnostics), stamped after its start.
Counted per node: exit codes (all must be 0), exits that needed SIGKILL, processes that
never came up, output holding 'Traceback', and cycles in which this probe itself was not
running for more than 5 s (seen stopped from outside on the shared machine: it then
waits again, up to three times, rather than call the node "not up").

The machine may be shared: each row also shows the 1-minute load average.
"""

import argparse
import collections
import os
import random
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from inertial_slider_ros.harness.processes import (cpu_seconds, executable,  # noqa: E402
                                                   ros_environment, rss_bytes,
                                                   start_nodes, stop_nodes)

NODES = ("slider_sim", "waveform_generator", "position_controller")
#: slider/reset is called when the slider is this fraction of the way to an end stop
#: (the paper's drive steps it 187 nm per 15 ms period, 12.4 um/s: 200 s to the stop).
RESET_FRACTION = float(os.environ.get("SOAK_RESET_FRACTION", "0.6"))
#: /diagnostics status name prefix of each node that publishes one.
STATUS_PREFIX = {"slider_sim": "slider_sim", "position_controller": "position_controller"}


def load_average():
    """1-minute load average of the machine."""
    with open("/proc/loadavg") as handle:
        return float(handle.read().split()[0])


def positive(kind):
    """argparse type: a number > 0 (0 allowed for counts that skip a part)."""
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a {kind.__name__}") from None
        if value < 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
        return value
    return parse


class Probe:
    """An rclpy node of this process: the latest diagnostics per node, joint states."""

    def __init__(self, domain_id):
        """Create the node on its own context on ``domain_id``."""
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState

        from inertial_slider_ros.nodes import interface as api
        from rclpy.signals import SignalHandlerOptions
        from std_srvs.srv import Trigger
        self.rclpy = rclpy
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.stop = []                # signals received: the soak ends cleanly
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda signum, frame: self.stop.append(signum))
        self.node = rclpy.create_node("soak_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.latest = {}              # node name -> (stamp s, values dict)
        self.chunk_stamp = -1.0       # wall time (s) of the last stream chunk seen
        self.positions = []           # (stamp s, x_s, x_a) of joint states since the last take
        self.record_states = False
        self.last_x = 0.0             # slider position of the newest joint state (m)
        self.longest_gap = 0.0        # longest time between two spins of this probe (s)
        self.node.create_subscription(DiagnosticArray, api.TOPIC_DIAGNOSTICS, self._on_diag,
                                      100)
        self.node.create_subscription(JointState, api.TOPIC_JOINT_STATES, self._on_state,
                                      api.RECORDER_QOS)
        self._api = api
        self._wave_sub = None
        self._reset = self.node.create_client(Trigger, api.SERVICE_RESET)

    def _on_diag(self, msg):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        for status in msg.status:
            for name, prefix in STATUS_PREFIX.items():
                if status.name.startswith(prefix):
                    self.latest[name] = (stamp, {kv.key: kv.value for kv in status.values})

    def _on_state(self, msg):
        if self.record_states:
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self.positions.append((stamp, msg.position[0], msg.position[1]))
        self.last_x = msg.position[0]

    def _on_chunk(self, msg):
        self.chunk_stamp = time.time()

    def watch_stream(self, on):
        """Subscribe to (or leave) the stream topic: waveform_generator's sign of life."""
        if on and self._wave_sub is None:
            self._wave_sub = self.node.create_subscription(
                self._api.VoltageChunk, self._api.TOPIC_CHUNKS, self._on_chunk,
                self._api.COMMAND_QOS)
        elif not on and self._wave_sub is not None:
            self.node.destroy_subscription(self._wave_sub)
            self._wave_sub = None

    def spin_for(self, seconds, until=None):
        """Spin up to ``seconds``; True as soon as ``until()`` holds."""
        end = time.monotonic() + seconds
        last = time.monotonic()
        while time.monotonic() < end:
            if self.stop:
                raise KeyboardInterrupt
            self.executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            self.longest_gap = max(self.longest_gap, now - last)   # this process starved?
            last = now
            if until is not None and until():
                return True
        return until is None

    def up_since(self, name, wall):
        """Whether ``name`` has shown life stamped at or after ``wall`` (time.time())."""
        if name == "waveform_generator":
            return self.chunk_stamp >= wall
        entry = self.latest.get(name)
        return entry is not None and entry[0] >= wall     # one machine, one clock

    def take_steps(self, publish_rate=1000.0):
        """(steps m, joint states received, joint states missed) since the last call.

        The steps are control.recording.steps_from_positions' differences of the rest
        positions, kept only between successive drops one period apart (a drop that falls
        in a gap of the received states would otherwise merge two periods into one step).
        """
        from inertial_slider_ros.control.recording import drop_indices
        data = np.array(self.positions).reshape(-1, 3)
        self.positions = []
        if data.shape[0] < 10:
            return np.empty(0), data.shape[0], 0
        data = data[np.argsort(data[:, 0], kind="stable")]
        missed = int(round((data[-1, 0] - data[0, 0]) * publish_rate)) + 1 - data.shape[0]
        idx = drop_indices(data[:, 2]) + 3            # as steps_from_positions (settle 2)
        idx = idx[idx < data.shape[0]]
        if idx.size < 3:
            return np.empty(0), data.shape[0], missed
        gaps = np.diff(data[idx, 0])
        steps = np.diff(data[idx, 1])
        return steps[gaps < 1.5 * np.median(gaps)], data.shape[0], missed

    def fresh_status(self, name, timeout=5.0):
        """Spin until ``name`` publishes a status stamped from now on; True if it did."""
        wall = time.time()
        return self.spin_for(timeout, until=lambda: self.up_since(name, wall))

    def reset_plant(self, timeout=10.0):
        """Call slider/reset (plant at rest at zero); True when it answered."""
        from std_srvs.srv import Trigger
        if not self._reset.wait_for_service(timeout_sec=timeout):
            return False
        future = self._reset.call_async(Trigger.Request())
        return self.spin_for(timeout, until=future.done)

    def close(self):
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def soak_run(probe, env, minutes, window, log_dir):
    """Part (a); returns the rows and the exit codes."""
    procs = start_nodes(env, log_dir=log_dir)
    sim_pid = procs[0].pid
    print(f"(a) slider_sim (pid {sim_pid}) + waveform_generator (pid {procs[1].pid}) for "
          f"{minutes:g} min, a row every {window:g} s; logs in {log_dir}", flush=True)
    rows = []
    try:
        if not probe.spin_for(60.0, until=lambda: "slider_sim" in probe.latest):
            raise RuntimeError("slider_sim published no /diagnostics within 60 s")
        probe.record_states = True
        probe.spin_for(2.0)
        probe.take_steps()                               # the start-up transient
        diag = probe.latest["slider_sim"][1]
        t0 = time.monotonic()
        prev = dict(t=t0, cpu=cpu_seconds(sim_pid), late=int(diag["late_updates"]),
                    under=int(diag["underruns"]), plant=float(diag["plant_time_s"]))
        rss0 = rss_bytes(sim_pid)
        print(f"RSS at start {rss0 / 1e6:.1f} MB", flush=True)
        header = (f"{'t (min)':>7s} {'RSS (MB)':>8s} {'CPU':>5s} {'resets':>6s} "
                  f"{'late':>5s} "
                  f"{'(total)':>7s} {'underr.':>7s} {'(total)':>7s} {'plant/wall':>10s} "
                  f"{'states':>7s} {'missed':>6s} {'steps':>6s} {'mean (nm)':>9s} "
                  f"{'min (nm)':>8s} {'max (nm)':>8s} {'load':>5s} {'win (s)':>7s} "
                  f"{'gap (s)':>7s}")
        print(header, flush=True)
        end = t0 + minutes * 60.0
        # the stream steps the slider 12 um/s forwards: reset it well before the end stop
        limit = RESET_FRACTION * 0.5 * float(diag.get("travel_m", "0.005"))
        while time.monotonic() < end - 1.0:
            stop_at = min(end, time.monotonic() + window)
            segments, resets, gained = [], 0, 0.0
            while time.monotonic() < stop_at:
                probe.spin_for(min(5.0, stop_at - time.monotonic()))
                if procs[0].poll() is not None or procs[1].poll() is not None:
                    raise RuntimeError("a node exited during the soak: "
                                       f"{[p.poll() for p in procs]}")
                if abs(probe.last_x) > limit:
                    segments.append(probe.take_steps())
                    # plant time up to the reset: from a status published just before it
                    probe.fresh_status("slider_sim")
                    gained += float(probe.latest["slider_sim"][1]["plant_time_s"]) - \
                        prev["plant"]
                    prev["plant"] = 0.0                  # the reset restarts plant time
                    if not probe.reset_plant():
                        raise RuntimeError("slider/reset did not answer within 10 s")
                    resets += 1
                    probe.fresh_status("slider_sim")     # no status from before the reset
                    probe.take_steps()                   # the states around the reset
            probe.fresh_status("slider_sim")
            segments.append(probe.take_steps())
            now, cpu = time.monotonic(), cpu_seconds(sim_pid)
            diag = probe.latest["slider_sim"][1]
            late, under = int(diag["late_updates"]), int(diag["underruns"])
            plant = float(diag["plant_time_s"])
            steps = np.concatenate([seg[0] for seg in segments])
            n_states = sum(seg[1] for seg in segments)
            missed = sum(seg[2] for seg in segments)
            gained += plant - prev["plant"]
            row = dict(t_min=(now - t0) / 60.0, rss_mb=rss_bytes(sim_pid) / 1e6,
                       length_s=now - prev["t"], gap_s=probe.longest_gap,
                       cpu=(cpu - prev["cpu"]) / (now - prev["t"]),
                       late=late - prev["late"], late_total=late,
                       under=under - prev["under"], under_total=under,
                       rtf=gained / (now - prev["t"]), resets=resets,
                       steps=steps.size, states=n_states, missed=missed,
                       mean_nm=float(np.mean(steps)) * 1e9 if steps.size else float("nan"),
                       min_nm=float(np.min(steps)) * 1e9 if steps.size else float("nan"),
                       max_nm=float(np.max(steps)) * 1e9 if steps.size else float("nan"),
                       load=load_average())
            rows.append(row)
            print(f"{row['t_min']:7.1f} {row['rss_mb']:8.1f} {row['cpu']:5.2f} {resets:6d} "
                  f"{row['late']:5d} {row['late_total']:7d} {row['under']:7d} "
                  f"{row['under_total']:7d} {row['rtf']:10.4f} {row['states']:7d} "
                  f"{row['missed']:6d} {row['steps']:6d} "
                  f"{row['mean_nm']:9.2f} {row['min_nm']:8.2f} {row['max_nm']:8.2f} "
                  f"{row['load']:5.2f} {row['length_s']:7.1f} {row['gap_s']:7.2f}",
                  flush=True)
            prev = dict(t=now, cpu=cpu, late=late, under=under, plant=plant)
            probe.longest_gap = 0.0
        if rows:
            growth = rows[-1]["rss_mb"] - rows[0]["rss_mb"]
            span_h = (rows[-1]["t_min"] - rows[0]["t_min"]) / 60.0
            rate = f", {growth / span_h:+.2f} MB/h" if span_h > 0 else ""
            print(f"RSS growth {growth:+.2f} MB from the first window to the last{rate} "
                  f"(start {rss0 / 1e6:.1f} MB, end {rows[-1]['rss_mb']:.1f} MB)", flush=True)
    finally:
        probe.record_states = False
        codes = stop_nodes(procs, timeout=10.0)
        print(f"exit codes after SIGINT: slider_sim {codes[0][0]}, waveform_generator "
              f"{codes[1][0]} ({max(c[1] for c in codes):.2f} s)", flush=True)
    return rows, codes


def one_cycle(probe, name, env, sig, log_path, up_timeout=60.0, exit_timeout=15.0):
    """Start ``name``, wait until it is up, send ``sig``; returns a result dict."""
    probe.latest.pop(name, None)            # a previous instance's status is no sign of life
    wall = time.time()
    with open(log_path, "w") as log:
        proc = subprocess.Popen([executable(name)], env=env, stdout=log,
                                stderr=subprocess.STDOUT)
        t0 = time.monotonic()
        stalled = 0
        probe.longest_gap = 0.0
        while True:
            up = probe.spin_for(up_timeout, until=lambda: probe.up_since(name, wall)
                                or proc.poll() is not None)
            if up or probe.longest_gap < 5.0 or stalled >= 3:
                break
            stalled += 1          # this process was not running (stopped from outside)
            probe.longest_gap = 0.0
        up = up and proc.poll() is None
        t_up = time.monotonic() - t0
        killed = False
        if proc.poll() is None:
            proc.send_signal(sig)
            try:
                code = proc.wait(timeout=exit_timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait()
                killed = True
        else:
            code = proc.returncode
        t_exit = time.monotonic() - t0 - t_up
    with open(log_path, errors="replace") as log:
        text = log.read()
    return dict(code=code, up=up, killed=killed, traceback="Traceback" in text,
                t_up=t_up, t_exit=t_exit, log=log_path, stalled=stalled)


def cycles(probe, env, count, names, log_dir):
    """Part (b); returns {name: summary dict}."""
    summary = {}
    sigs = (signal.SIGINT, signal.SIGTERM)
    for name in names:
        probe.watch_stream(name == "waveform_generator")
        codes = collections.Counter()
        by_signal = collections.Counter()
        bad = []
        ups, exits, stalls = [], [], 0
        print(f"(b) {name}: {count} start/stop cycles, SIGINT and SIGTERM alternating",
              flush=True)
        for i in range(count):
            sig = sigs[i % 2]
            log_path = os.path.join(log_dir, f"{name}_{i:03d}.log")
            res = one_cycle(probe, name, env, sig, log_path)
            codes[res["code"]] += 1
            by_signal[(sig.name, res["code"])] += 1
            ups.append(res["t_up"])
            exits.append(res["t_exit"])
            stalls += bool(res["stalled"])
            if res["code"] != 0 or not res["up"] or res["killed"] or res["traceback"]:
                bad.append((i, sig.name, res))
                print(f"  cycle {i}: {sig.name} -> exit {res['code']}, up {res['up']} "
                      f"after {res['t_up']:.1f} s, killed {res['killed']}, Traceback "
                      f"{res['traceback']} ({res['log']})", flush=True)
            elif res["stalled"]:
                print(f"  cycle {i}: this probe was not running for a while (up after "
                      f"{res['t_up']:.1f} s); exit {res['code']}", flush=True)
            else:
                os.remove(log_path)
            if (i + 1) % 5 == 0 or i + 1 == count:
                print(f"  {name}: {i + 1}/{count} cycles, exit codes {dict(codes)}, "
                      f"load {load_average():.2f}", flush=True)
            probe.spin_for(0.2)                          # drain the last messages
        summary[name] = dict(cycles=count, codes=dict(codes), by_signal=dict(by_signal),
                             not_up=sum(1 for b in bad if not b[2]["up"]),
                             killed=sum(1 for b in bad if b[2]["killed"]), stalls=stalls,
                             tracebacks=sum(1 for b in bad if b[2]["traceback"]),
                             up_s=(min(ups), float(np.median(ups)), max(ups)),
                             exit_s=(min(exits), float(np.median(exits)), max(exits)))
    probe.watch_stream(False)
    print(f"{'node':>20s} {'cycles':>6s} {'exit 0':>6s} {'other':>6s} {'not up':>6s} "
          f"{'SIGKILL':>7s} {'Traceback':>9s} {'stalls':>6s} {'up s (min/med/max)':>20s} "
          f"{'exit s (min/med/max)':>22s}")
    for name, s in summary.items():
        zero = s["codes"].get(0, 0)
        print(f"{name:>20s} {s['cycles']:6d} {zero:6d} {s['cycles'] - zero:6d} "
              f"{s['not_up']:6d} {s['killed']:7d} {s['tracebacks']:9d} {s['stalls']:6d} "
              f"{'/'.join(f'{v:.2f}' for v in s['up_s']):>20s} "
              f"{'/'.join(f'{v:.2f}' for v in s['exit_s']):>22s}", flush=True)
    return summary


def main(argv=None):
    """Run part (a), then part (b); exit 1 if a node misbehaved."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=positive(float), default=60.0,
                        help="length of the stream soak (a) in minutes; 0 skips it "
                        "(default 60)")
    parser.add_argument("--window", type=positive(float), default=600.0,
                        help="seconds per row of (a) (default 600, > 0)")
    parser.add_argument("--cycles", type=positive(int), default=100,
                        help="start/stop cycles per node in (b); 0 skips it (default 100)")
    parser.add_argument("--nodes", nargs="+", choices=NODES, default=list(NODES),
                        help="executables cycled in (b) (default: all three)")
    parser.add_argument("--domain", type=int, default=None,
                        help="ROS_DOMAIN_ID to use, 0..232 (default: random in 150..199)")
    parser.add_argument("--log-dir", default=None,
                        help="folder for the nodes' output (default: a temporary folder)")
    args = parser.parse_args(argv)
    if args.window <= 0:
        parser.error("--window: must be > 0 seconds")
    domain = random.randint(150, 199) if args.domain is None else args.domain
    if not 0 <= domain <= 232:
        parser.error(f"--domain: {domain} is out of range (0..232)")
    log_dir = args.log_dir or tempfile.mkdtemp(prefix="soak_")
    os.makedirs(log_dir, exist_ok=True)
    env = ros_environment(domain)
    print(f"domain {domain}, load average {open('/proc/loadavg').read().split()[:3]}, "
          f"{os.cpu_count()} cores", flush=True)
    probe = Probe(domain)
    failed = False
    try:
        if args.minutes > 0:
            _, codes = soak_run(probe, env, args.minutes, args.window, log_dir)
            failed |= any(c[0] != 0 for c in codes)
        if args.cycles > 0:
            summary = cycles(probe, env, args.cycles, args.nodes, log_dir)
            failed |= any(s["codes"].get(0, 0) != s["cycles"] or s["tracebacks"]
                          or s["not_up"] for s in summary.values())
    finally:
        probe.close()
    print(f"load average at the end {open('/proc/loadavg').read().split()[:3]}; "
          f"{'FAILED' if failed else 'all exits clean'}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
