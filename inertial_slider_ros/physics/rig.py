"""One axis as the nodes run it: the simulated amplifier and the plant, stepped together.

A :class:`Rig` advances the amplifier (:class:`~inertial_slider_ros.physics.drive.VoltageSource`:
the sample stream with its jitter buffer, held set-points) and the plant
(:class:`~inertial_slider_ros.physics.integrator.Simulator`) to given sample instants, and
returns the state at each instant as rows of :data:`RIG_COLUMNS`::

    rig = Rig(load_config("config/paper.yaml"))
    rig.source.push_chunk(samples, final=True)        # what the waveform topic delivers
    rows = rig.advance_to(rig.samples_done + np.arange(1, 5) * 250)   # 4 instants, 1 ms apart
    rows[:, R_XS]                                      # slider position at each (m)

Instants are sample indices counted from the last reset, so several rigs (the axes of a
stage) advanced to the same instants share one timeline. The ``slider_sim`` node, the
offline closed loop (:func:`~inertial_slider_ros.control.closed_loop.run_closed_loop`) and
the tests all step through this class, so a result seen over topics is the offline one.

Besides the sample stream and set-points, a rig plays a *drive command*
(:meth:`Rig.drive_command`, the ``piezo/drive_command`` topic): periods of a
:class:`~inertial_slider_ros.physics.waveforms.Waveform` handed to the kernel as the
waveform's own analytic pieces (:meth:`Waveform.pieces`, as the offline
:func:`~inertial_slider_ros.physics.run.simulate` does), cut only at the instants a state is
asked for, into blocks of a power of two of sample intervals so that the kernel's step
matrices stay few. Its times are whole sample intervals (rounded to the nearest, at least
one for the rise and the drop). A realistic amplifier (noise, current limit) acts on
samples: then the command's periods are sampled and pass it as a stream's would.
"""

import math

import numpy as np

from .drive import DEFAULT_SAMPLE_RATE, MERGE_BLOCK, Amplifier, VoltageSource, merge_collinear
from .integrator import O_F, O_V, O_VA, O_VS, O_XA, O_XS
from .run import make_simulator
from .sensor import Sensor
from .waveforms import SHAPES, Waveform

#: Columns of the rows :meth:`Rig.advance_to` returns (SI units): plant time since the
#: last reset (s), slider position and velocity, plate (contact) position and velocity,
#: friction force on the plate (N; the slider feels -F), plate voltage (V), and the
#: slider position the device's sensor measures (m; x_s itself for the ideal sensor).
RIG_COLUMNS = ("t", "x_s", "v_s", "x_a", "v_a", "F", "V", "x_m")
R_T, R_XS, R_VS, R_XA, R_VA, R_F, R_V, R_XM = (RIG_COLUMNS.index(n) for n in RIG_COLUMNS)
_FROM_OUT = [O_XS, O_VS, O_XA, O_VA, O_F, O_V]     # kernel columns of x_s .. V, in order

#: Longest block of stream samples merged into one piece when they are collinear.
MAX_MERGE_BLOCK = 64


def merge_block(bounds, limit=MAX_MERGE_BLOCK):
    """Largest block (<= ``limit`` samples) that divides every positive bound.

    Merged pieces then never straddle an instant at which a state is wanted.
    """
    positive = np.asarray(bounds, dtype=np.int64)
    positive = positive[positive > 0]
    if positive.size == 0:
        return 1
    g = int(np.gcd.reduce(positive))
    return max(d for d in range(1, min(limit, g) + 1) if g % d == 0)


#: Longest block of a drive command's pieces (sample intervals; a power of two): the
#: kernel's step matrices are built for 1, 2, 4, .. MAX_COMMAND_BLOCK sample intervals.
MAX_COMMAND_BLOCK = 4096
#: Drive command fields (and their order in a saved state).
COMMAND_FIELDS = ("shape", "amplitude", "rise_time", "drop_time", "delay_time")


def shifted_pieces(rows, offsets):
    """The piece rows re-expanded about local times ``offsets`` (s): V(offset + s).

    Exact for the analytic form c0 + c1 s + c2 s^2 + c3 s^3 + ce exp(mu s); the durations
    are left to the caller.
    """
    rows = np.array(rows, dtype=float, copy=True)
    s0 = np.asarray(offsets, dtype=float)
    c0, c1, c2, c3, ce, mu = (rows[:, k].copy() for k in range(1, 7))
    rows[:, 1] = c0 + s0 * (c1 + s0 * (c2 + s0 * c3))
    rows[:, 2] = c1 + s0 * (2.0 * c2 + 3.0 * s0 * c3)
    rows[:, 3] = c2 + 3.0 * s0 * c3
    nz = ce != 0.0
    rows[nz, 5] = ce[nz] * np.exp(mu[nz] * s0[nz])
    return rows


def piece_voltage(row, s):
    """Voltage of one piece row at local time ``s`` (a number or an array of them)."""
    value = row[1] + s * (row[2] + s * (row[3] + s * row[4]))
    return value + (row[5] * np.exp(row[6] * s) if row[5] != 0.0 else 0.0)


def piece_end_voltage(row, s=None):
    """Voltage of one piece row at local time ``s`` (default: its end), as a float."""
    return float(piece_voltage(row, row[0] if s is None else s))


def power_blocks(count, limit=MAX_COMMAND_BLOCK):
    """``count`` sample intervals as blocks of powers of two (largest first, <= limit)."""
    out = []
    while count > 0:
        b = min(1 << (count.bit_length() - 1), limit)
        out.append(b)
        count -= b
    return out


class DriveProgram:
    """Periods of one waveform on the sample grid: what a drive command plays.

    ``periods`` counted periods (None: continuous until replaced), optionally after a
    ``prologue`` ramp (from the voltage the plate holds down to the waveform's 0 V start).
    :meth:`take` hands out runs of its analytic segments; a run never crosses a segment.
    """

    def __init__(self, waveform, periods, sample_rate, prologue_from=0.0, slew_rate=1e8,
                 live=True):
        """Play ``periods`` periods of ``waveform`` (its times whole sample intervals).

        ``live`` False plays the periods at 0 V (a command of amplitude 0).
        """
        self.waveform, self.fs, self.live = waveform, float(sample_rate), bool(live)
        rows = waveform.pieces(1) * (1.0 if live else 0.0)
        self.counts = [int(round(r[0] * self.fs)) for r in rows]
        self.rows = rows
        self.period_samples = sum(self.counts)
        self.periods_left = periods          # None: continuous
        self.segment, self.offset = 0, 0
        self.prologue = None
        if prologue_from != 0.0:
            n = max(1, int(math.ceil(abs(prologue_from) / slew_rate * self.fs)))
            dur = n / self.fs
            self.prologue = (n, np.array([dur, prologue_from, -prologue_from / dur, 0, 0, 0,
                                          0.0]))
            self.segment = -1
        if self.periods_left == 0:
            self.segment = None

    @property
    def done(self) -> bool:
        """True when every period has played."""
        return self.segment is None

    @property
    def at_period_start(self) -> bool:
        """True between periods (a replacing command may start here)."""
        return self.segment is None or (self.segment == 0 and self.offset == 0)

    def _segment(self, i):
        return self.prologue if i == -1 else (self.counts[i], self.rows[i])

    def take(self, n, stop_at_period_end=False):
        """Runs (row, offset samples, count) of up to ``n`` samples; stops when done.

        ``stop_at_period_end``: stop at the next period boundary (a command waits there).
        """
        runs = []
        while n > 0 and self.segment is not None:
            if stop_at_period_end and self.segment == 0 and self.offset == 0 and runs:
                break
            count, row = self._segment(self.segment)
            k = min(n, count - self.offset)
            runs.append((row, self.offset, k))
            self.offset += k
            n -= k
            if self.offset == count:
                self.offset = 0
                if self.segment == len(self.counts) - 1:
                    self.segment = 0
                    if self.periods_left is not None:
                        self.periods_left -= 1
                        if self.periods_left <= 0:
                            self.segment = None
                    if stop_at_period_end:
                        break
                else:
                    self.segment += 1
        return runs

    def export(self) -> dict:
        """Where the program is, as plain numbers (see :meth:`restore`)."""
        wf = self.waveform
        return {"shape": wf.shape, "amplitude": float(wf.amplitude if self.live else 0.0),
                "rise_time": wf.rise_time, "drop_time": wf.drop_time,
                "delay_time": wf.delay_time, "direction": wf.direction,
                "periods_left": -1 if self.periods_left is None else int(self.periods_left),
                "segment": -1 if self.segment is None else int(self.segment),
                "offset": int(self.offset)}


def runs_to_pieces(runs, fs, limit=MAX_COMMAND_BLOCK, regular=0):
    """Piece rows and their sample counts for runs of analytic segments.

    Each run is cut into blocks of ``regular`` samples (the interval between the
    instants asked for, so that most runs are one block), the rest into power blocks.
    """
    base, offsets, counts = [], [], []
    for row, offset, k in runs:
        pos = offset
        blocks = [regular] * (k // regular) + power_blocks(k % regular, limit) if regular \
            else power_blocks(k, limit)
        for b in blocks:
            base.append(row)
            offsets.append(pos)
            counts.append(b)
            pos += b
    if not base:
        return np.empty((0, 7)), np.empty(0, dtype=np.int64)
    counts = np.array(counts, dtype=np.int64)
    rows = shifted_pieces(np.array(base), np.array(offsets) / fs)
    rows[:, 0] = counts / fs
    return rows, counts


class Rig:
    """The amplifier and the plant of one axis, advanced to sample instants."""

    def __init__(self, config, sample_rate=DEFAULT_SAMPLE_RATE, max_voltage=None,
                 slew_rate=1e8, latency=20e-3, underrun="hold"):
        """Build the plant of ``config`` at rest and its amplifier.

        ``max_voltage`` (V) defaults to the config's plate rating; ``slew_rate`` (V/s)
        applies to set-points, ``latency`` (s) is the jitter buffer before a new stream
        burst plays, ``underrun`` what the amplifier outputs when the stream runs dry.
        """
        self.config = config
        self.sim = make_simulator(config)
        limit = config.max_voltage if max_voltage is None else float(max_voltage)
        self.source = VoltageSource(sample_rate, limit, slew_rate, latency, underrun,
                                    amplifier=Amplifier.from_config(config))
        self.sensor = Sensor.from_config(config)
        self.samples_done = 0
        self.program = None          # the drive command playing (a DriveProgram)
        self.pending = None          # (DriveProgram, start sample) of the next command
        self.late_commands = 0       # stamped commands that arrived after their instant
        # step matrices of one sample interval, and the compiled kernel loaded, before use
        one = [[1.0 / self.source.sample_rate, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
        self.sim.prepare(one)
        self.sim.advance(one)
        self.sim.reset()

    @property
    def sample_rate(self) -> float:
        """Samples per second of plant time (Hz)."""
        return self.source.sample_rate

    @property
    def time(self) -> float:
        """Plant time since the last reset (s)."""
        return self.samples_done / self.source.sample_rate

    def reset(self):
        """Plant at rest at zero, amplifier at 0 V with an empty buffer, time zero."""
        self.sim.reset()
        self.source.reset()
        self.sensor.reset()
        self.samples_done = 0
        self.program = self.pending = None

    def export_state(self) -> dict:
        """Plant state and plate voltage as plain numbers (see :meth:`import_state`).

        A drive command that plays is saved with it (``drive``) and resumes on import; one
        that waits for its start or for the running period's end (``pending_drive``, with
        ``start_in``: samples from now) waits again after the import.
        """
        state = {"plant": self.sim.export_state(), "voltage_V": float(self.source.output)}
        if self.program is not None:
            state["drive"] = self.program.export()
        if self.pending is not None:
            program, begin = self.pending
            state["pending_drive"] = {**program.export(),
                                      "start_in": int(max(0, begin - self.samples_done))}
        return state

    # -- drive commands ---------------------------------------------------------------------
    def prepare_commands(self, regular=0):
        """Build the step matrices a drive command uses, now rather than at its first tick.

        ``regular``: the interval (samples) between the instants that will be asked for;
        its block and the power blocks below it are built (the kernel builds any other on
        first use). Costs about 50 ms per block for the FEM plant, nothing to speak of
        for the lumped one.
        """
        fs = self.source.sample_rate
        top = max(1, min(int(regular) or MAX_COMMAND_BLOCK, MAX_COMMAND_BLOCK))
        counts = {1 << j for j in range(top.bit_length()) if (1 << j) <= top}
        if regular:
            counts.add(int(regular))
        self.sim.prepare([[n / fs, 0, 0, 0, 0, 0, 0.0] for n in sorted(counts)])

    def command_waveform(self, shape, amplitude, rise_time, drop_time, delay_time,
                         direction=1):
        """The Waveform a drive command plays (times on the sample grid); ValueError if bad.

        The error names the field and its allowed range.
        """
        if shape not in SHAPES:
            raise ValueError(f"shape {shape!r} is not one of {', '.join(SHAPES)}")
        values = {"amplitude": amplitude, "rise_time": rise_time, "drop_time": drop_time,
                  "delay_time": delay_time}
        for name, value in values.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"{name} {value!r} must be a finite number")
        fs = self.source.sample_rate
        dt = 1.0 / fs
        for name in ("rise_time", "drop_time"):
            if not 0.0 < values[name] <= 10.0:
                raise ValueError(f"{name} {values[name]!r} must be in (0, 10] s")
        if not 0.0 <= delay_time <= 10.0:
            raise ValueError(f"delay_time {delay_time!r} must be in [0, 10] s")
        if not 0.0 <= amplitude <= self.source.max_voltage:
            raise ValueError(f"amplitude {amplitude!r} must be in [0, "
                             f"{self.source.max_voltage:g}] V (the plate's rating)")
        n = [max(1, int(round(rise_time * fs))), max(1, int(round(drop_time * fs))),
             int(round(delay_time * fs))]
        wf = Waveform(shape=shape, amplitude=amplitude if amplitude > 0 else 1.0,
                      rise_time=n[0] * dt, drop_time=n[1] * dt, delay_time=n[2] * dt,
                      direction=direction)
        return wf, amplitude > 0

    def drive_command(self, shape, amplitude, rise_time, drop_time, delay_time, periods,
                      continuous=False, start=None):
        """Play a parametric drive (a DriveCommand); returns None, or why it was refused.

        ``periods``: how many, its sign the direction (``continuous``: without end, the
        sign's direction); 0 stops. ``start`` (sample index, None = at once) delays it.
        A command that arrives while another plays takes over at the end of the running
        period (the plate at 0 V, no jump); otherwise at ``start`` or at once, the plate
        first ramped at the slew rate from the voltage it holds to the waveform's 0 V.
        """
        if isinstance(periods, bool) or not isinstance(periods, (int, np.integer)):
            return "periods must be a whole number"
        direction = -1 if periods < 0 else 1
        try:
            wf, live = self.command_waveform(shape, amplitude, rise_time, drop_time,
                                             delay_time, direction)
        except ValueError as exc:
            return str(exc)
        count = 0 if periods == 0 else (None if continuous else abs(int(periods)))
        program = DriveProgram(wf, count, self.source.sample_rate, live=live)
        begin = self.samples_done if start is None else max(int(start), self.samples_done)
        if start is not None and int(start) < self.samples_done:
            self.late_commands += 1
        self.pending = (program, begin)
        if self.program is None:
            self._start_pending_if_due(self.samples_done)
        return None

    def cancel_command(self):
        """Drop the playing and the pending drive command (another input took over)."""
        self.program = self.pending = None

    @property
    def command_mode(self) -> str:
        """'command' while a drive command plays, 'pending' while one waits, else ''."""
        return "command" if self.program is not None else ("pending" if self.pending else "")

    def _start_pending_if_due(self, sample):
        if self.pending is None or self.pending[1] > sample:
            return
        program, _ = self.pending
        self.pending = None
        if program.done:                 # a stop: hold 0 V (the period ended there)
            self.program = None
            self._hold(self.source.output)
            return
        held = self.source.output
        self.source.set_setpoint(held)   # the stream stops; the plate holds until the ramp
        self.source.output = held
        if held != 0.0:
            program = DriveProgram(program.waveform, program.periods_left, program.fs,
                                   prologue_from=held, slew_rate=self.source.slew_rate,
                                   live=program.live)
        self.program = program

    def _hold(self, volts):
        """After a command: the amplifier holds ``volts`` as a set-point."""
        self.source.output = float(volts)
        self.source.set_setpoint(float(volts))
        self.source.output = float(volts)

    @property
    def playable_samples(self) -> float:
        """Samples that can play without an underrun (inf with a drive command)."""
        if self.program is not None:
            return math.inf
        playable = self.source.playable_samples
        if self.pending is not None and playable >= self.pending[1] - self.samples_done:
            return math.inf
        return playable

    def import_state(self, saved):
        """Resume a saved state: the plant where it was, the plate voltage held.

        Plant time starts again at zero. ValueError if the state does not fit this rig.
        """
        volts = float(saved["voltage_V"])
        if not (math.isfinite(volts) and abs(volts) <= self.source.max_voltage):
            raise ValueError(f"voltage_V {volts!r} is not a finite voltage within "
                             f"+-{self.source.max_voltage:g} V")
        drive = saved.get("drive")
        program = self._restored_program(drive, volts) if drive is not None else None
        waiting = saved.get("pending_drive")
        pending = self._restored_pending(waiting) if waiting is not None else None
        self.reset()
        self.sim.import_state(saved["plant"])
        self.source.output = self.source.setpoint = volts
        self.sensor.last = float(self.sim.snapshot()["x_s"])
        self.program = program
        self.pending = pending

    def _saved_program(self, drive, key, fields):
        """A fresh DriveProgram of a saved command entry ``key`` and its integer ``fields``.

        ValueError naming ``key`` if the entry does not fit this rig.
        """
        try:
            wf, live = self.command_waveform(*(drive[k] for k in COMMAND_FIELDS),
                                             direction=int(drive["direction"]))
            left = int(drive["periods_left"])
            values = [int(drive[k]) for k in fields]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{key}: {exc}") from None
        return DriveProgram(wf, None if left < 0 else left, self.source.sample_rate,
                            live=live), values

    def _restored_pending(self, drive):
        """(program, start sample) of a saved ``pending_drive``; ValueError if it does not fit.

        The command starts afresh when due (with its ramp from the voltage held then).
        """
        program, (start_in,) = self._saved_program(drive, "pending_drive", ("start_in",))
        if start_in < 0:
            raise ValueError(f"pending_drive: start_in {start_in} must be >= 0")
        return program, start_in

    def _restored_program(self, drive, volts):
        """The DriveProgram of a saved ``drive`` entry; ValueError if it does not fit."""
        program, (segment, offset) = self._saved_program(drive, "drive", ("segment", "offset"))
        if segment == -1 or not 0 <= segment < len(program.counts) \
                or not 0 <= offset < program.counts[segment]:
            # saved during the ramp into the command (or out of range): ramp again
            return DriveProgram(program.waveform, program.periods_left, program.fs,
                                prologue_from=volts, slew_rate=self.source.slew_rate,
                                live=program.live)
        program.segment, program.offset = segment, offset
        return program

    def state_row(self) -> np.ndarray:
        """The present state as one row of :data:`RIG_COLUMNS`."""
        snap = self.sim.snapshot()
        measured = snap["x_s"] if self.sensor.is_ideal else self.sensor.last
        return np.array([self.time, snap["x_s"], snap["v_s"], snap["x_a"], snap["v_a"],
                         snap["F"], self.source.output, measured])

    def advance_to(self, instants) -> np.ndarray:
        """Advance to each sample index in ``instants``; one row of the state at each.

        ``instants`` ascend and are not before :attr:`samples_done` (an instant equal to
        it gives the present state). One integration call covers them all: the stream's
        collinear samples merge into blocks that never straddle an instant.
        """
        instants = np.atleast_1d(np.asarray(instants, dtype=np.int64))
        rows = np.empty((instants.size, len(RIG_COLUMNS)))
        if instants.size == 0:
            return rows
        bounds = instants - self.samples_done
        if bounds[0] < 0 or np.any(np.diff(bounds) < 0):
            raise ValueError("instants must ascend from the present sample "
                             f"({self.samples_done})")
        rows[:, R_T] = instants / self.source.sample_rate
        now = bounds <= 0
        if now.any():
            rows[now, 1:] = self.state_row()[1:]
        total = int(bounds[-1])
        if total > 0 and (self.program is not None or self.pending is not None):
            self._advance_commanded(bounds, now, rows)
        elif total > 0:
            fs = self.source.sample_rate
            pieces = self.source.pieces(total, block=merge_block(bounds))
            out, _ = self.sim.advance(pieces)
            ends = np.rint(np.cumsum(pieces[:, 0]) * fs).astype(np.int64)
            picks = np.minimum(np.searchsorted(ends, bounds[~now]), out.shape[0] - 1)
            rows[~now, 1:R_XM] = out[picks][:, _FROM_OUT]
            self.samples_done += total
        rows[~now, R_XM] = self.sensor.measure(rows[~now, R_T], rows[~now, R_XS])
        return rows

    def _advance_commanded(self, bounds, now, rows):
        """advance_to with a drive command playing or waiting: the pieces interval by interval.

        Between two instants the command's analytic pieces (cut into power blocks), or
        the amplifier's (stream or set-point) until a waiting command starts.
        """
        fs = self.source.sample_rate
        parts = []                        # runs (row, offset, count) and (pieces, counts)
        pos = 0
        steps = np.diff(bounds[bounds > 0])
        regular = int(steps[0]) if steps.size and 0 < steps[0] <= MAX_COMMAND_BLOCK else 0
        for cut in np.unique(bounds[bounds > 0]):
            cut = int(cut)
            while pos < cut:
                here = self.samples_done + pos
                if self.program is not None and self.pending is not None \
                        and self.program.at_period_start and self.pending[1] <= here:
                    self.program = None          # the next command takes over here
                if self.program is None:
                    self._start_pending_if_due(here)
                if self.program is not None:
                    runs = self.program.take(cut - pos,
                                             stop_at_period_end=self.pending is not None)
                    taken = sum(k for _, _, k in runs)
                    if runs and self.source.amplifier is not None:
                        parts.append(self._amplified(runs))
                    elif runs:
                        row, offset, k = runs[-1]
                        self.source.output = piece_end_voltage(row, (offset + k) / fs)
                        parts.extend(runs)
                    pos += taken
                    if self.program.done:
                        self.program = None
                        self._hold(self.source.output)
                else:
                    n = cut - pos
                    if self.pending is not None:
                        n = min(n, self.pending[1] - here)
                    p = self.source.pieces(n, block=merge_block([n]))
                    parts.append((p, np.rint(p[:, 0] * fs).astype(np.int64)))
                    pos += n
        pieces, counts = [], []
        runs = []
        for item in parts + [None]:       # consecutive runs become pieces in one call
            if item is not None and len(item) == 3:
                runs.append(item)
                continue
            if runs:
                p, c = runs_to_pieces(runs, fs, regular=regular)
                pieces.append(p)
                counts.append(c)
                runs = []
            if item is not None:
                pieces.append(item[0])
                counts.append(item[1])
        out, _ = self.sim.advance(np.concatenate(pieces))
        ends = np.cumsum(np.concatenate(counts))
        picks = np.searchsorted(ends, bounds[~now])
        rows[~now, 1:R_XM] = out[picks][:, _FROM_OUT]
        self.samples_done += pos

    def _amplified(self, runs):
        """(pieces, counts) of command runs through a realistic amplifier.

        Its current limit and noise act on samples (as on a stream): the runs' analytic
        segments are sampled at the sample instants, passed through the
        :class:`~inertial_slider_ros.physics.drive.Amplifier` and merged back into linear
        pieces where they are collinear, the stream's own path. The ideal amplifier (the
        default) never comes here: its commands play as analytic pieces.
        """
        fs = self.source.sample_rate
        samples = np.concatenate([piece_voltage(row, (offset + np.arange(1, k + 1)) / fs)
                                  for row, offset, k in runs])
        out = self.source.amplifier.apply(samples, fs, self.source.output,
                                          self.source.max_voltage)
        pieces = merge_collinear(out, 1.0 / fs, self.source.output, 1e-6, MERGE_BLOCK)
        self.source.output = float(out[-1])
        return pieces, np.rint(pieces[:, 0] * fs).astype(np.int64)

    def advance_by(self, samples) -> np.ndarray:
        """Advance by ``samples`` sample intervals; the state row at the end."""
        return self.advance_to([self.samples_done + int(samples)])[0]

    def instants_at(self, times) -> np.ndarray:
        """Sample indices nearest to plant times (s since the last reset)."""
        return np.rint(np.asarray(times, dtype=float) * self.source.sample_rate).astype(
            np.int64)
