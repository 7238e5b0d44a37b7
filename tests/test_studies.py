"""Sweeps, fits and the executor interface (inertial_slider_ros.studies).

Independent checks used here: a run done directly with ``simulate`` on a config built
another way (``load_config`` and the dataclass setters) as the reference for the
executors, the sweep and the cache; synthetic tables made by the simulator from hidden
parameter sets, so the truth a fit must find is known; rows left out of the fit as the
prediction check; a parameter the friction law does not use as an exact flat direction.
"""

import csv
import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from conftest import CONFIG, ROOT
from inertial_slider_ros.physics.config import ConfigError, load_config
from inertial_slider_ros.physics.run import run_many, simulate
from inertial_slider_ros.studies.executor import ProcessExecutor
from inertial_slider_ros.studies.fit import (fit, predict, read_table, synthetic_rows,
                                             write_fitted, write_step_table)
from inertial_slider_ros.studies.params import apply, build, load_raw
from inertial_slider_ros.studies.sweep import (ResultCache, config_key, parse_grid,
                                               sweep_grid)

PAPER = os.path.join(CONFIG, "paper.yaml")
CYCLES = 2
ENV = {**os.environ, "PYTHONPATH": ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""),
       "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}

FIT_ROWS = [{"amplitude": a, "direction": 1, "drop_time": d}
            for a in (100.0, 200.0, 300.0) for d in (4e-6, 30e-6, 100e-6)]
HELD_OUT = [{"amplitude": a, "direction": -1, "drop_time": d}
            for a in (150.0, 250.0) for d in (4e-6, 60e-6)]
HIDDEN = [{"mu_kinetic": 0.30, "damping_ratio": 0.030},
          {"mu_kinetic": 0.42, "damping_ratio": 0.012}]


@pytest.fixture(scope="module")
def pool():
    """Two local worker processes, shared by the tests of this module."""
    with ProcessExecutor(2) as executor:
        yield executor


def cli(*args):
    """Run the stand-alone studies CLI; (status, stdout, stderr)."""
    proc = subprocess.run([sys.executable, "-m", "inertial_slider_ros.studies.cli", *args],
                          capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=300)
    return proc.returncode, proc.stdout, proc.stderr


def direct(amplitude, mu_kinetic=None, direction=1, cycles=CYCLES):
    """Reference: the mean step from load_config and the dataclass setters."""
    config = load_config(PAPER).with_waveform(amplitude=amplitude, direction=direction)
    if mu_kinetic is not None:
        config = replace(config, friction=replace(config.friction, mu_kinetic=mu_kinetic))
    return simulate(config, cycles)


def test_run_many_same_bits_serial_and_processes():
    """run_many through the executor: 1 and 2 workers give the direct runs' exact numbers."""
    paper = load_config(PAPER)
    configs = [paper.with_waveform(amplitude=a, direction=d) for a, d in ((100.0, 1),
                                                                          (300.0, -1))]
    reference = [simulate(c, CYCLES).steps_m for c in configs]
    for workers in (1, 2):
        got = [r.steps_m for r in run_many(configs, CYCLES, workers=workers)]
        assert got == reference
    assert run_many([], CYCLES) == []


def test_grid_sweep_matches_direct_runs_and_cache(pool, tmp_path):
    """A 2 x 2 grid equals the direct runs bit for bit; the second sweep is all cache hits."""
    axes = parse_grid("amplitude=100,300,mu_kinetic=0.3,0.36")
    assert axes == {"amplitude": [100.0, 300.0], "mu_kinetic": [0.3, 0.36]}
    cache = ResultCache(str(tmp_path))
    first = sweep_grid(PAPER, axes, CYCLES, pool, cache)
    reference = [direct(p["amplitude"], p["mu_kinetic"]).mean_step_m for p in first.points]
    assert first.steps_m == reference
    assert (first.cache_hits, first.cache_misses) == (0, 4)
    again = sweep_grid(PAPER, axes, CYCLES, pool, cache)
    assert (again.cache_hits, again.cache_misses) == (4, 0)
    assert again.steps_m == reference
    assert [r.steps_m for r in again.results] == [r.steps_m for r in first.results]


def test_cache_key_follows_content_not_name(tmp_path):
    """Same content under another name: same key; other cycles or plant-file bytes: new key."""
    fem = os.path.join(CONFIG, "paper_fem.yaml")
    for name in ("paper_fem.yaml", "plant_fem.yaml"):
        shutil.copy(os.path.join(CONFIG, name), tmp_path / name)
    shutil.copy(fem, tmp_path / "renamed.yaml")
    here = load_config(fem)
    copy = load_config(str(tmp_path / "renamed.yaml"))
    assert config_key(here, 3) == config_key(copy, 3)
    assert config_key(here, 3) != config_key(here, 4)
    with open(tmp_path / "plant_fem.yaml", "a", encoding="utf-8") as handle:
        handle.write("\n# a re-reduced plant\n")
    assert config_key(copy, 3) != config_key(here, 3)
    lumped = load_config(PAPER)
    assert config_key(lumped, 3) != config_key(lumped.with_waveform(amplitude=299.0), 3)


def test_step_frequency_and_payload_mapping():
    """step_frequency sets the drive as vendor_waveform does; payload adds slider mass."""
    try:
        from inertial_slider_ros.control.controller import vendor_waveform
    except ImportError:
        from inertial_slider_ros.control import vendor_waveform
    raw, path = load_raw(PAPER)
    config = build(raw, path, {"step_frequency": 200.0, "drop_time": 1e-5, "amplitude": 120.0})
    wf = vendor_waveform(200.0, 120.0, drop_time=1e-5)
    assert config.waveform.rise_time == wf.rise_time
    assert config.waveform.delay_time == wf.delay_time
    assert config.waveform.period == pytest.approx(1 / 200.0, rel=1e-12)
    loaded = build(raw, path, {"payload": 1e-3})
    total = loaded.slider["mass"] + loaded.slider.get("payload", 0.0)
    assert total == pytest.approx(raw["slider"]["mass"] + 1e-3, rel=1e-12)
    with pytest.raises(ConfigError, match="mu_static"):
        apply(raw, path, {"mu_static": float("nan")})


@pytest.mark.parametrize("hidden", HIDDEN, ids=["set1", "set2"])
def test_fit_recovers_hidden_set_and_predicts_held_out_rows(pool, hidden):
    """Fit to a table made from hidden values: truth within 3 sigma, held-out rows < 2 % rms.

    The table is the simulator's own steps with 1 % Gaussian error (its step_sigma_m); the
    fit starts from the paper's values. The held-out rows are other amplitudes in the
    other direction.
    """
    seed = HIDDEN.index(hidden) + 1
    rows = synthetic_rows(PAPER, hidden, FIT_ROWS, CYCLES, pool, noise=0.01, seed=seed)
    result = fit(PAPER, rows, list(hidden), cycles=CYCLES, executor=pool)
    for name, truth in hidden.items():
        assert result.identified[name]
        sigma = result.uncertainty[name]
        assert 0 < sigma < 0.2 * truth
        assert abs(result.fitted[name] - truth) < 3 * sigma, (name, result.fitted[name], sigma)
    assert len(result.correlation) == 2 and abs(result.correlation[0][1]) < 1
    held = synthetic_rows(PAPER, hidden, HELD_OUT, CYCLES, pool)
    truth = np.array([r.step_m for r in held])
    guess = predict(PAPER, held, CYCLES, pool, result.fitted)
    assert np.all(truth < 0)                              # the other direction
    assert np.sqrt(np.mean(((guess - truth) / truth) ** 2)) < 0.02
    start = predict(PAPER, held, CYCLES, pool)
    assert np.sqrt(np.mean(((start - truth) / truth) ** 2)) > 0.02   # the fit was needed


def test_fit_reports_a_flat_direction(pool):
    """stick_velocity is unused by LuGre: reported flat, kept at its start, no uncertainty."""
    rows = synthetic_rows(PAPER, HIDDEN[0], FIT_ROWS[::2], CYCLES, pool, noise=0.01, seed=5)
    result = fit(PAPER, rows, ["mu_kinetic", "stick_velocity"], cycles=CYCLES, executor=pool)
    assert result.identified == {"mu_kinetic": True, "stick_velocity": False}
    assert result.uncertainty["stick_velocity"] is None
    assert result.fitted["stick_velocity"] == result.start["stick_velocity"]
    assert [f["held"] for f in result.flat_directions] == ["stick_velocity"]
    assert abs(result.fitted["mu_kinetic"] - 0.30) < 3 * result.uncertainty["mu_kinetic"]


def test_fit_cli_writes_a_loadable_device_file(tmp_path):
    """fit --json --plot --output: the written file loads, has the fitted value, keeps comments."""
    rows = synthetic_rows(PAPER, {"mu_kinetic": 0.30}, FIT_ROWS[1::3], CYCLES, noise=0.0)
    table = tmp_path / "steps.csv"
    write_step_table(str(table), rows)
    out, plot = tmp_path / "fitted.yaml", tmp_path / "fit.png"
    status, stdout, stderr = cli("fit", PAPER, str(table), "--params", "mu_kinetic",
                                 "--cycles", str(CYCLES), "--workers", "1", "--json",
                                 "--output", str(out), "--plot", str(plot))
    assert status == 0, stderr
    data = json.loads(stdout)
    value = data["parameters"]["mu_kinetic"]["fitted"]
    assert value == pytest.approx(0.30, rel=0.01)
    assert data["rms_relative_residual"] < 0.005
    assert len(data["residuals"]) == len(rows)
    fitted = load_config(str(out))
    assert fitted.friction.mu_kinetic == pytest.approx(value, rel=1e-8)
    assert fitted.friction.mu_static == load_config(PAPER).friction.mu_static
    text = out.read_text()
    assert "Marks' Standard Handbook" in text
    noted = re.search(r"mu_kinetic = ([0-9.]+) \+- ", text)
    assert noted and float(noted.group(1)) == pytest.approx(value, rel=1e-5)
    assert plot.stat().st_size > 10000
    assert "fit: evaluation" in stderr or data["evaluations"] > 0


def test_fitted_fem_file_elsewhere_finds_its_plant(tmp_path):
    """A fitted FEM device written to another folder points at the same plant file."""
    out = tmp_path / "sub" / "fitted_fem.yaml"
    out.parent.mkdir()
    write_fitted(os.path.join(CONFIG, "paper_fem.yaml"), str(out), {"mu_kinetic": 0.31})
    config = load_config(str(out))
    original = load_config(os.path.join(CONFIG, "paper_fem.yaml"))
    assert config.friction.mu_kinetic == 0.31
    assert config.build_plant().omega.tolist() == original.build_plant().omega.tolist()


@pytest.mark.parametrize("table, args, needle", [
    ("amplitude_V,step_m\n100,1e-7\n", [], "missing column 'direction'"),
    ("amplitude_V,direction,step_m\n100,1,nan\n", [], "line 2: step_m"),
    ("amplitude_V,direction,step_m\n100,2,1e-7\n", [], "direction"),
    ("amplitude_V,direction,step_m,speed\n100,1,1e-7,3\n", [], "unknown column 'speed'"),
    ("amplitude_V,direction,step_m\n100,1,1e-7\n", ["--params", "mu_kinetc"],
     "'mu_kinetc': unknown parameter"),
    ("amplitude_V,direction,step_m\n100,1,1e-7\n", ["--bounds", "mu_kinetic=0.5:0.9"],
     "mu_kinetic: the start value 0.36"),
    ("amplitude_V,direction,step_m\n100,1,1e-7\n", ["--bounds", "mu_kinetic=0.2:nan"],
     "--bounds mu_kinetic"),
])
def test_fit_cli_bad_input_one_line(tmp_path, table, args, needle):
    """Bad tables and options: exit status 2 and one line naming the column or option."""
    path = tmp_path / "t.csv"
    path.write_text(table)
    status, stdout, stderr = cli("fit", PAPER, str(path), "--params", "mu_kinetic", *args,
                                 "--output", str(tmp_path / "o.yaml"))
    assert status == 2
    assert len(stderr.strip().splitlines()) == 1 and needle in stderr, stderr
    assert not (tmp_path / "o.yaml").exists()


def test_sweep_cli_one_parameter_and_grid(tmp_path):
    """The old 1-D form gives the direct runs' numbers; the grid form writes the table."""
    status, stdout, stderr = cli("sweep", PAPER, "--param", "amplitude", "--values",
                                 "100,300", "--cycles", str(CYCLES), "--json", "--no-cache",
                                 "--workers", "1")
    assert status == 0, stderr
    data = json.loads(stdout)
    assert data["steps_m"] == [direct(a).mean_step_m for a in (100.0, 300.0)]
    table = tmp_path / "grid.csv"
    args = ["sweep", PAPER, "--grid", "amplitude=100:300:2,direction=1,-1",
            "--cycles", str(CYCLES), "--cache", str(tmp_path / "cache"), "--output",
            str(table), "--workers", "1", "--json"]
    status, stdout, stderr = cli(*args)
    assert status == 0, stderr
    with open(table, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 4
    assert rows[0].keys() >= {"amplitude", "direction", "mean_step_m", "first_step_m"}
    by_point = {(float(r["amplitude"]), int(r["direction"])): float(r["mean_step_m"])
                for r in rows}
    assert by_point[(300.0, -1)] == direct(300.0, direction=-1).mean_step_m
    assert by_point[(100.0, 1)] == data["steps_m"][0]
    status, stdout, stderr = cli(*args)
    assert status == 0 and json.loads(stdout)["cache_hits"] == 4


@pytest.mark.parametrize("args, needle", [
    (["--grid", "amplitude=-5,10"], "--grid amplitude: -5.0 is out of range"),
    (["--grid", "mu_kinetc=0.3"], "'mu_kinetc': unknown parameter"),
    (["--param", "amplitude", "--grid", "amplitude=1"], "give --param NAME"),
])
def test_sweep_cli_bad_input_one_line(args, needle):
    """Bad grids: exit status 2 and one line naming the option and the allowed range."""
    status, _, stderr = cli("sweep", PAPER, *args, "--no-cache")
    assert status == 2 and needle in stderr and len(stderr.strip().splitlines()) == 1, stderr


def test_read_table_optional_columns(tmp_path):
    """Optional columns become drive changes; step_frequency and rise_time together refused."""
    path = tmp_path / "t.csv"
    path.write_text("# bench, 2026\namplitude_V,direction,step_m,shape,step_frequency_Hz,"
                    "payload_kg\n120,-1,-5e-8,linear,100,0.002\n")
    (row,) = read_table(str(path))
    assert row.changes == {"amplitude": 120.0, "direction": -1, "shape": "linear",
                           "step_frequency": 100.0, "payload": 0.002}
    assert row.step_m == -5e-8 and row.line == 2
    path.write_text("amplitude_V,direction,step_m,step_frequency_Hz,rise_time_s\n"
                    "1,1,1e-9,100,1e-3\n")
    with pytest.raises(ConfigError, match="not both"):
        read_table(str(path))


def test_dask_cluster_gives_the_same_numbers(pool):
    """A small sweep on a local Dask cluster equals the local-process sweep bit for bit."""
    distributed = pytest.importorskip("distributed")
    from inertial_slider_ros.studies.executor import DaskExecutor
    axes = parse_grid("amplitude=100,300,mu_kinetic=0.3,0.4,direction=1,-1")
    local = sweep_grid(PAPER, axes, CYCLES, pool)
    old = {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    os.environ.update({k: "1" for k in old})
    try:
        with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                      dashboard_address=":0") as cluster, \
                distributed.Client(cluster) as client:
            executor = DaskExecutor(client=client)
            assert executor.workers == 2
            remote = sweep_grid(PAPER, axes, CYCLES, executor)
    finally:
        for key, value in old.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    assert [r.steps_m for r in remote.results] == [r.steps_m for r in local.results]
    assert remote.points == local.points
