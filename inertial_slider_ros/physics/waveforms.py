"""Drive waveforms of the paper's eq. 7 (MODEL.md section 2).

One period is rise (``rise_time``), drop (``drop_time``) and delay (``delay_time``).
With the phase ``u = tau / rise_time`` inside the rise:

- linear ``V0*u``, quadratic ``V0*u**2``, cubic ``V0*u**3``,
- exponential ``(V0 / 2**15) * (exp(10.39*u) - 1)``,

then a linear drop from the rise's end value to zero and zero during the delay.
A ``direction`` of -1 gives the same waveform with the opposite sign (reverse motion).

The integrator does not sample these curves: each period is handed over as three
*pieces*, each an exact analytic expression in the piece's local time ``s``::

    V(s) = c0 + c1*s + c2*s**2 + c3*s**3 + ce*exp(mu*s)

so that the rise is integrated without interpolation error. A sampled stream (the ROS
topic) is the same format with one linear piece per sample interval.
"""

from dataclasses import dataclass

import numpy as np

SHAPES = ("linear", "quadratic", "cubic", "exponential")

# Paper eq. 7: exponential rise (V0 / 2**15) * (exp(10.39 u) - 1).
EXP_RATE = 10.39
EXP_SCALE = 2.0 ** 15

#: Columns of a piece row: duration (s) and the coefficients of V(s).
PIECE_COLUMNS = ("duration", "c0", "c1", "c2", "c3", "ce", "mu")


@dataclass(frozen=True)
class Waveform:
    """One periodic stick-slip drive (SI units: volts, seconds)."""

    shape: str = "exponential"
    amplitude: float = 300.0
    rise_time: float = 12.0e-3
    drop_time: float = 4.0e-6
    delay_time: float = 3.0e-3
    direction: int = 1

    def __post_init__(self):
        """Refuse parameters outside their meaning, naming the field and its range."""
        if self.shape not in SHAPES:
            raise ValueError(f"waveform.shape: {self.shape!r} is not one of {', '.join(SHAPES)}")
        for name in ("amplitude", "rise_time", "drop_time"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f"waveform.{name}: {value!r} must be a finite number > 0")
        if not np.isfinite(self.delay_time) or self.delay_time < 0.0:
            raise ValueError(f"waveform.delay_time: {self.delay_time!r} must be finite and >= 0")
        if self.direction not in (1, -1):
            raise ValueError(f"waveform.direction: {self.direction!r} must be +1 or -1")

    @property
    def period(self) -> float:
        """Length of one period t_p = t_r + t_d + t_D (s)."""
        return self.rise_time + self.drop_time + self.delay_time

    @property
    def end_of_rise(self) -> float:
        """Voltage at the end of the rise (V, signed); the exponential ends just below V0."""
        if self.shape == "exponential":
            peak = self.amplitude / EXP_SCALE * np.expm1(EXP_RATE)
        else:
            peak = self.amplitude
        return self.direction * peak

    def rise_piece(self) -> np.ndarray:
        """The rise as one analytic piece row (see :data:`PIECE_COLUMNS`)."""
        v0, tr = self.direction * self.amplitude, self.rise_time
        row = np.zeros(7)
        row[0] = tr
        if self.shape == "linear":
            row[2] = v0 / tr
        elif self.shape == "quadratic":
            row[3] = v0 / tr ** 2
        elif self.shape == "cubic":
            row[4] = v0 / tr ** 3
        else:
            row[1] = -v0 / EXP_SCALE
            row[5] = v0 / EXP_SCALE
            row[6] = EXP_RATE / tr
        return row

    def pieces(self, cycles: int = 1) -> np.ndarray:
        """Rows (rise, drop, delay) for ``cycles`` periods, ready for the integrator."""
        one = [self.rise_piece()]
        v_end = self.end_of_rise
        one.append(np.array([self.drop_time, v_end, -v_end / self.drop_time, 0, 0, 0, 0]))
        if self.delay_time > 0.0:
            one.append(np.array([self.delay_time, 0, 0, 0, 0, 0, 0.0]))
        return np.tile(np.array(one), (int(cycles), 1))

    @property
    def pieces_per_period(self) -> int:
        """Number of piece rows per period (2 when there is no delay)."""
        return 3 if self.delay_time > 0.0 else 2

    def voltage(self, t) -> np.ndarray:
        """Drive voltage at times ``t`` (s), vectorised; t < 0 gives 0."""
        t = np.asarray(t, dtype=float)
        tau = np.mod(t, self.period)
        u = tau / self.rise_time
        v0 = self.direction * self.amplitude
        if self.shape == "linear":
            rise = v0 * u
        elif self.shape == "quadratic":
            rise = v0 * u ** 2
        elif self.shape == "cubic":
            rise = v0 * u ** 3
        else:
            rise = v0 / EXP_SCALE * np.expm1(EXP_RATE * np.minimum(u, 1.0))
        drop = self.end_of_rise * (1.0 - (tau - self.rise_time) / self.drop_time)
        v = np.where(tau < self.rise_time, rise,
                     np.where(tau < self.rise_time + self.drop_time, drop, 0.0))
        return np.where(t < 0.0, 0.0, v)


def piecewise_linear(samples, sample_period: float, start_value: float) -> np.ndarray:
    """Piece rows interpolating a sampled stream linearly.

    The first piece goes from ``start_value`` (the value held before the chunk) to
    ``samples[0]``, so consecutive chunks join without a gap.
    """
    samples = np.asarray(samples, dtype=float)
    previous = np.concatenate(([start_value], samples[:-1]))
    rows = np.zeros((samples.size, 7))
    rows[:, 0] = sample_period
    rows[:, 1] = previous
    rows[:, 2] = (samples - previous) / sample_period
    return rows
