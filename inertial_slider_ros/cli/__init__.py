"""The ``inertial-slider`` command line, the demo and every plot."""
