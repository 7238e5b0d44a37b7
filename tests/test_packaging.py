"""Packaging for a real ROS 2 workspace: colcon build puts what ros2 run needs in place."""

import os
import shutil
import subprocess
import sys

import pytest

from conftest import ROOT

PKG = "inertial_slider_ros"


def _sources():
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    return [f for f in listed.stdout.splitlines() if os.path.exists(os.path.join(ROOT, f))]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    colcon = shutil.which("colcon", path=os.path.dirname(sys.executable)) or \
        shutil.which("colcon")
    if not colcon:
        pytest.skip("colcon is not installed (pip install colcon-core colcon-ros)")
    ws = tmp_path_factory.mktemp("ws")
    src = ws / "src" / PKG
    for rel in _sources():
        dest = src / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(os.path.join(ROOT, rel), dest)
    proc = subprocess.run([colcon, "build", "--event-handlers", "console_direct-"],
                          cwd=ws, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return ws / "install" / PKG


def test_executables_land_in_lib_package(workspace):
    """ros2 run looks in lib/<package>: the node executables and the CLI are there."""
    for exe in ("slider_sim", "waveform_generator", "position_controller", "inertial-slider"):
        path = workspace / "lib" / PKG / exe
        assert path.exists() and os.access(path, os.X_OK), path


def test_ament_index_marker_and_share_files(workspace):
    """get_package_share_directory needs the marker; config and launch files are shared."""
    assert (workspace / "share" / "ament_index" / "resource_index" / "packages" / PKG).exists()
    share = workspace / "share" / PKG
    assert (share / "package.xml").exists()
    for name in ("paper.yaml", "nodes.yaml"):
        assert (share / "config" / name).exists()
    assert (share / "launch" / "slider.launch.py").exists()
    env = dict(os.environ, AMENT_PREFIX_PATH=str(workspace))
    code = ("from ament_index_python.packages import get_package_share_directory as g;"
            f"print(g('{PKG}'))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True)
    assert out.returncode == 0 and out.stdout.strip() == str(share), out.stderr


def test_launch_file_builds_its_description():
    """The launch file's description; needs launch_ros, which only a ROS install has."""
    pytest.importorskip("launch_ros", reason="launch_ros is not installable from PyPI; "
                        "the launch file is checked on ROS 2 installations")
    import importlib.util
    spec = importlib.util.spec_from_file_location("slider_launch",
                                                  os.path.join(ROOT, "launch",
                                                               "slider.launch.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert len(module.generate_launch_description().entities) == 3
