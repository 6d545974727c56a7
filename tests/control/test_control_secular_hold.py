"""Root locus by secular continuation with certified holds (control/_secular_bounds.py).

References: numpy/scipy eigenvalues of the assembled closed-loop state matrix (with
their condition numbers for the tolerance), the secular function summed term by term
here from the modal data, and Newton iterated to convergence from scratch.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from beamavc import FEBeam, LumpedBeam
from beamavc.control import PDController, critical_gain
from beamavc.control._secular_bounds import anchor_bounds, certified_hold, origin_anchors
from beamavc.control.damping_laws import PositivePositionFeedback
from beamavc.control.loop import as_loop
from beamavc.control.secular import SecularProblem, secular_problem

EPS = np.finfo(float).eps


def _dense_with_bound(A):
    """Eigenvalues of A and per eigenvalue the dense method's error bound: backward
    error O(n) eps ||A|| (QR) times the eigenvalue's condition 1 / |y^H x|."""
    lam, yl, xr = sla.eig(A, left=True, right=True)
    yl /= np.linalg.norm(yl, axis=0)
    xr /= np.linalg.norm(xr, axis=0)
    kappa = 1.0 / np.maximum(np.abs(np.sum(yl.conj() * xr, axis=0)), 1e-300)
    return lam, A.shape[0] * EPS * np.linalg.norm(A, 2) * kappa


def _check_equal_to_dense(s, A):
    """Every root matched one-to-one to a dense eigenvalue within the dense bound plus
    100 x the locus' own convergence tolerance (1e-12 |s|)."""
    lam, bound = _dense_with_bound(A)
    assert s.size == lam.size
    c = np.abs(s[:, None] - lam[None, :])
    r, k = linear_sum_assignment(c)
    tol = bound[k] + 1e-10 * np.abs(lam[k])
    bad = c[r, k] > tol
    assert not bad.any(), (np.max(c[r, k] / tol), lam[k][bad][:5], s[r][bad][:5])


LOOPS = {
    "lumped velocity": (lambda n: LumpedBeam(n_elements=n), {}),
    "lumped pd": (lambda n: LumpedBeam(n_elements=n),
                  dict(quantity="velocity", controller=PDController(400.0, 50.0))),
    "fe ppf": (lambda n: FEBeam(n_elements=n),
               dict(quantity="displacement",
                    controller=PositivePositionFeedback(1.0, 300.0, 0.2))),
    "fe velocity": (lambda n: FEBeam(n_elements=n), {}),
}


@pytest.mark.parametrize("name,n", [("lumped velocity", 50), ("lumped velocity", 200),
                                    ("lumped pd", 60), ("fe ppf", 30),
                                    ("fe velocity", 40)])
def test_locus_poles_are_the_dense_eigenvalues_past_the_critical_gain(name, n):
    make, kw = LOOPS[name]
    loop = as_loop(make(n), **kw)
    K = loop.kernel
    sec, why = secular_problem(K)
    assert sec is not None, why
    crit = critical_gain(loop).gain
    top = 3.0 * crit if crit else 30.0 * K.gain_scale()
    gains = np.concatenate([[0.0], np.geomspace(1e-3, 1.0, 40) * top])
    path = sec.locus(gains)
    assert path is not None
    for i in (5, 20, 30, 40):              # small gains, below and past the critical one
        _check_equal_to_dense(sec.roots(*path[i]), K.state_matrix(float(gains[i])))


def _problem(omega, zeta, b, cv, cq=None):
    """A velocity (or displacement + velocity) loop ``1 + g P`` on explicit modal data."""
    m = omega.size
    cq = np.zeros(m) if cq is None else cq
    empty = (np.zeros(0, complex), np.zeros((0, 1), complex), np.zeros(1))
    var = (np.zeros(0, complex), np.zeros((0, 1), complex), np.ones(1))
    return SecularProblem(omega, zeta, b, cq[None, :], cv[None, :], np.zeros(1), empty, var,
                          None, None)


def _dense(sec, g):
    m = sec.m
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -np.diag(sec.omega ** 2)
    A[m:, m:] = -np.diag(2 * sec.zeta * sec.omega)
    B = np.concatenate([np.zeros(m), sec._b])
    C = np.concatenate([sec._Cq[0], sec._Cv[0]])
    return A - g * np.outer(B, C)


def test_a_root_that_a_naive_hold_would_take_is_evaluated():
    """Two modes 1e-8 apart with large participation: a gain step moves the roots by
    ~1e-9 |s|, a free Newton step (a naive rule holds steps below 1e-8 |s|) lands
    farther from the root than the tolerance, and the certified rule evaluates it;
    every root it holds is within its certified error of Newton's converged root."""
    omega = np.array([1.0, 1.0 + 1e-8, 2.0, 3.7, 5.1])
    zeta = np.full(5, 1e-3)
    b = np.ones(5)
    cv = np.array([1.0, 1.0, 1e-9, 1e-9, 1e-9])
    sec = _problem(omega, zeta, b, cv)
    oidx = np.arange(sec.n)
    g0 = 1e-9
    d0, ok = sec.newton(np.zeros(sec.n, complex), oidx, g0, max_iter=60)
    assert ok.all()
    anchors = sec._anchors
    g1 = 2e-9
    truth, ok = sec.newton(d0, oidx, g1, max_iter=60)
    assert ok.all()
    s_true = sec.roots(truth, oidx)
    lam = np.linalg.eigvals(_dense(sec, g1))
    assert np.max(np.min(np.abs(s_true[:, None] - lam[None, :]), axis=1)) < 1e-9
    scale = np.abs(sec.origin)
    tol = 1e-12 * scale
    held, new, err = certified_hold(sec, anchors, oidx, g1, tol)
    a_point, a_at, a_parts, _ = anchors
    fa = a_parts[0] + (g1 - a_at) * a_parts[1]
    da = a_parts[2] + (g1 - a_at) * a_parts[3]
    free = sec.roots(a_point - fa / da, oidx)
    naive = np.abs(fa / da) <= 1e-8 * scale
    wrong = naive & (np.abs(free - s_true) > tol)
    assert wrong.any()                          # the case: a naive hold is wrong here
    assert not (held & wrong).any()             # ... and ours evaluates those roots
    assert held.any()                           # the far, weakly coupled modes are held
    hs = sec.roots(new, oidx)[held]
    assert np.all(np.abs(hs - s_true[held]) <= err[held] + 4 * EPS * scale[held])
    # and Newton from these anchors gives the converged roots
    got, ok = sec.newton(d0, oidx, g1, anchors=anchors)
    assert ok.all()
    assert np.all(np.abs(sec.roots(got, oidx) - s_true) <= 1e-10 * scale)


def test_origin_anchors_are_f_at_the_open_loop_poles():
    """f(0) and f'(0) about every origin at any gain, from the cached evaluation at
    g = 0 and its slope, equal a fresh evaluation at that gain."""
    loop = as_loop(LumpedBeam(n_elements=20))
    sec, _ = secular_problem(loop.kernel)
    point, at, parts, valid = origin_anchors(sec)
    assert valid.all() and not np.any(point) and not np.any(at)
    g = 3.0 * loop.kernel.gain_scale()
    f, df = sec.evaluate(np.zeros(sec.n, complex), np.arange(sec.n), g)
    assert np.allclose(parts[0] + g * parts[1], f, rtol=1e-12, atol=0)
    assert np.allclose(parts[2] + g * parts[3], df, rtol=1e-12, atol=1e-14 * np.abs(df).max())


def test_anchor_bounds_bound_the_plant_on_the_disc():
    """|P|, |P'|, |P''| sampled on the boundary of each anchor's disc (the plant without
    the root's own mode, summed here term by term) stay below the bounds."""
    loop = as_loop(LumpedBeam(n_elements=12), quantity="displacement",
                   controller=PDController(1.0, 0.1))
    sec, _ = secular_problem(loop.kernel)
    oidx = np.arange(sec.n)
    rng = np.random.default_rng(3)
    delta = 1e-4 * np.abs(sec.origin) * np.exp(2j * np.pi * rng.random(sec.n))
    b = anchor_bounds(sec, delta, oidx)
    assert b["ok"].all()
    z = sec.origin[oidx] + delta
    for t in np.linspace(0, 2 * np.pi, 7, endpoint=False):
        s = z + b["rho"] * np.exp(1j * t)
        for c in range(sec.bq.shape[1]):
            v = [np.zeros(sec.n, complex) for _ in range(3)]
            for j in range(sec.m):
                own = sec.omode[oidx] == j
                a, bb = s - sec.lp[j], s - sec.lm[j]
                T = 1 / (a * bb)
                u = 1 / a + 1 / bb
                T1 = -T * u
                T2 = T * (u * u + 1 / a ** 2 + 1 / bb ** 2)
                num = sec.bq[j, c] + s * sec.bv[j, c]
                terms = (num * T, sec.bv[j, c] * T + num * T1, 2 * sec.bv[j, c] * T1 + num * T2)
                for i in range(3):
                    v[i] += np.where(own, 0.0, terms[i])
            v[0] += sec.D[c]
            for i in range(3):
                assert np.all(np.abs(v[i]) <= b["P"][i, :, c] * (1 + 1e-9))


HELD = []


@settings(max_examples=25, deadline=None)
@given(st.integers(3, 8), st.integers(0, 2 ** 31 - 1),
       st.lists(st.floats(-3.0, 0.5), min_size=2, max_size=12))
def test_locus_on_random_gain_sequences_gives_every_root(m, seed, log_steps):
    """Random modal data (couplings over eight decades, so that some roots barely
    move and are held), random ascending gains: at every gain each root (held or
    evaluated) makes the secular function small against the sum of its terms'
    moduli, the n roots are distinct, and they are the dense eigenvalues."""
    import beamavc.control._secular_bounds as bounds

    rng = np.random.default_rng(seed)
    omega = np.sort(rng.uniform(1.0, 50.0, m))
    zeta = rng.uniform(1e-3, 0.2, m)
    b = rng.uniform(-1.0, 1.0, m)
    cv = rng.choice([-1.0, 1.0], m) * 10.0 ** rng.uniform(-8.0, 0.0, m)
    sec = _problem(omega, zeta, b, cv)
    gains = np.concatenate([[0.0], np.cumsum(10.0 ** np.asarray(log_steps))])
    held = []
    hold = bounds.certified_hold

    def counted(*a):
        out = hold(*a)
        held.append(int(out[0].sum()))
        return out

    bounds.certified_hold = counted
    try:
        path = sec.locus(gains)
    finally:
        bounds.certified_hold = hold
    HELD.append(sum(held))
    if path is None:                    # not certified: the callers take dense eigenvalues
        return
    def f_terms(delta, oidx, g):
        """delta F(o + delta) summed term by term here, and the sum of the moduli."""
        s = sec.roots(delta, oidx)
        num = (b * cv)[None, :] * s[:, None]
        own = sec.omode[oidx]
        with np.errstate(divide="ignore", invalid="ignore"):   # the own term: below
            T = 1.0 / ((s[:, None] - sec.lp[None, :]) * (s[:, None] - sec.lm[None, :]))
            terms = g * num * T * delta[:, None]
        k = np.flatnonzero(own >= 0)
        terms[k, own[k]] = g * num[k, own[k]] / (s[k] - sec.partner[oidx[k]])
        return delta + terms.sum(axis=1), np.abs(delta) + np.abs(terms).sum(axis=1)

    for g, (delta, oidx) in zip(gains, path):
        s = sec.roots(delta, oidx)
        F, size = f_terms(delta, oidx, g)
        h = 1e-7 * np.abs(s)
        dF = (f_terms(delta + h, oidx, g)[0] - f_terms(delta - h, oidx, g)[0]) / (2 * h)
        # |f| at rounding level of its terms, or within 1e-10 |s| of a root (Newton's
        # tolerance 1e-12 |s| with margin)
        assert np.all(np.abs(F) <= 1e-8 * size + 1e-10 * np.abs(s) * np.abs(dF))
        D = np.abs(s[:, None] - s[None, :])
        np.fill_diagonal(D, np.inf)
        assert D.min() > 0
        _check_equal_to_dense(s, _dense(sec, g))


def test_the_random_gain_sequences_exercised_the_hold():
    """The property test above held roots (it checks held ones, not only evaluated)."""
    if not HELD:
        pytest.skip("run with the property test")
    assert sum(HELD) > 0
