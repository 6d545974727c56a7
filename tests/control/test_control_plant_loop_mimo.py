"""A MIMO FeedbackLoop on a bare plant (an imported or identified StateSpace).

The loop closes all the plant's channels through the one MIMO algebra; checked
against (a) the same loop built on the structural model, whose plant the bare
loop is given, and (b) dense eigenvalues of the assembled closed loop.
"""

from __future__ import annotations

import numpy as np
import pytest

from beamavc import Beam, FeedbackLoop, LumpedBeam, critical_gain, root_locus, simulate
from beamavc.control import all_margins


def _structural_loop():
    model = LumpedBeam(Beam(), n_elements=8)
    K = np.array([[2.0, 0.3], [-0.4, 1.5]])
    return FeedbackLoop(model, K, actuator=[1, 4], sensor=[8, 5], quantity="velocity")


def _dense_critical(A, B, C, D, K, g_hi=1e6):
    """Smallest g > 0 with a closed-loop pole in the closed right half-plane, by a
    geometric scan and bisection on the eigenvalues of A - g B K (I + g D K)^-1 C."""
    def unstable(g):
        m = np.linalg.solve(np.eye(D.shape[0]) + g * D @ K, C)
        return np.linalg.eigvals(A - g * B @ K @ m).real.max() > 0

    gs = np.geomspace(1e-3, g_hi, 400)
    bad = [g for g in gs if unstable(g)]
    if not bad:
        return None
    hi = bad[0]
    lo = gs[np.searchsorted(gs, hi) - 1]
    for _ in range(100):
        mid = np.sqrt(lo * hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


def test_a_bare_mimo_plant_gives_the_structural_loops_critical_gain():
    loop = _structural_loop()
    bare = FeedbackLoop(loop.plant, loop.controller_system)
    assert bare.is_mimo and bare.on_plant
    ours, theirs = critical_gain(bare), critical_gain(loop)
    assert theirs.gain is not None
    np.testing.assert_allclose(ours.gain, theirs.gain, rtol=1e-8)


def test_the_critical_gain_agrees_with_dense_eigenvalues():
    rng = np.random.default_rng(3)
    n, m = 6, 2
    w, z = np.array([1.0, 2.5, 4.0]), 0.02
    A = np.zeros((n, n))
    for i, wi in enumerate(w):                 # lightly damped modes, non-collocated I/O
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[0, 1], [-wi ** 2, -2 * z * wi]]
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(m, n))
    from beamavc.lti.statespace import StateSpace

    P = StateSpace(A, B, C, np.zeros((m, m)))
    K = np.array([[1.0, 0.2], [0.1, 0.8]])
    cg = critical_gain(FeedbackLoop(P, K))
    ref = _dense_critical(A, B, C, np.zeros((m, m)), K)
    assert ref is not None
    np.testing.assert_allclose(cg.gain, ref, rtol=1e-7)


def test_margins_root_locus_and_simulation_run_on_a_bare_mimo_loop():
    loop = _structural_loop()
    bare = FeedbackLoop(loop.plant, loop.controller_system).with_gain(0.5)
    m_bare, m_struct = all_margins(bare), all_margins(loop.with_gain(0.5))
    np.testing.assert_allclose(m_bare.disk_margin, m_struct.disk_margin, rtol=1e-8)
    rl = root_locus(bare, gains=[0.0, 0.5, 1.0])
    A_cl = bare.closed_loop().A
    got = np.sort_complex(rl.poles[list(rl.gains).index(0.5)])
    np.testing.assert_allclose(got, np.sort_complex(np.linalg.eigvals(A_cl)),
                               rtol=1e-7, atol=1e-7 * np.abs(got).max())
    r = simulate(bare, duration=0.05, sample_rate=2000.0,
                 initial=np.full(bare.plant.n_states, 1e-4))
    assert r.outputs.shape == (101, 2) and np.all(np.isfinite(r.outputs))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"actuator": 3}, "the plant.s inputs 1..2"),
    ({"actuator": 2}, "must be 1 x 2"),        # input 2, every output: a 1 x 2 controller
    ({"sample_time": 1e-3}, "no sampling"),
    ({"controller": np.ones((3, 3))}, "must be 2 x 2"),
])
def test_a_bare_mimo_loop_refuses_what_it_cannot_take(kwargs, match):
    P = _structural_loop().plant
    kw = {"controller": np.eye(2), **kwargs}
    with pytest.raises(ValueError, match=match):
        FeedbackLoop(P, **kw)


def test_the_analysis_functions_take_a_bare_mimo_plant_or_pair():
    # critical_gain(P), critical_gain((P, K)) and all_margins(P | (P, K)) build the MIMO
    # loop on the bare plant (they once refused 'a SISO plant'); P alone is closed by K = I
    loop = _structural_loop()
    P, Ks = loop.plant, loop.controller_system
    pair = critical_gain((P, Ks)).gain
    np.testing.assert_allclose(pair, critical_gain(loop).gain, rtol=1e-8)
    unit = critical_gain(P).gain
    ref = _dense_critical(np.asarray(P.A), np.asarray(P.B), np.asarray(P.C),
                          np.asarray(P.D), np.eye(2))
    assert ref is not None
    np.testing.assert_allclose(unit, ref, rtol=1e-7)
    a, b = all_margins((P, Ks), 0.5), all_margins(loop, 0.5)
    np.testing.assert_allclose(a.disk_margin, b.disk_margin, rtol=1e-8)
    assert all_margins(P, 0.1).critical_gain == pytest.approx(unit, rel=1e-8)
    from beamavc.control import best_damping_gain

    with pytest.raises(TypeError, match="best_damping_gain needs a FeedbackLoop"):
        best_damping_gain(P)


def test_a_loop_on_some_channels_of_a_bare_plant_is_the_structural_loop_on_them():
    # actuator/sensor choose the plant's inputs/outputs (1-based): one channel pair is a
    # SISO loop, several a MIMO loop; each equals the loop built on the model's nodes
    model = LumpedBeam(Beam(), n_elements=6)
    from beamavc.lti.plant import plant

    P = plant(model, [1, 3, 5], [6, 4], "velocity")     # inputs: nodes 1, 3, 5
    siso = FeedbackLoop(P, 1.0, actuator=3, sensor=1)   # node 5 -> node 6
    assert siso.on_plant and not siso.is_mimo
    np.testing.assert_allclose(critical_gain(siso).gain,
                               critical_gain(FeedbackLoop(model, 1.0, 5, 6, "velocity")).gain,
                               rtol=1e-9)
    mimo = FeedbackLoop(P, np.eye(2), actuator=[1, 2], sensor=[2, 1])
    twin = FeedbackLoop(model, np.eye(2), [1, 3], [4, 6], "velocity")
    assert mimo.is_mimo and mimo.plant.n_inputs == 2
    np.testing.assert_allclose(critical_gain(mimo).gain, critical_gain(twin).gain, rtol=1e-8)
    np.testing.assert_allclose(all_margins(mimo).disk_margin, all_margins(twin).disk_margin,
                               rtol=1e-8)
    np.testing.assert_allclose(np.sort_complex(mimo.with_gain(2.0).poles()),
                               np.sort_complex(np.linalg.eigvals(
                                   twin.with_gain(2.0).closed_loop().A)), rtol=1e-8,
                               atol=1e-8)
    r_bare = simulate(mimo.with_gain(2.0), duration=0.02, sample_rate=5000.0,
                      initial=np.ones(P.n_states) * 1e-6)
    assert np.all(np.isfinite(np.asarray(r_bare.outputs if hasattr(r_bare, "outputs")
                                         else r_bare.y)))
    assert mimo.describe()["plant"]["output_channels"] == [2, 1]
    for bad, words in ((dict(actuator=4), "inputs 1..3"), (dict(actuator=[1, 1]), "once"),
                       (dict(sensor=3), "outputs 1..2")):
        with pytest.raises(ValueError, match=words):
            FeedbackLoop(P, 1.0, **bad)
