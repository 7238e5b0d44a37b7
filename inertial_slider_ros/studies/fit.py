"""Fit a device file to measured mean steps (system identification by least squares).

The measured table holds one row per drive condition: amplitude, direction, the measured
mean step and, optionally, the shape, step frequency, rise or drop time and payload of
that row. The model of a row is the mean step of the fast simulator
(:func:`~inertial_slider_ros.physics.run.simulate`) on the device file with the fitted
parameters and the row's drive. :func:`fit` minimises the scaled residuals

    r_i = (model_i - measured_i) / s_i,   s_i = step_sigma_m, or max(|measured_i|, 5 % of
                                                the largest |measured|) when not given

with :func:`scipy.optimize.least_squares` (trust-region reflective, bounds) in search
coordinates ``u`` (``ln p`` for log-scaled parameters, so their uncertainty is relative;
``p / typical`` for the others). The Jacobian is by central differences, every row at
every perturbed parameter set in one executor map (the runs are independent).

At the optimum, the covariance in search coordinates is ``s^2 (J^T J)^-1`` with ``s^2``
the residual variance (``1`` when the table gives ``step_sigma_m``); uncertainties and
correlations follow by the delta method. Identifiability comes from the singular values
of ``J``: a direction along which the data pin the parameters no better than
``flat_limit`` (in search units, default 0.5: a factor 1.65 for a log-scaled parameter)
at the noise level is flat. The parameter with the largest share of that direction is
held at its start value and reported as not identified, and the rest are fitted again,
until no flat direction is left.

References: Canudas de Wit et al. (1995) and the stick-slip identification literature fit
LuGre parameters to presliding and stepping data the same way (a two-body model,
least squares on measured steps).
"""

import copy
import csv
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from ..physics.config import ConfigError, parse_config, read_yaml
from ..physics.waveforms import SHAPES
from .params import apply, current_value, load_raw, lookup

#: Columns of a measured table: column -> (parameter it sets, required).
COLUMNS = {
    "amplitude_V": ("amplitude", True),
    "direction": ("direction", True),
    "step_m": (None, True),
    "shape": ("shape", False),
    "step_frequency_Hz": ("step_frequency", False),
    "rise_time_s": ("rise_time", False),
    "drop_time_s": ("drop_time", False),
    "payload_kg": ("payload", False),
    "step_sigma_m": (None, False),
}
REQUIRED = tuple(c for c, (_, req) in COLUMNS.items() if req)


class TableError(ConfigError):
    """A measured table that cannot be used; the message names the file, line and column."""


@dataclass
class Row:
    """One measured condition: the drive changes it makes and the measured mean step."""

    changes: dict
    step_m: float
    sigma_m: float = None
    line: int = 0

    def describe(self) -> str:
        """Short text of the row's drive, e.g. ``120 V, -1, drop 1e-05 s``."""
        parts = [f"{self.changes['amplitude']:g} V", f"{self.changes['direction']:+d}"]
        for key, label, unit in (("shape", "", ""), ("step_frequency", "", " Hz"),
                                 ("rise_time", "rise ", " s"), ("drop_time", "drop ", " s"),
                                 ("payload", "payload ", " kg")):
            if key in self.changes:
                value = self.changes[key]
                parts.append(f"{label}{value:g}{unit}" if isinstance(value, float) else value)
        return ", ".join(parts)


def _number(path, line, column, text):
    try:
        value = float(text)
    except ValueError:
        raise TableError(f"{path} line {line}: {column}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise TableError(f"{path} line {line}: {column}: {text!r} must be finite")
    return value


def read_table(path) -> list:
    """Read and check a measured step table (CSV with a header)."""
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            lines = [ln for ln in handle if ln.strip() and not ln.lstrip().startswith("#")]
    except FileNotFoundError:
        raise TableError(f"{path}: no such file") from None
    reader = csv.reader(lines)
    header = [h.strip() for h in next(reader, [])]
    if not header:
        raise TableError(f"{path}: empty (need a header with {', '.join(REQUIRED)})")
    for column in header:
        if column not in COLUMNS:
            raise TableError(f"{path}: unknown column {column!r} (allowed: "
                             f"{', '.join(COLUMNS)})")
    for column in REQUIRED:
        if column not in header:
            raise TableError(f"{path}: missing column {column!r} (need "
                             f"{', '.join(REQUIRED)})")
    if "step_frequency_Hz" in header and "rise_time_s" in header:
        raise TableError(f"{path}: give step_frequency_Hz or rise_time_s, not both "
                         "(the step frequency sets the rise)")
    rows = []
    for number, cells in enumerate(reader, start=2):
        if len(cells) != len(header):
            raise TableError(f"{path} line {number}: {len(cells)} cells for {len(header)} "
                             "columns")
        rows.append(_row(path, number, dict(zip(header, (c.strip() for c in cells)))))
    if not rows:
        raise TableError(f"{path}: no data rows")
    return rows


def _row(path, line, cells):
    changes, step, sigma = {}, None, None
    for column, text in cells.items():
        name = COLUMNS[column][0]
        if column == "shape":
            if text not in SHAPES:
                raise TableError(f"{path} line {line}: shape: {text!r} is not one of "
                                 f"{', '.join(SHAPES)}")
            changes["shape"] = text
            continue
        value = _number(path, line, column, text)
        if column == "step_m":
            step = value
        elif column == "step_sigma_m":
            if value <= 0:
                raise TableError(f"{path} line {line}: step_sigma_m: {text} must be > 0")
            sigma = value
        elif column == "direction":
            if value not in (1.0, -1.0):
                raise TableError(f"{path} line {line}: direction: {text!r} must be +1 or -1")
            changes["direction"] = int(value)
        else:
            try:
                changes[name] = lookup(name).check(value, column)
            except ConfigError as exc:
                raise TableError(f"{path} line {line}: {exc}") from None
            if column == "amplitude_V" and value <= 0:
                raise TableError(f"{path} line {line}: amplitude_V: {text} must be > 0 "
                                 "(the sign is the direction column)")
    return Row(changes, step, sigma, line)


def _predict_task(task):
    """Worker: the mean step of one (raw, path, changes, cycles, fitted names) task."""
    from ..physics.run import simulate
    raw, path, changes, cycles, fitted = task
    out = apply(raw, path, changes)
    fr = out["friction"]
    if float(fr["mu_static"]) < float(fr["mu_kinetic"]):
        # mu_static >= mu_kinetic: hold the pair on the boundary, moving the fitted one
        if "mu_static" in fitted:
            fr["mu_static"] = fr["mu_kinetic"]
        else:
            fr["mu_kinetic"] = fr["mu_static"]
    return simulate(parse_config(out, path), cycles).mean_step_m


class StepModel:
    """Mean steps of the table's rows for parameter values (one executor map per call)."""

    def __init__(self, raw, path, rows, cycles, executor, log=None):
        """Model the rows on the device file ``raw`` (from ``path``)."""
        self.raw, self.path, self.rows, self.cycles = raw, path, rows, int(cycles)
        self.executor, self.log = executor, log
        self.runs = 0

    def steps(self, value_sets, label=None) -> np.ndarray:
        """Array (len(value_sets), rows) of mean steps (m)."""
        tasks = []
        for values in value_sets:
            fitted = tuple(values)
            for row in self.rows:
                changes = dict(values)
                changes.update(row.changes)
                tasks.append((self.raw, self.path, changes, self.cycles, fitted))
        self.runs += len(tasks)
        out = self.executor.map(_predict_task, tasks, label=label)
        return np.array(out, dtype=float).reshape(len(value_sets), len(self.rows))


@dataclass
class FitResult:
    """Outcome of :func:`fit` (values in SI units)."""

    names: list
    start: dict
    fitted: dict                  # every named parameter (held ones at their start)
    uncertainty: dict             # 1-sigma; None where not identified
    identified: dict
    bounds: dict
    correlation: list             # among the identified parameters, in names order
    flat_directions: list
    rows: list
    measured_m: list
    fitted_m: list
    residual_scale_m: list
    noise: float                  # rms of the scaled residuals (relative step error)
    evaluations: int
    runs: int
    wall_time_s: float
    executor: str
    message: str = ""
    at_bound: dict = field(default_factory=dict)

    @property
    def relative_residuals(self):
        """(fitted - measured) / |measured| per row."""
        return [(f - m) / abs(m) if m else float("nan")
                for f, m in zip(self.fitted_m, self.measured_m)]

    @property
    def rms_relative_residual(self) -> float:
        """Root mean square of the relative residuals."""
        rel = np.array(self.relative_residuals)
        return float(np.sqrt(np.nanmean(rel ** 2)))

    def to_dict(self) -> dict:
        """JSON-ready summary (``inertial-slider fit --json``)."""
        free = [n for n in self.names if self.identified[n]]
        return {
            "parameters": {n: {"start": self.start[n], "fitted": self.fitted[n],
                               "uncertainty": self.uncertainty[n],
                               "relative_uncertainty": (self.uncertainty[n] / abs(self.fitted[n])
                                                        if self.uncertainty[n] is not None
                                                        and self.fitted[n] else None),
                               "identified": self.identified[n],
                               "at_bound": self.at_bound.get(n, False),
                               "bounds": list(self.bounds[n])} for n in self.names},
            "correlation": {"parameters": free, "matrix": self.correlation},
            "flat_directions": self.flat_directions,
            "residuals": [{"line": r.line, "drive": r.describe(), "measured_m": m,
                           "fitted_m": f, "residual_m": f - m, "relative": rel}
                          for r, m, f, rel in zip(self.rows, self.measured_m, self.fitted_m,
                                                  self.relative_residuals)],
            "rms_relative_residual": self.rms_relative_residual,
            "noise": self.noise,
            "evaluations": self.evaluations, "runs": self.runs,
            "wall_time_s": self.wall_time_s, "executor": self.executor,
            "message": self.message,
        }


def resolve_bounds(params, start, user_bounds=None):
    """Bounds per parameter: the table's, narrowed by the user's; the start must lie inside."""
    out = {}
    user_bounds = dict(user_bounds or {})
    for param in params:
        lo, hi = param.lower, param.upper
        if param.name in user_bounds:
            lo, hi = user_bounds.pop(param.name)
            for value, what in ((lo, "lower"), (hi, "upper")):
                param.check(value, f"--bounds {param.name} ({what})")
            if not lo < hi:
                raise ConfigError(f"--bounds {param.name}: need lower < upper (got {lo:g}, "
                                  f"{hi:g})")
            if param.log and lo <= 0:
                raise ConfigError(f"--bounds {param.name}: the lower bound must be > 0 "
                                  "(searched on a log scale)")
        value = start[param.name]
        if not lo <= value <= hi:
            raise ConfigError(f"{param.name}: the start value {value:g} (from the device file) "
                              f"is outside the bounds [{lo:g}, {hi:g}]{param.unit_text}")
        out[param.name] = (lo, hi)
    if user_bounds:
        raise ConfigError(f"--bounds: {', '.join(user_bounds)} not among --params")
    return out


def fit(config_path, rows, names, bounds=None, cycles=3, executor=None, log=None,
        diff_step=1e-2, flat_limit=0.5, precision=0.005, max_evaluations=40) -> FitResult:
    """Identify ``names`` of the device file at ``config_path`` from measured ``rows``.

    ``diff_step``: finite-difference step in search units. ``precision``: the relative
    step error assumed when judging identifiability if the residuals are smaller (a
    perfect fit to synthetic data). ``log``: called with one progress line per
    model evaluation.
    """
    from .executor import SerialExecutor
    started = time.perf_counter()
    executor = executor or SerialExecutor()
    log = log or (lambda text: None)
    raw, path = load_raw(config_path)
    names = list(dict.fromkeys(names))
    if not names:
        raise ConfigError("--params: name at least one parameter")
    params = [lookup(n, for_fit=True) for n in names]
    if "payload" in names and "payload" not in raw.get("slider", {}):
        from .params import schema_has
        if not schema_has(raw, path, ("slider", "payload")):
            raise ConfigError("payload: this device file format has no slider.payload yet; "
                              "fit mass instead")
    start = {p.name: current_value(raw, p) for p in params}
    for p in params:
        if p.log and start[p.name] <= 0:
            raise ConfigError(f"{p.name}: the start value {start[p.name]:g} must be > 0 "
                              "(searched on a log scale)")
    limits = resolve_bounds(params, start, bounds)
    log(f"fit: {len(names)} parameter{'s' if len(names) > 1 else ''} to {len(rows)} rows on "
        f"{executor.describe()}")
    measured = np.array([r.step_m for r in rows])
    floor = 0.05 * np.max(np.abs(measured))
    if floor <= 0:
        raise ConfigError("step_m: every measured step is zero; nothing to fit")
    absolute = all(r.sigma_m is not None for r in rows)
    scale = np.array([r.sigma_m if r.sigma_m is not None else max(abs(r.step_m), floor)
                      for r in rows])
    model = StepModel(raw, path, rows, cycles, executor)
    held = {}                     # name -> value, parameters held (not identified)
    flat_report = []

    def values_of(u, free):
        values = dict(held)
        for param, ui in zip(free, u):
            values[param.name] = param.from_internal(float(ui))
        return values

    def run(u_sets, free, what):
        run.count += 1
        steps = model.steps([values_of(u, free) for u in u_sets], label=f"fit {what}")
        return (steps - measured) / scale

    run.count = 0

    u_best = np.array([p.to_internal(start[p.name]) for p in params])
    u_start = u_best.copy()
    unit = "(in sigma)" if absolute else "%"
    factor = 1.0 if absolute else 100.0
    free = list(params)
    refit = True
    while True:
        if refit:
            r, J, message = _solve(run, free, u_best, names, limits, rows, diff_step,
                                   max_evaluations, log, unit, factor)
        m, k = J.shape
        noise = 1.0 if absolute else (math.sqrt(float(r @ r) / (m - k)) if m > k
                                      else float("nan"))
        judge = noise if absolute else max(noise if math.isfinite(noise) else 0.0, precision)
        if k == 0:
            break
        _, sing, vt = np.linalg.svd(J, full_matrices=False)
        spread = np.where(sing > 1e-12 * max(sing[0], 1e-300), judge / np.maximum(sing, 1e-300),
                          np.inf)
        worst = int(np.argmax(spread))
        if spread[worst] <= flat_limit and m > k:
            break
        direction = vt[worst]
        column = int(np.argmax(np.abs(direction)))
        victim = free[column]
        flat_report.append({
            "singular_value": float(sing[worst]),
            "spread": float(spread[worst]) if math.isfinite(spread[worst]) else None,
            "parameters": {p.name: float(c) for p, c in zip(free, direction)
                           if abs(c) > 0.1},
            "held": victim.name,
        })
        log(f"fit: flat direction {flat_report[-1]['parameters']} (spread "
            f"{spread[worst]:.3g}); holding {victim.name} at {start[victim.name]:.5g}")
        index = names.index(victim.name)
        held[victim.name] = start[victim.name]
        # a parameter the fit never moved leaves the optimum of the others as it is
        refit = u_best[index] != u_start[index]
        u_best[index] = u_start[index]
        free = [p for p in free if p.name != victim.name]
        J = np.delete(J, column, axis=1)

    if J.shape[1]:
        cov = np.linalg.pinv(J.T @ J) * (noise ** 2 if math.isfinite(noise) else np.nan)
    else:
        cov = np.zeros((0, 0))
    sigma_u = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    fitted, uncertainty, identified, at_bound = {}, {}, {}, {}
    for p in params:
        fitted[p.name] = held.get(p.name, p.from_internal(u_best[names.index(p.name)]))
        identified[p.name] = p.name not in held
        uncertainty[p.name] = None
    for j, p in enumerate(free):
        value = fitted[p.name]
        uncertainty[p.name] = float(value * sigma_u[j] if p.log else p.typical * sigma_u[j])
        lo_b, hi_b = limits[p.name]
        at_bound[p.name] = bool(np.isclose(value, lo_b, rtol=1e-6)
                                or np.isclose(value, hi_b, rtol=1e-6))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sigma_u, sigma_u)
    fitted_steps = measured + r * scale
    return FitResult(
        names=names, start=start, fitted=fitted, uncertainty=uncertainty,
        identified=identified, bounds=limits,
        correlation=[[float(c) for c in line] for line in corr],
        flat_directions=flat_report, rows=rows, measured_m=measured.tolist(),
        fitted_m=fitted_steps.tolist(), residual_scale_m=scale.tolist(), noise=noise,
        evaluations=run.count, runs=model.runs,
        wall_time_s=time.perf_counter() - started, executor=executor.describe(),
        message=str(message), at_bound=at_bound)


def _solve(run, free, u_best, names, limits, rows, diff_step, max_evaluations, log, unit,
           factor):
    """One least-squares fit of the ``free`` parameters from ``u_best`` (updated in place)."""
    from scipy.optimize import least_squares
    u0 = np.array([u_best[names.index(p.name)] for p in free])
    lo = np.array([p.to_internal(limits[p.name][0]) if not (p.log and limits[p.name][0] <= 0)
                   else -np.inf for p in free])
    hi = np.array([p.to_internal(limits[p.name][1]) for p in free])

    def fun(u):
        r = run([u], free, "residuals")[0]
        log(f"fit: evaluation {run.count}: "
            + ", ".join(f"{p.name}={p.from_internal(x):.5g}" for p, x in zip(free, u))
            + f"  rms {np.sqrt(np.mean(r ** 2)) * factor:.3f} {unit} ({len(rows)} runs)")
        return r

    def jac(u):
        k = len(u)
        plus, minus = [], []
        for j in range(k):
            up, um = u.copy(), u.copy()
            up[j] = min(u[j] + diff_step, hi[j])
            um[j] = max(u[j] - diff_step, lo[j])
            plus.append(up)
            minus.append(um)
        r = run(plus + minus, free, "jacobian")
        J = np.empty((len(rows), k))
        for j in range(k):
            J[:, j] = (r[j] - r[k + j]) / (plus[j][j] - minus[j][j])
        log(f"fit: jacobian {run.count}: {2 * k * len(rows)} runs")
        return J

    if not free:
        return run([u0], free, "residuals")[0], np.zeros((len(rows), 0)), "nothing to fit"
    solution = least_squares(fun, np.clip(u0, lo, hi), jac=jac, bounds=(lo, hi), x_scale=1.0,
                             method="trf", max_nfev=max_evaluations, xtol=1e-3, ftol=1e-4,
                             gtol=1e-8)
    for p, x in zip(free, solution.x):
        u_best[names.index(p.name)] = x
    # trf leaves the residuals and the Jacobian at its final point
    return solution.fun, solution.jac, str(solution.message)


def predict(config_path, rows, cycles=3, executor=None, values=None) -> np.ndarray:
    """Mean steps (m) the device file (with ``values`` changed) gives the table's rows."""
    from .executor import SerialExecutor
    raw, path = load_raw(config_path)
    model = StepModel(raw, path, rows, cycles, executor or SerialExecutor())
    return model.steps([dict(values or {})])[0]


def _format(value):
    return f"{value:.9g}"


def write_fitted(config_path, output, values, header_lines=()):
    """Write the device file with ``values`` (name -> value) changed, comments kept.

    The fitted keys are replaced in place in the file's text; a relative
    ``actuator.plant_file`` is rewritten relative to the new file's folder. The result is
    read back and checked; where the text could not be edited safely the whole mapping
    is written with ``yaml.safe_dump`` instead.
    """
    import yaml
    raw, path = load_raw(config_path)
    expected = copy.deepcopy(raw)
    for name, value in values.items():
        node = expected
        param = lookup(name)
        for key in param.path[:-1]:
            node = node.setdefault(key, {})
        node[param.path[-1]] = float(_format(value))
    plant = expected.get("actuator", {}).get("plant_file")
    new_plant = None
    if plant and not os.path.isabs(plant):
        target = os.path.join(os.path.dirname(path), plant)
        new_plant = os.path.relpath(target, os.path.dirname(os.path.abspath(output)))
        expected["actuator"]["plant_file"] = new_plant
    with open(path, encoding="utf-8") as handle:
        lines = handle.read().splitlines()
    edits = {lookup(n).path: _format(v) for n, v in values.items()}
    if new_plant is not None and new_plant != plant:
        edits[("actuator", "plant_file")] = new_plant
    text = _edit_lines(lines, edits)
    header = "".join(f"# {line}\n" for line in header_lines)
    if text is not None:
        body = header + text
        try:
            ok = yaml.load(body, Loader=_loader()) == expected
        except yaml.YAMLError:
            ok = False
    if text is None or not ok:
        body = header + yaml.safe_dump(expected, sort_keys=False)
    parse_config(yaml.load(body, Loader=_loader()), os.path.abspath(output))
    with open(output, "w", encoding="utf-8") as handle:
        handle.write(body)


def _loader():
    from ..physics.config import YamlLoader
    return YamlLoader


def _edit_lines(lines, edits):
    """Replace ``section: key: value`` lines in YAML text; None when not simple enough."""
    out = list(lines)
    for key_path, text in edits.items():
        if len(key_path) != 2:
            return None
        section, key = key_path
        start = next((i for i, ln in enumerate(out) if ln.rstrip() == f"{section}:"), None)
        if start is None:
            return None
        end = next((i for i in range(start + 1, len(out))
                    if out[i] and not out[i][0].isspace() and not out[i].startswith("#")),
                   len(out))
        done = False
        indent = "  "
        for i in range(start + 1, end):
            stripped = out[i].lstrip()
            if stripped.startswith(f"{key}:"):
                indent = out[i][:len(out[i]) - len(stripped)]
                comment = ""
                if " #" in stripped:
                    comment = "  #" + stripped.split(" #", 1)[1]
                out[i] = f"{indent}{key}: {text}{comment}"
                done = True
                break
            if stripped and not stripped.startswith("#"):
                indent = out[i][:len(out[i]) - len(stripped)]
        if not done:
            out.insert(start + 1, f"{indent}{key}: {text}")
    return "\n".join(out) + "\n"


def plot_fit(path, result, title):
    """Measured against fitted steps: per row, and fitted versus measured."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    measured = np.array(result.measured_m) * 1e9
    fitted = np.array(result.fitted_m) * 1e9
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10.0, 4.2))
    index = np.arange(len(measured))
    ax1.plot(index, measured, "o", label="measured")
    ax1.plot(index, fitted, "x", ms=8, label="fitted device")
    ax1.set_xticks(index, [r.describe() for r in result.rows], rotation=70, fontsize=6,
                   ha="right")
    ax1.set_ylabel("mean step (nm)")
    ax1.axhline(0.0, color="0.6", lw=0.8)
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    lim = [min(measured.min(), fitted.min()), max(measured.max(), fitted.max())]
    ax2.plot(lim, lim, "-", color="0.6", lw=0.8)
    ax2.plot(measured, fitted, "o")
    ax2.set_xlabel("measured step (nm)")
    ax2.set_ylabel("fitted step (nm)")
    ax2.set_title(f"rms relative residual {result.rms_relative_residual * 100:.2f} %",
                  fontsize=9)
    ax2.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def read_fitted_values(path, names):
    """Values of ``names`` in a device file (to check a written fit)."""
    raw = read_yaml(path)
    return {n: current_value(raw, lookup(n)) for n in names}


#: Table column of each drive change a row can carry (the inverse of :data:`COLUMNS`).
_COLUMN_OF = {name: column for column, (name, _) in COLUMNS.items() if name}


def synthetic_rows(config_path, hidden, conditions, cycles=3, executor=None, noise=0.0,
                   seed=0) -> list:
    """A table "measured" on the simulator itself with ``hidden`` parameter values.

    ``conditions``: dicts of row drive changes (``amplitude``, ``direction``, ...).
    ``noise``: relative rms of the Gaussian error put on each step (its
    ``step_sigma_m``), drawn from ``seed``. For testing what a table can identify.
    """
    rows = [Row(dict(c), 0.0, None, i + 2) for i, c in enumerate(conditions)]
    steps = predict(config_path, rows, cycles, executor, hidden)
    rng = np.random.default_rng(seed)
    for row, step in zip(rows, steps):
        row.step_m = float(step * (1.0 + noise * rng.standard_normal()))
        row.sigma_m = float(noise * abs(step)) if noise > 0 else None
    return rows


def write_step_table(path, rows):
    """Write rows as a measured-step CSV (the format :func:`read_table` reads)."""
    names = [n for n in _COLUMN_OF if any(n in r.changes for r in rows)]
    sigma = any(r.sigma_m is not None for r in rows)
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow([_COLUMN_OF[n] for n in names] + ["step_m"]
                        + (["step_sigma_m"] if sigma else []))
        for r in rows:
            cells = [r.changes[n] if n in r.changes else "" for n in names]
            cells = [repr(c) if isinstance(c, float) else c for c in cells]
            writer.writerow(cells + [repr(r.step_m)] + ([repr(r.sigma_m)] if sigma else []))


__all__ = ["COLUMNS", "Row", "TableError", "read_table", "StepModel", "FitResult", "fit",
           "predict", "write_fitted", "plot_fit", "resolve_bounds", "read_fitted_values",
           "synthetic_rows", "write_step_table"]
