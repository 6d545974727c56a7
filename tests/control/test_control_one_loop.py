"""Issue 26, acceptance: one p x m FeedbackLoop under every analysis.

``FeedbackLoop(model, [3.0, 5.0], actuator=[1, 5], sensor=[1, 5], quantity="velocity")``
on the paper's beam (N = 5) goes through critical_gain, root_locus, best_damping_gain,
all_margins and simulate, which return the same result types as for the SISO loop; the
poles they report agree with the eigenvalues of the closed-loop matrix A - B (g G) C,
assembled here independently in physical coordinates (states [y, y'], M, K and the
modal damping matrix from a scipy generalised eigenproblem), to 1e-8.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg as sla

from beamavc import Beam, LumpedBeam, simulate
from beamavc.control import (
    BestDamping,
    CriticalGain,
    FeedbackLoop,
    Margins,
    RootLocus,
    VelocityFeedback,
    all_margins,
    best_damping_gain,
    critical_gain,
    root_locus,
)
from beamavc.simulation import SimulationResult

G = np.diag([3.0, 5.0])
NODES = (1, 5)
#: the issue's case (collocated: stable for every multiplier) and a crossed one
SENSORS = [(1, 5), (5, 1)]


@pytest.fixture(scope="module")
def model():
    return LumpedBeam(Beam(), 5)


def dense_loop(model, sensors):
    """A(g) = A - B (g G) C of the beam in physical coordinates, built from M and K."""
    M = model.mass_matrix
    M = M.toarray() if hasattr(M, "toarray") else np.asarray(M, dtype=float)
    Kst = model.stiffness_matrix
    Kst = Kst.toarray() if hasattr(Kst, "toarray") else np.asarray(Kst, dtype=float)
    w2, V = sla.eigh(Kst, M)                       # V^T M V = I
    w = np.sqrt(w2)
    zeta = np.asarray(model.damping_ratios(model.modes()), dtype=float)
    Cd = M @ V @ np.diag(2 * zeta * w) @ V.T @ M   # the modal damping, physical
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A0 = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ Kst, -Minv @ Cd]])
    dofs = [model.dof(q) for q in NODES]
    B = np.zeros((2 * n, 2))
    B[n:, :] = Minv[:, dofs]
    C = np.zeros((2, 2 * n))
    C[[0, 1], [n + model.dof(r) for r in sensors]] = 1.0   # velocity at the sensor nodes

    def A(g):
        return A0 - B @ (g * G) @ C

    return A, Kst, n


def _eig(A):
    return np.linalg.eigvals(A)


def _match(got, ref, rtol):
    """Every pole of ``got`` has a partner in ``ref`` within rtol |pole| (and vice versa)."""
    got, ref = np.asarray(got), np.asarray(ref)
    assert got.size == ref.size
    for a, b in ((got, ref), (ref, got)):
        d = np.min(np.abs(a[:, None] - b[None, :]), axis=1)
        assert np.all(d <= rtol * np.maximum(np.abs(a), 1.0)), np.max(d / np.abs(a))


def test_one_class_and_the_scalar_gain_is_a_multiplier(model):
    loop = FeedbackLoop(model, [3.0, 5.0], actuator=[1, 5], sensor=[1, 5],
                        quantity="velocity")
    assert type(loop) is FeedbackLoop and loop.is_mimo and loop.gain == 1.0
    assert loop.actuators == (1, 5) and loop.sensors == (1, 5)
    with pytest.warns(DeprecationWarning, match="FeedbackLoop.sensor_type is deprecated"):
        assert loop.sensor_type == loop.quantity == "velocity"
    assert loop.backend == "low-rank"
    siso = FeedbackLoop(model, 3.0, 1, 5)
    assert type(siso) is FeedbackLoop and not siso.is_mimo and siso.backend == "secular"
    with pytest.raises(ValueError, match="quantity"):
        FeedbackLoop(model, 3.0, 1, 5, "velocity", quantity="displacement")


@pytest.mark.parametrize("sensors", SENSORS)
def test_acceptance_same_types_and_dense_poles(model, sensors):
    A, Kst, n = dense_loop(model, sensors)
    loop = FeedbackLoop(model, [3.0, 5.0], actuator=[1, 5], sensor=list(sensors),
                        quantity="velocity")
    siso = FeedbackLoop(model, 3.0, 1, 5)
    # the poles of the loop itself
    _match(loop.poles(), _eig(A(1.0)), 1e-8)
    _match(loop.poles(2.5), _eig(A(2.5)), 1e-8)

    # critical gain: a pole on the imaginary axis at g*, stable below, unstable above
    c, cs = critical_gain(loop), critical_gain(siso)
    assert type(c) is type(cs) is CriticalGain
    if sensors == (1, 5):            # collocated DVF: stable for every multiplier
        assert c.stable_for_every_gain
        assert all(np.max(_eig(A(g)).real) < 0 for g in np.geomspace(1e-3, 1e5, 17))
    else:
        assert c.gain is not None and c.status == "stable below the critical gain"
        lam = _eig(A(c.gain))
        i = int(np.argmax(lam.real))
        assert abs(lam[i].real) <= 1e-8 * abs(lam[i])
        assert abs(abs(lam[i].imag) / (2 * np.pi) - c.crossover_hz) <= 1e-8 * c.crossover_hz
        assert np.max(_eig(A(c.gain * (1 - 1e-6))).real) < 0
        assert np.max(_eig(A(c.gain * (1 + 1e-6))).real) > 0
    assert c.actuator_channels and len(c.sensor_channels) == 2
    assert "actuator_channels" in c.to_dict() and "actuator_channels" not in cs.to_dict()

    # root locus: every row is the dense spectrum at its multiplier
    rl, rls = root_locus(loop, n_points=12), root_locus(siso, n_points=12)
    assert type(rl) is type(rls) is RootLocus
    assert rl.critical.gain == c.gain and rl.gain_name == "gain"
    assert rl.gains.size >= 12
    for k in range(0, rl.gains.size, max(1, rl.gains.size // 8)):
        _match(rl.poles[k], _eig(A(rl.gains[k])), 1e-8)

    # best damping: its analysis is the dense spectrum at its gain
    b, bs = best_damping_gain(loop), best_damping_gain(siso)
    assert type(b) is type(bs) is BestDamping
    assert 0 < b.gain < (np.inf if c.gain is None else c.gain)
    lam = _eig(A(b.gain))
    zeta = -lam.real / np.abs(lam)
    assert b.min_damping == pytest.approx(float(np.min(zeta)), rel=1e-8)

    # all margins at the operating multiplier 1: g* / 1 and the dense stability verdict
    mg, ms = all_margins(loop), all_margins(siso)
    assert type(mg) is type(ms) is Margins
    assert mg.multivariable and not ms.multivariable
    assert mg.stable == bool(np.max(_eig(A(1.0)).real) < 0)
    if c.gain is None:
        assert mg.gain_margin == np.inf
    elif mg.stable:
        assert mg.gain_margin == pytest.approx(c.gain, rel=1e-12)
    assert len(mg.channels) == (2 if mg.stable else 0)

    # simulate: the same result type; its poles and the release response are the
    # dense closed loop's (expm of A(1) from the static deflection under 10 N at the tip)
    r, rs = simulate(loop, 0.05, 2000.0), simulate(siso, 0.05, 2000.0)
    assert type(r) is type(rs) is SimulationResult
    assert r.stable == mg.stable
    _match(r.poles, _eig(A(1.0)), 1e-8)
    f = np.zeros(n)
    f[model.tip_dof] = -10.0
    x0 = np.concatenate([np.linalg.solve(Kst, f), np.zeros(n)])
    for k in (1, 10, 60, 100):
        xk = sla.expm(A(1.0) * r.time_s[k]) @ x0
        np.testing.assert_allclose(r.displacements[k], xk[:n], atol=1e-10 * abs(x0).max())
    assert r.force.shape == (r.time_s.size, 2)
    header, rows = r.csv_header(), r.to_csv_rows()
    assert header[n + 1:n + 3] == ["force1_N", "force2_N"] and len(rows[0]) == len(header)
    assert rs.csv_header()[n + 1] == "force_N"


def test_old_entry_points_warn_and_agree(model):
    from beamavc.control.analysis.mimo_entry_points import mimo_critical_gain
    from beamavc.control.mimo import MimoLoop

    loop = FeedbackLoop(model, [3.0, 5.0], [1, 5], [1, 5], "velocity")
    with pytest.warns(DeprecationWarning, match="MimoLoop"):
        old = MimoLoop(model, [3.0, 5.0], (1, 5), (1, 5), "velocity")
    assert isinstance(old, FeedbackLoop) and isinstance(old, MimoLoop)
    assert isinstance(loop, MimoLoop)            # any MIMO FeedbackLoop
    assert not isinstance(FeedbackLoop(model, 3.0, 1, 5), MimoLoop)
    g = critical_gain(loop).gain
    with pytest.warns(DeprecationWarning, match="mimo_critical_gain"):
        assert mimo_critical_gain(loop).gain == g
    with pytest.warns(DeprecationWarning, match="critical_gain"):
        assert old.critical_gain() == g
    assert not hasattr(loop, "critical_gain")    # FeedbackLoop: the one function
    with pytest.raises(TypeError, match="beamavc.simulate"):
        old.simulate(0.01)
    with pytest.warns(DeprecationWarning, match="sensor_type"):
        a = critical_gain(model, 1, 5, sensor_type="displacement", kp=0.0).gain
    assert a == critical_gain(model, 1, 5, quantity="displacement").gain
    with pytest.warns(DeprecationWarning, match="realization"):
        FeedbackLoop(model, 3.0).realisation()


def test_pair_and_bare_plant_have_the_one_critical_gain(model):
    """A (plant, controller) pair and a bare plant (unit feedback): CriticalGain, the
    boundary of the dense closed loop's eigenvalues."""
    from beamavc.control.analysis.allmargins import pair_critical_gain
    from beamavc.control.closed_loop import closed_loop_state_matrix
    from beamavc.control.protocol import static_gain
    from beamavc.lti.plant import plant

    P = plant(model, 1, 5, "velocity")
    r = critical_gain(P)
    assert type(r) is CriticalGain and r.gain is not None
    assert r.gain == pytest.approx(critical_gain(model, 1, 5).gain, rel=1e-9)

    def growth(g):
        return np.max(np.linalg.eigvals(closed_loop_state_matrix(P, static_gain([[g]]))).real)

    assert growth(r.gain * (1 - 1e-7)) < 0 < growth(r.gain * (1 + 1e-7))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DeprecationWarning, match="pair_critical_gain"):
            pair_critical_gain(P, static_gain([[1.0]]))
    with pytest.warns(DeprecationWarning):
        assert pair_critical_gain(P, static_gain([[1.0]])) == r.gain


def test_a_pair_that_cannot_be_analysed_refuses_in_one_line(model):
    from beamavc.control.protocol import static_gain
    from beamavc.lti.plant import plant

    P2 = plant(model, [1, 5], [1, 5], "velocity")       # a MIMO plant is a MIMO loop now
    with pytest.raises(ValueError, match="controller must have 2 inputs"):
        critical_gain((P2, static_gain(np.eye(3))))
    with pytest.raises(ValueError,
                       match="controller of a MIMO loop must be a 2 x 2 .actuators x"):
        critical_gain((P2, "x"))


def test_a_loop_on_a_bare_plant_is_the_pair_and_refuses_what_it_cannot_be(model):
    from beamavc.control.protocol import static_gain
    from beamavc.lti.plant import plant

    P = plant(model, 1, 5, "velocity")
    loop = FeedbackLoop(P, VelocityFeedback(1.0), gain=2.0)
    assert loop.on_plant and not loop.is_mimo and loop.backend == "dense" and loop.gain == 2.0
    pair = critical_gain((P, static_gain([[1.0]])))
    assert critical_gain(loop).gain == pytest.approx(pair.gain, rel=1e-12)
    M = all_margins(loop)
    assert M.gain == 2.0 and M.gain_margin == pytest.approx(pair.gain / 2.0, rel=1e-9)
    # a 2 x 2 bare plant is a MIMO loop on all its channels (issue 26: any plant, MIMO)
    mimo = FeedbackLoop(plant(model, [1, 5], [1, 5], "velocity"), 1.0)
    structural = FeedbackLoop(model, np.eye(2), actuator=[1, 5], sensor=[1, 5])
    assert mimo.is_mimo and mimo.on_plant
    assert all_margins(mimo.with_gain(2.0)).disk_margin == pytest.approx(
        all_margins(structural.with_gain(2.0)).disk_margin, rel=1e-9)
    with pytest.raises(ValueError, match="actuator = 3"):
        FeedbackLoop(P, 1.0, actuator=3)
    with pytest.raises(ValueError, match="no structural release state"):
        simulate(loop)                     # a bare plant starts from its own state x(0)
    x0 = np.zeros(P.n_states)
    x0[0] = 1e-3
    r = simulate(loop, 0.01, 5000.0, initial=x0)       # the one simulator, exact ZOH
    from beamavc.control.pair import feedback_poles

    ref = feedback_poles(P, static_gain([[1.0]]), 2.0)
    np.testing.assert_allclose(np.sort_complex(r.poles), np.sort_complex(ref), rtol=1e-9)
    assert r.stable and r.gain == 1.0
