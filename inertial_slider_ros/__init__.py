"""Simulator of a piezoelectric stick-slip inertial slider.

The nanopositioner of "Finite Element Modelling of Stick-Slip Principle Based Inertial
Slider": a shear PZT-5A plate carrying a steel-ball slider by friction.

Three rooms: :mod:`inertial_slider_ros.physics` (waveforms, friction, plant,
integrator; no ROS), :mod:`inertial_slider_ros.fem` (the offline FEM pipeline) and
:mod:`inertial_slider_ros.nodes` (thin rclpy shells).
"""

__version__ = "0.1.0"
