"""Closed-loop positioning (no ROS): the controller, the offline loop, recordings."""
