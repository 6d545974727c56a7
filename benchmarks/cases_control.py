"""Critical gain cases (issue 4): the paper's loop (actuator 1, sensor N, velocity feedback).

ours: ``beamavc.control.critical_gain`` on a freshly built model (its modal
solution included): frequency-response phase crossings + eigenvalue
confirmation. peer: plain bisection on the largest real part of the
closed-loop eigenvalues ``A - T_D B C`` (``eigenvalue_critical_gain``, 61
geometric gains then bisection to 1e-12, 1e-10 for N = 200 in --quick), on the same plant.
Errors: ours vs
the bisection, and the bisection vs our independent frequency-method value.

Extra keys record python-control's ``stability_margins`` on the exported
state space (it goes through transfer-function polynomials): its gain margin
(``control_margins_gain``, None when it raises), whether it is right to 1e-6
(``control_margins_right``) and what it raised.
"""

from __future__ import annotations

import time
import warnings

from _harness import Result, best_time, case

from beamavc import LumpedBeam
from beamavc.control import critical_gain
from beamavc.control import eigenvalue_critical_gain as _deprecated_bisection
from beamavc.lti.plant import plant


def eigenvalue_critical_gain(*args, **kwargs):
    """The peer (eigenvalue bisection alone), deprecated in the API for one release."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return _deprecated_bisection(*args, **kwargs)


def _control_margin(model, n):
    try:
        import control
    except ImportError:  # pragma: no cover - bench extra missing
        return {"control_margins_gain": None, "control_margins_error": "not installed"}
    sys = plant(model, 1, n, "velocity").to_control()
    t = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gm = float(control.stability_margins(sys)[0])
        err = None
    except Exception as exc:
        gm, err = None, f"{type(exc).__name__}: {exc}"[:120]
    return {"control_margins_gain": gm, "control_margins_s": time.perf_counter() - t,
            "control_margins_error": err}


def _run(n: int, repeat: int, tol: float = 1e-12) -> Result:
    def ours():
        return critical_gain(LumpedBeam(n_elements=n))

    ours_s, res = best_time(ours, repeat=repeat, min_time=0.0)
    model = LumpedBeam(n_elements=n)
    model.modes()
    t = time.perf_counter()
    ref = eigenvalue_critical_gain(model, tol=tol)
    peer_s = time.perf_counter() - t
    extra = {"critical_gain": res.gain, "crossover_hz": res.crossover_hz,
             "unstable_mode": res.unstable_mode, "method_agreement": res.method_agreement,
             "bisection_gain": ref}
    extra.update(_control_margin(model, n))
    gm = extra["control_margins_gain"]
    extra["control_margins_right"] = bool(gm is not None and abs(gm - ref) <= 1e-6 * ref)
    return Result(ours_s, abs(res.gain - ref) / ref, "eigenvalue bisection", peer_s,
                  abs(ref - res.frequency_gain) / res.frequency_gain, extra)


@case("critical_gain_n5", quick=True)
def critical_gain_n5(quick: bool = False) -> Result:
    return _run(5, repeat=5)


@case("critical_gain_n200", quick=True)
def critical_gain_n200(quick: bool = False) -> Result:
    return _run(200, repeat=3, tol=1e-10 if quick else 1e-12)


@case("critical_gain_n500", quick=False)
def critical_gain_n500(quick: bool = False) -> Result:
    return _run(500, repeat=1)


def _run_reduced(n: int, peer_modes: int | None, tol: float) -> Result:
    """Large N: ours reduces automatically (``n_modes``, ``truncation_bound``).

    peer: the eigenvalue bisection on the full model (``peer_modes`` None) or on a
    ``peer_modes``-mode reduced model; ``ours_error`` is the relative difference
    to it, ``peer_error`` the bisection's difference to our frequency-method value.
    """
    from beamavc.control import FeedbackLoop, VelocityFeedback

    def ours():
        return critical_gain(LumpedBeam(n_elements=n))

    ours_s, res = best_time(ours, repeat=3, min_time=0.0)
    model = LumpedBeam(n_elements=n)
    loop = FeedbackLoop(model, VelocityFeedback(1.0), n_modes=peer_modes)
    t = time.perf_counter()
    _ = loop.kernel                               # the peer's plant (modes) included
    ref = eigenvalue_critical_gain(loop, tol=tol)
    peer_s = time.perf_counter() - t
    same = critical_gain(loop)                    # ours on the peer's (reduced) plant
    return Result(ours_s, abs(res.gain - ref) / ref,
                  "eigenvalue bisection" + ("" if peer_modes is None
                                            else f" ({peer_modes}-mode model)"),
                  peer_s, abs(ref - res.frequency_gain) / res.frequency_gain,
                  {"critical_gain": res.gain, "crossover_hz": res.crossover_hz,
                   "n_modes": res.n_modes, "truncation_bound": res.truncation_bound,
                   "method_agreement": res.method_agreement, "bisection_gain": ref,
                   "bisection_modes": peer_modes, "bisection_tol": tol,
                   "ours_on_peer_plant": same.gain,
                   "ours_on_peer_plant_error": abs(same.gain - ref) / ref})


@case("critical_gain_n1000", quick=False)
def critical_gain_n1000(quick: bool = False) -> Result:
    return _run_reduced(1000, None, 1e-9)


@case("critical_gain_n10000", quick=False)
def critical_gain_n10000(quick: bool = False) -> Result:
    return _run_reduced(10000, 50, 1e-12)


def _secular_error(sec, s, g):
    """Largest relative Newton correction ``|f / f'| / |s|`` at the poles ``s`` of a
    velocity loop ``1 + g P``, f = delta F(o + delta) about each pole's nearest origin
    summed here term by term (independently of the package's evaluation), f' by a
    central difference: the first-order distance of each pole to a root of F."""
    import numpy as np

    oidx = sec.nearest_origin(s)
    o = sec.origin[oidx]

    def f(delta, c):
        sc = o[c] + delta
        with np.errstate(divide="ignore", invalid="ignore"):
            T = 1.0 / ((sc[:, None] - sec.lp[None, :]) * (sc[:, None] - sec.lm[None, :]))
            num = sec.bq[None, :, 0] + sc[:, None] * sec.bv[None, :, 0]
            terms = g * num * T * delta[:, None]
        own = sec.omode[oidx[c]]
        k = np.flatnonzero(own >= 0)
        terms[k, own[k]] = g * num[k, own[k]] / (sc[k] - sec.partner[oidx[c][k]])
        return delta + terms.sum(axis=1)

    from beamavc.control.secular import CLUSTER

    err = np.empty(s.size)
    for c0 in range(0, s.size, 64):
        c = np.arange(c0, min(c0 + 64, s.size))
        d = s[c] - o[c]
        h = 1e-9 * np.abs(s[c])
        df = (f(d + h, c) - f(d - h, c)) / (2 * h)
        err[c] = np.abs(f(d, c) / df) / np.abs(s[c])
    # inside the cluster of open-loop poles at -1/beta (two within CLUSTER |s|) the roots
    # nearly coincide (f' ~ 0): a first-order correction says nothing there
    crowd = np.asarray(sec.origin_tree().query_ball_point(
        np.column_stack([s.real, s.imag]), CLUSTER * np.abs(s), return_length=True)) >= 2
    return float(np.max(err[~crowd], initial=0.0)), float(np.max(err))


def _root_locus_case(n: int, n_gains: int, dense_peer: bool, target_s: float) -> Result:
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    from beamavc.control import root_locus
    from beamavc.control.loop import as_loop
    from beamavc.control.secular import CLUSTER, secular_problem

    n_peer = 3
    model = LumpedBeam(n_elements=n)
    t = time.perf_counter()
    if dense_peer:
        model.modes()                # every mode shape (the dense peer's state matrix)
    loop = as_loop(model)
    K = loop.kernel                  # without the peer: the transducer rows only
    modes_s = time.perf_counter() - t
    t = time.perf_counter()
    crit = critical_gain(loop)
    crit_s = time.perf_counter() - t
    gains = np.geomspace(1e-3, 3.0, n_gains - 1) * crit.gain

    t, c = time.perf_counter(), time.process_time()
    rl = root_locus(loop, gains=gains, max_points=n_gains)
    ours_s, cpu_s = time.perf_counter() - t, time.process_time() - c
    sec, _ = secular_problem(K)
    pick = np.linspace(1, rl.gains.size - 1, n_peer).astype(int)
    extra = {"n_gains": int(rl.gains.size), "n_poles": int(rl.poles.shape[1]),
             "path": rl.path, "cpu_s": cpu_s, "target_s": target_s, "modes_s": modes_s,
             "critical_gain_s": crit_s, "critical_gain": crit.gain,
             "critical_gain_path": crit.path}
    if not dense_peer:
        # no dense peer at this size (eigenvalues of a 2N x 2N matrix per gain): the error
        # column is the secular residual at the reported poles, summed independently
        res = [_secular_error(sec, rl.poles[i], float(rl.gains[i])) for i in pick]
        extra["error_is"] = ("max relative Newton correction |f/f'|/|s| at the poles of 3 "
                             "gains outside the cluster at -1/beta (ours_error_all: all)")
        extra["ours_error_all"] = max(r[1] for r in res)
        return Result(ours_s, max(r[0] for r in res), None, None, None, extra)
    peer_t, errs, errs_all = 0.0, [], []
    for i in pick:
        t = time.perf_counter()
        dense = np.linalg.eigvals(K.state_matrix(float(rl.gains[i])))
        peer_t += time.perf_counter() - t
        s = rl.poles[i]
        c = np.abs(s[:, None] - dense[None, :])
        r, k = linear_sum_assignment(c)
        rel = c[r, k] / np.maximum(np.abs(dense[k]), 1.0)
        crowd = np.sum(np.abs(s[r, None] - sec.origin[None, :])
                       <= CLUSTER * np.abs(s[r])[:, None], axis=1) >= 2
        errs.append(float(np.max(rel[~crowd])))
        errs_all.append(float(np.max(rel)))
    extra.update({"peer_gains": n_peer, "peer_s_measured": peer_t,
                  "ours_error_all": max(errs_all)})
    return Result(ours_s, max(errs), "dense eig per gain (numpy)",
                  peer_t / n_peer * rl.gains.size, None, extra)


@case("root_locus_n1000", quick=False)
def root_locus_n1000(quick: bool = False) -> Result:
    """Root locus at N = 1000 (2000 poles) on 200 gains by the secular path (target 1 s).

    ours: ``root_locus(model, gains=...)`` (continuation + Aberth on the secular
    equation, every mode kept; the model's modes are computed beforehand and
    timed apart as ``modes_s``, as is the critical gain the locus includes).
    peer: numpy's dense eigenvalues of the closed-loop state matrix per gain
    (``Kernel.state_matrix``), timed on ``peer_gains`` of the 200 gains and
    scaled to 200 (``peer_s``; ``peer_s_measured`` is the raw time).
    ours_error: the largest relative distance of a matched pole to the dense
    ones on those gains, over the poles not inside the cluster of open-loop
    poles at -1/beta (``ours_error_all`` includes them: there neither method
    resolves the individual roots); peer_error: None.
    """
    return _root_locus_case(1000, 200, True, 1.0)


@case("root_locus_n10000", quick=False)
def root_locus_n10000(quick: bool = False) -> Result:
    """Root locus at N = 10^4 (20,000 poles) on 200 gains (target 10 s).

    As ``root_locus_n1000`` (the modes through the loop's kernel: transducer rows
    only); no dense peer (a 20,000-state eigenvalue problem per gain): ours_error is
    the largest relative Newton correction ``|f / f'| / |s|`` of the secular function
    at the reported poles of 3 gains, summed independently of the package's
    evaluation (the first-order distance of each pole to a root).
    """
    return _root_locus_case(10000, 200, False, 10.0)
