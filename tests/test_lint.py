"""The ament linters, as every ROS package runs them."""

import os

import pytest

from conftest import ROOT

PATHS = [os.path.join(ROOT, p) for p in ("inertial_slider_ros", "tests", "benchmarks",
                                         "examples", "launch", "tools", "setup.py")]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    from ament_flake8.main import main_with_errors
    rc, errors = main_with_errors(argv=[p for p in PATHS if os.path.exists(p)])
    assert rc == 0, "flake8 found %d problems:\n%s" % (len(errors), "\n".join(errors))


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    from ament_pep257.main import main
    # PEP 257 proper; imperative mood (D401/D402) is not asked of properties and records
    rc = main(argv=["--convention", "pep257", "--add-ignore", "D401", "D402", "--",
                    os.path.join(ROOT, "inertial_slider_ros")])
    assert rc == 0, "pep257 found problems"
