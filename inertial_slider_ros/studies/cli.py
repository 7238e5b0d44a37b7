"""The ``inertial-slider fit`` and ``inertial-slider sweep`` commands.

:func:`add_commands` registers both on the main CLI's subparsers; :func:`main` is a
stand-alone entry (``python -m inertial_slider_ros.studies.cli fit ...``) with the same
commands. Bad input exits with status 2 and one line naming the option, column or key.
"""

import argparse
import json
import math
import os
import sys

import numpy as np

from ..physics.config import ConfigError
from ..physics.friction import MODELS
from ..physics.waveforms import SHAPES
from .params import FITTABLE, PARAMETERS, lookup

#: The 1-D sweeps of the original ``sweep --param``: label, unit, scale, default range.
SWEEP_DEFAULTS = {
    "amplitude": ("waveform amplitude", "V", 1.0, (0.5, 300.0, 16, True)),
    "drop_time": ("drop time", "us", 1e6, (1e-6, 3e-3, 16, True)),
    "rise_time": ("rise time", "ms", 1e3, (0.5e-3, 50e-3, 12, True)),
    "slider_mass": ("slider mass", "g", 1e3, (1e-5, 5e-3, 12, True)),
}
SWEEPABLE = sorted(set(PARAMETERS) - {"direction"})


def _log(args):
    if getattr(args, "json", False) and not sys.stderr.isatty():
        return None
    return lambda text: print(text, file=sys.stderr, flush=True)


def _executor(args, lines=False):
    from .executor import make_executor
    executor = make_executor(getattr(args, "scheduler", None), getattr(args, "workers", None))
    executor.progress_lines = lines     # the fit logs a line per evaluation instead
    return executor


def _parse_bounds(text):
    out = {}
    if not text:
        return out
    for item in text.split(","):
        name, sep, rng = item.partition("=")
        lo, sep2, hi = rng.partition(":")
        if not sep or not sep2:
            raise ConfigError(f"--bounds: {item!r} must be NAME=LOWER:UPPER")
        try:
            out[lookup(name.strip(), for_fit=True).name] = (float(lo), float(hi))
        except ValueError:
            raise ConfigError(f"--bounds: {item!r}: LOWER and UPPER must be numbers") from None
    return out


def cmd_fit(args):
    """Fit the named parameters of a device file to a measured step table."""
    from .fit import fit, plot_fit, read_table, write_fitted
    names = [n.strip() for n in args.params.split(",") if n.strip()]
    names = [lookup(n, for_fit=True).name for n in names]
    rows = read_table(args.table)
    bounds = _parse_bounds(args.bounds)
    log = _log(args)
    with _executor(args) as executor:
        result = fit(args.config, rows, names, bounds=bounds, cycles=args.cycles,
                     executor=executor, log=log, precision=args.precision,
                     flat_limit=args.flat_limit)
    written = {n: result.fitted[n] for n in names if result.identified[n]}
    header = [f"Fitted by 'inertial-slider fit' to {os.path.basename(args.table)} "
              f"({len(rows)} rows), from {os.path.basename(args.config)}:"]
    for n in names:
        if result.identified[n]:
            header.append(f"  {n} = {result.fitted[n]:.6g} +- {result.uncertainty[n]:.2g}")
        else:
            header.append(f"  {n}: not identified by the table, kept at {result.start[n]:.6g}")
    header.append(f"  rms relative residual {result.rms_relative_residual * 100:.3g} %")
    write_fitted(args.config, args.output, written, header)
    if args.plot:
        plot_fit(args.plot, result, f"{os.path.basename(args.config)} fitted to "
                 f"{os.path.basename(args.table)}: {', '.join(names)}")
    if args.json:
        data = result.to_dict()
        data["output"] = args.output
        print(json.dumps(data))
        return 0
    print(f"{'parameter':>20s} {'start':>12s} {'fitted':>12s} {'+- 1 sigma':>11s}  note")
    for n in names:
        unc = result.uncertainty[n]
        note = "" if result.identified[n] else "not identified: kept at start"
        if result.at_bound.get(n):
            note = "at a bound"
        unc_text = f"{unc:11.3g}" if unc is not None else f"{'-':>11s}"
        print(f"{n:>20s} {result.start[n]:12.6g} {result.fitted[n]:12.6g} {unc_text}  {note}")
    for flat in result.flat_directions:
        parts = ", ".join(f"{c:+.2f} {n}" for n, c in flat["parameters"].items())
        print(f"flat direction ({parts}): held {flat['held']}")
    free = [n for n in names if result.identified[n]]
    if len(free) > 1:
        print("correlations: " + ", ".join(
            f"{free[i]}/{free[j]} {result.correlation[i][j]:+.2f}"
            for i in range(len(free)) for j in range(i + 1, len(free))))
    print(f"{'row':>5s} {'drive':>36s} {'measured (nm)':>14s} {'fitted (nm)':>12s} "
          f"{'residual':>9s}")
    for r, m, f, rel in zip(result.rows, result.measured_m, result.fitted_m,
                            result.relative_residuals):
        print(f"{r.line:5d} {r.describe():>36s} {m * 1e9:14.4f} {f * 1e9:12.4f} "
              f"{rel * 100:8.2f}%")
    print(f"rms relative residual {result.rms_relative_residual * 100:.3f} %, "
          f"{result.runs} runs in {result.wall_time_s:.1f} s on {result.executor}; "
          f"wrote {args.output}")
    return 0


def _one_axis(args):
    """Values of the 1-D ``--param`` sweep (the original command's rules)."""
    name = args.param
    param = lookup(name)
    label, unit, scale, (lo, hi, n, log) = SWEEP_DEFAULTS.get(
        name, (name, param.unit, 1.0, (None, None, 12, param.log)))
    if args.values:
        try:
            values = [float(v) for v in args.values.split(",")]
        except ValueError:
            raise ConfigError(f"--values: {args.values!r} must be comma-separated numbers") \
                from None
    else:
        lo = args.start if args.start is not None else lo
        hi = args.stop if args.stop is not None else hi
        n = args.points or n
        if lo is None or hi is None:
            raise ConfigError(f"--param {name}: give --values or --start and --stop")
        if not hi > lo or (log and not lo > 0):
            raise ConfigError(f"--start/--stop: need 0 < start < stop (got {lo}, {hi})")
        values = list(np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n))
    if any(not math.isfinite(v) or (v <= 0 and param.log) for v in values):
        raise ConfigError("--values: every value must be finite and > 0")
    for v in values:
        param.check(v, f"--values {name}")
    return {name: [float(v) for v in values]}, (label, unit, scale)


def cmd_sweep(args):
    """Step size over a grid of parameters (or one), cached, as a table and a plot."""
    from .sweep import ResultCache, default_cache_dir, parse_grid, plot_grid, sweep_grid
    from .sweep import write_table
    if bool(args.param) == bool(args.grid):
        raise ConfigError("sweep: give --param NAME (one parameter) or --grid NAME=VALUES,...")
    if args.grid:
        axes, labels = parse_grid(args.grid), None
    else:
        axes, labels = _one_axis(args)
    base = {"shape": args.shape} if args.shape else {}
    if args.shape and "shape" in axes:
        raise ConfigError("--shape: the grid already sweeps shape")
    cache = None if args.no_cache else ResultCache(args.cache or default_cache_dir())
    log = _log(args)
    n_points = int(np.prod([len(v) for v in axes.values()]))
    with _executor(args, lines=not args.json) as executor:
        if log and n_points > 1:
            log(f"sweep: {n_points} points on {executor.describe()}"
                + (f", cache {cache.folder}" if cache else ""))
        result = sweep_grid(args.config, axes, args.cycles, executor, cache, base,
                            label=None if args.json else f"sweep {', '.join(axes)}",
                            friction_model=args.friction)
    if log and cache:
        log(f"sweep: {result.cache_hits} points from the cache, {result.cache_misses} run")
    if args.output:
        write_table(args.output, result.rows())
    from .params import load_raw
    raw, _ = load_raw(args.config)
    shape = args.shape or ("swept" if "shape" in axes else raw["waveform"]["shape"])
    friction = args.friction or raw["friction"]["model"]
    steps = result.steps_m
    if labels is not None:
        name = args.param
        values = axes[name]
        if args.json:
            print(json.dumps({"param": name, "values": values, "steps_m": steps,
                              "shape": shape, "friction": friction,
                              "cache_hits": result.cache_hits}))
        else:
            label, unit, scale = labels
            head = f"{label} ({unit})" if unit else label
            print(f"{head:>22s} {'step (nm)':>12s}")
            for v, s in zip(values, steps):
                print(f"{v * scale:22.6g} {s * 1e9:12.4f}")
        if args.plot:
            _plot_one(args.plot, name, values, steps, labels, shape, friction)
        return 0
    if args.json:
        print(json.dumps({"axes": axes, "rows": result.rows(), "shape": shape,
                          "friction": friction, "cache_hits": result.cache_hits,
                          "output": args.output}))
    elif args.output and len(steps) > 100:
        print(f"{len(steps)} points written to {args.output}: mean step "
              f"{min(steps) * 1e9:.4f} .. {max(steps) * 1e9:.4f} nm "
              f"({result.cache_hits} from the cache)")
    else:
        names = list(axes)
        print(" ".join(f"{n:>14s}" for n in names) + f" {'step (nm)':>12s}")
        for point, s in zip(result.points, steps):
            cells = [f"{point[n]:>14.6g}" if not isinstance(point[n], str) else
                     f"{point[n]:>14s}" for n in names]
            print(" ".join(cells) + f" {s * 1e9:12.4f}")
    if args.plot:
        plot_grid(args.plot, result, f"{shape} drive, {friction} friction" if shape != "swept"
                  else f"{friction} friction")
    return 0


def _plot_one(path, name, values, steps, labels, shape, friction):
    """The original 1-D sweep plot (log x; symlog y for the amplitude)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    label, unit, scale = labels
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(np.array(values) * scale, np.array(steps) * 1e9, "o-")
    if all(v > 0 for v in values):
        ax.set_xscale("log")
    if name == "amplitude":
        # steps span four decades and turn slightly negative below the threshold
        ax.set_yscale("symlog", linthresh=0.1)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel(f"{label} ({unit})" if unit else label)
    ax.set_ylabel("step per period (nm)")
    ax.set_title(f"{shape} drive, {friction} friction", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _where(p, positive_int):
    p.add_argument("--workers", type=positive_int,
                   help="local worker processes (default: all CPUs), or Dask workers of a "
                        "local cluster")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a dask.distributed cluster: its address (tcp://host:8786) "
                        "or scheduler file (.json), or 'local' for one on this machine")


def _finite_positive(finite_float):
    def parse(text):
        value = finite_float(text)
        if value <= 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
        return value
    return parse


def add_commands(subparsers, finite_float, positive_int):
    """Register ``fit`` and ``sweep`` on an argparse subparsers object."""
    p = subparsers.add_parser(
        "fit", help="fit device parameters to a table of measured steps",
        description="Identify the named parameters of a device file from measured mean "
                    "steps (CSV with amplitude_V, direction, step_m and optional shape, "
                    "step_frequency_Hz, rise_time_s, drop_time_s, payload_kg, step_sigma_m) "
                    "and write a device file with the fitted values.")
    p.add_argument("config", help="device and drive YAML to start from")
    p.add_argument("table", help="measured steps, CSV with a header")
    p.add_argument("--params", default="mu_static,mu_kinetic",
                   help="comma-separated parameters to fit (default mu_static,mu_kinetic; "
                        f"known: {', '.join(FITTABLE)})")
    p.add_argument("--output", required=True, metavar="FITTED.yaml",
                   help="device file to write (the other values copied)")
    p.add_argument("--bounds", metavar="NAME=LO:HI,...", help="narrow the search range")
    p.add_argument("--cycles", type=positive_int, default=3,
                   help="drive periods per row (default 3; the mean skips the first)")
    p.add_argument("--precision", type=_finite_positive(finite_float), default=0.005,
                   help="relative step error assumed for identifiability when the fit is "
                        "better than that (default 0.005)")
    p.add_argument("--flat-limit", type=_finite_positive(finite_float), default=0.5,
                   help="a direction pinned no better than this (ln units) is flat "
                        "(default 0.5)")
    p.add_argument("--json", action="store_true",
                   help="print the fitted values, uncertainties and residuals as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="measured against fitted steps")
    _where(p, positive_int)
    p.set_defaults(func=cmd_fit)

    p = subparsers.add_parser(
        "sweep", help="step size over one parameter or a grid of several",
        description="Run the device over a grid of parameter values (device keys such as "
                    "mu_static, drive keys such as amplitude or step_frequency), cached, "
                    "and print or write the table; --plot draws step against the first axis.")
    p.add_argument("config", help="device and drive YAML (e.g. config/paper.yaml)")
    p.add_argument("--cycles", type=positive_int, default=4,
                   help="drive periods to run (default 4)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="write a PNG plot")
    p.add_argument("--friction", choices=MODELS, help="override the friction law")
    p.add_argument("--param", choices=SWEEPABLE, metavar="NAME",
                   help="sweep one parameter (amplitude, drop_time, rise_time, slider_mass, "
                        "or any of the grid names)")
    p.add_argument("--values", help="comma-separated values in SI units")
    p.add_argument("--start", type=finite_float, help="first value (SI), log-spaced range")
    p.add_argument("--stop", type=finite_float, help="last value (SI)")
    p.add_argument("--points", type=positive_int, help="number of values in the range")
    p.add_argument("--shape", choices=SHAPES, help="override the waveform shape")
    p.add_argument("--grid", metavar="NAME=VALUES,...",
                   help="several parameters: NAME=a,b,c or NAME=start:stop:points[:log], "
                        "e.g. amplitude=50:300:6,mu_static=0.4,0.5,0.6 (also shape=...)")
    p.add_argument("--output", metavar="TABLE.csv",
                   help="write the table (.csv, or .parquet with pyarrow)")
    p.add_argument("--cache", metavar="DIR",
                   help="cache folder (default ~/.cache/inertial_slider_ros)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    _where(p, positive_int)
    p.set_defaults(func=cmd_sweep)


def main(argv=None):
    """Stand-alone entry, ``python -m inertial_slider_ros.studies.cli fit|sweep ...``.

    The same as ``inertial-slider fit|sweep ...`` (the full command line registers these
    commands through :func:`add_commands`).
    """
    from ..cli.main import main as cli_main
    return cli_main(argv)


if __name__ == "__main__":
    sys.exit(main())
