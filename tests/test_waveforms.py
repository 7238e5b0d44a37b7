"""Drive waveforms: the analytic pieces against the paper's eq. 7 written out directly."""

import numpy as np
import pytest

from inertial_slider_ros.physics.drive import merge_collinear
from inertial_slider_ros.physics.waveforms import (SHAPES, PeriodStream, Waveform,
                                                   period_samples, vendor_waveform)


def piece_value(row, s):
    return row[1] + row[2] * s + row[3] * s ** 2 + row[4] * s ** 3 + row[5] * np.exp(row[6] * s)


@pytest.mark.parametrize("shape", SHAPES)
def test_pieces_reproduce_eq7(shape):
    """Each piece evaluated at its local time equals eq. 7 at the global time."""
    wf = Waveform(shape=shape)
    rows = wf.pieces(2)
    start = 0.0
    for row in rows:
        s = np.linspace(0.0, row[0], 50, endpoint=False)
        assert np.allclose(piece_value(row, s), wf.voltage(start + s), rtol=1e-12, atol=1e-9)
        start += row[0]


def test_eq7_values():
    """Spot values: V0 u^n for the polynomials, (V0/2^15)(e^{10.39 u} - 1) for the exponential."""
    u = 0.5
    t = u * 12e-3
    assert Waveform(shape="linear").voltage(t) == pytest.approx(150.0)
    assert Waveform(shape="quadratic").voltage(t) == pytest.approx(75.0)
    assert Waveform(shape="cubic").voltage(t) == pytest.approx(37.5)
    assert Waveform(shape="exponential").voltage(t) == pytest.approx(
        300.0 / 2 ** 15 * (np.exp(10.39 * u) - 1.0))
    wf = Waveform()
    assert wf.voltage(12e-3 + 2e-6) == pytest.approx(wf.end_of_rise / 2)   # mid-drop
    assert wf.voltage(13e-3) == 0.0                                         # delay


def test_direction_mirrors_voltage():
    """Reverse motion is the same waveform with the opposite sign."""
    t = np.linspace(0, 0.03, 1001)
    assert np.array_equal(Waveform(direction=-1).voltage(t), -Waveform().voltage(t))


@pytest.mark.parametrize("field,value", [("rise_time", 0.0), ("amplitude", np.nan),
                                         ("drop_time", -1.0), ("shape", "sine"),
                                         ("direction", 2), ("delay_time", np.inf)])
def test_bad_parameters_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        Waveform(**{field: value})


def test_stream_pieces_join_chunks():
    """A sampled stream becomes linear pieces that start where the last chunk ended (with
    nothing collinear to merge, merge_collinear is the piecewise-linear interpolant)."""
    rows = merge_collinear([1.0, 3.0, 2.0], 1e-6, 0.5, tolerance=1e-9, block=2)
    assert np.allclose(rows[:, 1], [0.5, 1.0, 3.0])
    assert np.allclose(rows[:, 1] + rows[:, 2] * rows[:, 0], [1.0, 3.0, 2.0])


def test_period_stream_is_the_sampled_waveform_in_any_chunks():
    """Chunks of any size concatenate to the sampled periods; counted periods stop."""
    wf = vendor_waveform(1000.0, 100.0, shape="linear")
    stream = PeriodStream(250e3)
    stream.add_periods(-2)
    parts = [stream.take(n, lambda d: vendor_waveform(1000.0, 100.0, "linear", direction=d),
                         continuous=False) for n in (7, 300, 193, 1000)]
    got = np.concatenate(parts)
    one = period_samples(wf, 250e3)
    assert np.array_equal(got, -np.tile(one, 2)) and stream.idle
    assert stream.take(10, lambda d: wf, continuous=False).size == 0
