"""beamavc.control.loop: FeedbackLoop, its realisations, poles and options."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import beam_model, sorted_poles

from beamavc import LumpedBeam
from beamavc.control import (
    FeedbackLoop,
    LTIController,
    VelocityFeedback,
    critical_gain,
)
from beamavc.lti.plant import plant

control = pytest.importorskip("control")


def test_sampled_analysis_with_delay_pole():
    """FeedbackLoop(..., delay_samples=1) at gain 0: the open-loop modes and one z = 0 pole."""
    m = beam_model()
    an = FeedbackLoop(m, 0.0, sample_time=1e-3, delay_samples=1).analysis()
    w = m.modes().omega
    zeta = m.damping.ratios(w)
    # gain 0: closed loop = open loop (natural frequency and damping ratio per mode)
    np.testing.assert_allclose([r.closed_hz for r in an.modes], w / (2 * np.pi), rtol=1e-9)
    np.testing.assert_allclose([r.closed_damping for r in an.modes], zeta, rtol=1e-9)
    assert an.stable
    assert an.extra_poles.size == 1 and np.isneginf(an.extra_poles[0].real)
    # growth rate = ln(max |z|) / Ts: the slowest mode's -zeta_1 omega_1
    assert an.growth_rate == pytest.approx(-zeta[0] * w[0], rel=1e-9)


def test_loop_options_that_contradict_a_given_feedback_loop_raise():
    from beamavc.control import FeedbackLoop, critical_gain

    loop = FeedbackLoop(LumpedBeam(), VelocityFeedback(1.0))
    assert critical_gain(loop, actuator=1, sensor=5).gain == critical_gain(loop).gain
    for kw in ({"sample_time": 1e-3}, {"actuator": 2}, {"quantity": "displacement"},
               {"kp": 10.0}):
        with pytest.raises(ValueError, match="FeedbackLoop"):
            critical_gain(loop, **kw)


def test_accelerometer_lti_controller_with_feedthrough_matches_python_control():
    """Acceleration output has D = V_r V_q^T: the algebraic loop (1 + D_k D)^-1."""
    m = beam_model(4)
    num, den = [0.02, 0.0], [1.0, 80.0]          # leaky integrator of the acceleration
    loop = FeedbackLoop(m, LTIController.from_tf(num, den), 1, 4, "acceleration")
    P = plant(m, 1, 4, "acceleration").to_control()
    ref = control.feedback(P, control.tf(num, den)).poles()
    np.testing.assert_allclose(sorted_poles(loop.poles()), sorted_poles(ref), rtol=1e-8)
    static = FeedbackLoop(m, LTIController.from_tf([0.3], [1.0]), 1, 4, "acceleration")
    ref = control.feedback(P, 0.3).poles()
    np.testing.assert_allclose(sorted_poles(static.poles()), sorted_poles(ref), rtol=1e-8)


def test_fe_model_loop_matches_python_control():
    from beamavc.models.fe_beam import FEBeam

    m = FEBeam(n_elements=4)
    loop = FeedbackLoop(m, 5.0, 1, 4)
    P = plant(m, 1, 4, "velocity").to_control()
    np.testing.assert_allclose(sorted_poles(loop.poles()),
                               sorted_poles(control.feedback(P, 5.0).poles()),
                               rtol=1e-9)
    res = critical_gain(m, 1, 4)
    gm = control.stability_margins(P)[0]
    assert res.gain == pytest.approx(gm, rel=1e-8)


def test_with_gain_shares_the_plants_and_repeated_analysis_is_the_same():
    """The loop at another gain shares its plants (they do not depend on the gain), and
    analysing the same poles again (margin: the best gain, then the operating gain)
    gives the analysis of a fresh loop, its extra poles a copy of their own."""
    from beamavc.control import PDController
    from beamavc.control.analysis import modal_damping

    beam = LumpedBeam(n_elements=8)
    loop = FeedbackLoop(beam, PDController(100.0, 1.0), 1, 8)
    assert loop.kernel is not None and loop.plant is not None   # built before with_gain
    at = loop.with_gain(3.0)
    assert at.displacement_plant is loop.displacement_plant and at.plant is loop.plant
    first = at.analysis()
    again = modal_damping.analyse_poles(at, at.poles())
    fresh = FeedbackLoop(LumpedBeam(n_elements=8), PDController(100.0, 3.0), 1, 8).analysis()
    assert again.modes == first.modes == fresh.modes
    np.testing.assert_array_equal(again.extra_poles, fresh.extra_poles)
    assert again.extra_poles is not first.extra_poles
    fresh_poles = FeedbackLoop(LumpedBeam(n_elements=8), PDController(100.0, 3.0), 1,
                               8).poles()
    assert fresh_poles.size == 16
    np.testing.assert_array_equal(at.poles(), fresh_poles)
