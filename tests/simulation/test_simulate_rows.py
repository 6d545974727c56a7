"""simulate on row-only modes (a large model's all-mode solve keeps only some rows).

The row-only path (:mod:`beamavc.simulation._rows`) is forced at small N by
lowering ``beamavc.models.modal.BANDED_LIMIT`` (the size above which
``model.modes(dofs=...)`` takes the banded solver that keeps the asked-for rows).
References, each independent of the path under test:

* the complete-modes path of today (dense modes, ``model.modes()`` first): the two
  differ by the dense modes' own error, the singular-vector error of the SVD,
  ``~ eps sigma_max / gap = eps w_N / w_1`` (the row-only modes' low shapes come from
  Lanczos with the exact flexibility, ~ eps); the bound used is ``2 eps w_N / w_1``
  relative to |y_N(0)|;
* a 30-digit solution of the same closed loop (tests/reference.py, fed the row-only
  modal data) and ``scipy.linalg.expm`` of the closed loop assembled from the same rows;
* the exact static deflection (``model.static_deflection``) for the initial state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from reference import mp_release_tip_response

import beamavc.models.modal as modal
from beamavc import Beam, LumpedBeam
from beamavc.control import FeedbackLoop, PDController, VelocityFeedback
from beamavc.simulation import Actuator, InitialCondition, _rows, release_state, simulate

EPS = float(np.finfo(float).eps)
ROWS = "row-only modes"


@pytest.fixture
def rows_only(monkeypatch):
    """modes(dofs=...) keeps the rows only at every size (the banded all-mode solve)."""
    monkeypatch.setattr(modal, "BANDED_LIMIT", 0)


def _laws():
    return {"velocity": VelocityFeedback(5.0), "pd": PDController(2000.0, 5.0),
            "displacement": PDController(2000.0, 0.0), "open": None}


def _run(n, law, **kw):
    model = LumpedBeam(Beam(), n_elements=n)
    ctrl = _laws()[law]
    return model, simulate(model, kw.pop("duration", 0.2), 10e3,
                           controller=None if ctrl is None else FeedbackLoop(model, ctrl), **kw)


@pytest.mark.parametrize("n", [50, 200])
@pytest.mark.parametrize("law", ["velocity", "pd", "displacement", "open"])
def test_rows_equal_the_complete_modes_path(rows_only, n, law):
    model, r1 = _run(n, law, nodes=[1, n // 2])
    assert ROWS in r1.metadata["eigen_path"]
    assert r1.nodes == (1, n // 2, n)
    dense = LumpedBeam(Beam(), n_elements=n)
    w = dense.modes().omega                                    # complete modes first
    ctrl = _laws()[law]
    r2 = simulate(dense, 0.2, 10e3, controller=None if ctrl is None else
                  FeedbackLoop(dense, ctrl))
    assert ROWS not in r2.metadata["eigen_path"]
    y0 = abs(r2.tip_displacement[0])
    tol = 2 * EPS * w[-1] / w[0] * y0
    np.testing.assert_allclose(r1.tip_displacement, r2.tip_displacement, rtol=0, atol=tol)
    cols = [0, n // 2 - 1, n - 1]
    np.testing.assert_allclose(r1.displacements, r2.displacements[:, cols], rtol=0, atol=tol)
    # velocities and forces scale with the fastest mode that has not decayed: relative
    # to their own peak
    for a, b in ((r1.velocities, r2.velocities[:, cols]), (r1.force, r2.force),
                 (r1.sensor_signal, r2.sensor_signal)):
        assert np.shape(a) == np.shape(b)
        if not np.size(b):
            continue
        scale = max(float(np.max(np.abs(b))), 1e-300)
        np.testing.assert_allclose(a, b, rtol=0, atol=tol / y0 * scale * 10)
    np.testing.assert_allclose(r1.tip_velocity, r2.tip_velocity, rtol=0,
                               atol=tol / y0 * float(np.max(np.abs(r2.tip_velocity))) * 10)
    assert r1.stable == r2.stable


def test_rows_against_a_30_digit_reference_on_the_same_modal_data(rows_only):
    n, td = 40, 5.0
    model = LumpedBeam(Beam(), n_elements=n)
    res = simulate(model, 1.0, 10e3, controller=FeedbackLoop(model, VelocityFeedback(td)))
    assert ROWS in res.metadata["eigen_path"]
    md = model.modes(dofs=[0, n - 1])
    assert not md.complete
    w, z = md.omega, model.damping_ratios(md)
    row1, rowN = md.rows([0])[0], md.rows([n - 1])[0]
    q0 = rowN * -10.0 / w ** 2                          # V^T f / w^2 for the 10 N tip load
    K = res.n_samples
    idx = np.unique(np.linspace(K // 20, K - 1, 12).astype(int))
    t = res.time_s[idx]
    ref = mp_release_tip_response(model, td, t, modal=(w, z, row1, rowN, q0))
    # the stated bound: per term |d mu| t with |d mu| ~ eps |mu| for the poles that have
    # not decayed (Re mu t > -40) plus the power tables' 2 sqrt(K) eps
    mu = res.poles
    live = mu[mu.real * t[0] > -40]
    bound = 10 * EPS * (float(np.max(np.abs(live))) * t[-1] + 2 * math.sqrt(K))
    y0 = abs(res.tip_displacement[0])
    err = np.max(np.abs(res.tip_displacement[idx] - ref)) / y0
    assert err <= bound, (err, bound)


def test_rows_against_expm_of_the_closed_loop_from_the_rows(rows_only):
    n, td = 20, 5.0
    model = LumpedBeam(Beam(), n_elements=n)
    res = simulate(model, 0.05, 10e3, controller=FeedbackLoop(model, VelocityFeedback(td)))
    md = model.modes(dofs=[0, n - 1])
    w, z = md.omega, model.damping_ratios(md)
    m = w.size
    row1, rowN = md.rows([0])[0], md.rows([n - 1])[0]
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-np.diag(w ** 2), -np.diag(2 * z * w)]])
    b = np.concatenate([np.zeros(m), row1])
    k = -td * np.concatenate([np.zeros(m), rowN])     # F_1 = -T_D v_N
    Acl = A + np.outer(b, k)
    x0 = np.concatenate([rowN * -10.0 / w ** 2, np.zeros(m)])
    c = np.concatenate([rowN, np.zeros(m)])
    idx = np.arange(0, res.n_samples, 50)
    ref = np.array([c @ (sla.expm(Acl * res.time_s[i]) @ x0) for i in idx])
    # expm: eps ||A|| t (||A||_1 of the assembled loop) relative to |x0|
    y0 = abs(res.tip_displacement[0])
    tol = EPS * np.linalg.norm(Acl, 1) * res.time_s[-1] * np.linalg.norm(x0) * 10 + 64 * EPS * y0
    np.testing.assert_allclose(res.tip_displacement[idx], ref, rtol=0, atol=tol)


@pytest.mark.parametrize("n", [60, 301])
def test_initial_state_is_the_static_deflection_at_the_rows(rows_only, n):
    model = LumpedBeam(Beam(), n_elements=n)
    nodes = [1, n // 3, n // 2, n]
    res = simulate(model, 0.01, 10e3, controller=FeedbackLoop(model, VelocityFeedback(5.0)),
                   nodes=nodes)
    assert ROWS in res.metadata["eigen_path"]
    y0 = model.static_deflection(model.point_load(n, -10.0))
    # a modal series of n terms, each accurate to ~ eps: n eps of the largest deflection
    np.testing.assert_allclose(res.displacements[0], y0[np.array(nodes) - 1], rtol=0,
                               atol=n * EPS * abs(y0[-1]))
    np.testing.assert_allclose(res.velocities[0], 0.0, atol=1e-10 * abs(y0[-1]) * 1e4)


def test_a_given_release_state_and_rest_take_the_rows(rows_only):
    n = 80
    model = LumpedBeam(Beam(), n_elements=n)
    ic = release_state(model, 3.0, node=n // 2)
    res = simulate(model, 0.01, 10e3, initial=ic, controller=5.0, nodes=[n // 2])
    assert ROWS in res.metadata["eigen_path"]
    np.testing.assert_allclose(res.displacements[0], ic.displacement[[n // 2 - 1, n - 1]],
                               rtol=0, atol=n * EPS * float(np.max(np.abs(ic.displacement))))
    rest = simulate(model, 0.01, 10e3, initial="rest", controller=5.0)
    assert ROWS in rest.metadata["eigen_path"]
    assert np.all(rest.tip_displacement == 0.0)


def test_what_needs_every_row_takes_the_complete_modes(rows_only):
    n = 40
    model = LumpedBeam(Beam(), n_elements=n)
    loop = FeedbackLoop(model, VelocityFeedback(5.0))
    y = np.linspace(0, -1e-3, n)
    cases = {"gravity": dict(gravity=True),
             "actuator model": dict(actuator_model=Actuator(time_constant=1e-3)),
             "initial state": dict(initial=InitialCondition(y, np.zeros(n))),
             "sensor noise": dict(sensor_noise=1e-6)}
    for word, kw in cases.items():
        res = simulate(model, 0.01, 10e3, controller=loop, **kw)
        assert ROWS not in res.metadata["eigen_path"]
        assert word in res.metadata["row_only_fallback"], (word, res.metadata)


def test_every_node_and_the_energies_on_demand_from_the_complete_run(rows_only):
    n = 60
    model, res = _run(n, "velocity", duration=0.05)
    assert ROWS in res.metadata["eigen_path"] and res.nodes == ()
    dense = LumpedBeam(Beam(), n_elements=n)
    dense.modes()
    ref = simulate(dense, 0.05, 10e3, controller=FeedbackLoop(dense, VelocityFeedback(5.0)))
    assert res.displacements.shape == (res.n_samples, n)
    w = dense.modes().omega
    np.testing.assert_allclose(res.displacements, ref.displacements, rtol=0,
                               atol=2 * EPS * w[-1] / w[0] * abs(ref.tip_displacement[0]))
    np.testing.assert_allclose(res.kinetic_energy, ref.kinetic_energy, rtol=0,
                               atol=1e-9 * float(np.max(ref.potential_energy)))


def test_row_only_errors_are_one_line(rows_only, monkeypatch):
    monkeypatch.setattr(_rows, "COMPLETE_ON_DEMAND_MAX", 10)
    model, res = _run(30, "velocity", duration=0.01)
    for name in ("kinetic_energy", "displacements", "dissipated_energy"):
        with pytest.raises(ValueError) as exc:
            getattr(res, name)
        msg = str(exc.value)
        assert "\n" not in msg and "row-only" in msg and "nodes=[...]" in msg
    with pytest.raises(ValueError, match="nodes") as exc:
        simulate(model, 0.01, 10e3, controller=5.0, nodes=[0])
    assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="nodes"):
        simulate(model, 0.01, 10e3, controller=5.0, nodes=[])


def test_nodes_select_columns_on_the_complete_path():
    model = LumpedBeam(Beam(), n_elements=12)
    full = simulate(model, 0.01, 10e3, controller=5.0)
    some = simulate(model, 0.01, 10e3, controller=5.0, nodes=[3, 7])
    assert some.nodes == (3, 7, 12) and full.nodes == ()
    np.testing.assert_array_equal(some.displacements, full.displacements[:, [2, 6, 11]])
    np.testing.assert_array_equal(some.tip_velocity, full.tip_velocity)
    assert some.csv_header()[1:4] == ["y3_m", "y7_m", "y12_m"]


def test_fe_beam_rows_equal_the_complete_modes_path(rows_only):
    from beamavc import FEBeam

    n = 20
    model = FEBeam(Beam(), n_elements=n)
    res = simulate(model, 0.1, 10e3, controller=FeedbackLoop(model, VelocityFeedback(5.0)),
                   nodes=[3])
    assert ROWS in res.metadata["eigen_path"] and res.nodes == (3, n)
    dense = FEBeam(Beam(), n_elements=n)
    w = dense.modes().omega
    ref = simulate(dense, 0.1, 10e3, controller=FeedbackLoop(dense, VelocityFeedback(5.0)))
    tol = 2 * EPS * w[-1] / w[0] * abs(ref.tip_displacement[0])
    np.testing.assert_allclose(res.tip_displacement, ref.tip_displacement, rtol=0, atol=tol)
    np.testing.assert_allclose(res.displacements, ref.displacements[:, [2, n - 1]], rtol=0,
                               atol=tol)


def test_an_unstable_loop_stops_where_the_complete_modes_path_stops(rows_only):
    n, kw = 50, dict(displacement_limit=0.05)
    model = LumpedBeam(Beam(), n_elements=n)
    with pytest.warns(UserWarning):                # positive feedback (a negative T_D)
        loop = FeedbackLoop(model, VelocityFeedback(-500.0))
    res = simulate(model, 2.0, 10e3, controller=loop, **kw)
    assert ROWS in res.metadata["eigen_path"]
    dense = LumpedBeam(Beam(), n_elements=n)
    w = dense.modes().omega
    with pytest.warns(UserWarning):
        dloop = FeedbackLoop(dense, VelocityFeedback(-500.0))
    ref = simulate(dense, 2.0, 10e3, controller=dloop, **kw)
    assert not res.stable and not ref.stable and res.diverged and ref.diverged
    assert res.stop_time_s == ref.stop_time_s
    assert res.growth_rate_per_s == pytest.approx(ref.growth_rate_per_s, rel=1e-10)
    peak = float(np.max(np.abs(ref.tip_displacement)))
    np.testing.assert_allclose(res.tip_displacement, ref.tip_displacement, rtol=0,
                               atol=2 * EPS * w[-1] / w[0] * peak)


def test_cli_release_test_on_row_only_modes(rows_only, capsys):
    from _helpers import cli_json

    from beamavc.simulation import participation_candidates

    n = 60
    data = cli_json(capsys, ["simulate", "-N", str(n), "--gain", "5", "--duration", "0.2",
                             "--json"])
    run = data["runs"][0]
    assert "residues from the mode-shape rows" in run["method"]
    assert "'norm'" in data["participation_note"]
    assert all(v is None for v in data["participation_candidates_percent"]["norm"])
    dense = LumpedBeam(Beam(), n_elements=n)
    w = dense.modes().omega
    ref = simulate(dense, 0.2, 10e3, controller=FeedbackLoop(dense, VelocityFeedback(5.0)))
    rel = 2 * EPS * w[-1] / w[0]
    assert run["peak_force_N"] == pytest.approx(float(np.max(np.abs(ref.force))), rel=10 * rel)
    assert run["initial_tip_displacement_m"] == pytest.approx(ref.tip_displacement[0],
                                                             rel=rel)
    cands = participation_candidates(dense, release_state(dense).displacement)
    np.testing.assert_allclose(data["participation_percent"], cands["amplitude"], rtol=0,
                               atol=100 * 10 * rel)


def test_cli_what_row_only_modes_lack_is_exit_2_one_line(rows_only, monkeypatch, tmp_path,
                                                          capsys):
    from beamavc.cli import main

    monkeypatch.setattr(_rows, "COMPLETE_ON_DEMAND_MAX", 10)
    out = tmp_path / "run.csv"
    code = main(["simulate", "-N", "30", "--gain", "5", "--duration", "0.01", "--csv",
                 str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "row-only" in err
    assert not out.exists()


def test_what_needs_the_complete_shapes_is_named_when_they_do_not_fit(rows_only,
                                                                       monkeypatch):
    from beamavc._memory import ENV_LIMIT, ResourceError

    model = LumpedBeam(Beam(), n_elements=40)
    monkeypatch.setenv(ENV_LIMIT, "1K")
    with pytest.raises(ResourceError) as exc:
        simulate(model, 0.01, 10e3, controller=5.0, gravity=True)
    msg = str(exc.value)
    assert "\n" not in msg and "gravity=True" in msg and "row-only path" in msg


def test_heavily_overdamped_modes_concentrated_mass(rows_only):
    """The concentrated-mass lumped model: zeta up to 3e3 (N = 100) .. 7e5 (N = 600),
    poles spanning 16 decades; the row-only path against the 30-digit reference on its
    modal data (closed loop) and the exact static deflection (open loop, whose 2 x 2
    blocks are too ill-conditioned for the eigenvector route: closed-form residues)."""
    n, td = 100, 5.0
    model = LumpedBeam(Beam(), n_elements=n, mass_model="concentrated")
    res = simulate(model, 0.2, 10e3, controller=FeedbackLoop(model, VelocityFeedback(td)))
    assert ROWS in res.metadata["eigen_path"]
    md = model.modes(dofs=[0, n - 1])
    w, z = md.omega, model.damping_ratios(md)
    assert z.max() > 1e3
    rowN = md.rows([n - 1])[0]
    idx = np.array([500, 1000, 2000])
    t = res.time_s[idx]
    ref = mp_release_tip_response(model, td, t, modal=(w, z, md.rows([0])[0], rowN,
                                                       rowN * -10.0 / w ** 2))
    mu = res.poles
    live = mu[mu.real * t[0] > -40]
    bound = 10 * EPS * (float(np.max(np.abs(live))) * t[-1] + 2 * math.sqrt(res.n_samples))
    y0 = abs(res.tip_displacement[0])
    assert np.max(np.abs(res.tip_displacement[idx] - ref)) / y0 <= bound
    big = LumpedBeam(Beam(), n_elements=600, mass_model="concentrated")
    free = simulate(big, 0.01, 10e3, nodes=[300])
    assert "closed form per mode (row-only modes)" in free.metadata["eigen_path"]
    y_static = big.static_deflection(big.point_load(600, -10.0))
    np.testing.assert_allclose(free.displacements[0], y_static[[299, 599]], rtol=0,
                               atol=600 * EPS * abs(y_static[-1]))
    # the first step after t = 0 from the closed-form residues vs the dense modes' path
    dense = LumpedBeam(Beam(), n_elements=600, mass_model="concentrated")
    wd = dense.modes().omega
    ref_free = simulate(dense, 0.01, 10e3)
    np.testing.assert_allclose(free.tip_displacement, ref_free.tip_displacement, rtol=0,
                               atol=2 * EPS * wd[-1] / wd[0] * abs(y_static[-1]))


@pytest.mark.parametrize("kwargs, message", [
    ({"displacement": "release", "load": None, "rows": ()}, None),
    ({"displacement": "other", "load": "release", "rows": ()}, "load must be the force whose"),
    ({"displacement": "release", "load": "release", "rows": [1.5]}, "rows must be an integer"),
    ({"displacement": "release", "load": "release", "rows": ["a"]}, "rows must be an integer"),
    ({"displacement": "release", "load": "release", "rows": [-1]}, "rows must be an integer"),
    ({"displacement": "release", "load": "release", "rows": [[1, 2]]}, "rows must be a seq"),
    ({"displacement": "complex", "load": None, "rows": ()}, "got complex values"),
])
def test_participation_candidates_checks_its_arguments(rows_only, kwargs, message):
    """The row-only participation trusts ``load`` to be the displacement's static force
    (it never reads the displacement then): it checks that, and each row index, by name;
    a complex displacement is refused (numpy dropped its imaginary part with a warning)."""
    from beamavc.simulation.initial import participation_candidates, static_load

    model = LumpedBeam(Beam(), n_elements=50)
    ic = release_state(model)
    f = static_load(model, ic)
    y = {"release": ic.displacement, "other": np.full(model.n_dof, 1e-3),
         "complex": ic.displacement + 1e-9j}[kwargs["displacement"]]
    load = None if kwargs["load"] is None else f
    if message is None:
        ref = participation_candidates(model, y)["amplitude"]
        assert np.allclose(participation_candidates(model, y, load=f)["amplitude"], ref,
                           rtol=1e-9)
        return
    with pytest.raises(ValueError, match=message) as info:
        participation_candidates(model, y, load=load, rows=kwargs["rows"])
    assert "\n" not in str(info.value)
