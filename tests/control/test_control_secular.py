"""beamavc.control.secular: closed-loop poles as roots of the secular equation.

References: numpy's eigenvalues of the dense closed-loop state matrix
(built here, independently, from the modal data), python-control's
``feedback(...).poles()``, and a physical-coordinates bisection for a
non-proportionally damped model.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from beamavc import LumpedBeam
from beamavc.control import LTIController, PDController, critical_gain, root_locus
from beamavc.control.loop import as_loop
from beamavc.control.protocol import static_gain
from beamavc.control.secular import (
    CLUSTER,
    SecularProblem,
    _pole_residue,
    damping_is_proportional,
    secular_problem,
)


def _match(a, b):
    """Largest relative distance of an optimal one-to-one matching of a and b."""
    c = np.abs(a[:, None] - b[None, :])
    r, k = linear_sum_assignment(c)
    return np.max(c[r, k] / np.maximum(np.abs(b[k]), 1.0)), r, k


def _resolved(sec, s):
    """Isolated roots: farther than 1e-3 |s| from every other root and outside a cluster
    of open-loop poles (the small real poles of heavily overdamped modes accumulate at
    -1/beta, where neither method resolves the individual roots)."""
    d = np.abs(s[:, None] - s[None, :])
    np.fill_diagonal(d, np.inf)
    crowd = np.abs(s[:, None] - sec.origin[None, :]) <= CLUSTER * np.abs(s)[:, None]
    return (np.min(d, axis=1) > 1e-3 * np.abs(s)) & (np.sum(crowd, axis=1) < 2)


def _dense_modal(omega, zeta, b, Cq, Cv, D, row):
    """Closed loop x' = (A - B row C / (1 + row D)) x of the modal plant, from scratch."""
    m = omega.size
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -np.diag(omega ** 2)
    A[m:, m:] = -np.diag(2 * zeta * omega)
    B = np.concatenate([np.zeros(m), b])[:, None]
    C = np.hstack([Cq, Cv])
    e = 1.0 / (1.0 + float(row @ D))
    return A - e * B @ (row[None, :] @ C)


CASES = {
    "velocity": dict(quantity="velocity"),
    "displacement": dict(quantity="displacement",
                         controller=LTIController.from_tf([1.0], [1.0])),
    "acceleration": dict(quantity="acceleration",
                         controller=LTIController.from_tf([1.0], [1.0])),
    "pd": dict(quantity="velocity", controller=PDController(400.0, 50.0)),
    "lti": dict(quantity="velocity",
                controller=LTIController.from_tf([1.0, 30.0], [1.0, 50.0, 1e4])),
}


@pytest.mark.parametrize("n", [5, 20, 100])
@pytest.mark.parametrize("case", sorted(CASES))
def test_secular_poles_match_dense_eigenvalues(n, case):
    loop = as_loop(LumpedBeam(n_elements=n), **CASES[case])
    K = loop.kernel
    sec, why = secular_problem(K)
    assert sec is not None, why
    for g in (0.0, 0.3 * K.gain_scale(), 3.0 * K.gain_scale()):
        out = sec.poles(g)
        assert out is not None
        s = sec.roots(*out)
        dense = np.linalg.eigvals(K.state_matrix(g))
        assert s.size == dense.size == sec.n
        err, r, k = _match(s, dense)
        ok = _resolved(sec, s)[r]
        rel = np.abs(s[r] - dense[k]) / np.maximum(np.abs(dense[k]), 1.0)
        assert ok.sum() >= min(10, s.size // 2)
        assert np.max(rel[ok]) < 1e-7, (case, n, g)
        assert err < 1e-4                                   # cluster roots too, loosely


def test_no_reduced_start_still_finds_every_pole():
    # certify_modes = 0 with a static controller: the reduced start problem is empty and
    # every root starts from its open-loop pole (it once failed on an argmin of nothing)
    loop = as_loop(LumpedBeam(n_elements=8))
    K = loop.kernel
    sec, _ = secular_problem(K)
    g = 0.3 * K.gain_scale()
    out = sec.poles(g, certify_modes=0)
    assert out is not None
    s = sec.roots(*out)
    dense = np.linalg.eigvals(K.state_matrix(g))
    err, r, k = _match(s, dense)
    assert s.size == dense.size and err < 1e-8 * np.abs(dense).max()


def test_secular_poles_at_n200_velocity():
    loop = as_loop(LumpedBeam(n_elements=200))
    K = loop.kernel
    sec, _ = secular_problem(K)
    g = 2.0 * K.gain_scale()
    s = sec.roots(*sec.poles(g))
    dense = np.linalg.eigvals(K.state_matrix(g))
    _, r, k = _match(s, dense)
    ok = _resolved(sec, s)[r]
    rel = np.abs(s[r] - dense[k]) / np.maximum(np.abs(dense[k]), 1.0)
    assert ok.sum() >= 20
    assert np.max(rel[ok]) < 1e-7


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 7), st.integers(0, 2**31 - 1), st.sampled_from([0, 1, 2]),
       st.floats(1e-3, 30.0))
def test_secular_roots_are_the_dense_eigenvalues_for_random_modal_data(m, seed, q, gain):
    """Random modal data, sensing order q: every secular root is an eigenvalue."""
    rng = np.random.default_rng(seed)
    omega = np.sort(rng.uniform(1.0, 100.0, m)) * np.arange(1, m + 1)
    zeta = rng.uniform(0.002, 0.4, m)
    b = rng.normal(size=m)
    c = rng.normal(size=m)
    # signal s^q c^T q(s): displacement (Cq), velocity (Cv), acceleration (via A, with D)
    if q == 0:
        Cq, Cv, D = c[None, :], np.zeros((1, m)), np.zeros(1)
    elif q == 1:
        Cq, Cv, D = np.zeros((1, m)), c[None, :], np.zeros(1)
    else:
        Cq, Cv, D = -(c * omega ** 2)[None, :], -(2 * zeta * omega * c)[None, :], \
            np.array([float(c @ b)])
    row = np.array([gain])
    sec = SecularProblem(omega, zeta, b, Cq, Cv, D, _pole_residue(None, 1),
                         _pole_residue(static_gain([[1.0]]), 1), None, static_gain([[1.0]]))
    out = sec.poles(gain)
    assert out is not None
    s = sec.roots(*out)
    dense = np.linalg.eigvals(_dense_modal(omega, zeta, b, Cq, Cv, D, row))
    err, _, _ = _match(s, dense)
    assert err < 1e-8
    # and each root makes sI - A_cl singular (smallest singular value ~ 0)
    A = _dense_modal(omega, zeta, b, Cq, Cv, D, row)
    scale = np.linalg.norm(A, 2)
    for x in s:
        sv = np.linalg.svd(x * np.eye(A.shape[0]) - A, compute_uv=False)[-1]
        assert sv <= 1e-8 * max(scale, abs(x))


def test_locus_tracks_branches_through_a_real_axis_collision():
    """Gains past the break-away of a pole pair: the set stays the dense one."""
    loop = as_loop(LumpedBeam(n_elements=5))
    K = loop.kernel
    sec, _ = secular_problem(K)
    gains = np.concatenate([[0.0], np.geomspace(1e-3, 30.0, 40) * K.gain_scale()])
    path = sec.locus(gains)
    assert path is not None
    for g, p in zip(gains[::8], path[::8]):
        err, _, _ = _match(sec.roots(*p), np.linalg.eigvals(K.state_matrix(g)))
        assert err < 1e-9


def test_root_locus_secular_path_vs_python_control():
    control = pytest.importorskip("control")
    from beamavc.lti.plant import plant

    m = LumpedBeam(n_elements=6)
    gains = np.array([0.5, 2.0, 10.0, 40.0])
    rl = root_locus(m, gains=gains)
    assert rl.path == "secular" and rl.to_dict()["path"] == "secular"
    P = plant(m, 1, 6, "velocity").to_control()
    for g in gains:
        i = int(np.argmin(np.abs(rl.gains - g)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = control.feedback(P, g).poles()
        err, _, _ = _match(rl.poles[i], ref)
        assert err < 1e-8
    # columns are branches: no jump larger than the refinement allows
    step = np.abs(np.diff(rl.poles, axis=0)) / (np.abs(rl.poles[:-1]) + 1.0)
    assert np.all(step < 0.5)


def test_root_locus_sampled_loop_reports_the_dense_path():
    rl = root_locus(LumpedBeam(n_elements=4), sample_time=1e-3, n_points=6, max_points=12)
    assert rl.path == "full eigenvalues"


def test_critical_gain_path_field(monkeypatch):
    import beamavc.control.analysis.margins as margins

    m = LumpedBeam(n_elements=8)
    small = critical_gain(m)          # 16 states: the dense eigenvalues are faster
    assert small.path == "full eigenvalues" and "16 states" in small.path_note
    monkeypatch.setattr(margins, "SECULAR_POLES_ABOVE", 0)
    full = critical_gain(m)
    assert full.gain == pytest.approx(small.gain, rel=1e-9)
    assert full.path == "secular" and full.path_note == ""
    assert full.to_dict()["path"] == "secular"
    red = critical_gain(m, n_modes=4)
    assert red.path == "reduced secular"
    samp = critical_gain(m, sample_time=1e-4)
    assert samp.path == "full eigenvalues" and "sampled" in samp.path_note


def test_critical_gain_secular_matches_dense_bisection(monkeypatch):
    """The confirmed gain is where the dense closed-loop matrix turns unstable."""
    import beamavc.control.analysis.margins as margins

    monkeypatch.setattr(margins, "SECULAR_POLES_ABOVE", 0)
    loop = as_loop(LumpedBeam(n_elements=30))
    K = loop.kernel
    r = critical_gain(LumpedBeam(n_elements=30))
    assert r.path == "secular"

    def growth(g):
        return np.max(np.linalg.eigvals(K.state_matrix(g)).real)

    assert growth(r.gain * (1 - 1e-6)) < 0 < growth(r.gain * (1 + 1e-6))


def _nonproportional_model(n=6):
    from beamavc import MatrixModel

    beam = LumpedBeam(n_elements=n)
    M = np.asarray(beam.mass_matrix.toarray() if hasattr(beam.mass_matrix, "toarray")
                   else beam.mass_matrix, dtype=float)
    Kst = np.asarray(beam.stiffness_matrix.toarray() if hasattr(beam.stiffness_matrix,
                                                                "toarray")
                     else beam.stiffness_matrix, dtype=float)
    C = np.zeros_like(M)
    C[n - 1, n - 1] = 2.0                       # a discrete dashpot at the tip
    C += 1e-5 * Kst
    return MatrixModel(M, Kst, C), M, Kst, C


def test_nonproportional_damping_uses_the_physical_state_matrix():
    model, M, Kst, C = _nonproportional_model()
    assert not damping_is_proportional(model)
    assert damping_is_proportional(LumpedBeam(n_elements=6))
    r = critical_gain(model, actuator=1, sensor=6)
    assert r.path == "full eigenvalues" and "non-proportional" in r.path_note
    # independent reference: physical coordinates, F_1 = -g v_6, bisection on max Re
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ Kst, -Mi @ C]])
    B = np.concatenate([np.zeros(n), Mi[:, 0]])[:, None]
    cv = np.zeros(2 * n)
    cv[n + n - 1] = 1.0

    def growth(g):
        return np.max(np.linalg.eigvals(A - g * B @ cv[None, :]).real)

    lo, hi = 0.0, 1.0
    while growth(hi) < 0:
        lo, hi = hi, 2 * hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if growth(mid) < 0 else (lo, mid)
    assert r.gain == pytest.approx(0.5 * (lo + hi), rel=1e-8)


def test_locus_through_a_tiny_step_then_a_long_one_n200():
    """A gain a hair above the previous one (a crossing gain next to a grid gain), then a
    step of 3x: the secant predictor measured on the tiny step holds only rounding noise
    and is not extrapolated; each set is certified and is the dense eigenvalues (the
    isolated roots to 1e-7, those in the cluster of overdamped poles at -1/beta loosely,
    as in test_secular_poles_match_dense_eigenvalues)."""
    loop = as_loop(LumpedBeam(n_elements=200))
    K = loop.kernel
    sec, _ = secular_problem(K)
    assert np.sum(sec.zeta > 1.0) > 100                  # the cluster is there
    g1 = 2.0 * K.gain_scale()
    gains = np.array([0.0, 0.5 * g1, g1, g1 * (1 + 1e-9), 3.0 * g1])
    path = sec.locus(gains)
    assert path is not None
    for g, p in zip(gains[2:], path[2:]):
        s = sec.roots(*p)
        dense = np.linalg.eigvals(K.state_matrix(g))
        err, r, k = _match(s, dense)
        ok = _resolved(sec, s)[r]
        rel = np.abs(s[r] - dense[k]) / np.maximum(np.abs(dense[k]), 1.0)
        assert ok.sum() >= 20
        assert np.max(rel[ok]) < 1e-7
        assert err < 1e-4


def _exactly_real_on_the_axis(monkeypatch):
    """Make the secular function exactly real at real s (as it is in exact arithmetic for
    a real plant, and in floating point without the fused multiply-add's rounding noise
    in numpy's complex products): real roots then stay exactly real under Newton."""
    evaluate = SecularProblem.evaluate

    def real_on_axis(self, delta, oidx, g, **kw):       # kw: slopes (newton's anchors)
        out = evaluate(self, delta, oidx, g, **kw)
        real = (self.origin[np.asarray(oidx)] + np.asarray(delta, complex)).imag == 0
        return tuple(np.where(real, x.real, x) for x in out)

    monkeypatch.setattr(SecularProblem, "evaluate", real_on_axis)


@pytest.mark.parametrize("n", [20, 100])
@pytest.mark.parametrize("case", sorted(CASES))
def test_secular_poles_with_exactly_real_arithmetic_on_the_axis(monkeypatch, n, case):
    """acceleration-100 used to return two identical real roots at -9.1018e7 where the
    dense eigenvalues are -9.0755e7 +- 3.4e5j (error 4.8e-3, not flagged): the pole set
    is certified and the dense one, or not certified (None: the callers' dense path)."""
    _exactly_real_on_the_axis(monkeypatch)
    loop = as_loop(LumpedBeam(n_elements=n), **CASES[case])
    K = loop.kernel
    sec, why = secular_problem(K)
    assert sec is not None, why
    for g in (0.3 * K.gain_scale(), 3.0 * K.gain_scale()):
        out = sec.poles(g)
        if out is None:
            continue
        s = sec.roots(*out)
        dense = np.linalg.eigvals(K.state_matrix(g))
        err, r, k = _match(s, dense)
        ok = _resolved(sec, s)[r]
        rel = np.abs(s[r] - dense[k]) / np.maximum(np.abs(dense[k]), 1.0)
        assert np.max(rel[ok]) < 1e-7, (case, n, g)
        assert err < 1e-4, (case, n, g)


@pytest.mark.parametrize("size", [10, 65, 200])
def test_duplicates_finds_two_roots_on_the_same_spot(size):
    """Every placement of an exact double among ``size`` distinct roots (above 64 the
    nearest neighbours come from a k-d tree, which may list the root itself second)."""
    sec = SecularProblem(np.array([1.0]), np.array([0.01]), np.ones(1), np.zeros((1, 1)),
                         np.ones((1, 1)), np.zeros(1), _pole_residue(None, 1),
                         _pole_residue(None, 1), None, None)
    rng = np.random.default_rng(size)
    base = -rng.uniform(10.0, 1e3, size) + 1j * rng.uniform(-1e3, 1e3, size)
    assert sec._distinct(base)
    for k in range(1, size, max(1, size // 40)):
        for same in (0, k // 2):
            s = base.copy()
            s[k] = s[same]
            pairs = sec._duplicates(s)
            assert {(k, same)} == {tuple(p) for p in pairs}, (k, same)
            assert not sec._distinct(s)


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 7), st.integers(0, 2**31 - 1), st.floats(0.1, 300.0))
def test_secular_roots_from_real_starts_form_complex_pairs(m, seed, gain):
    """Every mode overdamped: all open-loop poles are real, so the arithmetic on the real
    axis is exactly real; the closed loop often has complex pairs (two real poles that
    met and broke away). From the open-loop poles (the start of the modes above the
    reduced problem, and of the continuation in g) the roots are certified and are the
    dense eigenvalues: merged real roots are split off the axis before Aberth."""
    rng = np.random.default_rng(seed)
    omega = np.sort(rng.uniform(1.0, 100.0, m)) * np.arange(1, m + 1)
    zeta = rng.uniform(1.05, 5.0, m)
    b = rng.normal(size=m)
    c = rng.normal(size=m)
    Cq, Cv, D = np.zeros((1, m)), c[None, :], np.zeros(1)
    sec = SecularProblem(omega, zeta, b, Cq, Cv, D, _pole_residue(None, 1),
                         _pole_residue(static_gain([[1.0]]), 1), None, static_gain([[1.0]]))
    assert np.all(sec.origin.imag == 0)
    dense = np.linalg.eigvals(_dense_modal(omega, zeta, b, Cq, Cv, D, np.array([gain])))
    delta, oidx = sec.open_loop()
    new, ok = sec._settle(delta, oidx, gain)
    assert ok
    err, _, _ = _match(sec.roots(new, oidx), dense)
    assert err < 1e-8
    path = sec.locus(np.array([0.0, gain]))
    assert path is not None
    err, _, _ = _match(sec.roots(*path[-1]), dense)
    assert err < 1e-8


def test_duplicates_reports_a_close_pair_whose_nearest_relation_is_not_mutual():
    """Root 0 (uncertain, err 1) lies within its accuracy of root 1, whose own nearest
    root is 2 (closer, but farther apart than their accuracy 1e-12): the pair (1, 0) is
    a coincidence the certificate must see although it is root 0's view only."""
    sec = SecularProblem(np.array([1.0]), np.array([0.01]), np.ones(1), np.zeros((1, 1)),
                         np.ones((1, 1)), np.zeros(1), _pole_residue(None, 1),
                         _pole_residue(None, 1), None, None)
    s = np.array([-100.0 + 0.5j, -100.0 + 0.0j, -100.0 - 0.1j, -500.0 + 0j])
    err = np.array([1.0, 1e-12, 1e-12, 1e-12])
    assert {tuple(p) for p in sec._duplicates(s, err)} == {(1, 0)}
    assert not sec._distinct(s, err)
    err[0] = 1e-12
    assert sec._distinct(s, err)


def _condition_radius(A):
    """Per eigenvalue of A: the first-order rounding radius kappa_i n eps ||A||_F
    (kappa_i = 1 / |y_i^H x_i|, left and right eigenvectors normalised; Wilkinson)."""
    import scipy.linalg as sla

    lam, left, right = sla.eig(A, left=True, right=True)
    cos = np.abs(np.einsum("ij,ij->j", left.conj(), right))
    cos /= np.linalg.norm(left, axis=0) * np.linalg.norm(right, axis=0)
    return lam, A.shape[0] * np.finfo(float).eps * np.linalg.norm(A) / cos


@pytest.mark.parametrize("n", [3, 10])
@pytest.mark.parametrize("case", sorted(CASES))
def test_stacked_poles_are_the_dense_eigenvalues_of_every_gain(n, case):
    """All gains at once (one stacked eigenvalue call + Newton on the secular equation)
    = numpy's eigenvalues of each gain's closed-loop matrix, as multisets, to the
    eigenvalue's rounding radius (its condition) plus Newton's stopping rule 1e-12 |s|;
    and = the per-gain path (:meth:`SecularProblem.poles`). The gains in any order."""
    loop = as_loop(LumpedBeam(n_elements=n), **CASES[case])
    K = loop.kernel
    sec, why = secular_problem(K)
    assert sec is not None, why
    gains = np.random.default_rng(n).permutation(
        np.concatenate([[0.0], np.geomspace(1e-3, 30.0, 24) * K.gain_scale()]))
    delta, oidx, ok = sec.stacked_poles(gains)
    assert delta.shape == oidx.shape == (gains.size, sec.n) and ok.all()
    for g, d, o in zip(gains, delta, oidx):
        s = sec.roots(d, o)
        if case == "velocity":                          # the closed loop built from scratch
            A = _dense_modal(sec.omega, sec.zeta, sec._b, sec._Cq, sec._Cv, sec.D,
                             np.array([float(g)]))
        else:
            A = K.state_matrix(float(g))
        dense, radius = _condition_radius(A)
        c = np.abs(s[:, None] - dense[None, :])
        r, k = linear_sum_assignment(c)
        assert np.all(c[r, k] <= 10.0 * radius[k] + 1e-11 * np.abs(dense[k])), (case, g)
        single = sec.roots(*sec.poles(float(g)))
        err, _, _ = _match(s, single)
        assert err < 1e-10, (case, g)


def test_stacked_poles_with_a_gain_in_the_algebraic_loop_form_each_matrix():
    """Acceleration feedback through a static gain: 1 + g D_v D depends on g, the
    closed-loop matrix is not affine in g; each gain's matrix is formed and the roots
    are those of python-control's feedback loop."""
    control = pytest.importorskip("control")
    from beamavc.lti.plant import plant

    m = LumpedBeam(n_elements=4)
    loop = as_loop(m, **CASES["acceleration"])
    sec, _ = secular_problem(loop.kernel)
    assert float(np.dot(sec.Dv, sec.D)) != 0.0
    gains = np.array([0.1, 1.0, 5.0]) * loop.kernel.gain_scale()
    delta, oidx, ok = sec.stacked_poles(gains)
    assert ok.all()
    P = plant(m, 1, 4, "acceleration").to_control()
    for g, d, o in zip(gains, delta, oidx):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = control.feedback(P, float(g)).poles()
        err, _, _ = _match(sec.roots(d, o), ref)
        assert err < 1e-8


@pytest.mark.parametrize("case", ["velocity", "pd", "lti"])
def test_affine_secular_function_is_one_plus_the_loop_gain(case):
    """f0 + g f1 = delta (1 + sum_j (K_f + g K_v)_j(s) P_j(s)) at points off the poles:
    P_j the plant to each signal the controller reads (displacement, velocity) from
    its state space, K from the controller's (python-control's evaluation); f' against
    a central difference of that reference."""
    control = pytest.importorskip("control")
    from beamavc.lti.plant import plant

    m = LumpedBeam(n_elements=6)
    loop = as_loop(m, **CASES[case])
    K = loop.kernel
    sec, _ = secular_problem(K)
    Ps = [plant(m, 1, 6, q).to_control() for q in K.signals]

    def ss(sys):
        return None if sys is None else control.ss(sys.A, sys.B, sys.C, sys.D)

    kf, kv = ss(K.fixed), ss(K.variable)

    def F(s, g):
        row = g * np.atleast_1d(np.asarray(kv(s))).ravel()
        if kf is not None:
            row = row + np.atleast_1d(np.asarray(kf(s))).ravel()
        return 1.0 + sum(complex(r) * complex(P(s)) for r, P in zip(row, Ps))

    rng = np.random.default_rng(3)
    oidx = rng.integers(0, sec.n, 8)
    delta = (0.05 + 0.1 * rng.random(8)) * np.abs(sec.origin[oidx]) * np.exp(
        2j * np.pi * rng.random(8))
    f0, f1, d0, d1 = sec.affine(delta, oidx)
    for g in (0.5 * K.gain_scale(), 20.0 * K.gain_scale()):
        for i in range(8):
            s = sec.origin[oidx[i]] + delta[i]
            Fs = F(s, g)
            assert abs(f0[i] + g * f1[i] - delta[i] * Fs) <= 1e-9 * abs(delta[i]) * (
                1 + abs(Fs - 1))
            h = 1e-6 * abs(delta[i])
            dref = ((delta[i] + h) * F(s + h, g) - (delta[i] - h) * F(s - h, g)) / (2 * h)
            assert abs(d0[i] + g * d1[i] - dref) <= 1e-5 * (1 + abs(Fs - 1) + abs(dref))


def test_newton_from_anchors_holds_the_roots_that_do_not_move():
    """Anchored Newton (each root's last evaluated point, f affine in g there): at a
    nearby gain the roots whose step from the anchor is below the tolerance are taken
    without evaluation; the set equals plain Newton's and numpy's dense eigenvalues."""
    loop = as_loop(LumpedBeam(n_elements=100))
    K = loop.kernel
    sec, _ = secular_problem(K)
    g0 = 2.0 * K.gain_scale()
    delta, oidx = sec.poles(g0)
    delta, conv = sec.newton(delta, oidx, g0)
    assert conv.all()
    anchors = sec._anchors
    g1 = g0 * (1 + 1e-7)
    calls = []
    orig = sec.evaluate

    def counted(d, o, g, **kw):
        calls.append(np.size(d))
        return orig(d, o, g, **kw)

    sec.evaluate = counted
    new, ok = sec.newton(delta, oidx, g1, anchors=anchors)
    del sec.evaluate
    assert ok.all() and 0 < (calls[0] if calls else 0) < sec.n      # some held, some not
    plain, ok2 = sec.newton(delta, oidx, g1)
    assert ok2.all()
    s_new, s_plain = sec.roots(new, oidx), sec.roots(plain, oidx)
    ok = _resolved(sec, s_plain)
    rel = np.abs(s_new - s_plain) / np.abs(s_plain)
    assert np.max(rel[ok]) < 1e-10
    err, r, k = _match(s_new, np.linalg.eigvals(K.state_matrix(g1)))
    assert np.max((np.abs(s_new[r] - np.linalg.eigvals(K.state_matrix(g1))[k])
                   / np.abs(s_new[r]))[_resolved(sec, s_new)[r]]) < 1e-7
