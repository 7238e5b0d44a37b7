"""The inertial-slider command line: JSON contract, help, and one-line errors."""

import json
import os
import subprocess
import sys

import pytest

from conftest import CONFIG, ROOT

PAPER = os.path.join(CONFIG, "paper.yaml")


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "inertial_slider_ros.cli", *args],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)


def test_simulate_json_contract():
    proc = run_cli("simulate", PAPER, "--cycles", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    for key in ("steps_m", "final_position_m", "sim_time_s", "wall_time_s"):
        assert key in data
    assert len(data["steps_m"]) == 2
    assert data["final_position_m"] == pytest.approx(sum(data["steps_m"]), rel=1e-9)


def test_compare_json_has_the_four_shapes():
    proc = run_cli("compare", PAPER, "--cycles", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert set(data["steps_m"]) == {"linear", "quadratic", "cubic", "exponential"}
    assert data["paper_order_holds"] is True


@pytest.mark.parametrize("command", ["simulate", "compare", "sweep", "fem"])
def test_help(command):
    proc = run_cli(command, "--help")
    assert proc.returncode == 0 and "usage" in proc.stdout


def test_missing_file_is_one_line():
    proc = run_cli("simulate", "no/such.yaml")
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "no such file" in proc.stderr


def test_bad_value_names_the_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(open(PAPER).read().replace("mass: 6.54e-5", "mass: -6.54e-5"))
    proc = run_cli("simulate", str(bad))
    assert proc.returncode == 2 and "slider.mass" in proc.stderr


def test_bad_cycles():
    proc = run_cli("simulate", PAPER, "--cycles", "0")
    assert proc.returncode == 2 and "--cycles" in proc.stderr


def test_fem_json_contract_and_vtk(tmp_path):
    """inertial-slider fem on the coarse mesh: the contract's JSON keys, a plant file the
    core reads, and the VTK file for ParaView."""
    plant = tmp_path / "plant.yaml"
    proc = run_cli("fem", "--mesh", "coarse", "--json", "--output", str(plant),
                   "--vtk", str(tmp_path / "vtk"))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    for key in ("elements", "free_stroke_m_per_V", "static_displacement_140N_m",
                "peak_displacement_140N_m", "capacitance_free_F", "capacitance_clamped_F"):
        assert key in data["plate"]
    assert data["stack"]["modes_hz"] == sorted(data["stack"]["modes_hz"])
    for key in ("dc_gain_error", "frf_max_error"):
        assert key in data["reduced"]
    assert data["wall_time_s"] > 0 and data["peak_memory_bytes"] > 0
    assert plant.exists() and (tmp_path / "vtk" / "stack.vtu").exists()
    assert "[fem]" in proc.stderr          # progress on stderr
