"""All modes of a large lumped beam with only some mode-shape rows (method 'banded', issue 28).

References: the dense path (SVD of D L^-T, an independent algorithm), the
exact flexibility (cumulative sums) for the modal sum, and numbers that
follow from the problem (eigenvalue and eigenvector perturbation bounds):

* eigenvalues: the dense path's singular values carry an absolute error
  ~ eps s_max, so lambda = scale s^2 a relative error ~ 2 eps sqrt(lambda_max
  / lambda), times the condition number kappa_L = sqrt(cond M) of the
  Cholesky factor its triangular solves go through (large for the
  'concentrated' mass, whose M is nearly singular); its Rayleigh-quotient
  range and the banded path are ~ eps (checked against mpmath while
  developing): tolerance ``EIG_C eps kappa_L (1 + sqrt(lambda_max / lambda_i))``;
* shape rows: a backward error eps ||K|| moves an eigenvector by
  ~ eps lambda_max / gap_i (gap_i: distance to the nearest other eigenvalue),
  the bound of either path, again times kappa_L for the dense one:
  ``VEC_C eps kappa_L lambda_max / gap_i`` relative to the shape's 2-norm.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamavc.models.banded_eigen import pencil_eigenvalues
from beamavc.models.lumped import LumpedBeam

EPS = np.finfo(float).eps
EIG_C = 32.0
VEC_C = 8.0


def _rows(N):
    return np.array(sorted({0, N // 3, N // 2, N - 2, N - 1}))


def _kappa_l(model):
    ev = np.linalg.eigvalsh(model.mass_matrix.toarray())
    return float(np.sqrt(ev[-1] / ev[0]))


def _gaps(lam):
    d = np.diff(lam)
    return np.minimum(np.r_[np.inf, d], np.r_[d, np.inf])


@pytest.mark.parametrize("N", [50, 200, 1000])
@pytest.mark.parametrize("mass_model,eta", [("uniform", None), ("concentrated", None),
                                            ("uniform", 1.7)])
def test_banded_equals_dense(N, mass_model, eta):
    model = LumpedBeam(n_elements=N, mass_model=mass_model, stiffness_factor=eta)
    dense = model.dense_modes()
    dofs = _rows(N)
    banded = model.banded_modes(N, dofs)
    assert banded.count == N and banded.holds(dofs) and not banded.complete
    assert banded.dofs.dtype.kind == "i" and set(dofs) <= set(banded.dofs.tolist())
    lam_d, lam_b = dense.omega ** 2, banded.omega ** 2
    top, kl = lam_d[-1], _kappa_l(model)
    tol = EIG_C * EPS * kl * (1.0 + np.sqrt(top / lam_d))
    assert np.all(np.abs(lam_b - lam_d) <= tol * lam_d), float(np.max(
        np.abs(lam_b - lam_d) / (tol * lam_d)))
    norm = np.linalg.norm(dense.shapes, axis=0)
    vtol = VEC_C * EPS * kl * top / _gaps(lam_d) + EIG_C * EPS
    err = np.max(np.abs(banded.rows(dofs) - dense.shapes[dofs]), axis=0) / norm
    assert np.all(err <= vtol), (int(np.argmax(err / vtol)), float(np.max(err / vtol)))


@pytest.mark.parametrize("N", [50, 200])
@pytest.mark.parametrize("mass_model", ["consistent", "lumped"])
def test_fe_banded_equals_dense(N, mass_model):
    # the same bounds (the FE dense path: plain SVD of G L^-T, no Rayleigh quotients)
    from beamavc.models.fe_beam import FEBeam

    model = FEBeam(n_elements=N, mass_model=mass_model)
    n = model.n_dof
    dofs = np.array(sorted({0, 1, n // 2, n - 2, n - 1}))   # w and theta rows
    _check_against_dense(model, model.banded_modes(n, dofs), dofs)


def test_pencil_eigenvalues_match_eigh():
    import scipy.linalg as sla

    N = 300
    model = LumpedBeam(n_elements=N)
    K, M = model.stiffness_matrix.toarray(), model.mass_matrix.toarray()
    kb = np.zeros((3, N))
    for k in range(3):
        kb[2 - k, k:] = np.diag(K, k)
    mb = np.zeros((2, N))
    mb[1], mb[0, 1:] = np.diag(M), np.diag(M, 1)
    ref = sla.eigh(K, M, eigvals_only=True)
    # both backward stable: absolute error ~ eps N lambda_max
    assert np.max(np.abs(pencil_eigenvalues(kb, mb) - ref)) <= 8 * N * EPS * ref[-1]


def _modal_sum(model, r, q, modes):
    """(sum_i v_i(r) v_i(q) / omega_i^2 - F[r, q], the bound of that error, the terms)."""
    N = model.n_dof
    lam = modes.omega ** 2
    vr, vq = modes.rows([r])[0], modes.rows([q])[0]
    terms = vr * vq / lam
    e = np.zeros(N)
    e[q] = 1.0
    F = model.flexibility(e)[r]                        # exact: cumulative sums
    # the banded path's own bounds (no dense factor kappa_L here): rows eps lambda_max /
    # gap_i of the shape's norm, eigenvalues ~ eps (Lanczos, Rayleigh quotients)
    dense = model.modes(method="dense")                # its gaps and norms, for the bound
    ld, norm = dense.omega ** 2, np.linalg.norm(dense.shapes, axis=0)
    row = VEC_C * EPS * ld[-1] / _gaps(ld) * norm
    rel = EIG_C * EPS
    bound = np.sum((row * (np.abs(vr) + np.abs(vq)) + rel * np.abs(vr * vq)) / lam)
    return terms.sum() - F, bound + 8 * N * EPS * abs(F), terms


@settings(max_examples=8, deadline=None)
@given(N=st.integers(30, 160), concentrated=st.booleans(),
       eta=st.one_of(st.none(), st.floats(0.5, 3.0)),
       pick=st.lists(st.floats(0, 1), min_size=2, max_size=2))
def test_modal_sum_is_the_flexibility(N, concentrated, eta, pick):
    # sum_i v_i(r) v_i(q) / omega_i^2 = F[r, q]: every mode present once, mass-normalised
    model = LumpedBeam(n_elements=N, mass_model="concentrated" if concentrated else "uniform",
                       stiffness_factor=eta)
    r, q = (min(N - 1, int(p * N)) for p in pick)
    error, bound, _ = _modal_sum(model, r, q, model.modes(method="banded", dofs=[r, q]))
    assert abs(error) <= bound


@pytest.mark.parametrize("mass_model", ["uniform", "concentrated"])
def test_the_modal_sum_sees_a_lost_mode(mass_model):
    # at the tip every term v_i(N)^2 / omega_i^2 is positive: dropping (or doubling) any
    # mode of the lowest quarter, where the Lanczos/lattice seam lies, moves the sum by more
    # than the bound (the bound is a worst case: the error found is ~ eps F)
    model = LumpedBeam(n_elements=40, mass_model=mass_model)
    modes = model.modes(method="banded", dofs=[39])
    error, bound, terms = _modal_sum(model, 39, 39, modes)
    assert abs(error) <= bound < np.min(terms[:10])


def test_api_dofs_and_cache():
    model = LumpedBeam(n_elements=600)
    a = model.modes(dofs=[599, 10])
    assert not a.complete and a.count == 600 and a.holds([10, 599])
    assert model.modes(dofs=[10]) is a                 # cached: it holds the rows asked for
    b = model.modes(300, dofs=[10])                    # a smaller count: the cached solve
    np.testing.assert_array_equal(b.omega, a.omega[:300])
    dense = model.modes(method="dense")
    assert dense.complete
    c = model.modes(dofs=[5])                          # rows not held: the dense solve serves
    assert c.complete or c.holds([5])
    small = LumpedBeam(n_elements=100)                 # below BANDED_LIMIT: dense as before
    np.testing.assert_array_equal(small.modes(dofs=[3]).omega, small.modes().omega)


@pytest.mark.parametrize("dofs,match", [([0, 5000], r"dofs must lie in 0\.\.599.*got 5000"),
                                        ([-1], r"dofs must lie in 0\.\.599.*got -1"),
                                        ([1.5], r"dofs must be degree-of-freedom indices"),
                                        ([], r"dofs must name at least one")])
def test_bad_dofs(dofs, match):
    with pytest.raises(ValueError, match=match):
        LumpedBeam(n_elements=600).modes(dofs=dofs)


def test_banded_needs_dofs_and_a_hook():
    from beamavc.models.fe_beam import FEBeam

    with pytest.raises(ValueError, match="dofs must be given for method 'banded'"):
        LumpedBeam(n_elements=600).modes(method="banded")
    from beamavc.models.matrix import MatrixModel

    with pytest.raises(ValueError, match="no banded solver"):
        MatrixModel(np.eye(3), np.diag([1.0, 2.0, 3.0])).modes(method="banded", dofs=[0])
    assert MatrixModel(np.eye(3), np.diag([1.0, 2.0, 3.0])).modes(dofs=[0]).complete
    assert FEBeam(n_elements=4).modes(dofs=[0]).complete      # below BANDED_LIMIT: dense


def test_no_n_by_n_array():
    N = 5000
    model = LumpedBeam(n_elements=N)
    tracemalloc.start()
    try:
        modes = model.banded_modes(N, np.array([N // 2, N - 1]))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert modes.count == N
    assert peak < N * N * 8 / 10, peak                 # one N x N array: 200 MB


def test_the_seam_checks_catch_a_lost_or_doubled_mode():
    from beamavc.models.banded_eigen import check_refined, splice

    banded = np.array([1.0, 4.0, 9.0, 16.0, 25.0, 36.0])
    splice(banded, banded[:4] * (1 + 1e-12), 2)          # matching sets pass
    with pytest.raises(RuntimeError, match="do not splice"):
        splice(banded, np.array([1.0, 9.0, 16.0, 25.0]), 2)   # Lanczos missed mode 2
    with pytest.raises(RuntimeError, match="do not splice"):
        splice(banded, np.array([1.0, 1.0, 4.0, 9.0]), 2)     # a mode doubled
    check_refined(banded, banded[2:] * (1 + 1e-9), 2)
    with pytest.raises(RuntimeError, match="mode 4 refined"):
        check_refined(banded, np.array([9.0, 9.0, 25.0, 36.0]), 2)  # two converged to one


def test_pencil_eigenvalues_errors():
    with pytest.raises(ValueError, match="m_bands must have 4 columns"):
        pencil_eigenvalues(np.ones((3, 4)), np.ones((2, 5)))
    with pytest.raises(RuntimeError, match="M is not positive definite"):
        pencil_eigenvalues(np.ones((3, 4)), -np.ones((2, 4)))


@pytest.mark.parametrize("mass_model", ["consistent", "lumped"])
def test_fe_modal_sum_is_the_flexibility(mass_model):
    from beamavc.models.fe_beam import FEBeam

    model = FEBeam(n_elements=60, mass_model=mass_model)
    n = model.n_dof
    for r, q in [(n - 2, n - 2), (n - 1, 41), (20, n - 2)]:    # w-w, theta-w, w-w
        modes = model.modes(method="banded", dofs=[r, q])
        error, bound, _ = _modal_sum(model, r, q, modes)
        assert abs(error) <= bound


# --- the Lanczos range grows when a seam check fails (banded_eigen.spliced_modes) --------

def _spliced(n, lanczos, tries=3):
    from beamavc.models.banded_eigen import spliced_modes

    lam0 = np.arange(1.0, n + 1.0) ** 2
    # lowest = lambda_max puts the natural seam at the top: the cap sets it
    return lam0, spliced_modes(n, n, np.array([n - 1]), lam0, lam0[-1], lanczos,
                               lambda lam: (lam, np.zeros((1, lam.size))), tries=tries)


def test_the_seam_moves_up_when_the_sets_do_not_match():
    from beamavc.models.banded_eigen import SpliceError, seam_cap
    from beamavc.models.modal import Modes

    n = 3000
    calls = []

    def lanczos(k):                                    # the first solve misses mode 4
        calls.append(k)
        w = np.arange(1.0, k + 2.0) ** 2
        w = np.delete(w, 3) if len(calls) == 1 else w[:k]
        return Modes(np.sqrt(w), np.zeros((n, k)), n - 1)

    lam0, (lam, rows) = _spliced(n, lanczos)
    cap = seam_cap(n)
    assert calls == [cap + max(8, cap // 4), 4 * cap + 4 * cap // 4]   # retried, x 4
    np.testing.assert_array_equal(lam, lam0)
    calls.clear()

    def never(k):
        calls.append(k)
        return Modes(np.sqrt(np.delete(np.arange(1.0, k + 2.0) ** 2, 3)), np.zeros((n, k)),
                     n - 1)

    with pytest.raises(SpliceError) as info:
        _spliced(n, never)
    assert len(calls) == 3 and calls[0] < calls[1] < calls[2]
    message = str(info.value)
    assert "\n" not in message and "Lanczos eigenvalues below the seam" in message
    assert (f"with Lanczos ranges of {calls[0]}, {calls[1]}, {calls[2]} modes; method must "
            "be 'dense' or 'auto' (which falls back to it) for this model, got 'banded'"
            in message)



def test_no_retry_with_a_range_that_would_not_fit_in_memory(monkeypatch):
    """A grown Lanczos range is refused by the memory check (BEAMAVC_MEMORY_LIMIT below
    its ~3 n x run floats): the first failure is the error, no allocation attempted."""
    from beamavc.models.banded_eigen import SpliceError, seam_cap
    from beamavc.models.modal import Modes

    n = 3000
    calls = []

    def never(k):
        calls.append(k)
        return Modes(np.sqrt(np.delete(np.arange(1.0, k + 2.0) ** 2, 3)), np.zeros((n, k)),
                     n - 1)

    first = seam_cap(n) + max(8, seam_cap(n) // 4)
    grown = 4 * seam_cap(n) + seam_cap(n)
    assert 3 * 8 * n * first < 3 * 8 * n * grown
    monkeypatch.setenv("BEAMAVC_MEMORY_LIMIT", str(3 * 8 * n * (first + grown) // 2))
    with pytest.raises(SpliceError) as info:
        _spliced(n, never)
    assert calls == [first]
    assert f"with Lanczos ranges of {first} modes;" in str(info.value)

def _failing_splice(monkeypatch, fails):
    """be.splice failing its first ``fails`` calls; returns the Lanczos sizes it saw."""
    from beamavc.models import banded_eigen as be

    seen, real = [], be.splice

    def splice(banded, lanczos, below):
        seen.append(lanczos.size)
        if len(seen) <= fails:
            raise be.SpliceError("forced mismatch")
        return real(banded, lanczos, below)

    monkeypatch.setattr(be, "splice", splice)
    return seen


def _check_against_dense(model, banded, dofs):
    # the bounds of test_banded_equals_dense (module docstring)
    dense = model.dense_modes()
    assert banded.count == model.n_dof and not banded.complete and banded.holds(dofs)
    lam_d, lam_b = dense.omega ** 2, banded.omega ** 2
    top, kl = lam_d[-1], _kappa_l(model)
    tol = EIG_C * EPS * kl * (1.0 + np.sqrt(top / lam_d))
    assert np.all(np.abs(lam_b - lam_d) <= tol * lam_d)
    norm = np.linalg.norm(dense.shapes, axis=0)
    vtol = VEC_C * EPS * kl * top / _gaps(lam_d) + EIG_C * EPS
    err = np.max(np.abs(banded.rows(dofs) - dense.shapes[dofs]), axis=0) / norm
    assert np.all(err <= vtol), (int(np.argmax(err / vtol)), float(np.max(err / vtol)))


@pytest.mark.parametrize("kind,mass_model,N", [
    ("lumped", "uniform", 200), ("lumped", "concentrated", 1000),
    ("fe", "consistent", 100), ("fe", "lumped", 500)])
def test_a_failed_seam_check_retries_and_equals_dense(monkeypatch, kind, mass_model, N):
    from beamavc.models import banded_eigen as be
    from beamavc.models.fe_beam import FEBeam

    monkeypatch.setattr(be, "seam_cap", lambda n: 4)     # the cap sets the first seam
    seen = _failing_splice(monkeypatch, fails=1)
    model = (LumpedBeam if kind == "lumped" else FEBeam)(n_elements=N, mass_model=mass_model)
    n = model.n_dof
    dofs = np.array(sorted({0, 1, n // 2, n - 2, n - 1}))
    banded = model.modes(method="banded", dofs=dofs)
    assert len(seen) == 2 and seen[1] > seen[0] == 4 + 8    # retried with a larger range
    _check_against_dense(model, banded, dofs)


def test_a_first_range_too_small_is_retried(monkeypatch):
    # a concentrated mass's lambda_max ~ 1e20: with a seam after mode 1 the banded
    # eigenvalue of mode 2 is 4 % off and its lattice refinement leaves its gap (a real
    # check_refined failure); the range x 4 passes. Reference: the Lanczos modes
    # (exact flexibility) for modes 5.. (lattice rows in the banded result)
    from beamavc.models import banded_eigen as be

    seen, real = [], be.check_refined

    def check_refined(banded, refined, start):
        seen.append(start)
        return real(banded, refined, start)

    N = 3000
    monkeypatch.setattr(be, "seam_cap", lambda n: 1)
    monkeypatch.setattr(be, "check_refined", check_refined)
    dofs = np.array([0, N // 2, N - 1])
    banded = LumpedBeam(n_elements=N, mass_model="concentrated").modes(method="banded",
                                                                        dofs=dofs)
    assert seen == [1, 4]                              # failed at 1, passed at 4
    k = 60
    ref = LumpedBeam(n_elements=N, mass_model="concentrated").sparse_modes(k + 1)
    lam_r, lam_b = ref.omega ** 2, banded.omega[:k + 1] ** 2
    top = banded.omega[-1] ** 2
    tol = EIG_C * EPS * (1.0 + np.sqrt(top / lam_r))
    assert np.all(np.abs(lam_b - lam_r) <= tol * lam_r)
    gaps = _gaps(lam_r)[:k]
    norm = np.linalg.norm(ref.shapes[:, :k], axis=0)
    err = np.max(np.abs(banded.rows(dofs)[:, :k] - ref.shapes[dofs, :k]), axis=0) / norm
    assert np.all(err <= VEC_C * EPS * top / gaps + EIG_C * EPS)


def test_the_error_after_the_last_retry_names_the_method(monkeypatch):
    from beamavc.models import banded_eigen as be

    monkeypatch.setattr(be, "seam_cap", lambda n: 4)
    seen = _failing_splice(monkeypatch, fails=10)
    with pytest.raises(RuntimeError) as info:
        LumpedBeam(n_elements=600, mass_model="concentrated").modes(method="banded",
                                                                     dofs=[599])
    assert len(seen) == 3 and seen[0] < seen[1] < seen[2]
    assert str(info.value) == (
        f"banded all-mode solve: forced mismatch, with Lanczos ranges of {seen[0]}, "
        f"{seen[1]}, {seen[2]} modes; method must be 'dense' or 'auto' (which falls back "
        "to it) for this model, got 'banded'")
    seen.clear()                                       # 'auto': the retries, then dense
    md = LumpedBeam(n_elements=600, mass_model="concentrated").modes(dofs=[599])
    assert len(seen) == 3 and md.complete and md.count == 600


def test_no_retry_when_the_cap_did_not_set_the_seam(monkeypatch):
    # a uniform beam's seam sqrt(lambda_1 lambda_max) lies under the cap: a larger
    # range would give the same seam, so the first failure is the error
    seen = _failing_splice(monkeypatch, fails=10)
    with pytest.raises(RuntimeError, match=r"Lanczos ranges of \d+ modes; method must"):
        LumpedBeam(n_elements=600).modes(method="banded", dofs=[599])
    assert len(seen) == 1
