"""Packaging for a real ROS 2 workspace: colcon build puts what ros2 run needs in place."""

import os
import shutil
import subprocess
import sys

import pytest

from conftest import ROOT

PKG = "inertial_slider_ros"
IFACE = "inertial_slider_interfaces"


def _sources():
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    return [f for f in listed.stdout.splitlines() if os.path.exists(os.path.join(ROOT, f))]


def _rosidl_prefixes():
    """Prefixes that provide the rosidl generators: a sourced ROS 2, else this venv's."""
    sourced = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
               if p and os.path.isdir(os.path.join(p, "share", "rosidl_default_generators"))]
    if sourced:
        return []           # the environment already names them
    if os.path.isdir(os.path.join(sys.prefix, "share", "rosidl_default_generators")):
        return [sys.prefix]  # the PyPI wheels (pip install .[interfaces]), set up by make
    return None


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A colcon workspace with the repository as src/inertial_slider_ros, built.

    colcon does not look for packages inside a package's folder, so the interface package
    (inertial_slider_interfaces/ inside the repository) is named as a second base path.
    Without a sourced ROS 2 the venv's prefix (where the PyPI wheels put ament_cmake and
    the rosidl generators) is handed to CMake and ament as a sourced ROS 2 would be.
    """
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
    env = dict(os.environ)
    base_paths = ["src"]
    prefixes = _rosidl_prefixes()
    if prefixes is not None:
        base_paths.append(os.path.join("src", PKG, IFACE))
        for var in ("AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH"):
            env[var] = os.pathsep.join(prefixes + [p for p in [env.get(var)] if p])
        env["PATH"] = os.pathsep.join([os.path.dirname(sys.executable), env.get("PATH", "")])
    proc = subprocess.run([colcon, "build", "--base-paths", *base_paths,
                           "--event-handlers", "console_direct-"],
                          cwd=ws, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-5000:] + proc.stderr[-5000:]
    return ws, prefixes is not None


@pytest.fixture(scope="module")
def workspace(built):
    """The install prefix of inertial_slider_ros in the built workspace."""
    return built[0] / "install" / PKG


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


def test_interface_package_builds_beside_it(built):
    """colcon builds inertial_slider_interfaces too; its Python types import from install/."""
    ws, with_interfaces = built
    if not with_interfaces:
        pytest.skip("no rosidl generators here (pip install .[interfaces] or source ROS 2)")
    prefix = ws / "install" / IFACE
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / IFACE).exists()
    for rel in ("action/MoveTo.action", "action/MoveTo.idl", "msg/VoltageChunk.msg",
                "msg/DriveCommand.msg", "srv/DeviceInfo.srv"):
        assert (prefix / "share" / IFACE / rel).exists(), rel
    site = prefix / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}" / \
        "site-packages"
    # what `source install/setup.bash` puts in the environment for this package
    env = dict(os.environ, PYTHONPATH=str(site),
               AMENT_PREFIX_PATH=os.pathsep.join([str(prefix), sys.prefix]),
               LD_LIBRARY_PATH=os.pathsep.join([str(prefix / "lib"),
                                                os.environ.get("LD_LIBRARY_PATH", "")]))
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    code = (f"import {IFACE}.action as a, {IFACE}.msg as m;"
            "from rclpy.type_support import check_for_type_support as c;"
            "c(a.MoveTo); c(m.VoltageChunk); c(m.DriveCommand); print(a.__file__)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().startswith(str(site)), out.stdout


def test_installed_copy_finds_its_configs_from_any_directory(workspace, tmp_path):
    """From the colcon install, run in an unrelated directory: the default device file is
    the installed share's (not the current directory's, not the source tree's)."""
    site = workspace / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}" / \
        "site-packages"
    env = dict(os.environ, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(workspace))
    code = ("import inertial_slider_ros, os;"
            "from inertial_slider_ros.physics.config import default_config_path, load_config;"
            "p = default_config_path(); load_config(p);"
            "print(os.path.dirname(inertial_slider_ros.__file__)); print(p)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    package, config = out.stdout.split()
    assert package.startswith(str(workspace))          # the installed copy ran
    assert config.startswith(str(workspace / "share" / PKG / "config")), config


def test_colcon_test_runs_the_node_tests_on_the_installed_executables(built):
    """colcon test in the workspace: the test that starts slider_sim and
    waveform_generator processes finds the colcon-installed executables (lib/<package>)
    and passes; colcon test-result reports no failure."""
    ws, with_interfaces = built
    colcon = shutil.which("colcon", path=os.path.dirname(sys.executable)) or \
        shutil.which("colcon")
    env = dict(os.environ)
    installed = [str(ws / "install" / PKG)] + ([str(ws / "install" / IFACE)]
                                               if with_interfaces else [])
    prefixes = _rosidl_prefixes() or []
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(installed + prefixes
                                               + [p for p in [env.get("AMENT_PREFIX_PATH")]
                                                  if p])
    env["PATH"] = os.pathsep.join([os.path.dirname(sys.executable), env.get("PATH", "")])
    # what `source install/setup.bash` puts first on the Python path
    pyver = f"python{sys.version_info[0]}.{sys.version_info[1]}"
    env["PYTHONPATH"] = os.pathsep.join(
        str(ws / "install" / p / "lib" / pyver / "site-packages") for p in (PKG, IFACE))
    base = ["--base-paths", "src"] + (["src/" + PKG + "/" + IFACE] if with_interfaces else [])
    proc = subprocess.run([colcon, "test", *base, "--event-handlers", "console_direct-",
                           "--pytest-args", "-q", "-p", "no:cacheprovider", "-k",
                           "installed_executables"],
                          cwd=ws, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    result = subprocess.run([colcon, "test-result", "--all"], cwd=ws, env=env,
                            capture_output=True, text=True)
    import re
    summary = re.search(r"Summary: (\d+) tests, (\d+) errors, (\d+) failures", result.stdout)
    assert result.returncode == 0 and summary, result.stdout
    ran, errors, failures = (int(g) for g in summary.groups())
    assert ran >= 1 and errors == 0 and failures == 0, result.stdout
