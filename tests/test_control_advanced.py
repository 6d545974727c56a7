"""Eq. 21-22, sampled-data loops, root locus and actuator/sensor pairs."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamavc import Beam, LumpedBeam
from beamavc.control import (
    FeedbackLoop,
    LTIController,
    PDController,
    StructurallyStableController,
    VelocityFeedback,
    compare_pairs,
    critical_gain,
    critical_gain_vs_sample_time,
    internal_stability,
    root_locus,
    sampling_summary,
    structural_stability,
)
from beamavc.damping import NO_DAMPING
from beamavc.statespace import plant, transmission_zeros

control = pytest.importorskip("control")


def _model(n=5, **kw):
    return LumpedBeam(Beam(), n_elements=n, **kw)


def _sorted(p):
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((p.imag, p.real))]


# ------------------------------------------------------------------ eq. 21
def test_structural_test_undamped_even_law_is_structurally_unstable():
    """Eq. 21: undamped beam + s^k R(s) even in s (pure kp) -> no odd powers."""
    m = _model(5, damping=NO_DAMPING)
    loop = FeedbackLoop(m, PDController(500.0, 0.0), sensor_type="displacement")
    res = structural_stability(loop)
    assert res.controller_parity == "even" and res.structurally_unstable
    # independent check: the closed-loop poles stay on the imaginary axis
    p = loop.poles()
    assert np.max(np.abs(p.real)) < 1e-9 * np.max(np.abs(p))


def test_structural_test_velocity_feedback_has_odd_powers_but_is_not_sufficient():
    m = _model(5, damping=NO_DAMPING)
    res = structural_stability(FeedbackLoop(m, 3.0))
    assert res.controller_parity == "odd" and res.odd_powers_present
    assert not FeedbackLoop(m, 3.0).analysis().stable     # non-collocated: still unstable
    assert structural_stability(FeedbackLoop(_model(5), PDController(500.0, 0.0),
                                             sensor_type="displacement")).odd_powers_present


# ------------------------------------------------------------------ eq. 22
def test_eq22_controller_poles_are_the_undamped_plant_zeros():
    m = _model(5, damping=NO_DAMPING)
    ctrl = StructurallyStableController.design(m, 0.05)
    loop = FeedbackLoop(m, ctrl, 1, 5)
    cpoles = np.linalg.eigvals(loop.realisation().controller.A)
    zeros = transmission_zeros(plant(m, 1, 5, "displacement"))
    np.testing.assert_allclose(_sorted(cpoles), _sorted(zeros), rtol=1e-8)


def test_eq22_nominal_poles_follow_the_design_rule():
    """The non-cancelled closed-loop poles of the undamped design ~ zeta = 0.05 per mode."""
    m = _model(5, damping=NO_DAMPING)
    loop = FeedbackLoop(m, StructurallyStableController.design(m, 0.05), 1, 1)
    w = m.modes().omega
    target = np.concatenate([np.roots([1, 2 * 0.05 * x, x * x]) for x in w])
    p = loop.poles()
    for t in target:   # every target pole appears among the closed-loop poles (1st order)
        assert np.min(np.abs(p - t)) < 0.02 * abs(t)


@pytest.mark.parametrize("damped", [False, True])
def test_eq22_noncollocated_is_internally_unstable(damped):
    """The cancelled zeros of the non-minimum-phase plant are RHP: never report stable."""
    m = _model(5) if damped else _model(5, damping=NO_DAMPING)
    loop = FeedbackLoop(m, StructurallyStableController.design(m, 0.05), 1, 5)
    res = internal_stability(loop)
    assert not res.internally_stable
    assert "UNSTABLE" in res.message
    assert np.any(res.unstable_cancellations.real > 0)
    assert np.any(res.plant_zeros.real > 0)       # non-minimum phase
    assert not loop.analysis().stable
    assert critical_gain(loop).gain == 0.0        # unstable for every gain


def test_eq22_collocated_not_asymptotically_stable():
    m = _model(5, damping=NO_DAMPING)
    res = internal_stability(FeedbackLoop(m, StructurallyStableController.design(m, 0.05), 2, 2))
    assert not res.internally_stable
    assert res.unstable_cancellations.size > 0


def test_velocity_feedback_is_internally_stable_when_stable():
    res = internal_stability(FeedbackLoop(_model(5), 5.0))
    assert res.internally_stable and res.cancellations.size == 0


def test_eq22_rejects_improper_and_large_models():
    with pytest.raises(ValueError, match="td_coefficients"):
        FeedbackLoop(_model(3), StructurallyStableController((1.0,) * 4)).poles()
    with pytest.raises(ValueError, match="modes"):
        FeedbackLoop(_model(20), StructurallyStableController((1.0,))).poles()


# ------------------------------------------------------------------ sampled data
def _control_delay(d, Ts):
    A = np.eye(d, k=-1)
    B = np.zeros((d, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, d))
    C[0, -1] = 1.0
    return control.ss(A, B, C, 0.0, Ts)


@pytest.mark.parametrize("d", [0, 1, 3])
def test_sampled_poles_match_python_control(d):
    m = _model(5)
    Ts, td = 2e-4, 4.0
    loop = FeedbackLoop(m, td, sample_time=Ts, delay_samples=d)
    Pd = control.c2d(plant(m, 1, 5, "velocity").to_control(), Ts, "zoh")
    K = td * _control_delay(d, Ts) if d else td
    ref = control.feedback(Pd, K).poles()
    np.testing.assert_allclose(_sorted(loop.poles()), _sorted(ref), atol=1e-9)


def test_sampled_tustin_controller_matches_python_control():
    m = _model(5)
    Ts = 1e-4
    num, den = [30.0, 0.0], [1.0, 500.0]
    loop = FeedbackLoop(m, LTIController.from_tf(num, den), sample_time=Ts)
    Pd = control.c2d(plant(m, 1, 5, "velocity").to_control(), Ts, "zoh")
    Kd = control.c2d(control.tf(num, den), Ts, "tustin")
    ref = control.feedback(Pd, Kd).poles()
    np.testing.assert_allclose(_sorted(loop.poles()), _sorted(ref), atol=1e-9)


def test_discrete_closed_loop_has_delay_states():
    loop = FeedbackLoop(_model(5), 3.0, sample_time=1e-4, delay_samples=2)
    cl = loop.discrete_closed_loop()
    assert cl.dt == 1e-4 and cl.n_states == 10 + 2


def test_sampled_critical_gain_converges_to_continuous():
    m = _model(5)
    cont, sampled = critical_gain_vs_sample_time(m, [1e-3, 1e-4, 1e-5, 1e-6])
    err = [abs(r.gain - cont.gain) / cont.gain for r in sampled]
    assert all(a > b for a, b in itertools.pairwise(err))   # monotone convergence
    assert err[-1] < 1e-5
    assert all(r.method_agreement < 1e-6 for r in sampled)
    assert all(r.unstable_mode == 2 for r in sampled)


def test_sampled_critical_gain_matches_discrete_eigenvalues():
    m = _model(5)
    res = critical_gain(m, sample_time=5e-4, delay_samples=1)
    for f, stable in ((1 - 1e-6, True), (1 + 1e-6, False)):
        an = FeedbackLoop(m, res.gain * f, sample_time=5e-4, delay_samples=1).analysis()
        assert an.stable is stable


def test_sampling_period_changes_poles_and_frequency_range():
    """Section 3.1: the sampling period affects the number of poles and the frequency range."""
    m = _model(5)
    fast = sampling_summary(FeedbackLoop(m, 1.0, sample_time=1e-4))
    slow = sampling_summary(FeedbackLoop(m, 1.0, sample_time=1e-3, delay_samples=2))
    assert fast.modes_below_nyquist == 5 and slow.modes_below_nyquist == 3
    assert slow.n_poles == fast.n_poles + 2
    np.testing.assert_allclose(slow.aliased_hz[3:], 1000.0 - slow.mode_hz[3:])
    assert np.all(slow.aliased_hz <= slow.nyquist_hz)


# ------------------------------------------------------------------ root locus
def test_root_locus_contains_crossing_and_tracks_poles():
    m = _model(5)
    rl = root_locus(m)
    crit = rl.critical.gain
    i = int(np.argmin(np.abs(rl.gains - crit)))
    assert rl.gains[i] == pytest.approx(crit, rel=1e-12)
    assert np.max(rl.poles[i].real) == pytest.approx(0.0, abs=1e-6)
    # tracked branches are continuous and match a direct eigenvalue solve
    j = np.argmax(rl.poles[-1].real)
    assert np.all(np.abs(np.diff(rl.poles[:, j])) < 0.2 * np.abs(rl.poles[:-1, j]))
    direct = FeedbackLoop(m, rl.gains[-1]).poles()
    np.testing.assert_allclose(_sorted(rl.poles[-1]), _sorted(direct), rtol=1e-10)


def test_root_locus_vs_python_control_root_locus_map_small():
    m = _model(3)
    gains = np.array([0.5, 2.0, 10.0])
    rl = root_locus(m, gains=gains)
    P = plant(m, 1, 3, "velocity").to_control()
    for g in gains:
        i = int(np.argmin(np.abs(rl.gains - g)))
        ref = control.feedback(P, g).poles()
        np.testing.assert_allclose(_sorted(rl.poles[i]), _sorted(ref), rtol=1e-8)


# ------------------------------------------------------------------ pairs
def test_compare_pairs_collocated_vs_noncollocated():
    m = _model(4)
    res = {(p.actuator, p.sensor): p for p in compare_pairs(m, n_gains=12)}
    for q in range(1, 5):
        assert res[(q, q)].critical_gain is None and res[(q, q)].collocated
    assert res[(1, 4)].critical_gain is not None and res[(1, 4)].critical_gain > 0
    # reciprocity: H_rq = H_qr, so (q, r) and (r, q) have the same margin
    assert res[(1, 4)].critical_gain == pytest.approx(res[(4, 1)].critical_gain, rel=1e-9)
    assert res[(4, 4)].best_damping[0] > res[(1, 4)].best_damping[0]
    u = {(p.actuator, p.sensor): p for p in compare_pairs(_model(4, damping=NO_DAMPING),
                                                          pairs=[(1, 4), (2, 2)], n_gains=8)}
    assert u[(1, 4)].critical_gain == 0.0 and u[(2, 2)].critical_gain is None


# ------------------------------------------------------------------ properties
@settings(max_examples=25, deadline=None)
@given(q=st.integers(1, 5), r=st.integers(1, 5),
       st_=st.sampled_from(["displacement", "velocity", "acceleration"]))
def test_critical_gain_is_a_stability_boundary(q, r, st_):
    m = _model(5)
    res = critical_gain(m, q, r, st_)
    if res.gain is None:
        for g in (0.1, 10.0, 1e3):
            assert FeedbackLoop(m, g, q, r, st_).analysis().stable
    else:
        assert res.method_agreement < 1e-6
        assert FeedbackLoop(m, res.gain * (1 - 1e-6), q, r, st_).analysis().stable
        assert not FeedbackLoop(m, res.gain * (1 + 1e-6), q, r, st_).analysis().stable


def test_velocity_feedback_independent_of_sensor_type():
    """Table 3: s^k R(s) = T_D s for every sensor, so the loop is the same."""
    m = _model(5)
    p = [_sorted(FeedbackLoop(m, VelocityFeedback(6.0), sensor_type=s).poles())
         for s in ("displacement", "velocity", "acceleration")]
    np.testing.assert_allclose(p[0], p[1])
    np.testing.assert_allclose(p[0], p[2])


# ------------------------------------------------------------------ more oracles
def test_accelerometer_lti_controller_with_feedthrough_matches_python_control():
    """Acceleration output has D = V_r V_q^T: the algebraic loop (1 + D_k D)^-1."""
    m = _model(4)
    num, den = [0.02, 0.0], [1.0, 80.0]          # leaky integrator of the acceleration
    loop = FeedbackLoop(m, LTIController.from_tf(num, den), 1, 4, "acceleration")
    P = plant(m, 1, 4, "acceleration").to_control()
    ref = control.feedback(P, control.tf(num, den)).poles()
    np.testing.assert_allclose(_sorted(loop.poles()), _sorted(ref), rtol=1e-8)
    static = FeedbackLoop(m, LTIController.from_tf([0.3], [1.0]), 1, 4, "acceleration")
    ref = control.feedback(P, 0.3).poles()
    np.testing.assert_allclose(_sorted(static.poles()), _sorted(ref), rtol=1e-8)


def test_zoh_controller_discretisation_matches_python_control():
    m = _model(4)
    Ts = 2e-4
    num, den = [25.0, 0.0], [1.0, 400.0]
    loop = FeedbackLoop(m, LTIController.from_tf(num, den), 1, 4, sample_time=Ts,
                        discretisation="zoh")
    Pd = control.c2d(plant(m, 1, 4, "velocity").to_control(), Ts, "zoh")
    Kd = control.c2d(control.ss(control.tf(num, den)), Ts, "zoh")
    ref = control.feedback(Pd, Kd).poles()
    np.testing.assert_allclose(_sorted(loop.poles()), _sorted(ref), atol=1e-9)


def test_fe_model_loop_matches_python_control():
    from beamavc.fem import FEBeam

    m = FEBeam(n_elements=4)
    loop = FeedbackLoop(m, 5.0, 1, 4)
    P = plant(m, 1, 4, "velocity").to_control()
    np.testing.assert_allclose(_sorted(loop.poles()), _sorted(control.feedback(P, 5.0).poles()),
                               rtol=1e-9)
    res = critical_gain(m, 1, 4)
    gm = control.stability_margins(P)[0]
    assert res.gain == pytest.approx(gm, rel=1e-8)


def test_undamped_noncollocated_unstable_modes_are_negative_modal_constants():
    """dlambda/dT_D = -c_n / 2 at T_D = 0 (c_n = v_{q,n} v_{r,n}, eq. 19): the modes with
    c_n < 0 go unstable first."""
    m = _model(5, damping=NO_DAMPING)
    v = m.modes().shapes
    c = v[m.dof(1)] * v[m.dof(5)]
    res = critical_gain(m, 1, 5)
    assert set(res.unstable_modes) == {n + 1 for n in np.flatnonzero(c < 0)}


@settings(max_examples=15, deadline=None)
@given(ts=st.floats(2e-5, 1e-3), d=st.integers(0, 3),
       sensor=st.integers(2, 5))
def test_sampled_critical_gain_is_a_stability_boundary(ts, d, sensor):
    m = _model(5)
    res = critical_gain(m, 1, sensor, sample_time=ts, delay_samples=d)
    if res.gain is None:
        assert FeedbackLoop(m, 10.0, 1, sensor, sample_time=ts, delay_samples=d).analysis().stable
        return
    assert res.method_agreement < 1e-6
    for f, stable in ((1 - 1e-6, True), (1 + 1e-6, False)):
        loop = FeedbackLoop(m, res.gain * f, 1, sensor, sample_time=ts, delay_samples=d)
        assert loop.analysis().stable is stable
