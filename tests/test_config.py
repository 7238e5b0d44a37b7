"""Config loading: every bad value is refused with one line naming the key and range."""

import copy
import os

import pytest

from inertial_slider_ros.physics.config import ConfigError, parse_config, read_yaml

from conftest import CONFIG


@pytest.fixture()
def raw():
    return read_yaml(os.path.join(CONFIG, "paper.yaml"))


def expect_error(data, *fragments):
    with pytest.raises(ConfigError) as info:
        parse_config(data)
    text = str(info.value)
    assert "\n" not in text
    for fragment in fragments:
        assert fragment in text, text


def test_paper_config_loads(raw):
    cfg = parse_config(raw)
    assert cfg.friction.model == "lugre" and cfg.waveform.shape == "exponential"


def test_unknown_key(raw):
    raw["slider"]["colour"] = "red"
    expect_error(raw, "slider.colour", "unknown key", "allowed")


def test_unknown_section(raw):
    raw["motor"] = {}
    expect_error(raw, "motor", "unknown section")


def test_missing_key(raw):
    del raw["waveform"]["rise_time"]
    expect_error(raw, "waveform.rise_time", "missing")


def test_missing_key_of_the_model(raw):
    del raw["friction"]["sigma0"]
    expect_error(raw, "friction.sigma0", "lugre")


def test_wrong_type(raw):
    raw["waveform"]["amplitude"] = "loud"
    expect_error(raw, "waveform.amplitude", "number")


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_not_finite(raw, value):
    raw["actuator"]["stiffness"] = value
    expect_error(raw, "actuator.stiffness", "finite")


def test_negative_mass(raw):
    raw["slider"]["mass"] = -1e-5
    expect_error(raw, "slider.mass", "> 0", "kg")


def test_negative_time(raw):
    raw["waveform"]["delay_time"] = -1e-3
    expect_error(raw, "waveform.delay_time", ">= 0")


def test_static_below_kinetic(raw):
    raw["friction"]["mu_static"] = 0.1
    expect_error(raw, "friction.mu_static", "mu_kinetic")


def test_bad_choice(raw):
    raw["friction"]["model"] = "glue"
    expect_error(raw, "friction.model", "lugre")


def test_exponent_floats_are_read(tmp_path):
    """7.0e8 (no sign in the exponent) is a float here, not a YAML 1.1 string."""
    path = tmp_path / "x.yaml"
    path.write_text("a: 7.0e8\nb: 1e-3\nc: 5\n")
    assert read_yaml(str(path)) == {"a": 7.0e8, "b": 1e-3, "c": 5}


def test_does_not_modify_input(raw):
    before = copy.deepcopy(raw)
    parse_config(raw)
    assert raw == before
