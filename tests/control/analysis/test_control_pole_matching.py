"""Issue 28: nearest-neighbour pole matching, the best gain on the band's branches, and
the secular poles of large loops - each against an independent reference.

References: scipy's ``linear_sum_assignment`` (the minimum-cost assignment the
matcher replaces), the best gain of the objective on *every* closed-loop pole
(dense eigenvalues below 600 states, matched by assignment), and numpy's dense
eigenvalues of the closed-loop state matrix.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from beamavc import Beam, FEBeam, LumpedBeam
from beamavc.control import FeedbackLoop, PDController, VelocityFeedback
from beamavc.control.analysis import margins as M
from beamavc.control.analysis.modal_damping import match, track
from beamavc.control.secular import CLUSTER, secular_problem


def _cost(a, b, scale=None):
    c = np.abs(a[:, None] - b[None, :])
    return c if scale is None else c / scale[:, None]


@pytest.mark.parametrize("seed", range(6))
def test_match_is_the_minimum_cost_assignment(seed):
    """Conflict-free or small: the same total cost as the assignment problem."""
    rng = np.random.default_rng(seed)
    n = 40
    a = rng.normal(size=n) + 1j * rng.normal(size=n)
    b = np.concatenate([a + 0.3 * (rng.normal(size=n) + 1j * rng.normal(size=n)),
                        rng.normal(size=7) + 1j * rng.normal(size=7)])
    scale = np.abs(a) + 0.1
    r, c = match(a, b, scale)
    r0, c0 = linear_sum_assignment(_cost(a, b, scale))
    assert np.unique(c).size == n
    cost = _cost(a, b, scale)
    assert cost[r, c].sum() == pytest.approx(cost[r0, c0].sum(), rel=1e-12)
    # track: the same reordering as the assignment of prev to cur
    perm = rng.permutation(n)
    cur = (a + 1e-3 * rng.normal(size=n))[perm]
    assert np.array_equal(track(a, cur), cur[linear_sum_assignment(_cost(a, cur))[1]])


def test_match_large_conflicting_cluster_is_one_to_one_and_nearly_optimal():
    """Above ASSIGN_ABOVE a real-axis cluster (overdamped modes) is resolved greedily:
    one-to-one, and every point off the cluster keeps its assignment partner."""
    rng = np.random.default_rng(1)
    iso = -0.01 * np.arange(1, 301) + 1j * 10.0 * np.arange(1, 301)
    clu = -1000.0 - 1e-3 * rng.random(400)
    a = np.concatenate([iso, clu])
    b = np.concatenate([iso * (1 + 1e-4), clu + 1e-4 * rng.normal(size=400),
                        -5.0 - rng.random(100)])
    scale = np.abs(a)
    assert a.size * b.size > 250_000
    r, c = match(a, b, scale)
    assert np.unique(c).size == a.size
    r0, c0 = linear_sum_assignment(_cost(a, b, scale))
    assert np.array_equal(c[:300], c0[:300])           # the isolated poles: identical
    assert np.all(np.abs(b[c[300:]] + 1000.0) < 0.01)  # cluster poles stay in the cluster


def _loops():
    beam = LumpedBeam(Beam(), n_elements=40)
    return {
        "velocity": FeedbackLoop(beam, VelocityFeedback(1.0), 1, 40, "velocity"),
        "mid sensor": FeedbackLoop(beam, VelocityFeedback(1.0), 1, 20, "velocity"),
        "pd": FeedbackLoop(beam, PDController(300.0, 1.0), 1, 40, "velocity"),
    }


def _full_pole_best(loop, **kw):
    """The reference: the objective on every closed-loop pole (band path switched off)."""
    class Off:
        def __init__(self, *a):
            pass

        def __call__(self, t):
            raise M._Uncertified

    orig = M._BandObjective
    M._BandObjective = Off
    try:
        return M.best_damping_gain(loop, **kw)
    finally:
        M._BandObjective = orig


@pytest.mark.parametrize("name", sorted(_loops()))
@pytest.mark.parametrize("chosen", [None, (1,), (2,), 5, (1, 3)])
def test_band_best_gain_equals_the_full_pole_objective(name, chosen):
    """The band objective (branches followed on the secular equation) finds the best gain
    of the objective on all poles: the bounded search stops within xatol = 1e-5 in log g,
    so the gains agree to a few xatol and the damping to |dzeta/dlog g| xatol."""
    loop = _loops()[name]
    b = M.best_damping_gain(loop, damping_modes=chosen)
    d = _full_pole_best(loop, damping_modes=chosen)
    assert abs(np.log(b.gain / d.gain)) <= 3 * M.XATOL
    assert b.min_damping == pytest.approx(d.min_damping, abs=3 * M.XATOL * 0.1 + 1e-12)
    assert (b.degenerate, b.at_stability_limit, b.mode) == \
        (d.degenerate, d.at_stability_limit, d.mode)
    # the reported analysis holds every pole (checked once at the result)
    assert len(b.analysis.modes) == loop.displacement_plant.modes.count


def test_band_best_gain_on_a_refined_fe_mesh():
    """An FE beam refined to 100 elements (200 modes), the objective on its lowest 10."""
    m = FEBeam(Beam(), n_elements=100)
    loop = FeedbackLoop(m, VelocityFeedback(1.0), 1, 100, "velocity")
    b = M.best_damping_gain(loop, damping_modes=10)
    d = _full_pole_best(loop, damping_modes=10)
    assert abs(np.log(b.gain / d.gain)) <= 3 * M.XATOL
    assert b.min_damping == pytest.approx(d.min_damping, abs=3 * M.XATOL * 0.1 + 1e-12)


def test_kernel_poles_above_600_states_are_the_dense_eigenvalues():
    """Kernel.poles takes the certified secular roots from 600 states on: equal to the
    dense eigenvalues of the closed-loop state matrix to the certificate's accuracy
    (1e-9 relative, on the roots isolated by more than 1e-3 |s|: inside the -1/beta
    cluster of overdamped modes neither method resolves the individual roots)."""
    loop = FeedbackLoop(LumpedBeam(Beam(), n_elements=320), VelocityFeedback(5000.0), 1,
                        320, "velocity")
    K = loop.kernel
    lam = K.poles(5000.0)
    A = np.asarray(K.state_matrix(5000.0))
    dense = np.linalg.eigvals(A)
    # the dense eigenvalues' own rounding, measured: the same spectrum from A^T (another
    # balancing and Hessenberg reduction); 1e-10..1e-9 of |s| here, kernel-dependent (a
    # CI kernel gave 1.3e-9 against a fixed 1e-9). The first-order bound
    # kappa_i n eps ||A||_F is 1e-3 here: too loose to test anything.
    other = np.linalg.eigvals(A.T)
    _, j = linear_sum_assignment(np.abs(dense[:, None] - other[None, :]))
    dense_err = np.abs(dense - other[j])
    assert lam.size == dense.size == 640
    c = np.abs(lam[:, None] - dense[None, :])
    r, k = linear_sum_assignment(c)
    sec, _ = secular_problem(K)
    s = lam[r]
    d = np.abs(s[:, None] - s[None, :])
    np.fill_diagonal(d, np.inf)
    crowd = np.sum(np.abs(s[:, None] - sec.origin[None, :])
                   <= CLUSTER * np.abs(s)[:, None], axis=1) >= 2
    isolated = (np.min(d, axis=1) > 1e-3 * np.abs(s)) & ~crowd
    rel = c[r, k] / np.abs(dense[k])
    assert isolated.sum() > 300
    floor = 10 * dense_err[k] / np.abs(dense[k])
    assert np.all(rel[isolated] <= 1e-9 + floor[isolated])
    assert np.median(floor[isolated]) < 1e-8                 # the slack stays small
    i = np.argmax(dense.real)                  # the growth rate: accurate to 1e-9 |s|
    top = dense[i]
    assert K.growth(5000.0) == pytest.approx(top.real, abs=1e-9 * abs(top)
                                             + 10 * dense_err[i])


def _dense_pole_best(loop, **kw):
    """:func:`_full_pole_best` with every pole from the dense eigenvalues of the
    closed-loop state matrix (the secular path switched off at every size)."""
    from beamavc.control import _kernel

    saved = M.SECULAR_POLES_ABOVE, _kernel.SECULAR_POLES_ABOVE
    M.SECULAR_POLES_ABOVE = _kernel.SECULAR_POLES_ABOVE = 10 ** 9
    try:
        return _full_pole_best(loop, **kw)
    finally:
        M.SECULAR_POLES_ABOVE, _kernel.SECULAR_POLES_ABOVE = saved


class _Counting:
    """Counts the band objectives built and the pole analyses of a best-gain search."""

    def __init__(self):
        self.bands, self.analyses = [], 0

    def __enter__(self):
        self.saved = M._BandObjective, M.analyse_poles
        band_cls, analyse = self.saved
        counter = self

        class Band(band_cls):
            def __init__(self, sec, chosen, count):
                counter.bands.append(chosen)
                super().__init__(sec, chosen, count)

        def counted(loop, poles):
            counter.analyses += 1
            return analyse(loop, poles)

        M._BandObjective, M.analyse_poles = Band, counted
        return self

    def __exit__(self, *exc):
        M._BandObjective, M.analyse_poles = self.saved


def _auto_band_case(n, sensor, controller):
    beam = LumpedBeam(Beam(), n_elements=n)
    loop = FeedbackLoop(beam, controller, 1, sensor(n), "velocity")
    crit = M.critical_gain(loop)
    with _Counting() as c:
        b = M.best_damping_gain(loop, critical=crit)
    # the automatic band found it (every pole analysed once per band, not per gain)
    assert c.bands and c.bands[0] is not None and len(c.bands[0]) < n
    assert c.analyses == len(c.bands) <= 3
    d = _dense_pole_best(loop)
    # the bounded search stops within xatol in log g: gains within a few xatol, the
    # damping within |dzeta / dlog g| (< 0.1 here) times that
    assert abs(np.log(b.gain / d.gain)) <= 3 * M.XATOL
    assert b.min_damping == pytest.approx(d.min_damping, abs=3 * M.XATOL * 0.1 + 1e-12)
    assert (b.degenerate, b.at_stability_limit, b.mode, b.damping_modes) == \
        (d.degenerate, d.at_stability_limit, d.mode, None)
    assert len(b.analysis.modes) == n


_AUTO_LOOPS = {"tip sensor": (lambda n: n, VelocityFeedback(1.0)),
               "mid sensor": (lambda n: n // 2, VelocityFeedback(1.0)),
               "pd": (lambda n: n, PDController(300.0, 1.0))}


@pytest.mark.parametrize("n", [50, 100, 200])
@pytest.mark.parametrize("name", sorted(_AUTO_LOOPS))
def test_every_mode_best_gain_on_the_automatic_band_equals_the_dense_objective(n, name):
    """The best gain of *every* mode, found on the automatic band of modes (lowest and
    least damped, every pole checked once at the optimum, the band widened when another
    mode is less damped there), equals the best gain of the objective on every pole of
    the dense eigenvalues of the closed-loop state matrix."""
    _auto_band_case(n, *_AUTO_LOOPS[name])


@pytest.mark.slow
def test_every_mode_best_gain_on_the_automatic_band_at_500_elements():
    """The same at N = 500 (1000 states; the dense reference takes a minute)."""
    _auto_band_case(500, *_AUTO_LOOPS["tip sensor"])


def test_automatic_band_widens_when_a_mode_outside_it_is_less_damped():
    """A band that misses the least damped mode at its best gain is widened: the result
    is the dense objective's (the band made deliberately too narrow)."""
    loop = FeedbackLoop(LumpedBeam(Beam(), n_elements=60), VelocityFeedback(1.0), 1, 60,
                        "velocity")
    d = _dense_pole_best(loop)
    orig = M._auto_band
    seen = []

    def narrow(lp, count):
        seen.append(count)
        return tuple(k for k in range(1, count + 1) if k != d.mode)[:5]

    M._auto_band = narrow
    try:
        crit = M.critical_gain(loop)
        with _Counting() as c:
            b = M.best_damping_gain(loop, critical=crit)
    finally:
        M._auto_band = orig
    assert seen and d.mode not in narrow(loop, 60)
    # widened (the first band's optimum failed the check), never the all-pole search
    assert len(c.bands) >= 2 and c.analyses == len(c.bands)
    assert c.bands[-1] is None or d.mode in c.bands[-1]
    assert abs(np.log(b.gain / d.gain)) <= 3 * M.XATOL
    assert b.min_damping == pytest.approx(d.min_damping, abs=3 * M.XATOL * 0.1 + 1e-12)
    assert b.mode == d.mode


def _fake_loop(w, z):
    from types import SimpleNamespace

    P = SimpleNamespace(modes=SimpleNamespace(omega=np.asarray(w)), damping_ratios=np.asarray(z))
    return SimpleNamespace(displacement_plant=P, is_sampled=False, sample_time=None)


@pytest.mark.parametrize("seed", range(3))
def test_unstable_modes_shortcut_equals_the_full_analysis(seed):
    """The unstable modes without the greedy matching equal the full analysis' (an
    overdamped real cluster in conflict, unstable poles kept by one mode each or
    contested: then the full analysis decides)."""
    from beamavc.control.analysis.modal_damping import analyse_poles, unstable_modes
    from beamavc.lti import stability

    rng = np.random.default_rng(seed)
    m = 700
    w = np.sort(np.concatenate([np.linspace(10.0, 1e3, 300), 1e4 + rng.random(m - 300)]))
    z = np.where(w < 5e3, 0.01, 30.0)                    # the high ones overdamped
    ol = stability.modal_poles(w, z)
    s = ol * (1 + 1e-3 * (rng.random(ol.size) - 0.5))
    s[:5] = 0.001 * np.abs(s[:5]) + 1j * s[:5].imag      # the lowest five unstable
    s[5] = s[:5].mean()                                  # ... and one more next to them
    loop = _fake_loop(w, z)
    ref = analyse_poles(loop, s).unstable_modes
    assert len(ref) >= 5
    assert unstable_modes(loop, s) == tuple(sorted(ref))
    one = s.copy()
    one[5] = ol[5]                                       # each unstable pole claimed once
    assert unstable_modes(loop, one) == tuple(sorted(analyse_poles(loop, one).unstable_modes))


def test_unstable_modes_of_a_loop_above_its_critical_gain():
    """A 400-element beam just above its critical gain: the same unstable modes as the
    full analysis of the dense eigenvalues."""
    from beamavc.control.analysis.modal_damping import analyse_poles, unstable_modes

    loop = FeedbackLoop(LumpedBeam(Beam(), n_elements=400), VelocityFeedback(1.0), 1, 400,
                        "velocity")
    g = M.critical_gain(loop).gain * 1.01
    lam = np.linalg.eigvals(np.asarray(loop.kernel.state_matrix(g)))
    full = analyse_poles(loop, lam).unstable_modes
    assert full and unstable_modes(loop, lam) == tuple(sorted(full))


def test_instability_shown_by_one_continued_pole_is_the_dense_verdict():
    """Above the critical gain one unstable pole, continued by Newton from the certified
    poles just above the critical gain, shows instability: the dense eigenvalues of the
    closed-loop state matrix agree at every gain it decides, it decides nothing below
    the critical gain, and all_margins is the same with it switched off."""
    from beamavc.control import pair
    from beamavc.control.analysis.allmargins import all_margins

    loop = FeedbackLoop(LumpedBeam(Beam(), n_elements=320), VelocityFeedback(1.0), 1, 320,
                        "velocity")
    K = loop.kernel
    crit = M.critical_gain(loop)
    assert crit.path == "secular"
    shown = []
    for f in (1 + 1e-6, 1 + 1e-4, 1 + 1e-2, 1 - 1e-6, 0.5):
        g = crit.gain * f
        dense = np.linalg.eigvals(np.asarray(K.state_matrix(g)))
        dense_stable = bool(np.all(dense.real < -1e-12 * np.abs(dense)))
        if pair._shown_unstable(K, g):
            shown.append(f)
            assert not dense_stable
        if f < 1:
            assert dense_stable and not pair._shown_unstable(K, g)
    assert 1 + 1e-6 in shown
    at = loop.with_gain(0.4 * crit.gain)
    on = all_margins(at)
    saved = pair.UNSTABLE_WITNESS
    pair.UNSTABLE_WITNESS = np.inf                     # never shown: every pole decides
    try:
        off = all_margins(FeedbackLoop(LumpedBeam(Beam(), n_elements=320),
                                       VelocityFeedback(0.4 * crit.gain), 1, 320, "velocity"))
    finally:
        pair.UNSTABLE_WITNESS = saved
    assert (on.gain_margin, on.lower_gain_margin, on.eigenvalue_check, on.stable) == \
        (off.gain_margin, off.lower_gain_margin, off.eigenvalue_check, off.stable)
    assert np.isfinite(on.gain_margin)
