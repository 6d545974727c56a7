"""Modal identification: LSCF/pLSCF + LSFD recover known modes from noisy synthetic FRFs,
and the identified modal model is a plant (critical gain, loop, simulation)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamavc import (
    FeedbackLoop,
    FrequencyResponse,
    LumpedBeam,
    critical_gain,
    frequency_response,
    simulate,
)
from beamavc.lti.frf import receptance_matrix
from beamavc.measured.correlation import mac
from beamavc.measured.identification import identify, lscf, lsfd, select_poles
from beamavc.measured.modal_model import ModalModel


def _measure(model, f_hz, references=(1,), noise=0.01, seed=1, quantity="acceleration"):
    """FRFs of ``model`` at every node for each reference, with complex relative noise."""
    rng = np.random.default_rng(seed)
    out = []
    for q in references:
        for r in range(1, model.n_nodes + 1):
            h = frequency_response(model, 2 * np.pi * f_hz, actuator=q, sensor=r,
                                   quantity=quantity).response
            h = h * (1 + noise * (rng.standard_normal(h.size) + 1j * rng.standard_normal(h.size)))
            out.append(FrequencyResponse.from_measurement(f_hz, h, quantity, reference_node=q,
                                                          response_node=r))
    return out


@pytest.fixture(scope="module")
def truth():
    return LumpedBeam(n_elements=6)


@pytest.fixture(scope="module")
def noisy(truth):
    # 0.25 Hz resolution up to 450 Hz: modes 1..3 in band (16, 103, 292 Hz), 1 % noise
    f = np.arange(1, 1801) * 0.25
    return identify(_measure(truth, f, noise=0.01), band=(1.0, 450.0))


def test_noisy_identification_recovers_modes(truth, noisy):
    md = truth.modes(3)
    m = noisy.model
    assert m.count == 3 and m.mass_normalised
    # tolerances for 1 % noise: frequency 0.05 %, damping 2 %, MAC > 0.999, scale 3 %
    np.testing.assert_allclose(m.frequencies_hz, md.frequencies_hz, rtol=5e-4)
    np.testing.assert_allclose(m.zeta, truth.damping_ratios(md), rtol=0.02)
    V = md.shapes[[truth.dof(n) for n in range(1, truth.n_nodes + 1)], :]
    assert np.all(np.diag(mac(m.shapes, V)) > 0.999)
    np.testing.assert_allclose(np.linalg.norm(m.shapes, axis=0), np.linalg.norm(V, axis=0),
                               rtol=0.03)
    assert np.all(noisy.fit_error < 0.1)


def test_noise_free_complete_identification_is_tight():
    # every mode in band (no residual approximation): exact up to the LSCF fit
    truth = LumpedBeam(n_elements=4)
    f = np.linspace(0.25, 1.4 * truth.modes().frequencies_hz[-1], 4000)
    res = identify(_measure(truth, f, noise=0.0))
    md = truth.modes()
    np.testing.assert_allclose(res.model.frequencies_hz, md.frequencies_hz, rtol=1e-7)
    np.testing.assert_allclose(res.model.zeta, truth.damping_ratios(md), rtol=1e-6)
    np.testing.assert_allclose(res.model.shapes, md.shapes, rtol=1e-5, atol=1e-7)
    assert np.all(res.fit_error < 1e-6)


def test_polyreference_two_references(truth):
    f = np.arange(1, 1801) * 0.25
    res = identify(_measure(truth, f, references=(1, 6), noise=0.005), band=(1.0, 450.0))
    md = truth.modes(3)
    assert res.chart.n_references == 2 and res.model.source["method"] == "pLSCF + LSFD"
    np.testing.assert_allclose(res.model.frequencies_hz, md.frequencies_hz, rtol=5e-4)
    np.testing.assert_allclose(res.model.zeta, truth.damping_ratios(md), rtol=0.02)
    # participation vectors of the stable poles ~ the shapes at the references (1, 6)
    V = md.shapes[[truth.dof(1), truth.dof(6)], :]
    for n in range(3):
        near = np.flatnonzero((np.abs(res.chart.frequencies_hz - md.frequencies_hz[n])
                               < 1e-3 * md.frequencies_hz[n])
                              & (np.array(res.chart.status) == "stable"))
        top = near[np.argmax(res.chart.orders[near])]
        assert mac(res.chart.participation[top][:, None], V[:, [n]])[0, 0] > 0.99
    # reciprocity of the fitted modal constants: A_{6,1} = A_{1,6}
    A = res.model.residues
    o1, o6 = res.outputs.index((1, 3)), res.outputs.index((6, 3))
    np.testing.assert_allclose(A[o6, 0], A[o1, 1], rtol=0.02)


def test_lsfd_exact_for_exact_poles(truth):
    f = np.linspace(1.0, 450.0, 900)
    H = receptance_matrix(truth, 2 * np.pi * f, 1, range(1, 7), "velocity")
    md = truth.modes()
    z = truth.damping_ratios(md)
    poles = md.omega * (-z + 1j * np.sqrt(1 - z ** 2))
    A, B, _, _, synth = lsfd(f, H, poles, "velocity")    # all modes: no residual needed
    V = md.shapes[[truth.dof(n) for n in range(1, 7)]]
    np.testing.assert_allclose(A[:, 0, :], V * V[0], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(B, 0.0, atol=1e-7)
    np.testing.assert_allclose(synth, H, rtol=1e-8, atol=1e-12 * np.abs(H).max())


def test_stabilisation_chart_marks_physical_poles_stable(noisy, truth):
    c = noisy.chart
    stable = np.array([s == "stable" for s in c.status])
    for fn in truth.modes(3).frequencies_hz:
        near = np.abs(c.frequencies_hz - fn) < 0.002 * fn
        assert (near & stable).sum() >= 10          # seen at many orders
    # the stable-marked poles elsewhere are few: noise poles wander
    far = np.all(np.abs(c.frequencies_hz[:, None] - truth.modes(3).frequencies_hz) >
                 0.01 * truth.modes(3).frequencies_hz, axis=1)
    assert (far & stable).sum() < 0.2 * stable.sum()


def test_select_poles_near_frequencies(noisy, truth):
    fn = truth.modes(2).frequencies_hz
    p = select_poles(noisy.chart, frequencies_hz=[1.02 * fn[1], 0.99 * fn[0]])
    np.testing.assert_allclose(np.abs(p) / (2 * np.pi), fn, rtol=5e-4)
    with pytest.raises(ValueError, match="no stable pole within"):
        select_poles(noisy.chart, frequencies_hz=[60.0])


def test_lscf_bad_input():
    with pytest.raises(ValueError, match="H must have shape"):
        lscf(np.arange(10.0), np.ones((9, 1, 1)))
    with pytest.raises(ValueError, match="band"):
        lscf(np.arange(1.0, 11.0), np.ones((10, 1, 1)), band=(5.0, 2.0))
    with pytest.raises(ValueError, match="max_order"):
        lscf(np.arange(1.0, 11.0), np.ones((10, 1, 1)), max_order=0)


def test_no_driving_point_gives_unscaled_shapes(truth):
    f = np.arange(1, 1801) * 0.25
    frs = [h for h in _measure(truth, f, noise=0.0) if h.sensor != 1]
    m = identify(frs, band=(1.0, 450.0)).model
    assert not m.mass_normalised
    np.testing.assert_allclose(np.abs(m.shapes).max(axis=0), 1.0)
    with pytest.raises(ValueError, match="not mass-normalised"):
        m.modes()


# ---------------------------------------------------------------- the plant
@pytest.fixture(scope="module")
def complete():
    """A beam whose every mode is in band, identified: the modal model is then complete."""
    truth = LumpedBeam(n_elements=4)
    f = np.linspace(0.25, 1.4 * truth.modes().frequencies_hz[-1], 4000)
    return truth, identify(_measure(truth, f, noise=0.002, seed=3)).model


def test_identified_model_critical_gain(complete):
    truth, m = complete
    assert m.count == 4
    c_true, c_id = critical_gain(truth, 1, 4), critical_gain(m, 1, 4)
    assert c_id.gain == pytest.approx(c_true.gain, rel=2e-3)
    assert c_id.crossover_hz == pytest.approx(c_true.crossover_hz, rel=1e-3)
    assert c_id.method_agreement < 1e-6


def test_identified_model_loop_and_simulation(complete):
    truth, m = complete
    a_id = FeedbackLoop(m, 3.0, 1, 4).analysis()
    a_true = FeedbackLoop(truth, 3.0, 1, 4).analysis()
    assert a_id.stable and a_true.stable
    np.testing.assert_allclose([r.closed_damping for r in a_id.modes],
                               [r.closed_damping for r in a_true.modes], rtol=0.02)
    r_id = simulate(m, 0.1, 5000, controller=FeedbackLoop(m, 3.0, 1, 4))
    r_true = simulate(truth, 0.1, 5000, controller=FeedbackLoop(truth, 3.0, 1, 4))
    scale = np.abs(r_true.tip_displacement).max()
    np.testing.assert_allclose(r_id.tip_displacement, r_true.tip_displacement,
                               atol=0.02 * scale)


def test_modal_model_plant_matches_modal_synthesis(complete):
    # the state-space plant of the modal model = its own modal constants (independent path)
    from beamavc.lti.plant import plant

    _, m = complete
    w = 2 * np.pi * np.linspace(5, 600, 50)
    G = plant(m, 1, 4, "displacement").frequency_response(w)[:, 0, 0]
    o = m.points.index((4, 3))
    np.testing.assert_allclose(G, m.receptance(w, o, 0, residuals=False), rtol=0.02)


def test_modal_model_validation():
    with pytest.raises(ValueError, match="ascending"):
        ModalModel([2.0, 1.0], [0.01, 0.01], np.eye(2))
    with pytest.raises(ValueError, match="agree"):
        ModalModel([1.0, 2.0], [0.01], np.eye(2))
    with pytest.raises(ValueError, match="finite"):
        ModalModel([1.0, 2.0], [0.01, np.nan], np.eye(2))
    m = ModalModel([10.0, 20.0], [0.01, 0.02], [[1.0, 0.5], [0.5, -1.0]])
    assert m.point(2, 3) == 2
    with pytest.raises(ValueError, match="not a measured point"):
        m.point(7)
    # M, K of the modal model reproduce the modal data: Phi^T M Phi = I, Phi^T K Phi = W^2
    V = m.modes().shapes
    np.testing.assert_allclose(V.T @ m.mass_matrix @ V, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(V.T @ m.stiffness_matrix @ V, np.diag([100.0, 400.0]),
                               atol=1e-9)


@settings(max_examples=15, deadline=None)
@given(st.floats(5.0, 40.0), st.floats(1.6, 4.0), st.floats(0.002, 0.05),
       st.floats(0.002, 0.05), st.floats(0.2, 5.0), st.floats(0.2, 3.0), st.booleans())
def test_property_two_mode_system_is_recovered(f1, ratio, z1, z2, a1, a2, flip):
    a2 = -a2 if flip else a2
    # a synthetic two-mode receptance (closed form, eq. 24) with known modal constants
    f2 = f1 * ratio
    f = np.linspace(0.2 * f1, 1.6 * f2, 1200)
    w = 2 * np.pi * f
    wn, zn, A = 2 * np.pi * np.array([f1, f2]), np.array([z1, z2]), np.array([a1, a2])
    H = (A / (wn ** 2 - w[:, None] ** 2 + 2j * zn * wn * w[:, None])).sum(axis=1)
    chart = lscf(f, H[:, None, None], max_order=12)
    poles = select_poles(chart, n_modes=2)
    # noise-free, yet not exact: LSCF's common denominator is a polynomial in
    # z = exp(-j w dt), which represents a continuous-time receptance only
    # approximately at a finite order, so the poles carry a model bias. Over the
    # corners of this box (3 x 3 x 2^5 cases, order 12) it peaks at 2.7e-5 in the
    # frequency (close modes, ratio 1.6, a weak heavily damped second mode) and
    # 1.7e-4 in the damping ratio; the bounds below leave ~4x and ~6x for the interior
    np.testing.assert_allclose(np.abs(poles), wn, rtol=1e-4)
    np.testing.assert_allclose(-poles.real / np.abs(poles), zn, rtol=1e-3)
    Afit, *_ = lsfd(f, H[:, None, None], poles, "displacement")
    np.testing.assert_allclose(Afit[0, 0], A, rtol=1e-3, atol=1e-4 * np.abs(A).max())


def test_modal_model_implements_the_protocol(complete):
    from beamavc.models.protocol import StructuralModel, check_model

    _, m = complete
    assert isinstance(m, StructuralModel) and check_model("model", m) is m
    assert m.dof_map.n_dof == m.n_dof == 4
    np.testing.assert_array_equal(m.input_vector(2), [0, 1, 0, 0])
    with pytest.raises(TypeError, match="model must be a structural model"):
        from beamavc.measured.correlation import correlate

        correlate("beam", m)


def test_complete_modal_model_as_matrix_model(complete):
    truth, m = complete
    mm = m.to_matrix_model()
    np.testing.assert_allclose(mm.modes().omega, m.omega, rtol=1e-10)
    assert critical_gain(mm, 1, 4).gain == pytest.approx(critical_gain(m, 1, 4).gain, rel=1e-8)
    # the direct solve of (K + j w C - w^2 M) y = F agrees with the modal synthesis
    w = 2 * np.pi * np.array([10.0, 50.0, 200.0])
    H = receptance_matrix(mm, w, 1, 4, "displacement", method="direct")[:, 0, 0]
    np.testing.assert_allclose(H, m.receptance(w, 3, 0, residuals=False), rtol=1e-8)
    with pytest.raises(ValueError, match="as many points as modes"):
        ModalModel([10.0], [0.01], [[1.0], [0.5]]).to_matrix_model()
