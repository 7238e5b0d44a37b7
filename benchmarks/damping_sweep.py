"""The exponential drive's step beyond the stroke: the friction through the slip, and the
step against the stack's damping ratio and the drop time (docs/paper_figures.md, part 2).

On config/paper.yaml (lumped plant, LuGre friction): the second period of a run from rest,
its drop resolved with the trace; then the step, the motion during the rise (stick) and
after it (slip) for damping ratios 0.005 .. 0.2 and drop times 1 .. 32 us.

    PYTHONPATH=$PWD python benchmarks/damping_sweep.py [--plot docs/damping_sweep.png]
        [--slip-plot docs/slip_friction.png] [--output docs/damping_sweep.txt]
"""

import argparse
import dataclasses
import os
import sys
import time

import numpy as np

from inertial_slider_ros.physics.config import load_config
from inertial_slider_ros.physics.run import simulate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ZETAS = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
DROPS = (1e-6, 2e-6, 4e-6, 8e-6, 16e-6, 32e-6)
G = 9.81


def with_damping(cfg, zeta):
    """The config with the actuator's damping ratio replaced."""
    return dataclasses.replace(cfg, actuator={**cfg.actuator, "damping_ratio": float(zeta)})


def with_max_step(cfg, h):
    """The config with the integrator's longest step bounded (a finer trace)."""
    return dataclasses.replace(cfg, simulation={**cfg.simulation, "max_step": float(h)})


def period_split(cfg, cycles=3, trace_dt=5e-8):
    """Step, stick-phase and slip-phase motion (m) of the last period, and the trace."""
    res = simulate(cfg, cycles, trace_dt=trace_dt)
    wf = cfg.waveform
    t, xs = res.trace[:, 0], res.trace[:, 1]
    start = (cycles - 1) * wf.period
    x0 = res.period_end_positions_m[-2]
    x_rise = np.interp(start + wf.rise_time, t, xs)
    step = res.steps_m[-1]
    return {"step_m": step, "stick_m": x_rise - x0, "slip_m": step - (x_rise - x0)}, res


def slip_analysis(cfg, window=250e-6):
    """Friction force, relative and slider velocity through the second period's drop."""
    fine = with_max_step(cfg, 2e-8)
    split, res = period_split(fine, cycles=2, trace_dt=2e-8)
    wf = cfg.waveform
    t0 = wf.period + wf.rise_time                       # the drop starts
    tr = res.trace
    sel = (tr[:, 0] >= t0 - 5e-6) & (tr[:, 0] <= t0 + window)
    t, xs, xa, f, v = tr[sel, 0] - t0, tr[sel, 1], tr[sel, 2], tr[sel, 4], tr[sel, 5]
    vs = np.gradient(xs, t)
    va = vs - v
    n = cfg.slider["mass"] * G
    f_c = cfg.friction.mu_kinetic * n
    after = t >= wf.drop_time
    # the slider sticks again when the relative velocity stays inside the stick band
    moving = np.abs(v) > 10 * cfg.friction.stick_velocity
    last = t[moving][-1] if moving.any() else 0.0
    dt = np.diff(t)
    span = after[1:] & (t[1:] <= last)
    mean_f = float(np.sum(f[1:][span] * dt[span]) / np.sum(dt[span])) if span.any() else 0.0
    i_drop = np.searchsorted(t, wf.drop_time)
    ring = after & (t <= wf.drop_time + 20e-6)
    # the slider's velocity, averaged over one ringing period (3 us), after the drop
    vs_mean = running_mean(t, vs, 3e-6)
    peak = int(np.argmax(np.where(after, vs_mean, -np.inf)))
    below = np.flatnonzero(after & (np.arange(t.size) > peak)
                           & (vs_mean < 0.05 * vs_mean[peak]))
    coast_end = t[below[0]] if below.size else t[-1]
    out = {"split": split, "kinetic_friction_N": f_c, "mean_friction_in_slip_N": mean_f,
           "slider_velocity_end_of_drop_m_s": float(vs_mean[i_drop]),
           "ringing_velocity_amplitude_m_s": float(np.max(np.abs(va[ring]))),
           "slip_ends_after_s": float(last), "coast_distance_m": float(
               xs[t <= last][-1] - np.interp(wf.drop_time, t, xs)),
           "slider_peak_velocity_m_s": float(vs_mean[peak]),
           "slider_coasts_until_s": float(coast_end),
           "coulomb_stop_time_s": float(vs_mean[peak] / (f_c / cfg.slider["mass"]))}
    return out, (t, xs, xa, f, v, vs_mean, va)


def running_mean(t, y, width):
    """Mean of y over a sliding window of ``width`` (s) on an irregular time grid."""
    c = np.concatenate(([0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))))
    lo = np.interp(t - width / 2, t, c)
    hi = np.interp(t + width / 2, t, c)
    span = np.interp(t + width / 2, t, t) - np.interp(t - width / 2, t, t)
    return np.where(span > 0, (hi - lo) / np.maximum(span, 1e-30), y)


def sweep(cfg, progress=True):
    """Step, stick and slip motion over the damping ratios, and over the drop times."""
    rows = []
    for shape in ("exponential", "linear"):
        for z in ZETAS:
            split, _ = period_split(with_damping(cfg.with_shape(shape), z))
            rows.append({"shape": shape, "zeta": z, "drop_s": cfg.waveform.drop_time,
                         **split})
            if progress:
                print(f"[damping] {shape} zeta {z}: step {split['step_m'] * 1e9:.2f} nm",
                      file=sys.stderr, flush=True)
    drops = []
    for z in (0.005, 0.02, 0.2):
        for td in DROPS:
            split, _ = period_split(with_damping(cfg.with_waveform(drop_time=td), z))
            drops.append({"zeta": z, "drop_s": td, **split})
            if progress:
                print(f"[damping] zeta {z}, drop {td * 1e6:g} us: step "
                      f"{split['step_m'] * 1e9:.2f} nm", file=sys.stderr, flush=True)
    return rows, drops


def format_text(cfg, slip, rows, drops):
    """The figures as text (nm, us)."""
    wf = cfg.waveform
    stroke = cfg.actuator["stroke_per_volt"] * wf.end_of_rise
    s = slip["split"]
    lines = ["Exponential drive on config/paper.yaml (lumped plant, zeta "
             f"{cfg.actuator['damping_ratio']}), second period from rest",
             f"stroke at the end of the rise ({wf.end_of_rise:.1f} V): {stroke * 1e9:.2f} nm",
             f"step {s['step_m'] * 1e9:.2f} nm = rise (stuck) {s['stick_m'] * 1e9:.2f} nm "
             f"+ after the drop's start {s['slip_m'] * 1e9:+.2f} nm",
             f"slider velocity (mean over a ringing period) at the drop's end: "
             f"{slip['slider_velocity_end_of_drop_m_s']:.3e} m/s, largest after it "
             f"{slip['slider_peak_velocity_m_s']:.3e} m/s, below 5 % of that after "
             f"{slip['slider_coasts_until_s'] * 1e6:.0f} us",
             f"contact (plate) velocity amplitude in the first 20 us of ringing: "
             f"{slip['ringing_velocity_amplitude_m_s']:.3e} m/s",
             f"kinetic friction mu_k N = {slip['kinetic_friction_N'] * 1e6:.1f} uN; its mean "
             f"over the slip: {slip['mean_friction_in_slip_N'] * 1e6:+.2f} uN",
             f"slip ends {slip['slip_ends_after_s'] * 1e6:.1f} us after the drop's start "
             f"(Coulomb friction alone would stop the slider in "
             f"{slip['coulomb_stop_time_s'] * 1e6:.1f} us); coasting after the drop: "
             f"{slip['coast_distance_m'] * 1e9:+.2f} nm",
             "",
             "damping ratio sweep (drop 4 us): step, rise (stuck), after the drop (nm)",
             f"{'zeta':>6s} {'Q':>6s} | {'exp step':>9s} {'rise':>8s} {'after':>8s} | "
             f"{'lin step':>9s} {'rise':>8s} {'after':>8s}"]
    exp = [r for r in rows if r["shape"] == "exponential"]
    lin = [r for r in rows if r["shape"] == "linear"]
    for a, b in zip(exp, lin):
        lines.append(f"{a['zeta']:6.3f} {1 / (2 * a['zeta']):6.1f} | "
                     f"{a['step_m'] * 1e9:9.2f} {a['stick_m'] * 1e9:8.2f} "
                     f"{a['slip_m'] * 1e9:+8.2f} | {b['step_m'] * 1e9:9.2f} "
                     f"{b['stick_m'] * 1e9:8.2f} {b['slip_m'] * 1e9:+8.2f}")
    lines += ["", "drop time sweep, exponential drive: step (nm)",
              f"{'drop (us)':>9s} "
              + " ".join(f"{'zeta ' + str(z):>11s}" for z in (0.005, 0.02, 0.2))]
    for td in DROPS:
        vals = [d["step_m"] for d in drops if d["drop_s"] == td]
        lines.append(f"{td * 1e6:9g} " + " ".join(f"{v * 1e9:11.2f}" for v in vals))
    return "\n".join(lines)


def plot_slip(path, cfg, slip, series):
    """Positions, velocities and the friction force through the drop and the ringing."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t, xs, xa, f, v, vs, va = series
    us = t * 1e6
    i0 = np.searchsorted(t, 0.0)
    fig, ax = plt.subplots(4, 1, figsize=(7.0, 9.0), sharex=True)
    ax[0].plot(us, (xa - xa[i0]) * 1e9, lw=0.8, label="contact x_a")
    ax[0].plot(us, (xs - xs[i0]) * 1e9, lw=1.5, label="slider x_s")
    ax[0].set_ylabel("motion since the drop's start (nm)", fontsize=8)
    ax[0].legend(loc="center right", fontsize=8)
    ax[1].plot(us, va * 1e3, lw=0.6)
    ax[1].set_ylabel("contact velocity (mm/s)", fontsize=8)
    ax[2].plot(us, vs * 1e6, lw=1.5, color="C1")
    ax[2].set_ylabel("slider velocity (um/s)\n(mean over 3 us)", fontsize=8)
    fc = slip["kinetic_friction_N"]
    ax[3].plot(us, np.clip(f, -4 * fc, 4 * fc) * 1e6, lw=0.4, color="C0",
               label="friction F on the contact (clipped at 4 mu_k N)")
    ax[3].plot(us, running_mean(t, f, 3e-6) * 1e6, lw=1.5, color="C3",
               label="mean over one ringing period (3 us)")
    for s in (-1, 1):
        ax[3].axhline(s * fc * 1e6, color="gray", ls=":", lw=0.8)
    ax[3].set_ylim(-4.2 * fc * 1e6, 4.2 * fc * 1e6)
    ax[3].set_ylabel("force (uN); dotted: +-mu_k N", fontsize=8)
    ax[3].set_xlabel("time after the drop's start (us)")
    ax[3].legend(loc="upper right", fontsize=7)
    fig.suptitle(f"exponential drive, zeta {cfg.actuator['damping_ratio']}: step "
                 f"{slip['split']['step_m'] * 1e9:.1f} nm, of which "
                 f"{slip['split']['slip_m'] * 1e9:+.1f} nm after the drop's start",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sweep(path, cfg, rows, drops):
    """Step against the damping ratio (both shapes) and against the drop time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    stroke = cfg.actuator["stroke_per_volt"] * cfg.waveform.end_of_rise * 1e9
    fig, ax = plt.subplots(1, 2, figsize=(10.0, 4.0))
    for shape, mark in (("exponential", "o-"), ("linear", "s-")):
        r = [x for x in rows if x["shape"] == shape]
        ax[0].semilogx([x["zeta"] for x in r], [x["step_m"] * 1e9 for x in r], mark,
                       label=f"{shape}: step")
    ax[0].axhline(stroke, color="gray", ls=":",
                  label="exponential stroke at the end of the rise (297.8 V)")
    ax[0].set_xlabel("damping ratio of the plate (-)")
    ax[0].set_ylabel("step per period (nm)")
    ax[0].legend(fontsize=8)
    for z in (0.005, 0.02, 0.2):
        d = [x for x in drops if x["zeta"] == z]
        ax[1].semilogx([x["drop_s"] * 1e6 for x in d], [x["step_m"] * 1e9 for x in d], "o-",
                       label=f"zeta {z}")
    ax[1].axhline(stroke, color="gray", ls=":")
    ax[1].set_xlabel("drop time (us)")
    ax[1].set_ylabel("exponential step (nm)")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    """Run the slip analysis and the sweeps; print (or write) the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default=os.path.join(ROOT, "config", "paper.yaml"))
    p.add_argument("--output", help="write the table here as well")
    p.add_argument("--plot", help="PNG: step against damping ratio and drop time")
    p.add_argument("--slip-plot", help="PNG: friction and velocities through the slip")
    args = p.parse_args(argv)
    cfg = load_config(args.config)
    t0 = time.perf_counter()
    slip, series = slip_analysis(cfg)
    rows, drops = sweep(cfg)
    text = format_text(cfg, slip, rows, drops)
    text += f"\n(wall time {time.perf_counter() - t0:.0f} s)"
    print(text)
    if args.output:
        with open(args.output, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    if args.slip_plot:
        plot_slip(args.slip_plot, cfg, slip, series)
    if args.plot:
        plot_sweep(args.plot, cfg, rows, drops)
    return 0


if __name__ == "__main__":
    sys.exit(main())
