"""A minimal client of position_controller's ``move_to`` action: goals, feedback, results.

    .venv/bin/slider_sim &  .venv/bin/position_controller &
    .venv/bin/python examples/move_client.py 10e-6 -3.217e-6

The pattern for your own experiments: an rclpy ActionClient of
inertial_slider_interfaces/action/MoveTo on ``move_to`` (in the controller's namespace).
A goal the controller cannot take (NaN, inf, beyond the travel) is rejected at once; an
accepted one sends feedback (position, error, state, steps) while it moves and ends with
a result (position, error, settling time, steps, outcome). Exits 0 when every move ended
on target, 1 otherwise.
"""

import sys

import rclpy
from inertial_slider_interfaces.action import MoveTo
from rclpy.action import ActionClient


def move(node, client, target, timeout=300.0):
    """Send one goal; returns (outcome, result or None, feedback count)."""
    feedback = []
    goal = MoveTo.Goal(axis="", target=float(target))
    sent = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f))
    rclpy.spin_until_future_complete(node, sent, timeout_sec=30.0)
    handle = sent.result()
    if handle is None or not handle.accepted:
        return "rejected", None, 0
    done = handle.get_result_async()
    rclpy.spin_until_future_complete(node, done, timeout_sec=timeout)
    if not done.done():
        return "no answer", None, len(feedback)
    result = done.result().result
    return result.outcome, result, len(feedback)


def main(argv=None):
    """Move to each target given on the command line (metres), in turn."""
    targets = [float(a) for a in (sys.argv[1:] if argv is None else argv)]
    rclpy.init()
    node = rclpy.create_node("move_client")
    client = ActionClient(node, MoveTo, "move_to")
    ok = client.wait_for_server(timeout_sec=60.0)
    if not ok:
        print("no move_to server found (position_controller running, same ROS_DOMAIN_ID?)")
    for target in targets if ok else []:
        outcome, result, n_feedback = move(node, client, target)
        if result is None:
            print(f"target {target!r}: {outcome} (position_controller's log and "
                  "/diagnostics say why)")
            ok = False
            continue
        print(f"target {target:+.6e} m: {outcome}, position {result.position:+.6e} m, error "
              f"{result.error * 1e9:+.3f} nm, settling {result.settling_time:.3f} s, "
              f"{result.steps:+d} steps, {n_feedback} feedback messages")
        ok = ok and outcome == "on_target"
    client.destroy()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
