"""``make demo``: the paper's Fig. 14 comparison offline (the ROS demo replaces it)."""

import os
import sys

from .cli import main


def run():
    """Print the step table of the four shapes on config/paper.yaml and plot it."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    os.makedirs(os.path.join(root, "out"), exist_ok=True)
    return main(["compare", os.path.join(root, "config", "paper.yaml"),
                 "--plot", os.path.join(root, "out", "compare.png")])


if __name__ == "__main__":
    sys.exit(run())
