"""Metrics of time responses against closed forms of a single damped mode."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamavc import Beam, LumpedBeam
from beamavc.metrics import (
    damping_from_decrement,
    decay_envelope,
    logarithmic_decrement,
    peak,
    peaks,
    response_summary,
    rms,
    settling_time,
)
from beamavc.simulation import mode_state, simulate


def _damped(zeta, f=16.0, T=2.0, fs=5000.0, a=-4e-3):
    t = np.arange(int(T * fs) + 1) / fs
    w = 2 * math.pi * f
    wd = w * math.sqrt(1 - zeta ** 2)
    return t, a * np.exp(-zeta * w * t) * np.cos(wd * t), w, wd


@settings(max_examples=30, deadline=None)
@given(zeta=st.floats(1e-3, 0.1))
def test_log_decrement_of_a_damped_cosine(zeta):
    """delta = 2 pi zeta / sqrt(1 - zeta^2) exactly for e^{-zeta w t} cos(w_d t)."""
    t, y, _w, wd = _damped(zeta)
    ld = logarithmic_decrement(t, y)
    assert ld["log_decrement"] == pytest.approx(2 * math.pi * zeta / math.sqrt(1 - zeta ** 2),
                                                rel=1e-4)
    assert ld["damping_ratio"] == pytest.approx(zeta, rel=1e-4)
    assert ld["frequency_hz"] == pytest.approx(wd / (2 * math.pi), rel=1e-6)


def test_damping_from_decrement_inverts_the_definition():
    for z in (1e-4, 0.01, 0.3, 0.9):
        assert damping_from_decrement(2 * math.pi * z / math.sqrt(1 - z * z)) \
            == pytest.approx(z, rel=1e-12)


def test_settling_time_of_an_exponential_envelope():
    """|y| <= 5 % |y(0)| from t_s = ln(20) / (zeta w) on (up to a cycle)."""
    zeta = 0.02
    t, y, w, wd = _damped(zeta, T=3.0)
    ts = settling_time(t, y)
    exact = math.log(20.0) / (zeta * w)
    assert exact - 2 * math.pi / wd <= ts <= exact + 1e-3
    # not settled inside the record -> None; a zero record is settled at once
    assert settling_time(t[:100], y[:100]) is None
    assert settling_time(t, np.r_[1.0, np.zeros(t.size - 1)]) == t[1]
    # the threshold is relative to the reference
    assert settling_time(t, y, 0.05, reference=2 * y[0]) < ts


def test_envelopes_follow_the_exponential():
    zeta = 0.01
    t, y, w, _ = _damped(zeta, T=2.0)
    exact = 4e-3 * np.exp(-zeta * w * t)
    mid = slice(500, -500)
    np.testing.assert_allclose(decay_envelope(t, y)[mid], exact[mid], rtol=5e-2)
    np.testing.assert_allclose(decay_envelope(t, y, "peaks")[mid], exact[mid], rtol=2e-2)


def test_peak_and_rms_and_refined_peaks():
    t = np.linspace(0, 1, 10001)
    y = 3.0 * np.sin(2 * math.pi * 5 * t)
    assert peak(y) == pytest.approx(3.0, rel=1e-6)
    assert rms(y) == pytest.approx(3.0 / math.sqrt(2), rel=1e-3)
    tp, yp = peaks(t, y)
    np.testing.assert_allclose(tp, 0.05 + 0.2 * np.arange(5), atol=1e-7)
    np.testing.assert_allclose(yp, 3.0, rtol=1e-7)


def test_summary_of_a_pure_mode_release_recovers_its_damping_ratio():
    """A release in mode 1 of the Rayleigh-damped beam decays with zeta_1 (eq. 16)."""
    m = LumpedBeam(Beam(), n_elements=5)
    r = simulate(m, 2.0, 5000.0, initial=mode_state(m, 1))
    s = response_summary(r)
    zeta1 = m.damping_ratios()[0]
    assert s["damping_ratio"] == pytest.approx(zeta1, rel=1e-4)
    assert s["initial_tip_displacement_m"] == pytest.approx(-1e-3)
    assert s["peak_force_N"] == 0.0 and s["stable"] and s["settling_time_s"] is None
    assert s["frequency_hz"] == pytest.approx(m.modes().frequencies_hz[0]
                                              * math.sqrt(1 - zeta1 ** 2), rel=1e-6)


def test_bad_inputs():
    with pytest.raises(ValueError, match="same length"):
        settling_time([0, 1], [1.0])
    with pytest.raises(ValueError, match="threshold"):
        settling_time([0, 1], [1.0, 0.0], threshold=0.0)
    with pytest.raises(ValueError, match="method"):
        decay_envelope([0, 1], [1.0, 0.0], method="fft")


def test_settling_needs_one_dominant_period_inside_the_band():
    """A record cut while an undamped / growing oscillation passes zero has not settled."""
    fs = 1000.0
    t = np.arange(1002) / fs                        # 5 Hz, cut 1 ms after a zero crossing
    y = np.sin(2 * math.pi * 5 * t)
    assert np.all(np.abs(y[-3:]) < 0.05)            # the last samples are in the 5 % band
    assert settling_time(t, y, reference=1.0, hold=0.0) is not None   # the naive rule
    assert settling_time(t, y, reference=1.0) is None
    grow = np.exp(t) * y
    assert settling_time(t, grow, reference=1.0) is None
    # a genuine decay settles where |y| last leaves the band (envelope e^{-3t} = 5 %)
    t3 = np.arange(3001) / fs
    dec = np.exp(-3 * t3) * np.cos(2 * math.pi * 5 * t3)
    ts = settling_time(t3, dec)
    assert ts is not None and math.log(20) / 3 - 0.1 < ts <= math.log(20) / 3 + 1e-3
    # a signal that never changes sign needs no oscillation period
    mono = np.exp(-5 * t3)
    assert settling_time(t3, mono) == pytest.approx(math.log(20) / 5, abs=1 / fs)
    # an explicit hold longer than the settled stretch refuses
    assert settling_time(t3, dec, hold=2.5) is None
    with pytest.raises(ValueError, match="hold"):
        settling_time(t3, dec, hold=-1.0)


def test_response_summary_of_an_unstable_loop_reports_no_settling_time():
    """T_D = 8.2 > ~8.1 (just unstable): the early decay dips into the band, still None."""
    m = LumpedBeam()
    r = simulate(m, 3.0, 2000.0, controller=8.2)
    assert not r.stable and r.growth_rate_per_s > 0
    assert settling_time(r.time_s, r.tip_displacement, hold=0.0) is not None
    s = response_summary(r)
    assert s["settling_time_s"] is None and s["stable"] is False
