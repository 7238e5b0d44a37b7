"""Grid sweeps of a device file: many parameters at once, cached, written as a table.

A grid is the product of value lists, one per parameter of the table in
:mod:`inertial_slider_ros.studies.params` (device keys such as ``mu_static`` and drive
keys such as ``amplitude``, ``step_frequency`` or ``shape``). Each point is one
:func:`~inertial_slider_ros.physics.run.simulate` run, sent through an
:class:`~inertial_slider_ros.studies.executor.Executor`. Results are cached on disk, keyed
on the fully resolved config (including the plant file's content for an FEM plant), the
number of cycles and the code version, so a repeated or extended sweep only runs the new
points. The cache lives in ``~/.cache/inertial_slider_ros`` (``$XDG_CACHE_HOME`` honoured)
or a folder given, never inside the installed package.
"""

import csv
import dataclasses
import glob
import hashlib
import itertools
import json
import os

import numpy as np

from .. import __version__
from ..physics.config import ConfigError, parse_config
from ..physics.run import RunResult, simulate
from .params import CHOICES, apply, load_raw, lookup

_CODE_VERSION = None


def code_version() -> str:
    """Package version and a hash of the physics sources: a code change empties the cache."""
    global _CODE_VERSION
    if _CODE_VERSION is None:
        digest = hashlib.sha256(__version__.encode())
        folder = os.path.join(os.path.dirname(os.path.dirname(__file__)), "physics")
        for name in sorted(glob.glob(os.path.join(folder, "*.py"))):
            with open(name, "rb") as handle:
                digest.update(os.path.basename(name).encode() + handle.read())
        _CODE_VERSION = f"{__version__}+{digest.hexdigest()[:12]}"
    return _CODE_VERSION


def config_key(config, cycles) -> str:
    """Hash of everything that decides a run's numbers (not the file's name or comments)."""
    content = {
        "slider": config.slider, "actuator": config.actuator,
        "friction": dataclasses.asdict(config.friction),
        "waveform": dataclasses.asdict(config.waveform),
        "simulation": config.simulation, "cycles": int(cycles), "code": code_version(),
    }
    for name, value in vars(config).items():     # keys later versions add (seed, sensor ...)
        if name not in content and name not in ("path", "description"):
            content[name] = repr(value)
    digest = hashlib.sha256(json.dumps(content, sort_keys=True, default=repr).encode())
    if config.actuator.get("model") == "fem":
        with open(os.path.join(config.base_dir, config.actuator["plant_file"]), "rb") as f:
            digest.update(f.read())
    return digest.hexdigest()


def default_cache_dir() -> str:
    """``$XDG_CACHE_HOME/inertial_slider_ros`` or ``~/.cache/inertial_slider_ros``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "inertial_slider_ros")


class ResultCache:
    """Run results on disk, one small JSON file per key (safe to share between runs)."""

    def __init__(self, folder):
        """Use (and create when writing) ``folder``/sweep."""
        self.folder = os.path.join(os.path.abspath(folder), "sweep")
        self.hits = self.misses = 0

    def _file(self, key):
        return os.path.join(self.folder, key[:2], key + ".json")

    def get(self, key):
        """The cached :class:`RunResult`, or None."""
        try:
            with open(self._file(key), encoding="utf-8") as handle:
                data = json.load(handle)
        except (OSError, ValueError):
            self.misses += 1
            return None
        self.hits += 1
        return RunResult(**data)

    def put(self, key, result):
        """Store a result (written to a temporary name, then renamed)."""
        path = self._file(key)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        data = {f.name: getattr(result, f.name) for f in dataclasses.fields(RunResult)
                if f.name != "trace"}
        tmp = f"{path}.{os.getpid()}.tmp"
        with open(tmp, "w", encoding="utf-8") as handle:
            json.dump(data, handle)
        os.replace(tmp, path)


def run_point(task):
    """One sweep point: ``(config, cycles)`` -> :class:`RunResult` without its trace."""
    config, cycles = task
    return simulate(config, cycles)


def run_configs(configs, cycles, executor, cache=None, label=None):
    """Results of many configs, in order: cached ones read, the rest run on the executor."""
    configs = list(configs)
    results = [None] * len(configs)
    todo = []
    keys = [config_key(c, cycles) for c in configs] if cache is not None else []
    for i, config in enumerate(configs):
        hit = cache.get(keys[i]) if cache is not None else None
        if hit is None:
            todo.append(i)
        else:
            results[i] = hit

    def store(k, result):            # as results arrive: an interrupted sweep keeps them
        results[todo[k]] = result
        if cache is not None:
            cache.put(keys[todo[k]], result)

    executor.map(run_point, [(configs[i], cycles) for i in todo], label=label,
                 on_result=store)
    return results


def parse_values(name, text):
    """Values of one grid axis: ``a,b,c`` or ``start:stop:points[:log]`` (SI units)."""
    if name in ("shape",):
        values = [v.strip() for v in text.split(",") if v.strip()]
        bad = [v for v in values if v not in CHOICES[name]]
        if bad or not values:
            raise ConfigError(f"--grid {name}: {text!r} must be from {', '.join(CHOICES[name])}")
        return values
    param = lookup(name)
    pieces = [v.strip() for v in text.split(",") if v.strip()]
    values = []
    for piece in pieces:
        if ":" in piece:
            parts = piece.split(":")
            log = parts[-1] in ("log", "lin")
            spacing = parts.pop() if log else "lin"
            try:
                start, stop, points = float(parts[0]), float(parts[1]), int(parts[2])
            except (ValueError, IndexError):
                raise ConfigError(f"--grid {name}: {piece!r} must be start:stop:points"
                                  "[:log]") from None
            if len(parts) != 3 or points < 1:
                raise ConfigError(f"--grid {name}: {piece!r} must be start:stop:points[:log] "
                                  "with points >= 1")
            if spacing == "log":
                if not (start > 0 and stop > 0):
                    raise ConfigError(f"--grid {name}: a log range needs start, stop > 0")
                values.extend(np.geomspace(start, stop, points).tolist())
            else:
                values.extend(np.linspace(start, stop, points).tolist())
        else:
            try:
                values.append(float(piece))
            except ValueError:
                raise ConfigError(f"--grid {name}: {piece!r} is not a number") from None
    if not values:
        raise ConfigError(f"--grid {name}: no values")
    for v in values:
        param.check(v, f"--grid {name}")
    if name == "direction":
        values = [int(v) for v in values]
    return values


def parse_grid(text):
    """``amplitude=50:300:6,mu_static=0.4,0.5,0.6`` -> {name: [values]} (in order)."""
    axes = {}
    current = None
    pieces = {}
    for token in text.split(","):
        token = token.strip()
        if not token:
            continue
        if "=" in token:
            current, first = (t.strip() for t in token.split("=", 1))
            if current != "shape":
                lookup(current)
            if current in pieces:
                raise ConfigError(f"--grid: {current} given twice")
            pieces[current] = [first]
        elif current is None:
            raise ConfigError(f"--grid: {token!r} must start with NAME=")
        else:
            pieces[current].append(token)
    if not pieces:
        raise ConfigError("--grid: give NAME=VALUES[,NAME=VALUES ...]")
    for name, parts in pieces.items():
        axes[name] = parse_values(name, ",".join(parts))
    return axes


@dataclasses.dataclass
class SweepResult:
    """A finished grid: the axes, one row per point, and where the numbers came from."""

    axes: dict
    points: list          # dicts name -> value, in grid order (last axis fastest)
    results: list         # RunResult per point
    cache_hits: int = 0
    cache_misses: int = 0

    @property
    def steps_m(self):
        """Mean step per point (m)."""
        return [r.mean_step_m for r in self.results]

    def rows(self):
        """Table rows: the grid values, then the outcome."""
        out = []
        for point, res in zip(self.points, self.results):
            row = dict(point)
            row.update(mean_step_m=res.mean_step_m, first_step_m=res.steps_m[0],
                       final_position_m=res.final_position_m, sim_time_s=res.sim_time_s)
            out.append(row)
        return out


def grid_points(axes):
    """The product of the axes as dicts, the last axis varying fastest."""
    names = list(axes)
    return [dict(zip(names, combo)) for combo in itertools.product(*axes.values())]


def sweep_grid(config_path, axes, cycles=4, executor=None, cache=None, base_changes=None,
               label=None, friction_model=None):
    """Run every point of ``axes`` on the device file at ``config_path``."""
    from .executor import SerialExecutor
    raw, path = load_raw(config_path)
    if friction_model:
        raw["friction"]["model"] = friction_model
    points = grid_points(axes)
    configs = []
    for point in points:
        changes = dict(base_changes or {})
        changes.update(point)
        configs.append(parse_config(apply(raw, path, changes), path))
    hits0 = (cache.hits, cache.misses) if cache else (0, 0)
    results = run_configs(configs, cycles, executor or SerialExecutor(), cache, label)
    hits = (cache.hits - hits0[0], cache.misses - hits0[1]) if cache else (0, 0)
    return SweepResult(axes, points, results, *hits)


def write_table(path, rows):
    """CSV (any name) or parquet (``.parquet``, needs pyarrow) of the rows."""
    if not rows:
        raise ConfigError("--output: nothing to write")
    columns = list(rows[0])
    if path.endswith(".parquet"):
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise ConfigError("--output: writing .parquet needs pyarrow (pip install pyarrow); "
                              "a .csv name needs nothing") from None
        pq.write_table(pa.table({c: [r[c] for r in rows] for c in columns}), path)
        return
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([repr(v) if isinstance(v, float) else v for v in row.values()])


def plot_grid(path, sweep, title):
    """Step against the first axis, one line per combination of the others."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(sweep.axes)
    if (len(names) == 2 and "shape" not in names
            and min(len(v) for v in sweep.axes.values()) > 8):
        return _plot_map(path, sweep, title, plt)
    first = names[0]
    others = names[1:]
    groups = {}
    for point, step in zip(sweep.points, sweep.steps_m):
        groups.setdefault(tuple(point[n] for n in others), []).append((point[first], step))
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    numeric = first != "shape"
    for i, (combo, pairs) in enumerate(groups.items()):
        label = ", ".join(f"{n}={_fmt(v)}" for n, v in zip(others, combo)) or None
        xs = [p[0] for p in pairs] if numeric else list(range(len(pairs)))
        ax.plot(xs, [p[1] * 1e9 for p in pairs], "o-", ms=3,
                label=label if i < 12 else None)
    if not numeric:
        ax.set_xticks(range(len(sweep.axes[first])), sweep.axes[first])
    elif all(v > 0 for v in sweep.axes[first]) and _spans_decades(sweep.axes[first]):
        ax.set_xscale("log")
    ax.axhline(0.0, color="0.6", lw=0.8)
    unit = "" if first == "shape" else lookup(first).unit
    ax.set_xlabel(f"{first} ({unit})" if unit else first)
    ax.set_ylabel("mean step per period (nm)")
    ax.set_title(title, fontsize=10)
    if others:
        ax.legend(fontsize=7, title=(f"first 12 of {len(groups)}" if len(groups) > 12 else None))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_map(path, sweep, title, plt):
    """Two dense numeric axes: the step as a colour map."""
    (xn, xs), (yn, ys) = sweep.axes.items()
    steps = np.array(sweep.steps_m).reshape(len(xs), len(ys)).T * 1e9
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    mesh = ax.pcolormesh(xs, ys, steps, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="mean step per period (nm)")
    for name, values, axis in ((xn, xs, "x"), (yn, ys, "y")):
        unit = lookup(name).unit
        getattr(ax, f"set_{axis}label")(f"{name} ({unit})" if unit else name)
        if all(v > 0 for v in values) and _spans_decades(values):
            getattr(ax, f"set_{axis}scale")("log")
    ax.set_title(f"{title}: {len(sweep.points)} points", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _spans_decades(values):
    return max(values) / min(values) > 30.0


def _fmt(value):
    return f"{value:.4g}" if isinstance(value, float) else str(value)


__all__ = ["code_version", "config_key", "default_cache_dir", "ResultCache", "run_point",
           "run_configs", "parse_values", "parse_grid", "grid_points", "sweep_grid",
           "SweepResult", "write_table", "plot_grid"]
