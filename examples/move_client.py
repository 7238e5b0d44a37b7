"""A minimal client of position_controller: move to targets, wait, print the error.

    .venv/bin/slider_sim &  .venv/bin/position_controller &
    .venv/bin/python examples/move_client.py 10e-6 -3.217e-6

The pattern for your own experiments: publish std_msgs/Float64 on ``slider/target``,
watch ``position_controller/state`` (std_msgs/String, latched) for ``on_target`` or
``failed``, read the position from ``slider/joint_states``. Exits 0 when every move
ended on target.
"""

import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String


def main(argv=None):
    """Move to each target given on the command line (metres)."""
    targets = [float(a) for a in (sys.argv[1:] if argv is None else argv)]
    rclpy.init()
    node = rclpy.create_node("move_client")
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    seen = {"state": None, "x": None, "changes": 0}

    def on_state(msg):
        seen["state"] = msg.data
        seen["changes"] += 1

    def on_joints(msg):
        seen["x"] = msg.position[list(msg.name).index("slider")]

    node.create_subscription(String, "position_controller/state", on_state, latched)
    node.create_subscription(JointState, "slider/joint_states", on_joints, 10)
    pub = node.create_publisher(Float64, "slider/target", 10)

    def spin_until(condition, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
            if condition():
                return True
        return False

    ok = spin_until(lambda: seen["state"] is not None and seen["x"] is not None
                    and pub.get_subscription_count() > 0, 60.0)
    if not ok:
        print("no position_controller / slider_sim found (same ROS_DOMAIN_ID?)")
    for target in targets if ok else []:
        start, changes = time.monotonic(), seen["changes"]
        pub.publish(Float64(data=target))
        # the controller answers an accepted target with a new state at once ...
        if not spin_until(lambda: seen["changes"] > changes, 3.0):
            print(f"target {target!r}: no reaction: refused? (position_controller's log "
                  "and /diagnostics say why)")
            ok = False
            continue
        # ... and ends the move on target or failed
        ended = spin_until(lambda: seen["state"] in ("on_target", "failed"), 300.0)
        spin_until(lambda: False, 0.2)           # settle, then read the position
        state = seen["state"] if ended else "no answer"
        print(f"target {target:+.6e} m: {state}, position {seen['x']:+.6e} m, error "
              f"{(target - seen['x']) * 1e9:+.3f} nm, {time.monotonic() - start:.2f} s")
        ok = ok and state == "on_target"
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
