"""Modal analysis cases (issue: core model)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from _harness import Result, best_time, case

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference import lumped_fundamental_mp

from beamavc import LumpedBeam


def _fundamental_reference(N: int) -> float:
    return math.sqrt(float(lumped_fundamental_mp(N, dps=25, iterations=16)))


@case("modes_n100000", quick=True)
def modes_n100000(quick: bool) -> Result:
    """Lowest 10 modes at N = 100,000 (sparse shift-invert with the exact flexibility)."""
    N = 100_000

    def ours():
        return LumpedBeam(n_elements=N).modes(10).omega

    t, w = best_time(ours, repeat=2 if quick else 5, min_time=0.0)
    ref = _fundamental_reference(N) if not quick else None
    err = abs(w[0] - ref) / ref if ref else None
    return Result(t, err, extra={"n_modes": 10, "fundamental_hz": w[0] / (2 * math.pi)})


@case("modes_n2000", quick=True)
def modes_n2000(quick: bool) -> Result:
    """Lowest 10 modes at N = 2000: ours vs dense scipy.linalg.eigh(K, M)."""
    import scipy.linalg as sla

    N = 2000
    ref = _fundamental_reference(N)

    def ours():
        return LumpedBeam(n_elements=N).modes(10).omega

    model = LumpedBeam(n_elements=N)
    K, M = model.stiffness_matrix.toarray(), model.mass_matrix.toarray()

    def peer():
        return np.sqrt(sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 9]))

    t_ours, w_ours = best_time(ours, repeat=5)
    t_peer, w_peer = best_time(peer, repeat=1 if quick else 3, min_time=0.0)
    # and all modes, dense, for the record (ours: SVD route)
    t_all, w_all = best_time(lambda: LumpedBeam(n_elements=N).modes(method="dense").omega,
                             repeat=1, min_time=0.0)
    return Result(t_ours, abs(w_ours[0] - ref) / ref, "scipy.linalg.eigh (dense, K, M)",
                  t_peer, abs(w_peer[0] - ref) / ref,
                  extra={"ours_all_modes_dense_s": t_all,
                         "ours_all_modes_dense_error": abs(w_all[0] - ref) / ref})


def _scipy_dense_modes(model) -> np.ndarray:
    """The lumped dense route before issue 28 (scipy's trsm and gesdd): omega [rad/s]."""
    import scipy.linalg as sla

    from beamavc.models.modal import finalise_modes

    M = model.mass_matrix.toarray()
    L = np.linalg.cholesky(M)
    D = model.curvature_matrix.toarray()
    Bt = sla.solve_triangular(L, D.T, lower=True)
    _, s, Wt = sla.svd(Bt.T, full_matrices=False, lapack_driver="gesdd", check_finite=False)
    lam = model.joint_stiffness / model.element_length ** 2 * s ** 2
    V = sla.solve_triangular(L.T, Wt.T, lower=False)
    MV = model.mass_product(V)
    rq = np.einsum("ij,ij->j", V, MV) / np.einsum("ij,ij->j", MV, model.flexibility(MV))
    lam = np.where(lam < np.sqrt(lam.min() * lam.max()), rq, lam)
    return np.asarray(finalise_modes(lam, V, M, model.tip_dof).omega)


@case("lumped_dense_modes_numpy", quick=True)
def lumped_dense_modes_numpy(quick: bool) -> Result:
    """All modes, dense route, N = 5 / 400 / 1000: ours (numpy only: the bidiagonal Cholesky
    factor's two substitutions + numpy's gesdd; no scipy import, issue 28 item 3) vs the
    same route on scipy (solve_triangular + scipy.linalg.svd), in this process. Errors:
    the fundamental against the 25-digit reference; ``max_frequency_difference``: the
    largest relative difference of all frequencies between the two (0: bit for bit)."""
    sizes = (5, 400) if quick else (5, 400, 1000)
    extra, ours_s = {}, {}
    diff = 0.0
    for N in sizes:
        t_o, w_o = best_time(lambda N=N: LumpedBeam(n_elements=N).modes(method="dense").omega,
                             repeat=3, min_time=0.0)
        t_p, w_p = best_time(lambda N=N: _scipy_dense_modes(LumpedBeam(n_elements=N)),
                             repeat=3, min_time=0.0)
        ours_s[N] = (t_o, t_p)
        extra[f"n{N}_ours_s"], extra[f"n{N}_scipy_s"] = t_o, t_p
        diff = max(diff, float(np.max(np.abs(w_o - w_p) / w_p)))
    N = sizes[-1]
    ref = _fundamental_reference(N)
    w = LumpedBeam(n_elements=N).modes(method="dense").omega
    extra["max_frequency_difference"] = diff
    extra["note"] = f"timed at N = {N}; the other sizes in n*_s"
    return Result(ours_s[N][0], abs(w[0] - ref) / ref, "same route on scipy (trsm + gesdd)",
                  ours_s[N][1], abs(_scipy_dense_modes(LumpedBeam(n_elements=N))[0] - ref)
                  / ref, extra=extra)


def _transducer_rows(N: int) -> list[int]:
    """Six transducer rows (0-based dofs) spread along the beam, the tip among them."""
    return sorted({max(0, round(N * x) - 1) for x in (0.1, 0.25, 0.4, 0.6, 0.8, 1.0)})


def _modal_sum_error(model, modes) -> float:
    """|sum_i v_i(tip)^2 / omega_i^2 - F[tip, tip]| / F: completeness and normalisation."""
    tip = model.tip_dof
    e = np.zeros(model.n_dof)
    e[tip] = 1.0
    F = float(model.flexibility(e)[tip])
    v = modes.rows([tip])[0]
    return abs(float(np.sum(v * v / modes.omega ** 2)) - F) / F


@case("modes_all_rows_n10000", quick=True)
def modes_all_rows_n10000(quick: bool) -> Result:
    """All N = 10,000 modes with six transducer rows (method 'banded', issue 28 item 1):
    O(N^2) time, O(N) memory per mode. No peer at this size (the dense SVD path needs
    ~11 min and ~6 GB; see ``modes_all_rows_n2000``). Error: the fundamental against the
    25-digit reference; ``modal_sum_error``: the tip's modal sum against the exact
    flexibility (a lost or doubled mode would show)."""
    N = 2000 if quick else 10_000
    rows = _transducer_rows(N)

    def ours():
        model = LumpedBeam(n_elements=N)
        return model, model.modes(dofs=rows)

    t, (model, modes) = best_time(ours, repeat=1 if quick else 3, min_time=0.0)
    ref = _fundamental_reference(N)
    return Result(t, abs(modes.omega[0] - ref) / ref,
                  extra={"n": N, "n_modes": modes.count, "rows": len(modes.dofs),
                         "modal_sum_error": _modal_sum_error(model, modes),
                         "target_s": 10.0})


@case("modes_all_rows_n2000", quick=True)
def modes_all_rows_n2000(quick: bool) -> Result:
    """All modes with six transducer rows at N = 1000 / 2000: ours (method 'banded') vs the
    dense path (SVD of D L^-T, all rows) in the same run, and scipy.linalg.eigh(K, M) in
    ``eigh_*``. Errors: the fundamental against the 25-digit reference;
    ``max_frequency_difference``: the largest relative difference of all frequencies,
    banded vs dense; ``max_row_difference``: the largest difference of the held rows
    (shapes mass-normalised, same sign convention) over the largest row entry."""
    import scipy.linalg as sla

    sizes = (1000,) if quick else (1000, 2000)
    extra = {}
    for N in sizes:
        rows = _transducer_rows(N)
        t_o, b = best_time(lambda N=N, rows=rows: LumpedBeam(n_elements=N).modes(dofs=rows),
                           repeat=3, min_time=0.0)
        t_d, d = best_time(lambda N=N: LumpedBeam(n_elements=N).modes(method="dense"),
                           repeat=1, min_time=0.0)
        model = LumpedBeam(n_elements=N)
        K, M = model.stiffness_matrix.toarray(), model.mass_matrix.toarray()
        t_e, lam_e = best_time(lambda K=K, M=M: sla.eigh(K, M, eigvals_only=True), repeat=1,
                               min_time=0.0)
        ref = _fundamental_reference(N)
        extra[f"n{N}_ours_s"], extra[f"n{N}_dense_s"], extra[f"n{N}_eigh_s"] = t_o, t_d, t_e
        extra[f"n{N}_ours_error"] = abs(b.omega[0] - ref) / ref
        extra[f"n{N}_dense_error"] = abs(d.omega[0] - ref) / ref
        extra[f"n{N}_eigh_error"] = abs(math.sqrt(lam_e[0]) - ref) / ref
        extra[f"n{N}_max_frequency_difference"] = float(np.max(np.abs(b.omega - d.omega)
                                                               / d.omega))
        dr = d.shapes[b.dofs]
        extra[f"n{N}_max_row_difference"] = float(np.max(np.abs(b.shapes - dr))
                                                  / np.max(np.abs(dr)))
    N = sizes[-1]
    extra["note"] = f"timed at N = {N}; the other sizes in n*_s"
    return Result(extra[f"n{N}_ours_s"], extra[f"n{N}_ours_error"],
                  "dense path (SVD, all rows); eigh in eigh_*", extra[f"n{N}_dense_s"],
                  extra[f"n{N}_dense_error"], extra=extra)
