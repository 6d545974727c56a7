"""beamavc.control.analysis.rootlocus: adaptive root locus with pole tracking."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import beam_model, sorted_poles

from beamavc.control import (
    FeedbackLoop,
    root_locus,
)
from beamavc.lti.plant import plant

control = pytest.importorskip("control")


def test_root_locus_s_poles_use_the_shared_map():
    from beamavc.lti.stability import z_to_s

    rl = root_locus(beam_model(), sample_time=1e-3, delay_samples=2, n_points=8, max_points=40)
    np.testing.assert_array_equal(rl.s_poles, z_to_s(rl.poles, 1e-3))
    assert np.isneginf(rl.s_poles[0].real).sum() == 2     # two delay poles at gain 0


def test_root_locus_contains_crossing_and_tracks_poles():
    m = beam_model(5)
    rl = root_locus(m)
    crit = rl.critical.gain
    i = int(np.argmin(np.abs(rl.gains - crit)))
    assert rl.gains[i] == pytest.approx(crit, rel=1e-12)
    assert np.max(rl.poles[i].real) == pytest.approx(0.0, abs=1e-6)
    # tracked branches are continuous and match a direct eigenvalue solve
    j = np.argmax(rl.poles[-1].real)
    assert np.all(np.abs(np.diff(rl.poles[:, j])) < 0.2 * np.abs(rl.poles[:-1, j]))
    direct = FeedbackLoop(m, rl.gains[-1]).poles()
    np.testing.assert_allclose(sorted_poles(rl.poles[-1]), sorted_poles(direct), rtol=1e-10)


def test_root_locus_vs_python_control_root_locus_map_small():
    m = beam_model(3)
    gains = np.array([0.5, 2.0, 10.0])
    rl = root_locus(m, gains=gains)
    P = plant(m, 1, 3, "velocity").to_control()
    for g in gains:
        i = int(np.argmin(np.abs(rl.gains - g)))
        ref = control.feedback(P, g).poles()
        np.testing.assert_allclose(sorted_poles(rl.poles[i]), sorted_poles(ref), rtol=1e-8)


def _nearest_steps(poles):
    """Per gain step and branch: whether the branch's next pole is the pole of the next
    gain nearest its last one (nearest-neighbour continuity)."""
    d = np.abs(poles[:-1, :, None] - poles[1:, None, :])
    return np.argmin(d, axis=2) == np.arange(poles.shape[1])[None, :]


@pytest.mark.parametrize("n", [5, 10])
def test_stacked_root_locus_equals_the_continuation_path(monkeypatch, n):
    """Small loop: every gain at once (stacked eigenvalues + Newton, branches matched
    from gain to gain) = the continuation on the secular equation (branches by
    construction, STACKED_STATES = 0): same refined grid, same poles in the same
    columns; every branch step goes to the nearest pole of the next gain."""
    import beamavc.control.secular as secular

    m = beam_model(n)
    stacked = root_locus(m)
    assert stacked.path == "secular"
    monkeypatch.setattr(secular, "STACKED_STATES", 0)
    cont = root_locus(m)
    assert cont.path == "secular"
    np.testing.assert_array_equal(stacked.gains, cont.gains)
    scale = np.abs(cont.poles) + 1.0
    assert np.max(np.abs(stacked.poles - cont.poles) / scale) < 1e-10
    assert _nearest_steps(stacked.poles).all()
    # and each gain's poles are the dense closed-loop eigenvalues (python-control)
    P = plant(m, 1, n, "velocity").to_control()
    for i in (1, stacked.gains.size // 2, -1):
        ref = control.feedback(P, float(stacked.gains[i])).poles()
        np.testing.assert_allclose(sorted_poles(stacked.poles[i]), sorted_poles(ref),
                                   rtol=1e-8)
