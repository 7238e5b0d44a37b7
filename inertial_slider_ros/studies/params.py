"""The one table of parameters that sweeps and fits can change, and how to apply them.

A parameter has a name (``mu_static``), a place in the device file (``friction.mu_static``),
bounds, a unit and a scale: log-scaled parameters are searched and perturbed in
``ln(value)`` (their uncertainty is relative), linear ones in units of ``typical``.
Modified configs are built by editing the raw YAML mapping and calling
:func:`~inertial_slider_ros.physics.config.parse_config`, so every value passes the same
validation as a hand-written file. A key the device file format does not know yet (the
realism keys of issue 13: payload, incline, friction variation, amplifier, environment)
is refused by that validation with a line naming the key; adding one is one line here.
"""

import copy
import math
import os
from dataclasses import dataclass

from ..physics.config import ConfigError, parse_config, read_yaml
from ..physics.waveforms import SHAPES


@dataclass(frozen=True)
class Parameter:
    """One changeable quantity of a device file or its drive (SI units)."""

    name: str
    path: tuple          # keys in the YAML mapping, e.g. ("friction", "mu_static")
    lower: float
    upper: float
    log: bool            # searched in ln(value); else in units of ``typical``
    unit: str
    typical: float = 1.0
    drive: bool = False  # a property of the drive (sweepable, a table column), not the device
    fit: bool = True     # may be named in ``fit --params``

    @property
    def key(self) -> str:
        """The dotted key in the device file (``friction.mu_static``)."""
        return ".".join(self.path)

    def check(self, value, what=None):
        """Return the value as a float, or raise naming the parameter and its range."""
        label = what or self.name
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{label}: {value!r} is not a number") from None
        if not math.isfinite(value) or not self.lower <= value <= self.upper:
            raise ConfigError(f"{label}: {value!r} is out of range "
                              f"(must be in [{self.lower:g}, {self.upper:g}]{self.unit_text})")
        return value

    @property
    def unit_text(self) -> str:
        """`` unit`` or empty."""
        return f" {self.unit}" if self.unit else ""

    def to_internal(self, value):
        """Search coordinate of a value: ln(value) or value / typical."""
        return math.log(value) if self.log else value / self.typical

    def from_internal(self, u):
        """Value of a search coordinate."""
        return math.exp(u) if self.log else u * self.typical


def _p(name, path, lower, upper, log, unit, typical=1.0, drive=False, fit=True):
    return Parameter(name, tuple(path.split(".")), lower, upper, log, unit, typical, drive,
                     fit)


_TABLE = [
    # friction (docs/model.md section 5); bounds wide enough for any dry or lubricated contact
    _p("mu_static", "friction.mu_static", 1e-3, 3.0, True, ""),
    _p("mu_kinetic", "friction.mu_kinetic", 1e-3, 3.0, True, ""),
    _p("sigma0", "friction.sigma0", 1e1, 1e11, True, "N/m"),
    _p("sigma1", "friction.sigma1", 1e-4, 1e5, True, "N*s/m"),
    _p("stribeck_velocity", "friction.stribeck_velocity", 1e-8, 10.0, True, "m/s"),
    _p("stribeck_exponent", "friction.stribeck_exponent", 0.1, 10.0, True, ""),
    _p("viscous", "friction.viscous", 0.0, 1e4, False, "N*s/m", 1.0),
    _p("stick_velocity", "friction.stick_velocity", 1e-12, 1.0, True, "m/s"),
    # actuator
    _p("damping_ratio", "actuator.damping_ratio", 1e-5, 0.9, True, ""),
    _p("actuator_mass", "actuator.mass", 1e-8, 10.0, True, "kg"),
    _p("stiffness", "actuator.stiffness", 1e3, 1e13, True, "N/m"),
    _p("stroke_per_volt", "actuator.stroke_per_volt", 1e-13, 1e-7, True, "m/V"),
    # slider and load
    _p("mass", "slider.mass", 1e-8, 100.0, True, "kg"),
    _p("slider_mass", "slider.mass", 1e-8, 100.0, True, "kg", fit=False),  # old sweep name
    _p("preload", "slider.preload", 0.0, 1e3, False, "N", 1e-3),
    _p("payload", "slider.payload", 0.0, 100.0, False, "kg", 1e-3),
    _p("incline", "slider.incline", -90.0, 90.0, False, "deg", 10.0),
    # realism keys of the device file (issue 13), where they act on the mean step
    _p("friction_variation_rms", "friction.variation.rms", 0.0, 1.0, False, "", 0.05),
    _p("friction_correlation_length", "friction.variation.correlation_length", 1e-10, 1.0,
       True, "m"),
    _p("friction_asymmetry", "friction.variation.asymmetry", -1.0, 1.0, False, "", 0.05),
    _p("amplifier_max_current", "amplifier.max_current", 1e-9, 1e3, True, "A"),
    _p("amplifier_capacitance", "amplifier.capacitance", 1e-13, 1e-3, True, "F"),
    _p("temperature", "environment.temperature", 1.0, 600.0, False, "K", 10.0),
    # the drive: swept, or set per row of a measured table
    _p("amplitude", "waveform.amplitude", 1e-6, 1e4, True, "V", drive=True, fit=False),
    _p("rise_time", "waveform.rise_time", 1e-9, 1e3, True, "s", drive=True, fit=False),
    _p("drop_time", "waveform.drop_time", 1e-10, 1e3, True, "s", drive=True, fit=False),
    _p("delay_time", "waveform.delay_time", 0.0, 1e3, False, "s", 1e-3, drive=True, fit=False),
    _p("step_frequency", "waveform.step_frequency", 1e-3, 1e7, True, "Hz", drive=True,
       fit=False),
    _p("direction", "waveform.direction", -1.0, 1.0, False, "", drive=True, fit=False),
]
PARAMETERS = {p.name: p for p in _TABLE}
#: Choice-valued drive settings (swept by name, not by number).
CHOICES = {"shape": SHAPES, "direction": (1, -1)}
FITTABLE = tuple(p.name for p in _TABLE if p.fit)


def lookup(name, for_fit=False) -> Parameter:
    """The parameter of a name or dotted key; a one-line error lists the known names."""
    for param in _TABLE:
        if name in (param.name, param.key) and (param.fit or not for_fit):
            return param
    known = FITTABLE if for_fit else tuple(PARAMETERS) + ("shape",)
    raise ConfigError(f"{name!r}: unknown parameter (known: {', '.join(known)})")


def load_raw(path):
    """The raw mapping of a device file, with its absolute path (for worker processes)."""
    try:
        raw = read_yaml(path)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except Exception as exc:  # noqa: BLE001 - yaml errors: one line naming the file
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: the file must hold a YAML mapping")
    parse_config(copy.deepcopy(raw), os.path.abspath(path))   # fails early, names the key
    return raw, os.path.abspath(path)


def _set(raw, path, value):
    node = raw
    for key in path[:-1]:
        child = node.get(key)
        if child is None:
            child = node[key] = {}
        if not isinstance(child, dict):
            raise ConfigError(f"{'.'.join(path)}: {key} must be a mapping")
        node = child
    node[path[-1]] = value


def _get(raw, path, default=None):
    node = raw
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return default
        node = node[key]
    return node


def current_value(raw, param):
    """The value a device file gives a parameter (0 for an absent additive key)."""
    value = _get(raw, param.path)
    if value is None and param.name in ("preload", "payload", "viscous", "incline",
                                        "friction_variation_rms", "friction_asymmetry"):
        return 0.0
    if value is None:
        raise ConfigError(f"{param.key}: the device file has no value to start from "
                          "(add the key to the file)")
    return float(value)


_SUPPORTED = {}


def schema_has(raw, path, key_path):
    """Whether this version of the device file format knows a key (tried once)."""
    if key_path not in _SUPPORTED:
        trial = copy.deepcopy(raw)
        _set(trial, key_path, 0.0)
        try:
            parse_config(trial, path)
            _SUPPORTED[key_path] = True
        except ConfigError as exc:
            _SUPPORTED[key_path] = "unknown" not in str(exc)
    return _SUPPORTED[key_path]


def _vendor_waveform():
    """``vendor_waveform``: a step frequency's drive (physics.waveforms)."""
    from ..physics.waveforms import vendor_waveform
    return vendor_waveform


def apply(raw, path, changes):
    """A copy of ``raw`` with ``changes`` (name -> value) applied, in table order.

    ``step_frequency`` sets rise and delay as a stick-slip driver does (the period less
    the drop, split 4:1 as in the paper), after the other drive keys; ``payload`` is
    extra slider mass while the file format has no ``slider.payload``.
    """
    out = copy.deepcopy(raw)
    frequency = None
    for name, value in changes.items():
        if name == "shape":
            if value not in SHAPES:
                raise ConfigError(f"shape: {value!r} is not one of {', '.join(SHAPES)}")
            out["waveform"]["shape"] = value
            continue
        param = lookup(name)
        value = param.check(value)
        if name == "direction":
            if value not in (1.0, -1.0):
                raise ConfigError(f"direction: {value!r} must be +1 or -1")
            out["waveform"]["direction"] = int(value)
        elif name == "step_frequency":
            frequency = value
        elif name == "payload" and not schema_has(raw, path, param.path):
            slider = out["slider"]
            slider["mass"] = float(slider["mass"]) + value
        else:
            _set(out, param.path, value)
    if frequency is not None:
        wf = out["waveform"]
        try:
            drive = _vendor_waveform()(frequency, float(wf["amplitude"]),
                                       shape=wf.get("shape", "exponential"),
                                       drop_time=float(wf["drop_time"]),
                                       direction=int(wf.get("direction", 1)))
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        wf["rise_time"], wf["delay_time"] = drive.rise_time, drive.delay_time
    return out


def build(raw, path, changes):
    """The validated :class:`SimConfig` of ``raw`` with ``changes`` applied."""
    return parse_config(apply(raw, path, changes), path)


__all__ = ["Parameter", "PARAMETERS", "CHOICES", "FITTABLE", "lookup", "load_raw", "apply",
           "build", "current_value", "schema_has"]
