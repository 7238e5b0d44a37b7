"""Shared fixtures: the paper's config and small plants."""

import os

import numpy as np
import pytest

from inertial_slider_ros.physics.config import load_config
from inertial_slider_ros.physics.plant import ModalPlant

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
    omega = 2 * np.pi * np.array([3.5e5, 1.1e6])
    phi = np.array([95.0, 40.0])
    # split the DC gain 85 % / 15 % between the modes
    gain = 5.84e-10 * np.array([0.85, 0.15])
    b = gain * omega ** 2 / phi
    return ModalPlant(omega, np.array([0.02, 0.03]), phi, b, slider_mass)
