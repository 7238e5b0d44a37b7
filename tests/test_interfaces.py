"""The inertial_slider_interfaces package: built by the set-up, importable, usable over DDS.

The set-up (tools/build_interfaces.py, run by `make`) builds the ament_cmake/rosidl package
into the venv; these tests check that this Python imports it, that the generated types carry
the fields of the .msg/.srv/.action files, that each type survives rosidl's own CDR
serialisation unchanged, and that a real rclpy action server and client (two nodes, one
process, a private ROS_DOMAIN_ID, DDS limited to this host) do a goal round trip with
feedback and a result, and refuse a NaN goal.
"""

from array import array
import math
import os
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.action import ActionClient, ActionServer, GoalResponse  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rclpy.task import Future  # noqa: E402

try:
    from inertial_slider_interfaces.action import MoveTo
    from inertial_slider_interfaces.msg import DriveCommand, VoltageChunk
    from inertial_slider_interfaces.srv import DeviceInfo
except ImportError as error:  # a set-up defect, not a reason to skip
    raise ImportError(f"inertial_slider_interfaces is not importable ({error}); "
                      "`make test` builds it (tools/build_interfaces.py)") from error

pytestmark = pytest.mark.ros
# domain ids stay within 0..232 (the RTPS port mapping allows no more); test_ros.py uses
# 100..189
_DOMAIN = 200                      # tests/test_ros_control.py lists the blocks


def _fields(cls):
    return cls.get_fields_and_field_types()


def test_message_fields_and_types():
    """The generated classes carry exactly the fields and types the interface files name."""
    assert _fields(VoltageChunk) == {"header": "std_msgs/Header", "sample_rate": "double",
                                     "samples": "sequence<double>", "end_of_burst": "boolean"}
    assert _fields(DriveCommand) == {
        "header": "std_msgs/Header", "shape": "string", "amplitude": "double",
        "rise_time": "double", "drop_time": "double", "delay_time": "double",
        "periods": "int64", "continuous": "boolean"}
    assert _fields(DeviceInfo.Request) == {}
    assert _fields(DeviceInfo.Response) == {
        "description": "string", "plant_kind": "string", "friction_model": "string",
        "sample_rate": "double", "travel": "double", "stroke_per_volt": "double",
        "axis_names": "sequence<string>", "shapes": "sequence<string>",
        "steps_m": "sequence<double>"}
    assert _fields(MoveTo.Goal) == {"axis": "string", "target": "double"}
    assert _fields(MoveTo.Result) == {"position": "double", "error": "double",
                                      "settling_time": "double", "steps": "int64",
                                      "outcome": "string"}
    assert _fields(MoveTo.Feedback) == {"position": "double", "error": "double",
                                        "state": "string", "steps": "int64"}


def test_cdr_round_trip_keeps_every_field():
    """rosidl's C typesupport serialises and deserialises each type to equal values."""
    chunk = VoltageChunk(sample_rate=250000.0, end_of_burst=True,
                         samples=array("d", [0.0, 1.5, -300.0, 1e-9]))
    chunk.header.frame_id = "piezo"
    chunk.header.stamp.sec = 12
    command = DriveCommand(shape="exponential", amplitude=300.0, rise_time=12e-3,
                           drop_time=4e-6, delay_time=3e-3, periods=-7, continuous=False)
    info = DeviceInfo.Response(description="XYZ stack", plant_kind="fem",
                               friction_model="lugre", sample_rate=250000.0, travel=5e-3,
                               stroke_per_volt=5.84e-10, axis_names=["x", "y", "z"],
                               shapes=["linear", "cubic"], steps_m=[1e-8, 2.5e-8])
    goal = MoveTo.Goal(axis="x", target=-1.25e-6)
    result = MoveTo.Result(position=1e-6, error=2e-9, settling_time=0.25, steps=-40,
                           outcome="on_target")
    feedback = MoveTo.Feedback(position=3e-7, error=7e-7, state="stepping", steps=12)
    for message in (chunk, command, info, goal, result, feedback):
        data = serialize_message(message)
        assert len(data) > 4
        assert deserialize_message(data, type(message)) == message
    assert list(deserialize_message(serialize_message(chunk), VoltageChunk).samples) == \
        [0.0, 1.5, -300.0, 1e-9]


class _Mover:
    """A MoveTo server that moves a pretend slider halfway to the target per 5 ms update.

    Its execute callback is a coroutine that waits for a timer between updates, as a real
    controller waits for measurements, so the one executor also serves the client meanwhile.
    """

    UPDATES = 6
    PERIOD = 0.005  # s between updates

    def __init__(self, node):
        self.node = node
        self.executed = 0
        self.server = ActionServer(node, MoveTo, "move_to", execute_callback=self.execute,
                                   goal_callback=self.accept)

    @staticmethod
    def accept(goal):
        ok = math.isfinite(goal.target)
        return GoalResponse.ACCEPT if ok else GoalResponse.REJECT

    async def _tick(self):
        done = Future()
        timer = self.node.create_timer(self.PERIOD, lambda: done.done() or done.set_result(1))
        await done
        self.node.destroy_timer(timer)

    async def execute(self, handle):
        self.executed += 1
        position = 0.0
        target = handle.request.target
        for step in range(1, self.UPDATES + 1):
            await self._tick()
            position += 0.5 * (target - position)
            handle.publish_feedback(MoveTo.Feedback(position=position, error=target - position,
                                                    state="stepping", steps=step))
        await self._tick()
        handle.succeed()
        return MoveTo.Result(position=position, error=target - position, settling_time=0.5,
                             steps=self.UPDATES, outcome="on_target")


@pytest.fixture()
def action_graph():
    """A server node and a client node in one private context and executor."""
    os.environ["ROS_DOMAIN_ID"] = str(_DOMAIN)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    server_node = rclpy.create_node("move_to_server", context=context)
    client_node = rclpy.create_node("move_to_client", context=context)
    mover = _Mover(server_node)
    client = ActionClient(client_node, MoveTo, "move_to")
    for node in (server_node, client_node):
        executor.add_node(node)

    def spin_until(done, seconds=10.0):
        end = time.monotonic() + seconds
        while not done() and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        return done()

    assert spin_until(client.server_is_ready), "the move_to server was not discovered"
    yield mover, client, spin_until
    client.destroy()
    mover.server.destroy()
    executor.shutdown()
    for node in (server_node, client_node):
        node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_action_round_trip_with_feedback(action_graph):
    """A goal crosses DDS, the feedback arrives in order, the result carries the server's."""
    mover, client, spin_until = action_graph
    feedback = []
    target = 2.0e-6
    sent = client.send_goal_async(MoveTo.Goal(axis="", target=target),
                                  feedback_callback=lambda msg: feedback.append(msg.feedback))
    assert spin_until(sent.done), "no answer to the goal"
    handle = sent.result()
    assert handle.accepted
    got = handle.get_result_async()
    assert spin_until(got.done), "no result"
    spin_until(lambda: len(feedback) == _Mover.UPDATES, seconds=2.0)
    answer = got.result()
    assert answer.status == 4  # action_msgs/GoalStatus STATUS_SUCCEEDED
    # the server halves the distance per update: after n updates (1 - 2**-n) of the target
    expected = target * (1 - 0.5 ** _Mover.UPDATES)
    assert answer.result.position == pytest.approx(expected, rel=1e-15)
    assert answer.result.error == pytest.approx(target - expected, rel=1e-12)
    assert answer.result.steps == _Mover.UPDATES and answer.result.outcome == "on_target"
    assert [f.steps for f in feedback] == list(range(1, _Mover.UPDATES + 1))
    assert [f.position for f in feedback] == pytest.approx(
        [target * (1 - 0.5 ** n) for n in range(1, _Mover.UPDATES + 1)], rel=1e-15)
    assert all(f.state == "stepping" for f in feedback)
    assert mover.executed == 1


@pytest.mark.parametrize("target", [math.nan, math.inf])
def test_non_finite_goal_is_rejected(action_graph, target):
    """The server's goal callback refuses NaN and inf: the client sees a rejected goal."""
    mover, client, spin_until = action_graph
    sent = client.send_goal_async(MoveTo.Goal(axis="x", target=target))
    assert spin_until(sent.done), "no answer to the goal"
    assert not sent.result().accepted
    assert mover.executed == 0
