"""Real-time factor of the core, and its ratio to scipy's solve_ivp on the same equations.

    .venv/bin/python benchmarks/realtime.py [--config config/paper.yaml] [--cycles 40]

Both run in this process on one core. Ours: simulate() (start-up and compile excluded);
the baseline: the Reference solver (Radau rtol 1e-9 for LuGre, DOP853 rtol 1e-10 with
event location for the ideal-stick laws) on the same plant, friction and drive.
"""

import argparse
import json
import os
import sys
import time
from dataclasses import replace

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from inertial_slider_ros.physics.config import load_config  # noqa: E402
from inertial_slider_ros.physics.friction import MODELS  # noqa: E402
from inertial_slider_ros.physics.reference import Reference  # noqa: E402
from inertial_slider_ros.physics.run import simulate  # noqa: E402


def measure(config, cycles, ref_cycles):
    """(our RTF, baseline RTF, our mean step, baseline last step)."""
    ours = simulate(config, cycles)
    wf = config.waveform
    ref = Reference(config.build_plant(), config.friction,
                    rtol=1e-9 if config.friction.model == "lugre" else 1e-10)
    start = time.perf_counter()
    xs = ref.run(wf.pieces(ref_cycles))
    ref_wall = time.perf_counter() - start
    per = wf.pieces_per_period
    ends = xs[per - 1::per]
    ref_step = ends[-1] - (ends[-2] if len(ends) > 1 else 0.0)
    return (ours.real_time_factor, wf.period * ref_cycles / ref_wall, ours.mean_step_m,
            ref_step)


def main():
    """Print the table (or JSON) for the paper's config and, with --all, every law."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=os.path.join(HERE, "..", "config", "paper.yaml"))
    parser.add_argument("--cycles", type=int, default=40)
    parser.add_argument("--ref-cycles", type=int, default=2)
    parser.add_argument("--all", action="store_true", help="every friction law")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    base = load_config(args.config)
    # Karnopp's event-located baseline needs minutes per period (an event at every pass
    # through the 1e-6 m/s band); it is left out of the ratio table
    models = [m for m in MODELS if m != "karnopp"] if args.all else (base.friction.model,)
    rows = []
    for model in models:
        cfg = replace(base, friction=replace(base.friction, model=model))
        ours, ref, step, ref_step = measure(cfg, args.cycles, args.ref_cycles)
        rows.append({"friction": model, "rtf": ours, "baseline_rtf": ref,
                     "speedup": ours / ref, "step_m": step, "baseline_step_m": ref_step})
    if args.json:
        print(json.dumps(rows))
        return
    print(f"{args.config}: {base.waveform.shape} drive, {args.cycles} periods (ours), "
          f"{args.ref_cycles} (solve_ivp)")
    print(f"{'friction':12s} {'RTF ours':>10s} {'RTF solve_ivp':>14s} {'ratio':>9s} "
          f"{'step ours (nm)':>15s} {'step ref (nm)':>14s}")
    for r in rows:
        print(f"{r['friction']:12s} {r['rtf']:10.1f} {r['baseline_rtf']:14.4f} "
              f"{r['speedup']:9.0f} {r['step_m'] * 1e9:15.4f} {r['baseline_step_m'] * 1e9:14.4f}")


if __name__ == "__main__":
    main()
