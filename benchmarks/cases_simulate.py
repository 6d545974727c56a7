"""Time-simulation cases (issue: time simulation).

Ours: :func:`beamavc.simulation.simulate` (exact modal / matrix-exponential
solution, timed from the model and the loop object to the tip-displacement
array). Peers get the closed-loop state-space matrices ready-made, in the
same well-conditioned modal coordinates, and compute the same output:

* python-control ``initial_response`` / ``forced_response``,
* ``scipy.signal.lsim``,
* ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10, atol 1e-14 x scale).

Errors (max over the compared samples of |y_N - y_ref| / |y_N(0)| or
/ max|y_N|) are against references computed here: ``scipy.linalg.expm(A t) x0``
at 200 sample times for the N = 5 free decay; for N = 100, where float64
expm is itself off by ~1e-9 (|lambda| up to 9e7 rad/s), a 30-digit mpmath
solution of the secular equation of the rank-one closed loop; for the
forced case an independent step-by-step FOH recurrence (Van Loan matrices
by ``expm``, accumulated in extended precision).
"""

from __future__ import annotations

import sys
import time
from functools import cache
from pathlib import Path

import numpy as np
import scipy.linalg as sla
from _harness import Result, best_time, case

from beamavc import Beam, LumpedBeam
from beamavc.control import FeedbackLoop, VelocityFeedback
from beamavc.lti.plant import plant
from beamavc.simulation import Chirp, release_state, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference import mp_release_tip_response


def _closed_loop(model, td):
    """Modal closed loop A - T_D B C (F_1 = -T_D v_N), x0 of the release test, tip row."""
    P = plant(model, 1, model.n_nodes, "velocity")
    A = P.A - td * P.B @ P.C
    V = model.modes().shapes
    y0 = release_state(model).displacement
    x0 = np.concatenate([V.T @ (model.mass_matrix @ y0), np.zeros(V.shape[1])])
    c_tip = np.concatenate([V[-1], np.zeros(V.shape[1])])
    return A, P.B, c_tip, x0


def _expm_reference(A, x0, c, t, idx):
    return np.array([c @ (sla.expm(A * t[k]) @ x0) for k in idx])


def _err(y, ref, idx, scale):
    return float(np.max(np.abs(np.asarray(y)[idx] - ref)) / scale)


@cache
def _free_decay(n_elements: int, td: float, duration: float, fs: float, peers: tuple,
                quick: bool, reference: str = "expm") -> dict:
    """Time and error of ours and of each peer on one release test (cached per run)."""
    import control
    from scipy.integrate import solve_ivp
    from scipy.signal import lsim

    model = LumpedBeam(Beam(), n_elements=n_elements)
    loop = FeedbackLoop(model, VelocityFeedback(td))
    A, B, c, x0 = _closed_loop(model, td)
    K = round(duration * fs) + 1
    t = np.arange(K) / fs
    if reference == "mp":
        idx = np.unique(np.linspace(K // 20, K - 1, 20).astype(int))
        ref = mp_release_tip_response(model, td, t[idx])
        scale = abs(float(c @ x0))
    else:
        idx = np.unique(np.linspace(0, K - 1, 200).astype(int))
        ref = _expm_reference(A, x0, c, t, idx)
        scale = abs(ref[0])

    def ours():
        return simulate(model, duration, fs, controller=loop).tip_displacement

    out = {}
    t_ours, y = best_time(ours, repeat=20, min_time=0.5)
    out["ours"] = (t_ours, _err(y, ref, idx, scale))
    sys_c = control.ss(A, B, c[None, :], np.zeros((1, 1)))

    def pc():
        return control.initial_response(sys_c, t, x0).outputs

    def ls():
        return lsim((A, B, c[None, :], np.zeros((1, 1))), np.zeros(K), t, X0=x0)[1]

    def ivp():
        sol = solve_ivp(lambda _t, x: A @ x, (0.0, t[-1]), x0, method="DOP853", rtol=1e-10,
                        atol=1e-14 * np.max(np.abs(x0)), t_eval=t)
        return c @ sol.y

    fns = {"python-control initial_response": pc, "scipy.signal.lsim": ls,
           "scipy solve_ivp DOP853 rtol 1e-10": ivp}
    for name in peers:
        tp, yp = best_time(fns[name], repeat=1 if quick else 3, min_time=0.0)
        out[name] = (tp, _err(yp, ref, idx, scale))
    return out


_PEERS_N5 = ("python-control initial_response", "scipy.signal.lsim",
             "scipy solve_ivp DOP853 rtol 1e-10")


def _record(data, peer, extra_note):
    t_ours, e_ours = data["ours"]
    tp, ep = data[peer]
    extra = {"note": extra_note}
    for name, (ts, es) in data.items():
        if name != "ours":
            extra[f"peer:{name}"] = {"s": ts, "error": es, "ratio": ts / t_ours}
    return Result(t_ours, e_ours, peer, tp, ep, extra=extra)


_NOTE5 = ("closed loop T_D = 7, release test (eq. 26), 1 s at 100 kHz (100,001 samples), "
          "error vs expm(A t) x0 at 200 times, relative to |y_N(0)|")


@case("free_decay_n5", quick=True)
def free_decay_n5(quick: bool) -> Result:
    """Release test, T_D = 7, 1 s at 100 kHz: ours vs python-control initial_response."""
    data = _free_decay(5, 7.0, 1.0, 100e3, _PEERS_N5, quick)
    return _record(data, "python-control initial_response", _NOTE5)


@case("free_decay_n5_lsim", quick=True)
def free_decay_n5_lsim(quick: bool) -> Result:
    """Same problem: ours vs scipy.signal.lsim."""
    data = _free_decay(5, 7.0, 1.0, 100e3, _PEERS_N5, quick)
    return _record(data, "scipy.signal.lsim", _NOTE5)


@case("free_decay_n5_solve_ivp", quick=True)
def free_decay_n5_solve_ivp(quick: bool) -> Result:
    """Same problem: ours vs solve_ivp (DOP853, rtol 1e-10)."""
    data = _free_decay(5, 7.0, 1.0, 100e3, _PEERS_N5, quick)
    return _record(data, "scipy solve_ivp DOP853 rtol 1e-10", _NOTE5)


@case("free_decay_n100", quick=False)
def free_decay_n100(quick: bool) -> Result:
    """N = 100, T_D = 5, 1 s at 10 kHz (10,001 samples): ours vs initial_response and lsim.

    (solve_ivp with an explicit method is not a peer here: the overdamped high
    modes make the problem stiff.)
    """
    data = _free_decay(100, 5.0, 1.0, 10e3, ("python-control initial_response",
                                             "scipy.signal.lsim"), quick, "mp")
    return _record(data, "python-control initial_response",
                   "N = 100 closed loop T_D = 5, release test, 1 s at 10 kHz; error vs a "
                   "30-digit secular-equation modal reference at 20 times in [0.05, 1] s "
                   "(float64 expm itself is off by ~1e-9 here)")


def _foh_reference(A, B, c, x0, u, h):
    """Independent FOH recurrence, Van Loan matrices from expm, extended-precision sums."""
    n = A.shape[0]
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n], M[n, n + 1] = A, B, 1.0
    E = sla.expm(M * h)
    Phi, G0, G1 = E[:n, :n], E[:n, n] - E[:n, n + 1] / h, E[:n, n + 1] / h
    ld = np.longdouble
    Phi, G0, G1 = Phi.astype(ld), G0.astype(ld), G1.astype(ld)
    x = x0.astype(ld)
    y = np.empty(u.size, dtype=ld)
    cl = c.astype(ld)
    ul = u.astype(ld)
    y[0] = cl @ x
    for k in range(u.size - 1):
        x = Phi @ x + G0 * ul[k] + G1 * ul[k + 1]
        y[k + 1] = cl @ x
    return y.astype(float)


@case("forced_chirp_n5", quick=False)
def forced_chirp_n5(quick: bool) -> Result:
    """Chirp 1-1000 Hz (1 N) at the actuator node, closed loop T_D = 7, 1e5 samples at 100 kHz.

    Ours (FOH, exact) vs python-control forced_response and scipy lsim (both
    linear interpolation of the samples, i.e. the same FOH problem).
    """
    import control
    from scipy.signal import lsim

    model = LumpedBeam(Beam(), n_elements=5)
    td, fs, K = 7.0, 100e3, 100_000
    duration = (K - 1) / fs
    loop = FeedbackLoop(model, VelocityFeedback(td))
    A, B, c, _ = _closed_loop(model, td)
    x0 = np.zeros(A.shape[0])
    chirp = Chirp(1, 1.0, 1.0, 1000.0, duration)
    t = np.arange(K) / fs
    u = chirp.signal(t)
    ref = _foh_reference(A, B[:, 0], c, x0, u, 1 / fs)
    scale = float(np.max(np.abs(ref)))
    idx = np.arange(K)

    def ours():
        return simulate(model, duration, fs, initial="rest", controller=loop,
                        disturbances=[chirp]).tip_displacement

    t_ours, y = best_time(ours, repeat=5, min_time=0.3)
    sys_c = control.ss(A, B, c[None, :], np.zeros((1, 1)))
    t_pc, y_pc = best_time(lambda: control.forced_response(sys_c, t, u).outputs, repeat=1,
                           min_time=0.0)
    t_ls, y_ls = best_time(lambda: lsim((A, B, c[None, :], np.zeros((1, 1))), u, t)[1],
                           repeat=1, min_time=0.0)
    e_ours, e_pc, e_ls = (_err(v, ref, idx, scale) for v in (y, y_pc, y_ls))
    return Result(t_ours, e_ours, "python-control forced_response", t_pc, e_pc,
                  extra={"note": "error vs an extended-precision FOH recurrence, relative to "
                                 "max |y_N|",
                         "peer:scipy.signal.lsim": {"s": t_ls, "error": e_ls,
                                                    "ratio": t_ls / t_ours}})


def _row_modal_data(model):
    """(omega, zeta, row of node 1, row of node N, q0) of the model's row-only modes
    (the data the row-only simulation uses: q0 = V^T f / omega^2 for the 10 N tip load)."""
    n = model.n_nodes
    md = model.modes(dofs=[0, n - 1])
    w = md.omega
    row_n = md.rows([n - 1])[0]
    return w, model.damping_ratios(md), md.rows([0])[0], row_n, row_n * -10.0 / w ** 2


def _fresh_run(n, td, fs):
    """ours end to end: a new model (its mode solve included), the loop, the tip record."""
    model = LumpedBeam(Beam(), n_elements=n)
    res = simulate(model, 1.0, fs, controller=FeedbackLoop(model, VelocityFeedback(td)))
    _ = res.tip_displacement                 # the record evaluated (cached)
    return model, res


@case("simulate_closed_n1000", quick=False)
def simulate_closed_n1000(quick: bool) -> Result:
    """The paper's loop (F_1 = -T_D v_N, T_D = 5) at N = 1000, release test, 1 s at 10 kHz.

    Ours: :func:`simulate` on a new model, end to end (the all-mode solve that keeps the
    transducer rows, O(N^2), the loop's secular-equation poles, the residues from the
    rows; ``eigen_path`` in the record). Peers on the same closed-loop state-space system
    (modal coordinates of the complete dense modes, 2000 states, same x0, same 10,001
    output times): python-control ``initial_response`` and ``scipy.signal.lsim``.
    Errors vs the 30-digit secular-equation modal reference at 20 times in [0.05, 1] s,
    relative to |y_N(0)|, each on its own modal data: ours on the row-only modes, the
    peers and today's complete-modes path (``dense_path_*``: ``model.modes()`` first,
    O(N^3)) on the dense modes. The dense modes' own error (their SVD's singular-vector
    error, ~ eps w_N / w_1 = 4e-11) shows as ``dense_path_vs_row_reference``. The record
    also gives the open-loop time at N = 200 and 1000 (complete modes, as before).
    """
    import control
    from scipy.signal import lsim

    n, td, fs = 1000, 5.0, 10e3
    t_ours, (model, res) = best_time(lambda: _fresh_run(n, td, fs), repeat=3, min_time=0.0)
    K = res.n_samples
    t = res.time_s
    idx = np.unique(np.linspace(K // 20, K - 1, 20).astype(int))
    scale = abs(float(res.tip_displacement[0]))
    ref_rows = mp_release_tip_response(model, td, t[idx], modal=_row_modal_data(model))
    e_ours = _err(res.tip_displacement, ref_rows, idx, scale)
    # today's path: the complete dense modes (cached first), the rank-one secular path
    dense = LumpedBeam(Beam(), n_elements=n)
    t0 = time.perf_counter()
    dense.modes()
    dense_modes_s = time.perf_counter() - t0
    dloop = FeedbackLoop(dense, VelocityFeedback(td))
    t_dense, dres = best_time(lambda: simulate(dense, 1.0, fs, controller=dloop
                                               ).tip_displacement, repeat=3, min_time=0.0)
    ref_dense = mp_release_tip_response(dense, td, t[idx])
    A, B, c, x0 = _closed_loop(dense, td)
    sys_c = control.ss(A, B, c[None, :], np.zeros((1, 1)))
    t_pc, y_pc = best_time(lambda: control.initial_response(sys_c, t, x0).outputs, repeat=1,
                           min_time=0.0)
    t_ls, y_ls = best_time(lambda: lsim((A, B, c[None, :], np.zeros((1, 1))), np.zeros(K), t,
                                        X0=x0)[1], repeat=1, min_time=0.0)
    e_pc, e_ls = _err(y_pc, ref_dense, idx, scale), _err(y_ls, ref_dense, idx, scale)
    extra = {"note": "N = 1000 closed loop T_D = 5, release test, 1 s at 10 kHz (10,001 "
                     "samples), ours end to end on a new model; errors vs a 30-digit "
                     "secular-equation modal reference at 20 times in [0.05, 1] s on the "
                     "same modal data, relative to |y_N(0)|",
             "method": res.method, "eigen_path": res.metadata.get("eigen_path"),
             "dense_path_s": t_dense, "dense_path_modes_s": dense_modes_s,
             "dense_path_error": _err(dres, ref_dense, idx, scale),
             "dense_path_vs_row_reference": _err(dres, ref_rows, idx, scale),
             "peer:scipy.signal.lsim": {"s": t_ls, "error": e_ls, "ratio": t_ls / t_ours}}
    for m_n in (200, 1000):   # closed vs open loop in the same run (complete modes)
        mdl = LumpedBeam(Beam(), n_elements=m_n)
        mdl.modes()
        lp = FeedbackLoop(mdl, VelocityFeedback(td))
        t_open, _ = best_time(lambda mdl=mdl: simulate(mdl, 1.0, fs).tip_displacement,
                              repeat=3, min_time=0.0)
        t_closed, _ = best_time(lambda mdl=mdl, lp=lp: simulate(
            mdl, 1.0, fs, controller=lp).tip_displacement, repeat=3, min_time=0.0)
        extra[f"open_loop_n{m_n}_s"] = t_open
        extra[f"closed_loop_n{m_n}_s"] = t_closed
        extra[f"closed_over_open_n{m_n}"] = t_closed / t_open
    return Result(t_ours, e_ours, "python-control initial_response", t_pc, e_pc, extra=extra)


@case("simulate_closed_n10000", quick=False)
def simulate_closed_n10000(quick: bool) -> Result:
    """The paper's loop (F_1 = -T_D v_N, T_D = 5) at N = 10^4, release test, 1 s at 10 kHz.

    Ours: :func:`simulate` on a new model, end to end (row-only all-mode solve, O(N^2);
    secular-equation poles; residues from the rows; 256 MB peak). No peer runs here:
    the complete-modes path and every dense peer need the 20,000-state closed loop
    (3.2 GB per matrix, an O(N^3) mode solve of ~11 min, 6 GB) - the record gives the
    dense path's measured scaling instead (N = 3000: 70 s wall, 2.6 GB). Error vs the
    30-digit secular-equation modal reference on the same row-only modal data at 20
    times in [0.05, 1] s (its Newton started at our live poles, Re(mu) t > -40, and
    refined in 30 digits; residues in 30 digits), relative to |y_N(0)|; and y(0) (the
    modal series of the exact flexibility) vs the static deflection
    (``initial_error``).
    """
    n, td, fs = 10000, 5.0, 10e3
    t_ours, (model, res) = best_time(lambda: _fresh_run(n, td, fs), repeat=1, min_time=0.0)
    K = res.n_samples
    t = res.time_s
    idx = np.unique(np.linspace(K // 20, K - 1, 20).astype(int))
    y = res.tip_displacement
    y0 = float(model.static_deflection(model.point_load(n, -10.0))[-1])
    mu = np.asarray(res.poles)
    live = mu[(mu.real * t[idx[0]] > -40) & (mu.imag >= 0)]
    live = np.concatenate([live, np.conj(live[live.imag > 0])])
    t0 = time.perf_counter()
    ref = mp_release_tip_response(model, td, t[idx], modal=_row_modal_data(model),
                                  guesses=live)
    ref_s = time.perf_counter() - t0
    e_ours = _err(y, ref, idx, abs(y0))
    return Result(t_ours, e_ours, None, None, None, extra={
        "note": "N = 10^4 closed loop T_D = 5, release test, 1 s at 10 kHz, ours end to end "
                "on a new model (target <= 10 s); error vs a 30-digit reference on the same "
                "row-only modal data at 20 times in [0.05, 1] s, relative to |y_N(0)|",
        "method": res.method, "eigen_path": res.metadata.get("eigen_path"),
        "initial_error": abs(float(y[0]) - y0) / abs(y0), "live_poles": int(live.size),
        "reference_s": ref_s, "dense_path_n3000_s_measured": 70.3,
        "dense_path_n3000_peak_gb_measured": 2.6})
