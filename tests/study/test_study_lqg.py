"""``controller.law = "lqg"`` (study files) and ``--law lqg`` (CLI) through the one loop.

Reference, independent of beamavc's LQG, modal-plant and loop code: the modes of the
assembled M, K by ``scipy.linalg.eigh``, the LQR and Kalman gains by
``scipy.linalg.solve_continuous_are`` on the lowest modes, the compensator
``(A - B K - L C, L, K, 0)`` closed around the *physical* second-order model
``M y'' + C y' + K y = b F`` (all modes: the spill-over the design leaves out), and the
dense eigenvalues of that closed loop. Tolerances: the Riccati solutions and the
eigenvalues are backward stable, so the poles agree to a few ulps times the
conditioning of the modal problem, ``(omega_N / omega_1)^2`` ~ 1e4 at N = 5.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg as sla

from beamavc import LumpedBeam
from beamavc import defaults as D
from beamavc.cli import main
from beamavc.study import Study

LQG_STUDY = """
[loop]
actuator = 1
sensor = 5
quantity = "velocity"

[controller]
law = "lqg"
lqg_modes = 2
lqg_state_weight = 1.0e4
lqg_control_weight = 1.0
lqg_process_noise = 1.0
lqg_measurement_noise = 1.0e-8
"""


def _oracle(model, actuator=1, sensor=5, modes=2, q=1e4, r=1.0, w=1.0, v=1e-8):
    """(closed-loop state matrix as a function of the multiplier g, K(s) matrices);
    lists of actuator and sensor nodes make the MIMO design (R = r I, W = w I, V = v I)."""
    M = model.mass_matrix.toarray()
    K = model.stiffness_matrix.toarray()
    C = model.damping_matrix.toarray()
    n = M.shape[0]
    lam, phi = sla.eigh(K, M)
    om = np.sqrt(lam)
    acts, sens = np.atleast_1d(actuator), np.atleast_1d(sensor)
    b = np.zeros((n, acts.size))
    b[[model.dof(int(a)) for a in acts], np.arange(acts.size)] = 1.0
    c = np.zeros((sens.size, n))
    c[np.arange(sens.size), [model.dof(int(x)) for x in sens]] = 1.0
    # design model: the lowest modes, mass-normalised, [eta, eta']
    p = phi[:, :modes]
    cm = np.diag(p.T @ C @ p)                 # 2 zeta omega (Rayleigh: diagonal)
    Ad = np.block([[np.zeros((modes, modes)), np.eye(modes)],
                   [-np.diag(om[:modes] ** 2), -np.diag(cm)]])
    Bd = np.vstack([np.zeros((modes, acts.size)), p.T @ b])
    Cd = np.hstack([np.zeros((sens.size, modes)), c @ p])          # velocity
    Q = np.diag(np.concatenate([om[:modes] ** 2 * q, np.full(modes, q)]))
    P = sla.solve_continuous_are(Ad, Bd, Q, r * np.eye(acts.size))
    Klqr = Bd.T @ P / r
    S = sla.solve_continuous_are(Ad.T, Cd.T, w * Bd @ Bd.T, v * np.eye(sens.size))
    L = S @ Cd.T / v
    Ak, Bk, Ck = Ad - Bd @ Klqr - L @ Cd, L, Klqr
    Minv = np.linalg.inv(M)
    nk = Ak.shape[0]

    def closed(g):
        # x = [y, y', xk]; F = -g Ck xk; xk' = Ak xk + Bk c y'
        top = np.hstack([np.zeros((n, n)), np.eye(n), np.zeros((n, nk))])
        mid = np.hstack([-Minv @ K, -Minv @ C, -g * (Minv @ b) @ Ck])
        bot = np.hstack([np.zeros((nk, n)), Bk @ c, Ak])
        return np.vstack([top, mid, bot])

    return closed, om


def _alpha(A):
    return np.max(np.linalg.eigvals(A).real)


def _same_poles(got, ref, tol):
    """Equal multisets of poles within ``tol`` (a one-to-one assignment, not a sort:
    a conjugate pair sorts either way when its real parts differ by round-off)."""
    from scipy.optimize import linear_sum_assignment

    got, ref = np.asarray(got), np.asarray(ref)
    assert got.shape == ref.shape
    cost = np.abs(got[:, None] - ref[None, :])
    i, j = linear_sum_assignment(cost)
    assert np.max(cost[i, j]) <= tol, np.max(cost[i, j])


@pytest.fixture
def lqg_file(tmp_path):
    f = tmp_path / "lqg.toml"
    f.write_text(LQG_STUDY)
    return f


def test_lqg_study_loop_has_the_oracles_poles(lqg_file):
    loop = Study.from_toml(lqg_file).build_loop()
    assert loop.gain == 1.0                      # the design itself (no controller.gain)
    closed, om = _oracle(LumpedBeam())
    ref = np.linalg.eigvals(closed(1.0))
    tol = 1e3 * np.finfo(float).eps * (om[-1] / om[0]) ** 2 * np.max(np.abs(ref))
    _same_poles(loop.poles(), ref, tol)


def test_margin_of_lqg_is_where_the_oracles_loop_loses_stability(capsys, lqg_file):
    assert main(["margin", "--config", str(lqg_file), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    g = d["critical_gain"]
    closed, _ = _oracle(LumpedBeam())
    assert _alpha(closed(g * (1 - 1e-6))) < 0 < _alpha(closed(g * (1 + 1e-6)))
    # the same loop from the command line (--law lqg, defaults.py's design keys)
    assert main(["margin", "--law", "lqg", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["critical_gain"] == pytest.approx(g, rel=1e-9)


def test_lqg_through_rlocus_simulate_and_plant(capsys, lqg_file, tmp_path):
    closed, om = _oracle(LumpedBeam())
    assert main(["rlocus", "--config", str(lqg_file), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    k = len(d["gains"]) // 3
    got = np.asarray(d["poles_real"][k]) + 1j * np.asarray(d["poles_imag"][k])
    ref = np.linalg.eigvals(closed(d["gains"][k]))
    _same_poles(got, ref, 1e3 * np.finfo(float).eps * (om[-1] / om[0]) ** 2
                * np.max(np.abs(ref)))
    csv = tmp_path / "run.csv"
    assert main(["simulate", "--config", str(lqg_file), "--gain", "1", "--duration", "0.02",
                 "--sample-rate", "5000", "--csv", str(csv), "--json"]) == 0
    run = json.loads(capsys.readouterr().out)["runs"][0]
    assert run["growth_rate_per_s"] == pytest.approx(_alpha(closed(1.0)), rel=1e-9)
    # the release test of eq. 26 by the matrix exponential of the oracle's closed loop:
    # static deflection under 10 N down at the tip, at rest, the compensator at zero
    model = LumpedBeam()
    n = model.n_dof
    f = np.zeros(n)
    f[model.dof(5)] = -10.0
    A = closed(1.0)
    x0 = np.zeros(A.shape[0])
    x0[:n] = np.linalg.solve(model.stiffness_matrix.toarray(), f)
    t = np.arange(101) / 5000.0
    ref = np.array([(sla.expm(A * tk) @ x0)[model.dof(5)] for tk in t])
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    header = csv.read_text().splitlines()[0].split(",")
    y = rows[:, header.index("y5_m")]
    # the simulation's modal path: round-off x the closed loop's eigenvector condition
    # (4.7e2 x 2.2e-16 = 1e-13 a sample, accumulated over 100 samples: 1e-11; found 1e-12)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))
    f = tmp_path / "p.npz"
    assert main(["plant", "--config", str(lqg_file), "--npz", str(f)]) == 0   # the plant
    capsys.readouterr()
    assert f.exists()


def test_lqg_defaults_come_from_defaults_py():
    s = Study.from_text('[controller]\nlaw = "lqg"\n')
    design = s.controller.lqg_design()
    assert design["modes"] == tuple(range(1, D.LQG_MODES + 1))
    assert design["state_weight"] == D.LQG_STATE_WEIGHT
    assert design["measurement_noise"] == D.LQG_MEASUREMENT_NOISE
    assert Study.from_text('[controller]\nlaw = "lqg"\ngain = 0.5\n').controller.gain == 0.5


@pytest.mark.parametrize("text, words", [
    ('[controller]\nlaw = "ppf"\nfrequency = 16.0\nfilter_damping = 0.3\nlqg_modes = 2\n'
     '[loop]\nquantity = "displacement"\n', "controller.lqg_modes applies to controller.law = "
                                            "'lqg'"),
    ('[controller]\nlaw = "lqg"\nfrequency = 16.0\n', "does not apply to controller.law = "
                                                     "'lqg'"),
    ('[controller]\nlaw = "lqg"\nlqg_state_weight = -1.0\n', "controller.lqg_state_weight "
                                                             "must be a finite number > 0"),
    ('[[channel]]\nactuator = 1\nsensor = 5\ngain = 2.0\n[controller]\nlaw = "lqg"\n',
     "channel gains do not apply to controller.law = 'lqg'"),
])
def test_refused_lqg_studies_say_why(text, words):
    with pytest.raises(ValueError, match=words):
        Study.from_text(text)


def test_lqg_modes_beyond_the_model_is_refused_in_option_words(capsys):
    assert main(["margin", "--law", "lqg", "--lqg-modes", "9"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--lqg-modes must be at most the model's 5 modes" in err


def test_lqg_on_a_force_sensor_and_a_failed_design_say_why(capsys):
    assert main(["margin", "--actuator-strut", "3:1e6", "--law", "lqg"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "use --law 'iff' there" in err
    # (numpy's overflow warning inside the Riccati solver: one line on stderr before it)
    assert main(["margin", "--law", "lqg", "--lqg-state-weight", "1e300"]) == 2
    err = capsys.readouterr().err.splitlines()[-1]
    assert "--law 'lqg': the design on modes 1..2 failed" in err


MIMO_LQG_STUDY = LQG_STUDY.replace("actuator = 1\nsensor = 5", "actuators = [1, 3]\n"
                                                             "sensors = [5, 3]")


def test_a_mimo_lqg_study_is_one_design_on_all_channels(tmp_path, capsys):
    # the oracle's 2 x 2 design (Riccati equations of the lowest modes, closed around the
    # physical model): the study loop's poles, and the critical multiplier of margin from
    # a study file and from the command line's channel options
    f = tmp_path / "mimo_lqg.toml"
    f.write_text(MIMO_LQG_STUDY)
    loop = Study.from_toml(f).build_loop()
    assert loop.is_mimo and loop.gain == 1.0
    closed, om = _oracle(LumpedBeam(), actuator=[1, 3], sensor=[5, 3])
    ref = np.linalg.eigvals(closed(1.0))
    tol = 1e3 * np.finfo(float).eps * (om[-1] / om[0]) ** 2 * np.max(np.abs(ref))
    _same_poles(loop.poles(), ref, tol)
    assert main(["margin", "--config", str(f), "--json"]) == 0
    g = json.loads(capsys.readouterr().out)["critical_gain"]
    assert _alpha(closed(g * (1 - 1e-6))) < 0 < _alpha(closed(g * (1 + 1e-6)))
    assert main(["margin", "--actuator", "1,3", "--sensor", "5,3", "--quantity",
                 "velocity", "--law", "lqg", "--lqg-modes", "2", "--lqg-state-weight", "1e4",
                 "--lqg-measurement-noise", "1e-8", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["critical_gain"] == pytest.approx(g, rel=1e-9)
    assert main(["margin", "--actuator", "1,3", "--sensor", "5,3", "--lqg-modes", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--lqg-modes applies to --law lqg" in err
