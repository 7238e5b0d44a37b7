"""Physics core: waveforms, friction laws, plants and the integrator. Imports no rclpy."""
