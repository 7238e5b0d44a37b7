"""rosbag2 MCAP recordings (harness/bag.py), checked by two independent readers.

Messages are written as rclpy objects (serialised by rclpy's C typesupport) and read back
by (a) the MCAP project's reader with mcap-ros2-support's decoder, which parses the
``ros2msg`` schema text stored in the file, and (b) the rosbags package's rosbag2 reader,
with a type store built only from the bag's own schema text and its own CDR decoder.
Neither reader uses rclpy or this project's code.
"""

import math
import os
import time

import numpy as np
import pytest
import yaml

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from inertial_slider_ros.harness.bag import (DELIMITER, BagError, BagRecorder,  # noqa: E402
                                             BagWriter, bag_info, main, message_definition,
                                             read_bag)

JOINTS = "sensor_msgs/msg/JointState"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"
T0 = 1_700_000_000_000_000_000  # ns since the epoch
N_STATES, N_DIAG = 50, 5


def _state(i):
    msg = JointState(name=["slider", "piezo"])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(T0 + i * 1_000_000, 10 ** 9)
    msg.header.frame_id = "base"
    msg.position = [i * 1.25e-8, 5.84e-10 * (i % 7)]
    msg.velocity = [1e-6 * math.sin(i), -2.5e-7]
    msg.effort = [-1.3e-4 if i % 2 else 1.3e-4, math.nan if i == 3 else 0.0]
    return msg


def _diag(i):
    status = DiagnosticStatus(level=DiagnosticStatus.WARN if i % 2 else DiagnosticStatus.OK,
                              name="slider_sim: real time", message=f"update {i}",
                              hardware_id="sim")
    status.values = [KeyValue(key="real_time_factor", value=f"{0.9 + i / 100:.3f}"),
                     KeyValue(key="late_updates", value=str(i))]
    msg = DiagnosticArray(status=[status])
    msg.header.stamp.sec = T0 // 10 ** 9 + i
    return msg


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """A bag of 50 joint states at 1 kHz and 5 diagnostics at 1 Hz, interleaved."""
    path = tmp_path_factory.mktemp("bag") / "run.mcap"
    with BagWriter(path) as writer:
        writer.add_topic("slider/joint_states", JOINTS, reliability="best_effort", depth=5)
        for i in range(N_STATES):
            writer.write("slider/joint_states", JOINTS, _state(i), T0 + i * 1_000_000)
            if i % 10 == 0:
                writer.write("/diagnostics", DIAGNOSTICS, _diag(i // 10),
                             T0 + i * 1_000_000 + 1)
        assert writer.counts == {"/slider/joint_states": N_STATES, "/diagnostics": N_DIAG}
    return path


def test_mcap_reader_decodes_every_field(bag):
    """mcap-ros2-support decodes each message from the stored schema to the values sent."""
    topics = read_bag(bag)
    assert sorted(topics) == ["/diagnostics", "/slider/joint_states"]
    states, diags = topics["/slider/joint_states"], topics["/diagnostics"]
    assert len(states) == N_STATES and len(diags) == N_DIAG
    for i, got in enumerate(states):
        sent = _state(i)
        assert list(got.name) == ["slider", "piezo"] and got.header.frame_id == "base"
        assert (got.header.stamp.sec, got.header.stamp.nanosec) == \
            (sent.header.stamp.sec, sent.header.stamp.nanosec)
        assert list(got.position) == list(sent.position)     # float64: bit for bit
        assert list(got.velocity) == list(sent.velocity)
        assert got.effort[0] == sent.effort[0]
        assert math.isnan(got.effort[1]) == (i == 3)
    for i, got in enumerate(diags):
        status = got.status[0]
        assert status.level == (1 if i % 2 else 0) and status.message == f"update {i}"
        assert [(kv.key, kv.value) for kv in status.values] == \
            [("real_time_factor", f"{0.9 + i / 100:.3f}"), ("late_updates", str(i))]


def test_rosbags_reads_the_rosbag2_layer(bag):
    """rosbags' rosbag2 reader: types, counts, offered QoS, and CDR from the bag's schema."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.EMPTY)
    with Reader(bag) as reader:
        connections = {c.topic: c for c in reader.connections}
        assert {t: c.msgtype for t, c in connections.items()} == \
            {"/slider/joint_states": JOINTS, "/diagnostics": DIAGNOSTICS}
        assert {t: c.msgcount for t, c in connections.items()} == \
            {"/slider/joint_states": N_STATES, "/diagnostics": N_DIAG}
        qos = connections["/slider/joint_states"].ext.offered_qos_profiles[0]
        assert qos.reliability.name == "BEST_EFFORT" and qos.depth == 5
        assert connections["/diagnostics"].ext.offered_qos_profiles[0].reliability.name == \
            "RELIABLE"
        for connection in reader.connections:
            assert connection.msgdef.format.name == "MSG"
            store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        positions = [store.deserialize_cdr(raw, c.msgtype).position
                     for c, _, raw in reader.messages()
                     if c.topic == "/slider/joint_states"]
    assert [list(p) for p in positions] == [list(_state(i).position) for i in range(N_STATES)]


def test_file_layout_is_rosbag2s(bag):
    """Profile ros2, ros2msg schemas, cdr channels, type hashes and the rosbag2 record."""
    info = bag_info(bag)
    assert info["profile"] == "ros2"
    assert info["message_count"] == N_STATES + N_DIAG
    assert (info["start_ns"], info["end_ns"]) == (T0, T0 + (N_STATES - 1) * 1_000_000)
    for topic, channel in info["channels"].items():
        assert channel["message_encoding"] == "cdr"
        assert channel["metadata"]["topic_type_hash"].startswith("RIHS01_")
        assert yaml.safe_load(channel["metadata"]["offered_qos_profiles"])[0]["history"] == \
            "keep_last"
        assert info["schemas"][channel["type"]]["encoding"] == "ros2msg"
    meta = yaml.safe_load(info["metadata"]["rosbag2"]["serialized_metadata"])
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == N_STATES + N_DIAG
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in meta["topics_with_message_count"]} == \
        {"/slider/joint_states": N_STATES, "/diagnostics": N_DIAG}
    assert meta["relative_file_paths"] == ["run.mcap"]


def test_definition_text_is_msg_then_dependencies():
    """JointState's text, then Header and (through it) Time, each once, as rosbag2 does."""
    text = message_definition(JOINTS)
    blocks = text.split("\n" + DELIMITER + "\n")
    assert blocks[0].lstrip().startswith("#") and "string[] name" in blocks[0]
    assert [b.splitlines()[0] for b in blocks[1:]] == ["MSG: std_msgs/Header",
                                                       "MSG: builtin_interfaces/Time"]
    assert "builtin_interfaces/Time stamp" in blocks[1] and "uint32 nanosec" in blocks[2]
    # DiagnosticArray -> DiagnosticStatus (same package, unqualified) -> KeyValue; Header
    deps = [b.splitlines()[0] for b in message_definition(DIAGNOSTICS).split(
        "\n" + DELIMITER + "\n")[1:]]
    assert sorted(deps) == ["MSG: builtin_interfaces/Time",
                            "MSG: diagnostic_msgs/DiagnosticStatus",
                            "MSG: diagnostic_msgs/KeyValue", "MSG: std_msgs/Header"]
    assert len(deps) == len(set(deps))


def test_bad_input_gives_one_clear_line(tmp_path):
    """A mismatched type, a bad topic, a bad time or an unknown package is refused."""
    with BagWriter(tmp_path / "bad.mcap", compression="none") as writer:
        with pytest.raises(BagError, match="msg_type: diagnostic_msgs/msg/DiagnosticArray "
                                           "given for a sensor_msgs/msg/JointState"):
            writer.write("/j", DIAGNOSTICS, _state(0), T0)
        with pytest.raises(BagError, match="topic: 'a b'"):
            writer.write("a b", JOINTS, _state(0), T0)
        with pytest.raises(BagError, match="log_time_ns"):
            writer.write("/j", JOINTS, _state(0), -1)
        with pytest.raises(BagError, match="not installed"):
            writer.add_topic("/x", "no_such_msgs/msg/Thing")
        writer.write("/j", None, _state(0), T0)
        with pytest.raises(BagError, match="already recorded as sensor_msgs/msg/JointState"):
            writer.write("/j", None, _diag(0), T0)
    kept = read_bag(tmp_path / "bad.mcap")
    assert list(kept) == ["/j"] and len(kept["/j"]) == 1   # only the one good message
    with pytest.raises(BagError, match="compression"):
        BagWriter(tmp_path / "c.mcap", compression="gzip")


def test_summary_command(bag, capsys):
    """``python -m inertial_slider_ros.harness.bag FILE`` lists topics, types and counts."""
    assert main([str(bag)]) == 0
    out = capsys.readouterr().out
    assert f"/slider/joint_states  {JOINTS}  {N_STATES} messages" in out
    assert f"/diagnostics  {DIAGNOSTICS}  {N_DIAG} messages" in out


def test_recorder_stores_live_topics(tmp_path):
    """BagRecorder's raw subscriptions over DDS keep every message; the reader decodes them."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    os.environ["ROS_DOMAIN_ID"] = "190"
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    talker = rclpy.create_node("talker", namespace="/lab", context=context)
    listener = rclpy.create_node("bag_recorder", namespace="/lab", context=context)
    try:
        for node in (talker, listener):
            executor.add_node(node)
        path = tmp_path / "live.mcap"
        with BagWriter(path) as writer:
            recorder = BagRecorder(listener, writer,
                                   [("slider/joint_states", JointState, 50),
                                    ("/diagnostics", DiagnosticArray, 10)])
            joints = talker.create_publisher(JointState, "slider/joint_states", 50)
            diags = talker.create_publisher(DiagnosticArray, "/diagnostics", 10)
            end = time.monotonic() + 10
            while (joints.get_subscription_count() < 1 or diags.get_subscription_count() < 1) \
                    and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
            for i in range(20):
                joints.publish(_state(i))
                if i % 10 == 0:
                    diags.publish(_diag(i // 10))
                executor.spin_once(timeout_sec=0.001)
            expected = {"/lab/slider/joint_states": 20, "/diagnostics": 2}
            while writer.counts != expected and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
            assert writer.counts == expected
            recorder.destroy()
        info = bag_info(path)
        assert info["channels"]["/lab/slider/joint_states"]["count"] == 20
        topics = read_bag(path)
        assert [list(m.position) for m in topics["/lab/slider/joint_states"]] == \
            [list(_state(i).position) for i in range(20)]
        assert [m.status[0].message for m in topics["/diagnostics"]] == ["update 0", "update 1"]
    finally:
        executor.shutdown()
        talker.destroy_node()
        listener.destroy_node()
        rclpy.try_shutdown(context=context)


def test_demo_bag_holds_the_steps_the_demo_printed(tmp_path):
    """make demo's open-loop part (shortened) writes out/demo.mcap; rosbags, a reader
    independent of ours and of rclpy, reads its joint states and diagnostics back, and the
    steps in it are the ones the demo printed."""
    import re
    import subprocess
    import sys
    rosbags = pytest.importorskip("rosbags.highlevel")
    from rosbags.typesys import Stores, get_typestore
    from inertial_slider_ros.control.recording import steps_from_positions
    demo = [sys.executable, "-m", "inertial_slider_ros.cli.demo", "--seconds", "2",
            "--warmup", "0.5", "--skip-closed-loop", "--domain", "195", "--out", str(tmp_path)]
    proc = subprocess.run(demo, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    printed = float(re.search(r"mean step \(nm\)\s+([-\d.]+)", proc.stdout).group(1))
    periods = int(re.search(r"periods\s+(\d+)", proc.stdout).group(1))
    store = get_typestore(Stores.ROS2_KILTED)
    states, diagnostics = [], 0
    with rosbags.AnyReader([tmp_path / "demo.mcap"], default_typestore=store) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert {"/slider/joint_states", "/diagnostics"} <= set(topics)
        for conn, _, raw in reader.messages(connections=reader.connections):
            if conn.topic == "/slider/joint_states":
                msg = reader.deserialize(raw, conn.msgtype)
                states.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                               msg.position[0], msg.position[1]))
            elif conn.topic == "/diagnostics":
                diagnostics += 1
    assert diagnostics >= 1
    data = np.array(sorted(states))
    keep = data[:, 0] >= data[0, 0] + 0.5
    steps = steps_from_positions(data[keep, 1], data[keep, 2])
    assert abs(steps.size - periods) <= 1
    assert np.mean(steps) * 1e9 == pytest.approx(printed, rel=5e-3)
