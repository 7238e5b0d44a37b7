"""Fit speed and recovery: 20 measured rows, 4 parameters, on synthetic tables.

    .venv/bin/python benchmarks/fit_speed.py [--config config/paper.yaml] [--workers N]
        [--scheduler ADDRESS] [--cycles 3] [--json]

For each hidden parameter set, a 20-row table (5 amplitudes x 4 drop times, direction +1,
1 % Gaussian error with its step_sigma_m) is made by the simulator itself; the fit starts
from the device file's values and identifies mu_static, mu_kinetic, damping_ratio and
stribeck_velocity. Printed: the recovery table (hidden, fitted, 1-sigma, deviation in
sigma), the prediction error on rows left out of the fit (other amplitudes, the other
direction), the fit's wall time, and its runs per second against the same runs on one
single-threaded worker process (the baseline).
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np  # noqa: E402

from inertial_slider_ros.studies.executor import ProcessExecutor, make_executor  # noqa: E402
from inertial_slider_ros.studies.fit import Row, fit, predict, synthetic_rows  # noqa: E402

PARAMS = ["mu_static", "mu_kinetic", "damping_ratio", "stribeck_velocity"]
HIDDEN = [
    {"mu_static": 0.60, "mu_kinetic": 0.30, "damping_ratio": 0.030, "stribeck_velocity": 2e-3},
    {"mu_static": 0.45, "mu_kinetic": 0.40, "damping_ratio": 0.012, "stribeck_velocity": 6e-4},
]
FIT_ROWS = [{"amplitude": a, "direction": 1, "drop_time": d}
            for a in (100.0, 150.0, 200.0, 250.0, 300.0) for d in (4e-6, 30e-6, 60e-6, 100e-6)]
HELD_OUT = ([{"amplitude": a, "direction": 1, "drop_time": d}
             for a in (120.0, 280.0) for d in (4e-6, 60e-6)]
            + [{"amplitude": a, "direction": -1, "drop_time": d}
               for a in (150.0, 250.0) for d in (4e-6, 30e-6, 100e-6)])


def one(config, hidden, executor, cycles, seed):
    """Fit one hidden set; return its figures."""
    rows = synthetic_rows(config, hidden, FIT_ROWS, cycles, executor, noise=0.01, seed=seed)
    log = (lambda text: print(text, file=sys.stderr, flush=True))
    result = fit(config, rows, PARAMS, cycles=cycles, executor=executor, log=log)
    fitted = {n: result.fitted[n] for n in PARAMS if result.identified[n]}
    held = synthetic_rows(config, hidden, HELD_OUT, cycles, executor)   # exact, no noise
    truth = np.array([r.step_m for r in held])
    guess = predict(config, held, cycles, executor, fitted)
    error = (guess - truth) / np.abs(truth)
    return {
        "hidden": hidden,
        "fitted": result.fitted, "uncertainty": result.uncertainty,
        "identified": result.identified,
        "deviation_sigma": {n: ((result.fitted[n] - hidden[n]) / result.uncertainty[n]
                                if result.uncertainty[n] else None) for n in PARAMS},
        "flat_directions": result.flat_directions,
        "fit_rms_relative_residual": result.rms_relative_residual,
        "held_out_rms_error": float(np.sqrt(np.mean(error ** 2))),
        "held_out_max_error": float(np.max(np.abs(error))),
        "fit_wall_time_s": result.wall_time_s, "runs": result.runs,
        "runs_per_s": result.runs / result.wall_time_s,
    }


def main(argv=None):
    """Run the benchmark and print its table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=os.path.join(os.path.dirname(HERE), "config",
                                                         "paper.yaml"))
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--scheduler", default=None)
    parser.add_argument("--cycles", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    out = {"rows": len(FIT_ROWS), "params": PARAMS, "cycles": args.cycles, "sets": []}
    with make_executor(args.scheduler, args.workers) as executor:
        out["executor"] = executor.describe()
        executor.map(abs, list(range(2 * executor.workers)))     # workers up before timing
        for i, hidden in enumerate(HIDDEN):
            out["sets"].append(one(args.config, hidden, executor, args.cycles, seed=i + 1))
    # baseline: the fit's runs on one single-threaded worker process
    with ProcessExecutor(1) as one_worker:
        one_worker.map(abs, [0, 1])
        rows = [Row(dict(c), 0.0) for c in FIT_ROWS] * 4
        start = time.perf_counter()
        predict(args.config, rows, args.cycles, one_worker, HIDDEN[0])
        out["serial_runs_per_s"] = len(rows) / (time.perf_counter() - start)
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    print(f"{out['rows']} rows, {len(PARAMS)} parameters, {args.cycles} cycles a row, "
          f"on {out['executor']}")
    for k, s in enumerate(out["sets"]):
        print(f"hidden set {k + 1}:")
        print(f"  {'parameter':>18s} {'hidden':>11s} {'fitted':>11s} {'1 sigma':>10s} "
              f"{'dev/sigma':>9s}")
        for n in PARAMS:
            unc = s["uncertainty"][n]
            dev = s["deviation_sigma"][n]
            print(f"  {n:>18s} {s['hidden'][n]:11.5g} {s['fitted'][n]:11.5g} "
                  + (f"{unc:10.3g} {dev:+9.2f}" if unc else f"{'not identified':>20s}"))
        print(f"  fit rms residual {s['fit_rms_relative_residual'] * 100:.2f} %, held-out "
              f"rows: rms error {s['held_out_rms_error'] * 100:.3f} % (max "
              f"{s['held_out_max_error'] * 100:.3f} %)")
        print(f"  fit time {s['fit_wall_time_s']:.1f} s, {s['runs']} runs, "
              f"{s['runs_per_s']:.1f} runs/s ({s['runs_per_s'] / out['serial_runs_per_s']:.2f}"
              f" x the rate of one worker process,"
              f" {out['serial_runs_per_s']:.1f} runs/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
