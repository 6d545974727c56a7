"""Issue 28: the all-poles solve at one gain, fast at N = 10^4 (secular equation).

What changed and what each test checks it against (independent references):

* real points' modal sums in real arithmetic -> the textbook complex sum, written
  out here, to the rounding of the sum of |terms|;
* Newton's stall rule, the near-gain solve from the last solve's anchors and the
  shared problems -> numpy's dense eigenvalues of the assembled closed loop, each
  pole within the dense method's own first-order bound (n eps ||A||_F times its
  condition number 1 / |y^H x|, Wilkinson) plus the certificate's accuracy;
* the duplicate test (k-d tree, second-nearest pole for the crowd) -> all pairwise
  distances by brute force, the rule of its docstring;
* the critical gain and the gain margin at N = 1000 -> the dense eigenvalues just
  below and just above it (stable / unstable).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from beamavc import FEBeam, LumpedBeam
from beamavc.control import (
    FeedbackLoop,
    LTIController,
    PDController,
    VelocityFeedback,
    all_margins,
    critical_gain,
)
from beamavc.control import secular as S
from beamavc.control._secular_shared import forget
from beamavc.control.damping_laws import PositivePositionFeedback
from beamavc.control.loop import as_loop
from beamavc.control.protocol import static_gain
from beamavc.control.secular import CLUSTER, SecularProblem, _pole_residue, secular_problem
from beamavc.models.damping import ModalDamping

EPS = np.finfo(float).eps

CONTROLLERS = {
    "velocity": dict(quantity="velocity"),
    "pd": dict(quantity="velocity", controller=PDController(400.0, 50.0)),
    "ppf": dict(quantity="displacement",
                controller=PositivePositionFeedback(1.0, 2 * np.pi * 30.0, 0.1)),
    "lti": dict(quantity="velocity",
                controller=LTIController.from_tf([1.0, 30.0], [1.0, 50.0, 1e4])),
}


def _models():
    return {
        "lumped50": LumpedBeam(n_elements=50),
        "lumped300": LumpedBeam(n_elements=300),
        "fe30": FEBeam(n_elements=30),
        # proportional but not Rayleigh: a damping ratio per mode, none overdamped
        "lumped80_modal": LumpedBeam(n_elements=80,
                                     damping=ModalDamping((0.02, 0.005, 0.03, 0.01))),
    }


def _dense_with_bounds(A):
    """Dense eigenvalues of A and each one's first-order rounding bound."""
    lam, left, right = sla.eig(A, left=True, right=True)
    cos = np.abs(np.einsum("ij,ij->j", left.conj(), right))
    cos /= np.linalg.norm(left, axis=0) * np.linalg.norm(right, axis=0)
    bound = A.shape[0] * EPS * np.linalg.norm(A) / np.maximum(cos, 1e-300)
    return lam, bound


def _crowded(sec, s):
    """Roots inside a cluster of open-loop poles (the -1/beta accumulation of
    overdamped modes: neither method resolves the individual roots there)."""
    d = np.abs(s[:, None] - sec.origin[None, :])
    return np.sum(d <= 10 * CLUSTER * np.abs(s)[:, None], axis=1) >= 2


def _assert_equal_to_dense(sec, s, A):
    lam, bound = _dense_with_bounds(A)
    assert s.size == lam.size == sec.n
    c = np.abs(s[:, None] - lam[None, :])
    r, k = linear_sum_assignment(c)
    gap = c[r, k]
    # ours: converged to 1e-8 |s| at worst (the certificate's rule), 1e-12 |s| typically
    tol = bound[k] + 1e-8 * np.abs(lam[k]) + 1e-300
    crowd = _crowded(sec, s)[r]
    assert (~crowd).sum() >= min(10, s.size // 2)
    worst = np.max(gap[~crowd] / tol[~crowd])
    assert worst <= 1.0, worst
    # inside a cluster: the same number of poles, each within the cluster's width
    assert np.all(gap[crowd] <= 10 * CLUSTER * np.abs(lam[k][crowd]) + tol[crowd])


@pytest.mark.parametrize("model", sorted(_models()))
@pytest.mark.parametrize("law", sorted(CONTROLLERS))
def test_poles_at_one_gain_are_the_dense_eigenvalues(model, law):
    loop = as_loop(_models()[model], **CONTROLLERS[law])
    K = loop.kernel
    sec, why = secular_problem(K)
    assert sec is not None, why
    for g in (0.4 * K.gain_scale(), 2.0 * K.gain_scale()):
        out = sec.poles(g)
        assert out is not None, (model, law, g)
        _assert_equal_to_dense(sec, sec.roots(*out), K.state_matrix(g))


def test_near_gain_solve_from_anchors_is_the_fresh_solve_with_fewer_evaluations():
    """The check beside a computed gain (all_margins' gain bound at g (1 +- 1e-6)):
    Newton from the roots and anchors of the nearby solve, every pole the dense one,
    and fewer evaluations than a solve from scratch."""
    loop = as_loop(LumpedBeam(n_elements=300))
    K = loop.kernel
    forget()
    sec, _ = secular_problem(K)
    g = 0.8 * K.gain_scale()
    assert sec.poles(g) is not None
    count = {"roots": 0}
    orig = SecularProblem.evaluate

    def counted(self, delta, *a, **k):
        count["roots"] += np.size(delta)
        return orig(self, delta, *a, **k)

    SecularProblem.evaluate = counted
    try:
        near = sec.poles(g * (1 + 1e-6))
        near_count = count["roots"]
        count["roots"] = 0
        forget()
        fresh_sec = secular_problem(as_loop(LumpedBeam(n_elements=300)).kernel)[0]
        assert fresh_sec is not sec
        fresh = fresh_sec._direct(g * (1 + 1e-6), S.CERTIFY_MODES)
        fresh_count = count["roots"]
    finally:
        SecularProblem.evaluate = orig
    assert near is not None and fresh is not None
    A = K.state_matrix(g * (1 + 1e-6))
    _assert_equal_to_dense(sec, sec.roots(*near), A)
    _assert_equal_to_dense(fresh_sec, fresh_sec.roots(*fresh), A)
    assert near_count < 0.5 * fresh_count, (near_count, fresh_count)


def test_loops_of_the_same_data_share_one_problem():
    model = LumpedBeam(n_elements=40)
    a = FeedbackLoop(model, VelocityFeedback(1.0), 1, 40, "velocity")
    b = FeedbackLoop(model, VelocityFeedback(3.0), 1, 40, "velocity")
    c = FeedbackLoop(model, PDController(300.0, 1.0), 1, 40, "velocity")
    d = FeedbackLoop(model, VelocityFeedback(1.0), 1, 20, "velocity")
    sa, sb = secular_problem(a.kernel)[0], secular_problem(b.kernel)[0]
    assert sa is sb                                      # the scanned gain is the same g
    assert secular_problem(c.kernel)[0] is not sa        # another controller
    assert secular_problem(d.kernel)[0] is not sa        # another sensor row
    g = 0.5 * a.kernel.gain_scale()
    assert np.array_equal(sa.roots(*sa.poles(g)), sb.roots(*sb.poles(g)))
    _assert_equal_to_dense(sb, sb.roots(*sb.poles(g)), b.kernel.state_matrix(g))
    # the margins' frequency grid too: the second loop's is the first's, which is the
    # grid computed from scratch on a third loop of the same data
    from beamavc.control.analysis.margins import loop_response_grid

    ga = loop_response_grid(a.kernel)
    assert loop_response_grid(b.kernel) is ga
    assert loop_response_grid(d.kernel) is not ga
    forget()
    fresh = loop_response_grid(FeedbackLoop(model, VelocityFeedback(2.0), 1, 40,
                                            "velocity").kernel)
    assert fresh is not ga
    for u, v in zip(fresh, ga):
        assert np.array_equal(u, v)


def _modal(m, seed, overdamped):
    rng = np.random.default_rng(seed)
    omega = np.sort(rng.uniform(1.0, 50.0, m)) * np.arange(1, m + 1)
    zeta = rng.uniform(0.002, 0.5, m)
    if overdamped:
        k = rng.random(m) < 0.5
        zeta[k] = rng.uniform(1.01, 40.0, k.sum())
    return omega, zeta, rng.normal(size=m), rng.normal(size=m)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(0, 2**31 - 1), st.booleans(), st.sampled_from([0, 1]))
def test_modal_sums_at_real_points_are_the_complex_sum(m, seed, overdamped, q):
    """Real arithmetic on the real axis: the textbook complex sum to the rounding of
    the sum of |terms| (points beside every pole included)."""
    omega, zeta, b, c = _modal(m, seed, overdamped)
    Cq, Cv = (c[None, :], np.zeros((1, m))) if q == 0 else (np.zeros((1, m)), c[None, :])
    sec = SecularProblem(omega, zeta, b, Cq, Cv, np.zeros(1), _pole_residue(None, 1),
                         _pole_residue(static_gain([[1.0]]), 1), None, static_gain([[1.0]]))
    rng = np.random.default_rng(seed + 1)
    real = np.flatnonzero(sec.origin.imag == 0)
    x = np.concatenate([sec.origin.real[real] * (1 + 1e-7 * rng.normal(size=real.size)),
                        -rng.uniform(0, 3 * omega.max(), 20)])
    md = np.concatenate([sec.omode[real], rng.integers(-1, m, 20)])
    TB, TdB = sec._modal_sums(x.astype(complex), md)
    lp, lm = sec.lp[None, :], sec.lm[None, :]
    T = 1.0 / ((x[:, None] - lp) * (x[:, None] - lm))
    dT = -(2 * x[:, None] - lp - lm) * T * T
    own = md >= 0
    T[np.flatnonzero(own), md[own]] = 0.0
    dT[np.flatnonzero(own), md[own]] = 0.0
    B = sec._bqv
    for got, ref in ((TB, T @ B), (TdB, dT @ B)):
        scale = np.abs(T if got is TB else dT) @ np.abs(B)
        assert np.all(np.abs(got - ref) <= 8 * m * EPS * scale + 1e-300)
        assert np.all(got.imag == 0)                  # real on the real axis, exactly


def _brute_pairs(sec, s, err):
    """The rule of ``_duplicates`` by all pairwise distances."""
    n = s.size
    D = np.abs(s[:, None] - s[None, :])
    np.fill_diagonal(D, np.inf)
    j = np.argmin(D, axis=1)
    dj = D[np.arange(n), j]
    close = np.flatnonzero(dj <= 10.0 * (err + err[j]) + 8 * EPS * np.abs(s))
    pairs = {(max(i, int(j[i])), min(i, int(j[i]))) for i in close}
    out = set()
    for i, k in pairs:
        r = CLUSTER * abs(s[i])
        crowd = np.sum(np.abs(s[i] - sec.origin) <= r)
        d = abs(s[i] - s[k])
        real_double = d == 0 and s[i].imag == 0
        excused = crowd >= 2 and d <= r and s[i].real < -1e-3 * abs(s[i]) and not real_double
        if not excused:
            out.add((i, k))
    return out


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(1e-12, 1e-4))
def test_duplicates_are_the_brute_force_rule(seed, rel_err):
    """The k-d tree pairs and the crowd test by the second-nearest pole: the pairs of
    the docstring's rule, on roots with clusters, exact doubles and isolated ones."""
    rng = np.random.default_rng(seed)
    m = 60
    omega = np.sort(rng.uniform(1.0, 10.0, m)).cumsum() * 10
    zeta = np.where(rng.random(m) < 0.6, rng.uniform(2.0, 50.0, m), rng.uniform(0.01, 0.5, m))
    sec = SecularProblem(omega, zeta, rng.normal(size=m), np.zeros((1, m)),
                         rng.normal(size=(1, m)), np.zeros(1), _pole_residue(None, 1),
                         _pole_residue(static_gain([[1.0]]), 1), None, static_gain([[1.0]]))
    s = sec.origin * (1 + rel_err * rng.normal(size=sec.n))
    s[sec.origin.imag == 0] = s[sec.origin.imag == 0].real            # real stay real
    dup = rng.choice(sec.n, 4, replace=False)
    s[dup[1]] = s[dup[0]]                                             # an exact double
    s = s.astype(complex)
    err = np.abs(s) * rel_err * rng.uniform(0.1, 10.0, sec.n)
    got = {tuple(p) for p in sec._duplicates(s, err).tolist()}
    # ties (two roots equidistant from a third) may pick either nearest: compare the
    # pairs whose nearest root is unique
    D = np.abs(s[:, None] - s[None, :])
    np.fill_diagonal(D, np.inf)
    srt = np.sort(D, axis=1)
    unique_nn = srt[:, 0] < srt[:, 1]
    ref = _brute_pairs(sec, s, err)
    def keep(ps):
        return {p for p in ps if unique_nn[p[0]] and unique_nn[p[1]]}

    assert keep(got) == keep(ref)


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 30), st.integers(0, 2**31 - 1), st.floats(1e-2, 30.0))
def test_random_modal_loops_every_root_is_a_pole(m, seed, gain):
    """Random modal data (under- and overdamped modes), random gain: n certified roots,
    each the dense eigenvalue within its bound, as many roots on the real axis (to
    1e-12 |s|) as the dense method finds real eigenvalues."""
    omega, zeta, b, c = _modal(m, seed, True)
    row = np.array([gain])
    sec = SecularProblem(omega, zeta, b, np.zeros((1, m)), c[None, :], np.zeros(1),
                         _pole_residue(None, 1), _pole_residue(static_gain([[1.0]]), 1),
                         None, static_gain([[1.0]]))
    out = sec.poles(gain)
    assert out is not None
    s = sec.roots(*out)
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -np.diag(omega ** 2)
    A[m:, m:] = -np.diag(2 * zeta * omega) - np.outer(b, row * c)
    _assert_equal_to_dense(sec, s, A)
    lam, _ = _dense_with_bounds(A)
    # near a real-axis collision (a pair about to split) the count is not decided
    near_axis = np.abs(lam.imag) <= 1e-6 * np.abs(lam)
    if np.all((lam.imag == 0) | ~near_axis):
        assert np.sum(np.abs(s.imag) <= 1e-12 * np.abs(s)) == np.sum(lam.imag == 0)


@pytest.mark.slow
def test_critical_gain_and_margins_at_n1000_bracketed_by_dense_eigenvalues():
    """N = 1000 (2000 states, every mode): the critical gain of the secular path is
    where the dense eigenvalues change from stable to unstable (within 1e-6), and the
    gain margin at 0.4 x it, times that gain, is the same gain."""
    model = LumpedBeam(n_elements=1000)
    loop = FeedbackLoop(model, VelocityFeedback(1.0), 1, 1000, "velocity")
    c = critical_gain(loop)
    assert c.path == "secular"
    K = loop.kernel

    def stable(g):
        return bool(np.max(np.linalg.eigvals(K.state_matrix(g)).real) < 0)

    assert stable(c.gain * (1 - 1e-6)) and not stable(c.gain * (1 + 1e-6))
    g0 = 0.4 * c.gain
    m = all_margins(FeedbackLoop(model, VelocityFeedback(g0), 1, 1000, "velocity"))
    assert m.stable
    assert m.gain_margin * g0 == pytest.approx(c.gain, rel=1e-6)


def test_fe_pd_loop_with_real_doubles_in_the_cluster_is_certified():
    """FE N = 400 (1600 states, 787 modes overdamped) under PD at 1.7 x the gain scale:
    the exact real sums keep two roots merged inside the -1/beta cluster on the real
    axis, where the Aberth step left them unresolved (no certificate, the gain
    continuation took 11 s); the solve retried in complex arithmetic certifies the set,
    which is the dense one."""
    loop = as_loop(FEBeam(n_elements=400), **CONTROLLERS["pd"])
    K = loop.kernel
    forget()
    sec, _ = secular_problem(K)
    g = 1.7 * K.gain_scale()
    out = sec._direct(g, S.CERTIFY_MODES)
    assert out is not None
    _assert_equal_to_dense(sec, sec.roots(*out), K.state_matrix(g))


def test_complex_sums_is_scoped_and_the_locus_uses_it():
    """The continuation sums at real points in complex arithmetic (its rounding lets
    merged real roots leave the axis); the flag is restored after, also on an error."""
    from beamavc import LumpedBeam
    from beamavc.control._secular_real import complex_sums
    from beamavc.control.loop import as_loop
    from beamavc.control.secular import secular_problem

    sec, _ = secular_problem(as_loop(LumpedBeam(n_elements=30)).kernel)
    seen = []
    real = sec._modal_sums

    def spy(s, md):
        seen.append(sec.__dict__.get("_real_axis", True))
        return real(s, md)

    sec._modal_sums = spy
    try:
        assert sec.locus(np.array([0.0, 10.0, 20.0])) is not None
        assert seen and not any(seen)                     # complex arithmetic throughout
        assert sec.__dict__.get("_real_axis", True)       # ... and restored
        with pytest.raises(RuntimeError), complex_sums(sec):
            raise RuntimeError("inside")
        assert sec.__dict__.get("_real_axis", True)
    finally:
        del sec._modal_sums


def test_a_problem_solves_one_call_at_a_time():
    """A loop's kernel caches its secular problem, and a loop may be used from several
    threads: the solves keep their last iteration's state on the problem (anchors,
    errors), so they hold its lock. While this thread holds it, another thread's poles()
    waits; after, it gives the serial answer."""
    import threading

    from beamavc import LumpedBeam
    from beamavc.control._secular_shared import lock_of
    from beamavc.control.loop import as_loop
    from beamavc.control.secular import secular_problem

    sec, _ = secular_problem(as_loop(LumpedBeam(n_elements=40)).kernel)
    ref = sec.roots(*sec.poles(50.0))
    got = {}
    worker = threading.Thread(target=lambda: got.setdefault("r", sec.roots(*sec.poles(80.0))))
    with lock_of(sec):
        worker.start()
        worker.join(0.5)
        assert worker.is_alive() and "r" not in got         # waiting for the lock
    worker.join(60)
    assert not worker.is_alive()
    delta, oidx = sec.poles(50.0)                  # newton: analyses call it directly
    newton = threading.Thread(target=lambda: got.setdefault("n", sec.newton(delta, oidx,
                                                                            50.0)))
    with lock_of(sec):
        newton.start()
        newton.join(0.5)
        assert newton.is_alive() and "n" not in got
    newton.join(60)
    assert np.all(got["n"][1])
    dense = np.linalg.eigvals(as_loop(LumpedBeam(n_elements=40)).kernel.state_matrix(80.0))
    assert np.allclose(np.sort_complex(got["r"]), np.sort_complex(dense), rtol=1e-8,
                       atol=1e-8 * np.max(np.abs(dense)))
    assert np.array_equal(sec.roots(*sec.poles(50.0)), ref)



def test_a_loop_that_ran_an_analysis_still_pickles():
    """Its kernel caches the secular problem; the problem's lock lives outside it, so the
    loop still goes to a process pool (robust workers) after a critical gain."""
    import pickle

    from beamavc import FeedbackLoop, LumpedBeam, VelocityFeedback
    from beamavc.control import all_margins, critical_gain

    loop = FeedbackLoop(LumpedBeam(n_elements=400), VelocityFeedback(1.0), 1, 400,
                        "velocity")
    gain = critical_gain(loop).gain
    all_margins(loop)
    back = pickle.loads(pickle.dumps(loop))
    assert critical_gain(back).gain == pytest.approx(gain, rel=1e-12)
