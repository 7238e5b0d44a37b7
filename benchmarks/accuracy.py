"""Step errors of the core against an independent tight-tolerance solution.

    .venv/bin/python benchmarks/accuracy.py [--cycles 2] [--json]

For each of the four shapes on config/paper.yaml (LuGre), for every friction law on the
paper's exponential drive, for a two-mode modal plant, for the FEM plant of
config/paper_fem.yaml (LuGre; ``--no-fem`` leaves its Radau run of some minutes out; the
ideal laws Coulomb and Stribeck on it always run, their reference takes seconds) and
for an axis inclined by 10 degrees (LuGre, the weight along the axis): the step of each
period from the core and from scipy solve_ivp (Radau rtol 1e-9 for LuGre; DOP853 rtol
1e-10 between located stick/slip events for the ideal laws), integrated piecewise over
rise, drop and delay; and the change of the step when the core's tolerance is halved
(convergence).
"""

import argparse
import json
import os
import sys
from dataclasses import replace

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from inertial_slider_ros.physics.config import load_config  # noqa: E402
from inertial_slider_ros.physics.friction import MODELS  # noqa: E402
from inertial_slider_ros.physics.integrator import O_XS, Simulator  # noqa: E402
from inertial_slider_ros.physics.plant import example_two_mode_plant  # noqa: E402
from inertial_slider_ros.physics.reference import Reference  # noqa: E402
from inertial_slider_ros.physics.waveforms import SHAPES  # noqa: E402


def steps(xs_ends):
    """Per-period steps from the positions at the periods' ends."""
    return np.diff(np.concatenate(([0.0], xs_ends)))


def compare(plant, friction, wf, cycles, tolerance=1.0):
    """Per-period steps (ours, reference, ours at half the tolerance)."""
    per = wf.pieces_per_period
    pieces = wf.pieces(cycles)
    ours = steps(Simulator(plant, friction, tolerance=tolerance).advance(pieces)[0]
                 [per - 1::per, O_XS])
    half = steps(Simulator(plant, friction, tolerance=tolerance / 2).advance(pieces)[0]
                 [per - 1::per, O_XS])
    rtol = 1e-9 if friction.model == "lugre" else 1e-10
    ref = steps(Reference(plant, friction, rtol=rtol).run(pieces)[per - 1::per])
    return ours, ref, half


def main():
    """Print the error table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--no-fem", action="store_true",
                        help="leave out the FEM plant (its Radau reference takes minutes)")
    parser.add_argument("--karnopp-reference", action="store_true",
                        help="also Karnopp against its event-located reference (its stick "
                        "band makes that reference take minutes per period)")
    args = parser.parse_args()
    cfg = load_config(os.path.join(HERE, "..", "config", "paper.yaml"))
    plant = cfg.build_plant()
    cases = [(f"lugre/{s}", plant, cfg.friction, cfg.waveform.__class__(
        **{**cfg.waveform.__dict__, "shape": s})) for s in SHAPES]
    for model in MODELS:
        if model in ("lugre",) or (model == "karnopp" and not args.karnopp_reference):
            continue
        cases.append((f"{model}/exponential", plant, replace(cfg.friction, model=model),
                      cfg.waveform))
    # a Stribeck-type law's reversals inside a step on other drives than the paper's
    stribeck = replace(cfg.friction, model="stribeck")
    cases.append(("stribeck/linear", plant, stribeck, replace(cfg.waveform, shape="linear")))
    cases.append(("stribeck/exponential, 100 V", plant, stribeck,
                  replace(cfg.waveform, amplitude=100.0)))
    cases.append(("lugre/exponential, 2-mode plant", example_two_mode_plant(), cfg.friction,
                  cfg.waveform))
    cases.append(("lugre/exponential, 10 deg incline", replace(plant, incline=10.0),
                  cfg.friction, cfg.waveform))
    if not args.no_fem:
        fem = load_config(os.path.join(HERE, "..", "config", "paper_fem.yaml"))
        cases.append(("lugre/exponential, FEM plant", fem.build_plant(), fem.friction,
                      fem.waveform))
    # the ideal laws on the FEM plant: its ringing makes the contact stick ~95 times a
    # period, each stick an event (the DOP853 reference takes seconds here)
    fem = load_config(os.path.join(HERE, "..", "config", "paper_fem.yaml"))
    for model in ("coulomb", "stribeck"):
        cases.append((f"{model}/exponential, FEM plant", fem.build_plant(),
                      replace(fem.friction, model=model), fem.waveform))
    rows = []
    for name, pl, fr, wf in cases:
        tol = 0.3 if name.endswith("2-mode plant") else 1.0
        ours, ref, half = compare(pl, fr, wf, args.cycles, tol)
        rows.append({"case": name, "steps_m": ours.tolist(), "reference_m": ref.tolist(),
                     "max_rel_error": float(np.max(np.abs(ours / ref - 1.0))),
                     "half_tolerance_change": float(np.max(np.abs(half / ours - 1.0)))})
        if not args.json:
            r = rows[-1]
            print(f"{name:34s} ours {' '.join(f'{s * 1e9:9.4f}' for s in ours)}  ref "
                  f"{' '.join(f'{s * 1e9:9.4f}' for s in ref)}  max err "
                  f"{r['max_rel_error'] * 100:.4f} %  tol/2 change "
                  f"{r['half_tolerance_change'] * 100:.4f} %", flush=True)
    if args.json:
        print(json.dumps(rows))


if __name__ == "__main__":
    main()
