"""The active strut (beamavc.transducers.ActiveStrut) against first principles.

References built here, not by beamavc: the equation of motion of the structure
with a spring k_a in series with a free elongation delta, assembled by hand from
the bare model's M and K (``K_a = K + k_a b b^T``), its dense solve per frequency
and its eigenvalues (scipy.linalg.eigh); the static gain of two springs in series
(k_a and the structure's stiffness 1 / b^T K^-1 b at the node); the closed loop
with an integrator integrated by hand (states u, u', x_c; scipy expm) and
python-control's ``feedback`` on the exported plant (D = k_a != 0).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from beamavc import Beam, FEBeam, LumpedBeam
from beamavc.control import FeedbackLoop
from beamavc.control.closed_loop import assemble_closed_loop
from beamavc.control.damping_laws import IntegralForceFeedback, tune_iff
from beamavc.control.modal_plant import ModalPlant
from beamavc.lti.plant import plant
from beamavc.transducers import ActiveStrut, PiezoPatch, instrument, transducer_from_dict

control = pytest.importorskip("control")


def _dense(a):
    return a.toarray() if hasattr(a, "toarray") else np.asarray(a, dtype=float)


def _row(model, node, node2=None):
    b = np.zeros(model.n_dof)
    b[model.dof(node)] = 1.0
    if node2 is not None:
        b[model.dof(node2)] -= 1.0
    return b


def _by_hand(model, ka, b):
    """(M, C, K_a) of the structure with the strut, from the bare matrices."""
    M, K = _dense(model.mass_matrix), _dense(model.stiffness_matrix)
    Ka = K + ka * np.outer(b, b)
    d = model.damping
    return M, d.alpha * M + d.beta * Ka, Ka


MODELS = [lambda: LumpedBeam(Beam(), n_elements=8), lambda: FEBeam(Beam(), n_elements=8)]


def _match(a, b):
    """Max distance between two pole sets after a nearest-neighbour matching (relative)."""
    from scipy.optimize import linear_sum_assignment

    a, b = np.asarray(a, complex), np.asarray(b, complex)
    assert a.size == b.size
    cost = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(cost)
    return float(np.max(cost[r, c]) / max(1.0, np.max(np.abs(b))))


# ------------------------------------------------------------------ the plant
@pytest.mark.parametrize("make", MODELS)
@pytest.mark.parametrize("node,node2", [(8, None), (4, None), (8, 3)])
def test_plant_is_ka_minus_ka2_bHb(make, node, node2):
    """G = k_a - k_a^2 b^T (M s^2 + C s + K_a)^-1 b, by a dense solve of the hand-built
    equation of motion; the modal plant and the instrumentation's own solve agree."""
    model = make()
    ka = 700.0
    s = ActiveStrut(node=node, stiffness=ka, node2=node2)
    M, C, Ka = _by_hand(model, ka, _row(model, node, node2))
    b = _row(model, node, node2)
    w = np.geomspace(20.0, 8000.0, 25)
    ref = np.array([ka - ka ** 2 * b @ np.linalg.solve(Ka + 1j * x * C - x * x * M, b)
                    for x in w])
    P = plant(model, s, s)
    np.testing.assert_allclose(P.frequency_response(w)[:, 0, 0], ref, rtol=1e-8)
    np.testing.assert_allclose(instrument(model, s, s).frequency_response(w)[:, 0, 0], ref,
                               rtol=1e-9)
    assert P.D[0, 0] == ka
    assert P.outputs[0].unit == "N" and P.inputs[0].unit == "m"


@pytest.mark.parametrize("make", MODELS)
def test_static_gain_is_two_springs_in_series(make):
    model = make()
    ka = 300.0
    s = ActiveStrut(node=8, stiffness=ka)
    K = _dense(model.stiffness_matrix)
    b = _row(model, 8)
    k_node = 1.0 / (b @ np.linalg.solve(K, b))          # the beam's stiffness at the node
    series = ka * k_node / (ka + k_node)
    ins = instrument(model, s, s)
    assert ins.static_response()[0, 0] == pytest.approx(series, rel=1e-10)
    # the equipped model's flexibility (Woodbury) against K_a^-1 by hand
    f = np.linspace(1.0, 2.0, model.n_dof)
    np.testing.assert_allclose(ins.model.flexibility(f),
                               np.linalg.solve(K + ka * np.outer(b, b), f), rtol=1e-9)


@settings(max_examples=25, deadline=None)
@given(ka=st.floats(1.0, 1e5), node=st.integers(1, 8), fe=st.booleans())
def test_zeros_are_the_bare_modes_and_interlace_with_the_poles(ka, node, fe):
    """Zeros of G = natural frequencies without the strut; poles = with it; rank-one
    update: z_i <= w_i <= z_{i+1} (Cauchy interlacing)."""
    model = (FEBeam if fe else LumpedBeam)(Beam(), n_elements=8)
    s = ActiveStrut(node=node, stiffness=ka)
    M, _, Ka = _by_hand(model, ka, _row(model, node))
    K = _dense(model.stiffness_matrix)
    bare = np.sqrt(sla.eigh(K, M, eigvals_only=True))
    equipped = np.sqrt(sla.eigh(Ka, M, eigvals_only=True))
    P = plant(model, s, s, n_modes=5)
    np.testing.assert_allclose(P.modes.omega, equipped[:5], rtol=1e-9)
    mp = ModalPlant.from_state_space(P)
    assert mp.quantity == "force"
    z = ModalPlant.from_state_space(plant(model, s, s)).undamped_zeros()
    # every zero is a bare natural frequency; every bare mode that moves the node is a zero
    # (a mode with no motion at the node cancels: it is a pole and a zero of both)
    lam, V = sla.eigh(K, M)
    moves = np.abs(V[model.dof(node)]) > 1e-4 * np.max(np.abs(V[model.dof(node)]))
    for zz in z[z < bare[4]]:
        assert np.min(np.abs(zz - bare)) < 1e-7 * zz
    for wi in bare[:4][moves[:4]]:
        assert np.min(np.abs(z - wi)) < 1e-7 * wi
    assert np.all(bare[:5] <= equipped[:5] * (1 + 1e-12))
    assert np.all(equipped[:4] <= bare[1:5] * (1 + 1e-12))


def test_equipped_model_modes_and_voltage_input():
    model = LumpedBeam(Beam(), n_elements=6)
    ka = 500.0
    s = ActiveStrut(node=6, stiffness=ka, elongation_per_volt=2e-7)   # n d33 [m/V]
    M, _, Ka = _by_hand(model, ka, _row(model, 6))
    eq = instrument(model, s, s).model
    np.testing.assert_allclose(eq.modes().omega, np.sqrt(sla.eigh(Ka, M, eigvals_only=True)),
                               rtol=1e-10)
    P = plant(model, s, s)
    Pm = plant(model, ActiveStrut(node=6, stiffness=ka), ActiveStrut(node=6, stiffness=ka))
    w = np.geomspace(10, 3000, 9)
    np.testing.assert_allclose(P.frequency_response(w), 2e-7 * Pm.frequency_response(w),
                               rtol=1e-12)
    assert P.inputs[0].unit == "V" and P.D[0, 0] == pytest.approx(ka * 2e-7)


def test_strut_with_another_sensor_and_a_passive_strut():
    """A strut driven, the tip displacement read: no feed-through, the load k_a b; a strut
    read but not driven is a passive spring with a force sensor (no D)."""
    model = LumpedBeam(Beam(), n_elements=6)
    s = ActiveStrut(node=3, stiffness=400.0)
    from beamavc.transducers import DisplacementSensor, PointForce

    ins = instrument(model, s, DisplacementSensor(node=6))
    assert ins.feedthrough[0, 0] == 0.0
    np.testing.assert_allclose(ins.input_matrix[:, 0], 400.0 * _row(model, 3))
    passive = instrument(model, PointForce(node=6), s)
    assert passive.feedthrough[0, 0] == 0.0
    np.testing.assert_allclose(passive.output_matrix[0], -400.0 * _row(model, 3))


# ------------------------------------------------------------------ the loop
def test_iff_loop_on_the_strut_against_python_control_and_a_hand_integration():
    model = LumpedBeam(Beam(), n_elements=6)
    ka = 500.0
    s = ActiveStrut(node=6, stiffness=ka)
    P = plant(model, s, s)
    t = tune_iff(P, 1)
    loop = FeedbackLoop(model, t.controller, s, s)
    assert loop.quantity == "displacement"
    K = t.controller.realization()
    ref = control.feedback(control.ss(P.A, P.B, P.C, P.D), control.ss(K.A, K.B, K.C, K.D))
    assert _match(loop.poles(), ref.poles()) < 1e-10
    assert loop.analysis().stable
    # the release test, integrated by hand on the physical states [u, u', x_c]
    from beamavc.simulation import simulate

    r = simulate(model, duration=0.1, sample_rate=2000, controller=loop)
    M, C, Ka = _by_hand(model, ka, _row(model, 6))
    n, g, b = model.n_dof, t.parameters["gain"], _row(model, 6)
    Mi = np.linalg.inv(M)
    A = np.zeros((2 * n + 1, 2 * n + 1))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n], A[n:2 * n, n:2 * n] = -Mi @ Ka, -Mi @ C
    A[n:2 * n, 2 * n] = -g * ka * (Mi @ b)           # k_a b delta, delta = -g x_c
    A[2 * n, :n], A[2 * n, 2 * n] = -ka * b, -g * ka  # x_c' = F = k_a (delta - b^T u)
    x0 = np.concatenate([np.linalg.solve(Ka, -10.0 * b), np.zeros(n + 1)])  # 10 N down
    X = np.array([sla.expm(A * tt) @ x0 for tt in r.time_s])
    F = ka * (-g * X[:, 2 * n] - X[:, :n] @ b)
    np.testing.assert_allclose(r.tip_displacement, X[:, model.dof(6)], atol=1e-9 * abs(x0).max())
    np.testing.assert_allclose(np.ravel(r.sensor_signal), F, atol=1e-8 * abs(F).max())


def test_algebraic_loop_with_a_static_force_gain():
    """u = -k F on the strut: the closed loop solves (1 + k k_a) u = ... (python-control);
    k = -1/k_a makes it singular: refused."""
    model = LumpedBeam(Beam(), n_elements=5)
    ka = 500.0
    s = ActiveStrut(node=5, stiffness=ka)
    P = plant(model, s, s)
    k = 3e-3
    Kss = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[k]]))
    cl = assemble_closed_loop(P, Kss)
    ref = control.feedback(control.ss(P.A, P.B, P.C, P.D), k)
    assert _match(cl.poles(), ref.poles()) < 1e-10
    w = np.geomspace(10, 3000, 7)
    np.testing.assert_allclose(cl.system().frequency_response(w)[:, 0, 0],
                               ref(1j * w), rtol=1e-9)
    with pytest.raises(ValueError, match="singular algebraic loop"):
        assemble_closed_loop(P, Kss[:3] + (np.array([[-1.0 / ka]]),))


def test_velocity_feedback_on_a_strut_is_refused():
    model = LumpedBeam(Beam(), n_elements=5)
    s = ActiveStrut(node=5, stiffness=500.0)
    with pytest.raises(ValueError, match="VelocityFeedback reads the velocity of sensor "
                                         "'strut at node 5' \\(ActiveStrut\\)"):
        FeedbackLoop(model, 1.0, s, s)
    from beamavc.control._kernel import signal_rows

    with pytest.raises(ValueError, match="feed-through.*not a proper signal"):
        signal_rows(plant(model, s, s), ("velocity",))


def test_iff_refuses_the_self_sensing_patch():
    """The bridged self-sensing patch has no feed-through: its zeros lie above the poles."""
    model = FEBeam(Beam(), n_elements=10)
    p = PiezoPatch(0.0, 0.05, faces=2)
    P = ModalPlant.from_state_space(plant(model, p, p, n_modes=6))
    assert P.quantity == "charge"
    with pytest.raises(ValueError, match="no zero below it"):
        tune_iff(P, 1)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("kwargs,match", [
    ({"node": 3, "stiffness": 0.0}, "stiffness must be a finite number > 0 N/m"),
    ({"node": 3, "stiffness": -5.0}, "stiffness must be a finite number > 0 N/m"),
    ({"node": 3, "stiffness": float("nan")}, "stiffness"),
    ({"node": 0, "stiffness": 5.0}, "node"),
    ({"node": 3, "stiffness": 5.0, "node2": 3}, "node2 must differ"),
    ({"node": 3, "stiffness": 5.0, "elongation_per_volt": 0.0}, "elongation_per_volt"),
])
def test_bad_struts(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ActiveStrut(**kwargs)


def test_strut_on_a_node_that_does_not_exist():
    model = LumpedBeam(Beam(), n_elements=5)
    with pytest.raises(ValueError, match=r"node of 'strut at node 9' must be in 1\.\.5, got 9"):
        plant(model, ActiveStrut(node=9, stiffness=5.0), ActiveStrut(node=9, stiffness=5.0))
    with pytest.raises(ValueError, match=r"node2 of .* must be in 1\.\.5, got 7"):
        plant(model, ActiveStrut(node=2, stiffness=5.0, node2=7), 5)


def test_strut_from_a_study_table():
    s = transducer_from_dict({"kind": "strut", "node": 4, "stiffness": 250.0, "name": "leg"})
    assert s == ActiveStrut(node=4, stiffness=250.0, name="leg")
    assert transducer_from_dict(s.as_dict()) == s
    with pytest.raises(ValueError, match="stifness is not a parameter of a 'strut'"):
        transducer_from_dict({"kind": "strut", "node": 4, "stifness": 1.0})


def test_iff_needs_a_force_type_plant():
    model = LumpedBeam(Beam(), n_elements=5)
    with pytest.raises(ValueError, match="plant must have a force-type sensor.*'velocity'"):
        tune_iff(ModalPlant.from_model(model, 5, 5, "velocity"), 1)
    assert IntegralForceFeedback(1.0).quantity == "force"


def test_patch_with_its_capacitive_charge_has_its_zeros_above_the_poles():
    """The documented reason the patch is not an IFF plant: q/V = C_p + G^T H G (the C_p V
    the bridge removes, added back) has its zeros at the open-circuit frequencies (the
    electrical stiffness of beamavc's open-circuit patch, another code path), above the
    short-circuit poles; tune_iff refuses it."""
    from beamavc.transducers import PointForce, blocked_capacitance

    model = FEBeam(Beam(), n_elements=10)
    p = PiezoPatch(0.0, 0.05, faces=2)
    Cp = blocked_capacitance(model.beam, p)
    bridged = ModalPlant.from_state_space(plant(model, p, p))      # all modes: no truncation
    with_cv = bridged.replace(feedthrough=[[Cp]])
    z = with_cv.undamped_zeros()
    open_circuit = instrument(model, PointForce(node=10),
                              PiezoPatch(0.0, 0.05, faces=2, output="voltage")).model
    w_oc = open_circuit.modes().omega[:3]
    np.testing.assert_allclose(z[:3], w_oc, rtol=1e-6)
    assert np.all(z[:3] > bridged.omega[:3])
    for P in (bridged, with_cv):
        with pytest.raises(ValueError, match="no zero below it"):
            tune_iff(P, 1)


def test_iff_margins_on_the_strut_against_python_control():
    """all_margins of the IFF loop (plant with D = k_a) against stability_margins of
    L = P g/s built by python-control from the exported plant."""
    from beamavc.control import all_margins

    model = LumpedBeam(Beam(), n_elements=5)
    s = ActiveStrut(node=5, stiffness=500.0)
    P = plant(model, s, s)
    g = 0.3
    mm = all_margins(FeedbackLoop(model, IntegralForceFeedback(g), s, s))
    L = control.ss(P.A, P.B, P.C, P.D) * control.tf([g], [1.0, 0.0])
    gm, pm, _, _, wpc, _ = control.stability_margins(L, returnall=True)
    assert gm.size == 0 and mm.gain_margin == np.inf
    ours = [c for c in mm.crossings if c.kind == "gain_crossover"]
    np.testing.assert_allclose([c.frequency_hz * 2 * np.pi for c in ours], wpc, rtol=1e-8)
    np.testing.assert_allclose([c.value for c in ours], pm, rtol=1e-8)


# ------------------------------------------------------------------ the IFF dual: a patch
def test_charge_driven_patch_read_by_its_voltage_is_the_iff_dual():
    """V/Q = 1/C - G^T (M s^2 + C_s s + K + G G^T / C)^-1 G / C^2, built here from the
    short-circuit equipped matrices (K, M, the load per volt G) and the blocked
    capacitance C: feed-through 1/C, poles at the open-circuit frequencies, zeros at the
    short-circuit ones (below); IFF closed form vs numerical; loop vs python-control."""
    from beamavc.transducers import DisplacementSensor, blocked_capacitance

    model = FEBeam(Beam(), n_elements=10)
    pv = PiezoPatch(0.0, 0.05, faces=2)
    pq = PiezoPatch(0.0, 0.05, faces=2, drive="charge", output="voltage")
    sc = instrument(model, pv, pv)
    K, M = sc.stiffness_matrix.toarray(), sc.mass_matrix.toarray()
    G = sc.input_matrix[:, 0]
    C = blocked_capacitance(model.beam, pv)
    Koc = K + np.outer(G, G) / C
    Cs = model.damping.alpha * M + model.damping.beta * Koc
    w = np.geomspace(50.0, 20000.0, 15)
    ref = np.array([1 / C - G @ np.linalg.solve(Koc + 1j * x * Cs - x * x * M, G) / C ** 2
                    for x in w])
    P = plant(model, pq, pq)
    np.testing.assert_allclose(P.frequency_response(w)[:, 0, 0], ref, rtol=1e-7)
    assert P.D[0, 0] == pytest.approx(1 / C, rel=1e-12)
    assert P.inputs[0].unit == "C" and P.outputs[0].unit == "V"
    mp = ModalPlant.from_state_space(P)
    assert mp.quantity == "voltage"
    w_sc = np.sqrt(sla.eigh(K, M, eigvals_only=True))[:3]
    w_oc = instrument(model, pq, DisplacementSensor(node=10)).model.modes().omega[:3]
    np.testing.assert_allclose(mp.omega[:3], w_oc, rtol=1e-10)
    np.testing.assert_allclose(mp.undamped_zeros()[:3], w_sc, rtol=1e-7)
    assert np.all(w_sc < w_oc)
    c, n = tune_iff(mp, 1), tune_iff(mp, 1, method="numerical")
    assert c.damping == pytest.approx(n.damping, rel=1e-4)
    loop = FeedbackLoop(model, c.controller, pq, pq)
    Kc = c.controller.realization()
    cl = control.feedback(control.ss(P.A, P.B, P.C, P.D), control.ss(Kc.A, Kc.B, Kc.C, Kc.D))
    assert _match(loop.poles(), cl.poles()) < 1e-10
    assert loop.analysis().stable


def test_bad_charge_drive():
    model = FEBeam(Beam(), n_elements=10)
    with pytest.raises(ValueError, match="drive must be one of"):
        PiezoPatch(0.0, 0.05, drive="current")
    p = PiezoPatch(0.0, 0.05, faces=2, drive="charge")        # output 'charge'
    with pytest.raises(ValueError, match="is charge-driven: its charge is its input"):
        instrument(model, p, p)
    v = PiezoPatch(0.0, 0.05, faces=2, output="voltage")
    with pytest.raises(ValueError, match="driven by a voltage; use output 'charge'"):
        instrument(model, v, v)
    assert transducer_from_dict(p.as_dict() | {"name": "x"}).drive == "charge"
