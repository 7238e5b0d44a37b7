"""Shared fixtures: the paper's config and small plants."""

import os

import pytest

from inertial_slider_ros.physics.config import load_config
from inertial_slider_ros.physics.plant import example_two_mode_plant

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, "config")


@pytest.fixture(scope="session")
def paper():
    """config/paper.yaml, validated."""
    return load_config(os.path.join(CONFIG, "paper.yaml"))


@pytest.fixture(scope="session")
def paper_plant(paper):
    """The lumped plant of config/paper.yaml."""
    return paper.build_plant()


def two_mode_plant(slider_mass=6.54e-5):
    """A two-mode modal plant with the paper plate's static gain (584 pm/V)."""
    return example_two_mode_plant(slider_mass)
