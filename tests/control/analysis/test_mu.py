"""mu of parametric uncertainty on SISO and MIMO loops, against independent references:
the LFT's poles against the public API's closed-loop poles (rebuilt loops), the exact real
mu of one parameter against the critical gain of the margins module, the frequency
sweep against a dense grid (its upper bound never below the grid's), a destabilising
perturbation against the closed-loop eigenvalues of the rebuilt loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamavc.control import FeedbackLoop, critical_gain
from beamavc.control.analysis.mu import mu_bounds, mu_peak, uncertain_pencil
from beamavc.control.analysis.robust import loop_at
from beamavc.paper.data import paper_model

MODEL = paper_model()                         # N = 5 lumped beam, Rayleigh damping
SISO = FeedbackLoop(MODEL, 5.0)               # velocity feedback, node 5 -> node 1
MIMO = FeedbackLoop(MODEL, [3.0, 3.0], [3, 5], [3, 5], "velocity")
GC = float(critical_gain(SISO).gain)


def _sorted(p):
    return np.sort_complex(np.round(np.asarray(p), 6))


@pytest.mark.parametrize("loop", [SISO, MIMO], ids=["siso", "mimo"])
@settings(max_examples=8, deadline=None)
@given(d=st.lists(st.floats(-1, 1), min_size=2, max_size=2))
def test_lft_poles_are_the_rebuilt_loops_poles(loop, d):
    lp = uncertain_pencil(loop, "youngs_modulus=5,gain=0.5:1.5" if loop.is_mimo
                          else "alpha=50,gain=3:7")
    _same_poles(lp, loop, d)


@pytest.mark.parametrize("box", ["tip_mass=0:0.02,youngs_modulus=5",
                                 "sensor_position=0.42:0.5,alpha=50",
                                 "actuator_position=0.02:0.1,density=3"])
@settings(max_examples=6, deadline=None)
@given(d=st.lists(st.floats(-1, 1), min_size=2, max_size=2))
def test_lft_of_tip_mass_and_positions_is_the_rebuilt_loops(box, d):
    # the parameters mu gained by building on the certifier's pencil: a tip mass on node
    # N (rebuilt as a MatrixModel with M + m e e^T), a transducer's position inside an
    # element (rebuilt as a velocity sensor / point force there: the row interpolates)
    _same_poles(uncertain_pencil(SISO, box), SISO, d)


def _same_poles(lp, loop, d):
    got = lp.poles(d)
    want = loop_at(loop, lp.point(d)).poles()
    assert got.size == want.size
    scale = np.abs(want).max()
    for p in want:                            # each public pole is a pole of the LFT
        assert np.min(np.abs(got - p)) <= 1e-8 * scale


def test_one_real_parameter_mu_is_exact_at_the_phase_crossover():
    """gain in [3, 7] (centre 5, half-width 2): I - M delta is singular at the phase
    crossover for delta = (g_c - 5) / 2, so mu = 2 / (g_c - 5) there (g_c from the
    margins module), and lower = exact <= upper."""
    cg = critical_gain(SISO)
    b = mu_bounds(SISO, "gain=3:7", [cg.crossover_hz])
    exact = 2 / (GC - 5)
    assert b.lower[0] == pytest.approx(exact, rel=1e-6)
    assert b.upper[0] >= exact * (1 - 1e-9)
    # one rank-one real block: at a frequency where M is not real the real mu is 0
    b = mu_bounds(SISO, "gain=3:7", [50.0])
    assert b.lower[0] == 0.0 and b.upper[0] > 0


def test_peak_contains_the_exact_real_mu_and_its_destabilising_point():
    pk = mu_peak(SISO, "gain=3:7")
    exact = 2 / (GC - 5)
    assert pk.lower == pytest.approx(exact, rel=1e-6)
    assert pk.upper >= exact and pk.upper <= exact * 1.02   # rtol 1 %, one block: complex = real
    assert pk.verdict == "certified_stable"
    d = pk.destabilising
    assert d["verified"] and d["parameters"]["gain"] == pytest.approx(GC, rel=1e-6)
    assert d["frequency_hz"] == pytest.approx(critical_gain(SISO).crossover_hz, rel=1e-4)


def test_a_box_over_the_critical_gain_is_unstable_with_a_verified_point():
    pk = mu_peak(SISO, "gain=6:10")
    assert pk.verdict == "unstable" and pk.lower > 1 and pk.upper >= pk.lower
    p = pk.destabilising["parameters"]
    assert 6 <= p["gain"] <= 10
    assert np.max(SISO.with_gain(p["gain"] * 1.001).poles().real) > 0     # public API


@pytest.mark.parametrize(("loop", "box"), [(SISO, "alpha=50,gain=3:7"),
                                           (MIMO, "youngs_modulus=5,gain=0.5:1.5")],
                         ids=["siso", "mimo"])
def test_the_sweep_upper_bound_is_never_below_a_dense_grid(loop, box):
    lp = uncertain_pencil(loop, box)
    pk = mu_peak(loop, lp)
    f = np.concatenate([np.linspace(0, 1000, 1001), [pk.upper_frequency_hz]])
    grid = mu_bounds(loop, lp, f, lower=False)
    both = mu_bounds(loop, lp, np.linspace(0, 1000, 41), samples=4)
    assert np.all(both.lower <= both.upper * (1 + 1e-9))
    # the D optimiser is the sweep's too: the same minimum up to its tolerance
    assert pk.upper >= grid.upper.max() * (1 - 1e-6)
    assert pk.lower <= pk.upper
    # the grid misses the peak when it lies between grid points: the sweep does not
    coarse = mu_bounds(loop, lp, np.linspace(0, 1000, 101), samples=0)
    assert coarse.upper.max() <= pk.upper


def test_verdicts_agree_with_dense_eigenvalues_on_the_box():
    """certified_stable: no vertex or random point of the box is unstable (dense
    eigenvalues of the rebuilt loops); unstable: the point is."""
    rng = np.random.default_rng(1)
    verdicts = []
    for box in ("gain=3:7", "gain=2:4,alpha=30"):
        pk = mu_peak(SISO, box)
        verdicts.append(pk.verdict)
        if pk.verdict == "certified_stable":
            lp = uncertain_pencil(SISO, box)
            for d in np.vstack([rng.uniform(-1, 1, (20, len(lp.names))),
                                np.ones(len(lp.names)), -np.ones(len(lp.names))]):
                loop = loop_at(SISO, lp.point(d))
                assert np.max(loop.poles().real) < 0
        elif pk.verdict == "unstable":
            p = pk.destabilising["parameters"]
            assert np.max(loop_at(SISO, p).poles().real) >= 0
    assert verdicts[0] == "certified_stable"


def test_bad_input_one_line():
    with pytest.raises(ValueError, match="youngs_modulus and beta enter the loop as a product"):
        uncertain_pencil(SISO, "youngs_modulus=5,beta=50")
    with pytest.raises(ValueError, match="uncertain parameter 'length'"):
        uncertain_pencil(SISO, {"length": (0.4, 0.5)})
    with pytest.raises(ValueError, match="tip_mass and alpha enter the loop as a product"):
        uncertain_pencil(SISO, "tip_mass=0:0.02,alpha=50")
    with pytest.raises(ValueError, match="mu: sensor_position: positions vary on a SISO"):
        uncertain_pencil(MIMO, "sensor_position=0.45:0.5")
    with pytest.raises(ValueError, match="sampled"):
        uncertain_pencil(FeedbackLoop(MODEL, 5.0, sample_time=1e-4), "alpha=5")
    with pytest.raises(ValueError, match="frequency_hz"):
        mu_bounds(SISO, "alpha=5", [-1.0])
    with pytest.raises(ValueError, match="nominal loop .* is unstable"):
        mu_peak(SISO.with_gain(9.0), "alpha=5")
    assert math.isfinite(mu_bounds(SISO, "alpha=5", [0.0]).upper[0])


def test_cli_robust_mu_json_and_errors(capsys):
    import json

    from beamavc.cli import main

    assert main(["robust", "--mu", "--uncertainty", "gain=3:7", "--gain", "5", "--json",
                 "--quiet", "--no-metadata"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"verdict", "mu_upper", "mu_lower", "mu_upper_frequency_hz", "destabilising",
            "intervals_checked", "parameters", "time_s", "ranges"} <= set(data)
    assert data["verdict"] == "certified_stable"
    assert data["mu_lower"] == pytest.approx(2 / (GC - 5), rel=1e-6)
    assert data["mu_lower"] <= data["mu_upper"]
    for argv, words in ((["--uncertainty", "gain=3:7", "--certify"], "exclude each other"),
                        (["--uncertainty", "tip_mass=0:0.02,alpha=50"], "as a product"),
                        (["--uncertainty", "gain=3:7", "--mu-rtol", "0"], "--mu-rtol")):
        assert main(["robust", "--mu", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err


def _real_mu_2x2(M, R=1e3, n=200_001):
    """Exact real mu of two real scalar blocks: 1 / min max(|d1|, |d2|) over the real
    solutions of det(I - M diag(d1, d2)) = 0, by a dense scan of d1 (d2 from the
    imaginary part, which is linear in d2) and root refinement of the real part."""
    from scipy.optimize import brentq

    a, b, c = M[0, 0], M[1, 1], np.linalg.det(M)

    def d2_of(d1):
        den = c.imag * d1 - b.imag
        return np.where(np.abs(den) > 0, a.imag * d1 / np.where(den == 0, 1, den), np.nan)

    def res(d1):
        d2 = d2_of(d1)
        return (1 - a * d1 - b * d2 + c * d1 * d2).real

    d1 = np.concatenate([-np.geomspace(R, 1e-6, n // 2), np.geomspace(1e-6, R, n // 2)])
    r = res(d1)
    best = np.inf
    for i in np.flatnonzero(np.isfinite(r[:-1]) & np.isfinite(r[1:]) & (r[:-1] * r[1:] < 0)):
        try:                        # a sign change across a pole of d2(d1) is no root
            x = brentq(lambda t: float(res(np.array([t]))[0]), d1[i], d1[i + 1], xtol=1e-14)
        except ValueError:
            continue
        d2 = float(d2_of(np.array([x]))[0])
        det = 1 - a * x - b * d2 + c * x * d2
        if abs(det) < 1e-6 * (1 + abs(a * x) + abs(b * d2) + abs(c * x * d2)):
            best = min(best, max(abs(x), abs(d2)))
    return 0.0 if not np.isfinite(best) else 1 / best


def test_bounds_bracket_the_exact_real_mu_of_random_2x2_matrices():
    from beamavc.control.analysis.mu import _lower, box_samples, d_scaled_norm

    rng = np.random.default_rng(7)
    pts = box_samples(2, 64, 0)
    checked = 0
    for _ in range(40):
        M = rng.normal(size=(2, 2)) + 1j * rng.normal(size=(2, 2)) * rng.choice([0.1, 1.0])
        exact = _real_mu_2x2(M)
        up, _ = d_scaled_norm(M, (1, 1))
        low = _lower(M, (1, 1), pts)
        assert low <= exact * (1 + 1e-6) + 1e-12
        assert exact <= up * (1 + 1e-6)
        if exact > 0:                       # the chords meet the destabilising set
            checked += 1
            assert low >= exact * (1 - 1e-6), (M, low, exact)
    assert checked >= 10                    # most draws have a destabilising real point
