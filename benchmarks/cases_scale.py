"""Every analysis at N = 1000 and 10^4 (issue 28 item 1): modal FRF, margins, plant export.

The paper's loop (force on node 1, velocity of node N, T_D feedback) on a lumped beam
of N = 1000 elements (2000 states). Each case times ours on a model whose modes are
computed beforehand (their solve is recorded apart as ``modes_s``: it is shared by
every analysis of a model) and ``ours_with_modes_s`` from a fresh model. The other
analyses of item 1 have their cases elsewhere: ``simulate_closed_n1000``
(cases_simulate), ``root_locus_n1000`` (cases_control), ``best_damping_gain_n1000``
(cases_control_scale).

The ``_n10000`` cases keep every one of the 10^4 modes: the model's all-mode solve
keeps only the mode-shape rows the plant's transducers reach (``model.modes(count,
dofs=...)``, O(N) memory per mode; a model without that request gives its complete
shapes, the dense O(N^3) solve) and the modal plant keeps its state matrix implicit,
so no N x N (or 2N x 2N) array is formed by the analyses; the file of the plant
export holds the dense A by its format (written row block by row block). Their
``modes_s`` is the first call on a fresh model (the solve included), ``ours_s`` a
second call on it. ``rows_error`` of the ``_n1000`` cases: the largest relative
difference between the analysis on row-only modes (the dense solve's rows) and on
the complete ones.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
from _harness import Result, best_time, case

N = 1000
BIG = 10_000


def _model(n=N, solve=True):
    from beamavc import LumpedBeam

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")           # N = 1000: DiscretisationWarning
        model = LumpedBeam(n_elements=n)
        t = time.perf_counter()
        if solve:
            model.modes()
    return model, time.perf_counter() - t


def _rows_only(model):
    """A fresh copy of ``model`` (no complete modes cached): its analyses ask for the
    transducers' rows, which the model's all-mode solver for large models ('banded',
    above ``BANDED_LIMIT`` DOFs) computes alone; ``rows_error`` compares its results
    with the dense path's (the model given, solved densely beforehand)."""
    from dataclasses import replace

    return replace(model)


def _cold() -> None:
    """Forget the secular problems of earlier loops (shared by their data: a loop on the
    same model and controller reuses their certified roots), so that a case times the
    solve itself."""
    from beamavc.control import _secular_shared

    _secular_shared.forget()


def _rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b) / np.abs(b)))


@case("frf_modal_n1000", quick=False)
def frf_modal_n1000(quick: bool = False) -> Result:
    """Modal FRF j w H_{N,1} on 1000 frequencies (1 Hz - 5 kHz), every mode kept.

    peer: the direct banded solve of (K + j w C - w^2 M) Y = F with one refinement
    step (``second_order(...).frequency_response(w, refine=1)``), which is also the
    reference: ``ours_error`` = max relative difference to it, ``peer_error`` how much
    a second refinement step moves it (its own accuracy).
    """
    from beamavc import LumpedBeam, frequency_response
    from beamavc.lti.plant import second_order

    w = 2 * math.pi * np.geomspace(1.0, 5000.0, 1000)
    model, modes_s = _model()
    ours_s, h = best_time(lambda: frequency_response(model, w, 1, N, "velocity").response,
                          repeat=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t = time.perf_counter()
        frequency_response(LumpedBeam(n_elements=N), w, 1, N, "velocity")
        fresh_s = time.perf_counter() - t
    so = second_order(model, 1, N, "velocity")
    peer_s, ref = best_time(lambda: so.frequency_response(w, refine=1)[:, 0, 0], repeat=3)
    ref2 = so.frequency_response(w, refine=2)[:, 0, 0]
    err = float(np.max(np.abs(h - ref) / np.abs(ref)))
    rows = frequency_response(_rows_only(model), w, 1, N, "velocity").response
    return Result(ours_s, err, "direct banded solve (refined)", peer_s,
                  float(np.max(np.abs(ref2 - ref) / np.abs(ref))),
                  {"modes_s": modes_s, "ours_with_modes_s": fresh_s, "n_frequencies": 1000,
                   "rows_error": _rel(rows, h)})


@case("frf_modal_n10000", quick=False)
def frf_modal_n10000(quick: bool = False) -> Result:
    """As ``frf_modal_n1000`` at N = 10^4 (every mode kept; the transducers' rows only)."""
    from beamavc import frequency_response
    from beamavc.lti.plant import second_order

    w = 2 * math.pi * np.geomspace(1.0, 5000.0, 1000)
    model, _ = _model(BIG, solve=False)
    t = time.perf_counter()
    first = frequency_response(model, w, 1, BIG, "velocity")
    modes_s = time.perf_counter() - t
    ours_s, h = best_time(lambda: frequency_response(model, w, 1, BIG, "velocity").response,
                          repeat=2, min_time=0.0)
    so = second_order(model, 1, BIG, "velocity")
    peer_s, ref = best_time(lambda: so.frequency_response(w, refine=1)[:, 0, 0], repeat=1,
                            min_time=0.0)
    ref2 = so.frequency_response(w, refine=2)[:, 0, 0]
    return Result(ours_s, _rel(h, ref), "direct banded solve (refined)", peer_s,
                  _rel(ref2, ref), {"modes_s": modes_s, "n_modes": int(first.n_modes),
                                    "n_frequencies": 1000})


@case("margins_at_gain_n1000", quick=False)
def margins_at_gain_n1000(quick: bool = False) -> Result:
    """all_margins at T_D = 0.4 x the critical gain (every closed-loop pole certified).

    peer: python-control ``stability_margins`` on the exported state space (2000
    states; it expands transfer-function polynomials). Errors: the gain margin times
    the operating gain against the critical gain (``critical_gain``, frequency and
    eigenvalue methods), relative.
    """
    from beamavc.control import FeedbackLoop, VelocityFeedback, all_margins, critical_gain
    from beamavc.lti.plant import plant

    model, modes_s = _model()
    crit = critical_gain(FeedbackLoop(model, VelocityFeedback(1.0), 1, N, "velocity")).gain
    g = 0.4 * crit

    def ours():
        _cold()                 # each repeat from scratch (no roots of an earlier call)
        return all_margins(FeedbackLoop(model, VelocityFeedback(g), 1, N, "velocity"))

    ours_s, m = best_time(ours, repeat=3, min_time=0.0)
    twin = _rows_only(model)
    rc = critical_gain(FeedbackLoop(twin, VelocityFeedback(1.0), 1, N, "velocity")).gain
    rm = all_margins(FeedbackLoop(twin, VelocityFeedback(g), 1, N, "velocity"))
    extra = {"modes_s": modes_s, "gain": g, "critical_gain": crit,
             "gain_margin": m.gain_margin, "phase_margin_deg": m.phase_margin_deg,
             "rows_error": max(_rel(rc, crit), _rel(rm.gain_margin, m.gain_margin),
                               _rel(rm.phase_margin_deg, m.phase_margin_deg))}
    try:
        import control

        sys_c = plant(model, 1, N, "velocity").to_control()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t = time.perf_counter()
            gm = float(control.stability_margins(sys_c * g)[0])
            peer_s = time.perf_counter() - t
        peer_err = abs(gm * g - crit) / crit
    except Exception as exc:  # record what the peer raised
        peer_s, peer_err = None, None
        extra["peer_raised"] = f"{type(exc).__name__}: {exc}"[:120]
    return Result(ours_s, abs(m.gain_margin * g - crit) / crit,
                  "control.stability_margins", peer_s, peer_err, extra)


@case("margins_at_gain_n10000", quick=False)
def margins_at_gain_n10000(quick: bool = False) -> Result:
    """all_margins at T_D = 0.4 x the critical gain at N = 10^4, every mode kept.

    No peer runs at this size (python-control's polynomials of 20000 states); the
    critical gain (``critical_gain_s``, both methods) and the margins are timed on a
    model whose all-mode solve (``modes_s``) ran first; ``ours_s`` from scratch (the
    secular problems of the critical gain's loop forgotten), ``after_critical_gain_s``
    right after it (its certified roots shared, as in ``beamavc margin``). ours_error:
    the gain margin times the operating gain against the critical gain, relative;
    peer_error: the critical gain's frequency-method value against its eigenvalue
    (secular) value.
    """
    from beamavc.control import FeedbackLoop, VelocityFeedback, all_margins, critical_gain

    model, _ = _model(BIG, solve=False)
    t = time.perf_counter()
    _ = FeedbackLoop(model, VelocityFeedback(1.0), 1, BIG, "velocity").displacement_plant
    modes_s = time.perf_counter() - t
    t = time.perf_counter()
    c = critical_gain(FeedbackLoop(model, VelocityFeedback(1.0), 1, BIG, "velocity"))
    crit_s = time.perf_counter() - t
    g = 0.4 * c.gain
    t = time.perf_counter()
    warm = all_margins(FeedbackLoop(model, VelocityFeedback(g), 1, BIG, "velocity"))
    warm_s = time.perf_counter() - t
    _cold()
    t = time.perf_counter()
    m = all_margins(FeedbackLoop(model, VelocityFeedback(g), 1, BIG, "velocity"))
    ours_s = time.perf_counter() - t
    assert m.gain_margin == warm.gain_margin
    return Result(ours_s, abs(m.gain_margin * g - c.gain) / c.gain, None, None,
                  abs(c.frequency_gain - c.gain) / c.gain,
                  {"modes_s": modes_s, "critical_gain_s": crit_s, "critical_gain": c.gain,
                   "after_critical_gain_s": warm_s,
                   "critical_gain_path": c.path, "n_modes": c.n_modes, "gain": g,
                   "gain_margin": m.gain_margin, "phase_margin_deg": m.phase_margin_deg})


@case("plant_export_2ch_n1000", quick=False)
def plant_export_2ch_n1000(quick: bool = False) -> Result:
    """``plant`` of a 2 x 2 plant (force on nodes 1 and N/2, velocity of N and N/2)
    written to .npz (atomic, compressed).

    peer: python-control ``ss`` of the same matrices written by
    ``numpy.savez_compressed`` (A, B, C, D only). ours_error: the largest difference
    of the matrices read back by ``read_plant`` (0: the file holds the exact floats).
    ``rows_error``: the file of the large-model row-only solve against this one, each
    matrix relative to its largest entry (the shapes on the rows it holds).
    """
    import tempfile
    from pathlib import Path

    from beamavc.io.plant_export import write_npz
    from beamavc.io.plants import read_plant
    from beamavc.lti.plant import plant

    model, modes_s = _model()
    tmp = Path(tempfile.mkdtemp())

    def ours():
        p = plant(model, [1, N // 2], [N, N // 2], "velocity")
        write_npz(p, tmp / "ours.npz")
        return p

    ours_s, p = best_time(ours, repeat=3, min_time=0.0)
    back = read_plant(tmp / "ours.npz").system
    err = max(float(np.max(np.abs(np.asarray(getattr(back, k)) - getattr(p, k))))
              for k in "ABCD")
    peer, peer_s = None, None
    try:
        import control

        def peer_fn():
            s = control.ss(p.A, p.B, p.C, p.D)
            np.savez_compressed(tmp / "peer.npz", A=s.A, B=s.B, C=s.C, D=s.D)

        peer = "control.ss + numpy.savez_compressed"
        peer_s, _ = best_time(peer_fn, repeat=3, min_time=0.0)
    except ImportError:  # pragma: no cover - bench extra missing
        pass
    twin = plant(_rows_only(model), [1, N // 2], [N, N // 2], "velocity")
    write_npz(twin, tmp / "rows.npz")
    with np.load(tmp / "rows.npz") as a, np.load(tmp / "ours.npz") as b:
        def rel(x, y):                 # relative to the matrix's largest entry
            return float(np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300))

        rows_err = max(rel(a[k], b[k]) for k in "ABCD")
        rows_err = max(rows_err, rel(a["mode_shapes"], b["mode_shapes"][
            a["mode_shape_dofs"].astype(int)]))
    return Result(ours_s, err, peer, peer_s, None,
                  {"modes_s": modes_s, "states": int(p.A.shape[0]),
                   "file_bytes": (tmp / "ours.npz").stat().st_size, "rows_error": rows_err})


@case("plant_export_2ch_n10000", quick=False)
def plant_export_2ch_n10000(quick: bool = False) -> Result:
    """As ``plant_export_2ch_n1000`` at N = 10^4 (20000 states, every mode kept).

    The modal plant keeps A implicit; the .npz member A (the file format's dense
    20000 x 20000 matrix, 3.2 GB before compression) is written row block by row
    block. No peer at this size (python-control ``ss`` would hold the dense A).
    ours_error: the largest difference of B, C, D read back (``numpy.load``) and of
    A's nonzero pattern and values checked block by block against omega and zeta.
    """
    import tempfile
    from pathlib import Path

    from beamavc.io.plant_export import write_npz
    from beamavc.lti.plant import plant

    model, _ = _model(BIG, solve=False)
    tmp = Path(tempfile.mkdtemp())
    t = time.perf_counter()
    p = plant(model, [1, BIG // 2], [BIG, BIG // 2], "velocity")
    modes_s = time.perf_counter() - t

    def ours():
        q = plant(model, [1, BIG // 2], [BIG, BIG // 2], "velocity")
        write_npz(q, tmp / "ours.npz")
        return q

    ours_s, p = best_time(ours, repeat=1, min_time=0.0)
    with np.load(tmp / "ours.npz", mmap_mode=None) as f:
        err = max(float(np.max(np.abs(f[k] - getattr(p, k)))) for k in "BCD")
        A = f["A"]
        m = p.modes.count
        w, z = p.modes.omega, p.damping_ratios
        i = np.arange(m)
        err = max(err, float(np.max(np.abs(A[i, m + i] - 1.0))),
                  float(np.max(np.abs(A[m + i, i] + w ** 2))),
                  float(np.max(np.abs(A[m + i, m + i] + 2 * z * w))))
        nnz = int(np.count_nonzero(A))
        del A
    return Result(ours_s, err, None, None, None,
                  {"modes_s": modes_s, "states": int(p.n_states), "A_nonzeros": nnz,
                   "file_bytes": (tmp / "ours.npz").stat().st_size})
