"""The inertial-slider command line: JSON contract, help, and one-line errors."""

import json
import os
import subprocess
import sys

import pytest

from conftest import CONFIG, ROOT

PAPER = os.path.join(CONFIG, "paper.yaml")


def run_cli(*args, cwd=ROOT):
    env = dict(os.environ, PYTHONPATH=ROOT)      # this checkout, from any directory
    return subprocess.run([sys.executable, "-m", "inertial_slider_ros.cli", *args],
                          capture_output=True, text=True, cwd=cwd, timeout=600, env=env)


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


@pytest.mark.parametrize("command", ["simulate", "compare", "sweep", "fem", "move",
                                     "target-sweep", "record", "plot"])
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
    core reads (written to the current directory, never inside the package), and the VTK
    file for ParaView."""
    plant = tmp_path / "plant_fem.yaml"      # the default: the current directory
    proc = run_cli("fem", "--mesh", "coarse", "--json", "--vtk", str(tmp_path / "vtk"),
                   cwd=tmp_path)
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


def test_move_json_negative_targets_with_units_and_plot(tmp_path):
    """inertial-slider move: targets in m or with units (negative too), JSON moves, the
    recording and its plot; `plot` redraws the recording."""
    rec, png = tmp_path / "move.csv", tmp_path / "move.png"
    proc = run_cli("move", PAPER, "1.5um", "-0.25um", "--json", "--output", str(rec),
                   "--plot", str(png))
    assert proc.returncode == 0, proc.stderr
    moves = json.loads(proc.stdout)["moves"]
    assert [m["target"] for m in moves] == pytest.approx([1.5e-6, -0.25e-6])
    assert all(m["state"] == "on_target" and abs(m["final_error"]) <= 1e-9 for m in moves)
    assert rec.exists() and png.exists()
    again = run_cli("plot", str(rec), "--output", str(tmp_path / "again.png"))
    assert again.returncode == 0 and (tmp_path / "again.png").exists()


@pytest.mark.parametrize("args, words", [
    (["move", PAPER, "nan"], "not a length"),
    (["move", PAPER, "3parsec"], "not a length"),
    (["move", PAPER, "1um", "--tolerance", "-1nm"], "tolerance"),
    (["plot", "no/such.csv"], "no such file"),
    (["target-sweep", PAPER, "--min", "1um", "--max", "10nm"], "min"),
])
def test_closed_loop_commands_refuse_bad_input_in_one_line(args, words):
    proc = run_cli(*args)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    last = proc.stderr.strip().splitlines()[-1]          # argparse's usage lines come first
    assert "error:" in last and words in last and "Traceback" not in proc.stderr


def test_unreachable_target_exits_1_and_says_why():
    """A target beyond the travel is refused: the run exits 1 with the reason."""
    proc = run_cli("move", PAPER, "3mm")
    assert proc.returncode == 1
    assert "beyond the travel" in proc.stdout


def test_target_sweep_json():
    proc = run_cli("target-sweep", PAPER, "--points", "2", "--min", "20nm", "--max", "0.5um",
                   "--json", "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    moves = json.loads(proc.stdout)["moves"]
    assert [m["target"] for m in moves] == pytest.approx([20e-9, 0.5e-6, -20e-9, -0.5e-6])
