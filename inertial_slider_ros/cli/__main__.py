"""``python -m inertial_slider_ros.cli``: the same as the ``inertial-slider`` command."""

import sys

from .main import main

sys.exit(main())
