"""Certified robustness: verdicts never contradicted by dense eigenvalues, guaranteed
intervals that contain the truth of one-parameter families (dense grid + refinement with
the public critical_gain on rebuilt loops), an interior worst case the corners miss."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from beamavc.control import FeedbackLoop, critical_gain
from beamavc.control.analysis.certify import (
    certified_critical_gain,
    certified_min_damping,
    certify_stability,
    parameter_ranges,
)
from beamavc.control.controllers import LTIController, PDController
from beamavc.models.damping import RayleighDamping
from beamavc.paper.data import paper_model
from beamavc.transducers import VelocitySensor

MODEL = paper_model()                    # the paper's N = 5 lumped beam (10 states)
E0 = MODEL.physical_parameter("youngs_modulus")
RHO0 = MODEL.physical_parameter("density")


def _rebuilt(loop, params):
    """The loop rebuilt through the PUBLIC API at the parameter values ``params``."""
    m = loop.model
    for k in ("youngs_modulus", "density"):
        if k in params:
            m = m.with_physical_parameter(k, params[k])
    d = m.damping
    damp = RayleighDamping(params.get("alpha", d.alpha), params.get("beta", d.beta))
    new = replace(loop, model=m.replace(damping=damp))
    return new.with_gain(params["gain"]) if "gain" in params else new


def _max_re(loop):
    return float(np.max(loop.poles().real))


def _critical(loop, **params):
    g = critical_gain(_rebuilt(loop, params)).gain
    return np.inf if g is None else float(g)


def _truth_min(loop, name, lo, hi, n=41):
    """min over [lo, hi] of the critical gain: dense grid, then bounded refinement."""
    xs = np.linspace(lo, hi, n)
    gs = np.array([_critical(loop, **{name: x}) for x in xs])
    i = int(np.argmin(gs))
    a, b = xs[max(i - 1, 0)], xs[min(i + 1, n - 1)]
    res = minimize_scalar(lambda x: _critical(loop, **{name: x}), bounds=(a, b),
                          method="bounded", options={"xatol": 1e-9 * abs(hi)})
    return min(float(res.fun), float(gs.min())), xs, gs


# ------------------------------------------------------------------ the pencil
def test_pencil_is_the_loop_at_nominal_and_at_rebuilt_parameters():
    from beamavc.control.analysis._parametric import loop_pencil

    for ctrl in (5.0, PDController(200.0, 5.0),
                 LTIController.from_tf([400.0 ** 2], [1, 2 * 0.1 * 400.0, 400.0 ** 2], 2.0)):
        loop = FeedbackLoop(MODEL, ctrl)
        rng = parameter_ranges(loop, "youngs_modulus=5,density=3,alpha=50,beta=50")
        p = loop_pencil(loop, {**rng, "gain": (0.0, 10.0)})
        want = np.sort_complex(loop.poles())
        got = np.sort_complex(p.eigenvalues({}))
        # relative accuracy of two eigen-solvers on a 10-12 state matrix
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
        params = {"youngs_modulus": 1.04 * E0, "density": 0.98 * RHO0,
                  "alpha": 0.2, "beta": 3e-5, "gain": 3.0}
        var = {"youngs_modulus": 1.04, "density": 0.98, "alpha": 0.2, "beta": 3e-5,
               "gain": 3.0}
        want = np.sort_complex(_rebuilt(loop, params).poles())
        got = np.sort_complex(p.eigenvalues(var))
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_pencil_tip_mass_and_sensor_position_against_independent_assembly():
    from scipy.linalg import eigvals

    from beamavc.control.analysis._parametric import loop_pencil

    loop = FeedbackLoop(MODEL, 4.0)
    p = loop_pencil(loop, {"tip_mass": (0.0, 0.02), "sensor_position": (0.49, 0.5)})
    # sensor at 0.495 m through the public transducer API (interpolated row)
    sensed = FeedbackLoop(MODEL, 4.0, sensor=VelocitySensor(position=0.495))
    want = np.sort_complex(sensed.poles())
    got = np.sort_complex(p.eigenvalues({"sensor_position": 0.5}))
    assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    # tip mass: M + m e_N e_N^T assembled here from the model's own matrices
    M = MODEL.mass_matrix.toarray()
    K = MODEL.stiffness_matrix.toarray()
    C = MODEL.damping_matrix.toarray()
    M[-1, -1] += 0.015
    C = C + 0.015 * MODEL.damping.alpha * np.diag([0, 0, 0, 0, 1.0])
    C[0, -1] += 4.0                       # F_1 = -g v_N
    n = MODEL.n_dof
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    want = np.sort_complex(eigvals(A))
    got = np.sort_complex(p.eigenvalues({"tip_mass": 0.015, "sensor_position": 1.0}))
    assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


# ------------------------------------------------------------------ verdicts
@pytest.mark.needs("flint")
def test_verdicts_on_the_paper_loop_agree_with_dense_eigenvalues():
    loop = FeedbackLoop(MODEL, 5.0)
    c = certify_stability(loop, "youngs_modulus=5,density=3")
    assert c.verdict == "certified_stable" and c.undecided_volume == 0.0
    for f in np.linspace(0.95, 1.05, 7):          # the box's points are stable
        for r in (0.97, 1.03):
            assert _max_re(_rebuilt(loop, {"youngs_modulus": f * E0,
                                           "density": r * RHO0})) < 0
    u = certify_stability(loop.with_gain(9.0), "youngs_modulus=5")
    assert u.verdict == "unstable"
    cx = u.counterexample
    assert cx.pole_real[0] > 0
    assert 0.95 * E0 <= cx.parameters["youngs_modulus"] <= 1.05 * E0
    assert _max_re(_rebuilt(loop, cx.parameters)) > 0      # the public loop agrees
    d = u.to_dict()
    assert set(d) >= {"verdict", "boxes_checked", "undecided_volume", "counterexample",
                      "time_s"}


@pytest.mark.needs("flint")
def test_undecided_when_the_budget_is_too_small():
    c = certify_stability(FeedbackLoop(MODEL, 7.0), "youngs_modulus=5,density=3",
                          max_boxes=20)
    assert c.verdict == "undecided"
    assert 0 < c.undecided_volume <= 1 and c.undecided_boxes


@pytest.mark.needs("flint")
@settings(max_examples=10, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(e_lo=st.floats(0.9, 1.0), e_w=st.floats(0.0, 0.1), a_lo=st.floats(0.05, 0.3),
       a_w=st.floats(0.0, 0.2), gain=st.floats(1.0, 12.0),
       probes=st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=4,
                       max_size=4))
def test_a_verdict_is_never_contradicted_by_dense_eigenvalues(e_lo, e_w, a_lo, a_w, gain,
                                                               probes):
    loop = FeedbackLoop(MODEL, gain)
    box = {"youngs_modulus": (e_lo * E0, (e_lo + e_w) * E0), "alpha": (a_lo, a_lo + a_w)}
    c = certify_stability(loop, box, max_boxes=1500)
    if c.verdict == "certified_stable":
        for s, t in probes + [(0, 0), (1, 1), (0, 1), (1, 0)]:
            pt = {"youngs_modulus": (e_lo + s * e_w) * E0, "alpha": a_lo + t * a_w}
            assert _max_re(_rebuilt(loop, pt)) < 0
    elif c.verdict == "unstable":
        pt = c.counterexample.parameters
        assert box["alpha"][0] <= pt["alpha"] <= box["alpha"][1]
        assert _max_re(_rebuilt(loop, pt)) > 0


# ------------------------------------------------------------------ worst cases
@pytest.mark.needs("flint")
def test_certified_critical_gain_contains_the_dense_grid_truth():
    loop = FeedbackLoop(MODEL, 1.0)
    r = certified_critical_gain(loop, "youngs_modulus=5", rel_width=0.02)
    truth, _, _ = _truth_min(loop, "youngs_modulus", 0.95 * E0, 1.05 * E0, n=21)
    # critical_gain's own accuracy (root refinement, ~1e-9 relative) on both sides
    assert r.low <= truth * (1 + 1e-8) and truth <= r.high * (1 + 1e-8)
    assert r.width_reached and r.high - r.low <= 0.02 * r.high
    assert _max_re(_rebuilt(loop, r.counterexample.parameters)) > 0
    assert r.counterexample.parameters["gain"] == pytest.approx(r.high)


@pytest.mark.needs("flint")
def test_an_interior_worst_case_missed_by_the_corners_is_bracketed():
    from beamavc.control.analysis.robust import robust_critical_gain

    # velocity feedback through a lightly damped low-pass tuned to mode 2: the critical
    # gain dips where E brings mode 2 onto the filter (inside the box, not at a corner)
    wc, zc = 647.4, 0.02
    loop = FeedbackLoop(MODEL, LTIController.from_tf([wc ** 2], [1, 2 * zc * wc, wc ** 2]))
    lo, hi = 0.9 * E0, 1.1 * E0
    truth, xs, gs = _truth_min(loop, "youngs_modulus", lo, hi)
    assert gs.min() < 0.9 * min(gs[0], gs[-1])              # strictly interior
    corners = robust_critical_gain(loop, "youngs_modulus=10", maxiter=0)
    r = certified_critical_gain(loop, "youngs_modulus=10", rel_width=0.02)
    assert r.low <= truth * (1 + 1e-8) and truth <= r.high * (1 + 1e-8)
    assert corners.worst_gain > r.high                       # the corners miss it
    assert lo < r.counterexample.parameters["youngs_modulus"] < hi


@pytest.mark.needs("flint")
def test_smallest_damping_ratio_interior_minimum_closed_form():
    # open loop (gain 0): zeta_n(E) = alpha / (2 w_n) + beta w_n / 2 with w_n ~ sqrt(E);
    # alpha = beta w1^2 puts min_E zeta_1 = sqrt(alpha beta) = beta w1 at the nominal E
    w1 = float(MODEL.modes().omega[0])
    beta = 4.11e-5
    model = MODEL.replace(damping=RayleighDamping(beta * w1 ** 2, beta))
    loop = FeedbackLoop(model, 0.0)
    r = certified_min_damping(loop, "youngs_modulus=40", abs_width=4e-4, max_boxes=4000)
    truth = beta * w1
    assert 0.5 * truth < r.low <= truth <= r.high
    corner = min(float(np.min(model.damping.ratios(model.modes().omega * np.sqrt(f))))
                 for f in (0.6, 1.4))
    assert corner > r.high                                    # corners miss the minimum
    assert _max_re(_rebuilt(loop, r.counterexample.parameters)) < 0   # a real point


# ------------------------------------------------------------------ the enclosure itself
@pytest.mark.needs("flint")
def test_float_bound_and_balls_agree_and_proved_cells_are_nonsingular():
    from beamavc.control.analysis.certify import _Certifier, _prepare, _Region

    loop = FeedbackLoop(MODEL, 5.0)
    _, pencil, var = _prepare(loop, "youngs_modulus=5")
    c = _Certifier(pencil, var, _Region(0.0), 1 / 512, 1000)
    rng = np.random.default_rng(1)
    proved = 0
    for w0 in np.linspace(0, 6000, 40):
        a, b = c.lo0.copy(), c.hi0.copy()
        a[-1], b[-1] = w0, w0 + 40.0
        test = c.tests[0]
        ok, state, _ = test.estimate(a, b)
        if not ok:
            continue
        fast, balls = test.nonsingular_float(a, b, state), test.nonsingular(a, b, state)
        assert fast == balls or not fast        # never proves what the balls refute badly
        if fast:
            proved += 1
            for _ in range(5):                  # points of the cell: far from singular
                x = a + rng.random(a.size) * (b - a)
                E, A = pencil.matrices(c.point(x))
                T = x[-1] * 1j * E - A
                assert np.linalg.svd(T, compute_uv=False).min() > 1e-12 * np.abs(T).max()
    assert proved > 10


# ------------------------------------------------------------------ sampled bands
def test_pole_cloud_rows_are_the_rebuilt_loops_poles(tmp_path):
    from beamavc.control.analysis.certify import pole_cloud
    from beamavc.plots.certify import plot_pole_cloud

    loop = FeedbackLoop(MODEL, 5.0)
    cloud = pole_cloud(loop, "youngs_modulus=5,alpha=50", n=5)
    assert cloud.poles.shape == (1 + 4 + 5, 10)
    for row, pt in list(zip(cloud.poles, cloud.points))[::3]:
        want = np.sort_complex(_rebuilt(loop, pt).poles())
        assert np.allclose(row, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    ax = plot_pole_cloud(cloud, title="box")
    ax.figure.savefig(tmp_path / "cloud.png")
    assert (tmp_path / "cloud.png").stat().st_size > 0


# ------------------------------------------------------------------ CLI
@pytest.mark.needs("flint")
def test_cli_robust_certify_json(capsys):
    import json

    from beamavc.cli import main

    rc = main(["robust", "--uncertainty", "youngs_modulus=5", "--certify", "--json",
               "--gain-width", "0.05", "--gain", "5", "--quiet"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert {"verdict", "boxes_checked", "undecided_volume", "counterexample",
            "worst_case_gain", "time_s"} <= set(data)
    assert data["verdict"] == "certified_stable"
    low, high = data["worst_case_gain"]["low"], data["worst_case_gain"]["high"]
    assert 0 < low <= high <= 1.05 * low / 0.95 and data["counterexample"] is None


def test_cli_robust_certify_bad_parameter(capsys):
    from beamavc.cli import main

    assert main(["robust", "--uncertainty", "tip_mas=0:0.02", "--certify"]) == 2
    assert "tip_mas" in capsys.readouterr().err


# ------------------------------------------------------------------ bad input
def test_bad_input_one_line_errors():
    loop = FeedbackLoop(MODEL, 5.0)
    with pytest.raises(ValueError, match="youngs_modlus"):
        certify_stability(loop, {"youngs_modlus": 5})
    with pytest.raises(ValueError, match="low <= high"):
        parameter_ranges(loop, {"alpha": (0.3, 0.1)})
    with pytest.raises(ValueError, match="crosses the node"):
        certify_stability(loop, "sensor_position=0.35:0.45")
    with pytest.raises(ValueError, match="tip_mass.*nonzero nominal"):
        parameter_ranges(loop, "tip_mass=5")
    with pytest.raises(ValueError, match="sampled"):
        certify_stability(FeedbackLoop(MODEL, 5.0, sample_time=1e-4), "alpha=5")
    with pytest.raises(ValueError, match="n_modes"):
        certify_stability(FeedbackLoop(MODEL, 5.0, n_modes=3), "alpha=5")
    with pytest.raises(ValueError, match="min_damping"):
        certify_stability(loop, "alpha=5", min_damping=1.5)


@pytest.mark.needs("flint")
def test_a_gain_box_is_certified_on_a_model_with_modal_damping():
    # only the gain varies, so C is the model's own (fixed) damping matrix; the verdicts
    # follow the critical gain of the secular path (an independent algorithm)
    from beamavc import Beam, LumpedBeam
    from beamavc.control.analysis.certify import certify_stability
    from beamavc.models.damping import ModalDamping

    loop = FeedbackLoop(LumpedBeam(Beam(), n_elements=5, damping=ModalDamping([0.01] * 5)),
                        1.0)
    gc = float(critical_gain(loop).gain)
    assert certify_stability(loop.with_gain(0.5 * gc),
                             {"gain": (0.4 * gc, 0.6 * gc)}).verdict == "certified_stable"
    assert certify_stability(loop.with_gain(gc),
                             {"gain": (0.9 * gc, 1.1 * gc)}).verdict == "unstable"
    with pytest.raises(ValueError, match="certify: youngs_modulus: the model's ModalDamping"):
        certify_stability(loop, {"youngs_modulus": 5})
