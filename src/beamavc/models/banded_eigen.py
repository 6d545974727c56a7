"""All modes of a banded symmetric-definite pencil (K, M) in O(n^2), rows kept only.

The 'banded' method of :func:`beamavc.models.modal.solve_modes`: a model with
banded K and M and an exact flexibility computes all n modes without an
n x n array (the dense SVD/eig path is O(n^3) time, O(n^2) memory):

1. every eigenvalue from LAPACK ``dsbgv`` (jobz = 'N': split Cholesky of M,
   reduction to a banded standard problem, ``dsbtrd`` to tridiagonal,
   ``dsterf``; O(n^2 kd) time, O(n kd) memory), :func:`pencil_eigenvalues`.
   scipy does not wrap it in ``scipy.linalg.lapack``; its ``cython_lapack``
   exports the routine as a PyCapsule (C calling convention, all arguments
   by pointer, no hidden string lengths), called here through ctypes, so it
   works with whatever LAPACK scipy was built against. Their absolute error
   is ~ eps lambda_max (backward stable), so the lowest modes (relative error
   up to eps lambda_max / lambda_1 ~ eps n^4) are useless there;
2. the lowest modes (below ``sqrt(lambda_1 lambda_max)``, as the dense path's
   Rayleigh-quotient range, plus a margin) from the model's shift-invert
   Lanczos with its exact flexibility (~ eps), at most sqrt(n) + 16 of them
   at first, spliced by :func:`splice`, which proves that no mode is lost or
   doubled at the seam; :func:`spliced_modes` grows the range when a check
   fails;
3. the eigenvector rows of the rest from a model-specific O(1)- or
   O(n)-per-mode solver (e.g. :meth:`beamavc.models.lumped.LumpedBeam.banded_modes`).
"""

from __future__ import annotations

import ctypes

import numpy as np

__all__ = ["SpliceError", "check_dofs", "check_refined", "inverse_iteration",
           "pencil_eigenvalues", "seam_count", "seam_cap", "splice", "spliced_modes",
           "upper_bands"]

_EPS = float(np.finfo(float).eps)


def _lapack(name: str, nargs: int):
    """The C function ``name`` of ``scipy.linalg.cython_lapack`` as a ctypes callable."""
    from scipy.linalg import cython_lapack

    capsule = getattr(cython_lapack, "__pyx_capi__", {}).get(name)
    if capsule is None:
        raise RuntimeError(f"banded all-mode solve: this scipy's cython_lapack has no "
                           f"{name}; use method 'dense'")
    get_name = ctypes.pythonapi.PyCapsule_GetName
    get_name.restype, get_name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    get_pointer = ctypes.pythonapi.PyCapsule_GetPointer
    get_pointer.restype = ctypes.c_void_p
    get_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
    address = get_pointer(capsule, get_name(capsule))
    return ctypes.CFUNCTYPE(None, *([ctypes.c_void_p] * nargs))(address)


def pencil_eigenvalues(k_bands: np.ndarray, m_bands: np.ndarray) -> np.ndarray:
    """All eigenvalues of K x = lambda M x, K and M symmetric banded, M positive definite.

    Parameters
    ----------
    k_bands : ndarray, shape (ka + 1, n)
        K in LAPACK upper band storage: ``k_bands[ka + i - j, j] = K[i, j]``
        for ``max(0, j - ka) <= i <= j``.
    m_bands : ndarray, shape (kb + 1, n), kb <= ka
        M in the same storage.

    Returns
    -------
    ndarray, shape (n,)
        Ascending; absolute error ~ eps (||K|| + |lambda| ||M||) ||M^-1||.
    """
    ab = np.array(k_bands, dtype=float, order="F")
    bb = np.array(m_bands, dtype=float, order="F")
    ka, n = ab.shape[0] - 1, ab.shape[1]
    kb = bb.shape[0] - 1
    if bb.shape[1] != n or kb > ka:
        raise ValueError(f"m_bands must have {n} columns and at most {ka + 1} rows, got "
                         f"shape {bb.shape}")
    w = np.empty(n)
    z = np.empty(1)
    work = np.empty(3 * n)
    info = ctypes.c_int(0)
    ints = [ctypes.c_int(v) for v in (n, ka, kb, ka + 1, kb + 1, 1)]
    jobz, uplo = ctypes.c_char(b"N"), ctypes.c_char(b"U")
    ref = ctypes.byref
    _lapack("dsbgv", 14)(ref(jobz), ref(uplo), ref(ints[0]), ref(ints[1]), ref(ints[2]),
                         ab.ctypes.data, ref(ints[3]), bb.ctypes.data, ref(ints[4]),
                         w.ctypes.data, z.ctypes.data, ref(ints[5]), work.ctypes.data,
                         ref(info))
    if info.value != 0:
        why = ("M is not positive definite" if info.value > n else
               "the tridiagonal QR iteration did not converge" if info.value > 0 else
               f"argument {-info.value} is illegal")
        raise RuntimeError(f"banded all-mode solve: LAPACK dsbgv failed (info = "
                           f"{info.value}: {why}); use method 'dense'")
    if not np.all(np.isfinite(w)):
        raise RuntimeError("banded all-mode solve: LAPACK dsbgv returned non-finite "
                           "eigenvalues; use method 'dense'")
    return w


class SpliceError(RuntimeError):
    """A check of the spliced spectra failed: the Lanczos modes below the seam and the
    banded eigenvalues above it do not match (a mode lost or doubled), or a refined
    eigenvalue left its banded one. :func:`spliced_modes` retries with a larger Lanczos
    range; a :class:`RuntimeError`, so 'auto' falls back to the dense path after it.

    Attribute ``reason``: what failed (the message without the prefix and advice).
    """

    def __init__(self, reason: str, advice: str = "use method 'dense'"):
        super().__init__(f"banded all-mode solve: {reason}; {advice}")
        self.reason = reason


#: the Lanczos range of :func:`spliced_modes` grows by this factor after a failed check
SEAM_GROWTH = 4
#: ... this many ranges in all (sqrt(n) + 16, x 4, x 16) before the error
SEAM_TRIES = 3


def seam_cap(n: int) -> int:
    """The first Lanczos range's cap, sqrt(n) + 16 modes (its cost grows with its square)."""
    return int(np.sqrt(n)) + 16


def seam_count(banded: np.ndarray, lowest: float, margin: int = 8,
               cap: int | None = None) -> tuple[int, int]:
    """(below, run): the modes Lanczos supplies, and how many it computes (a margin more).

    ``below``: the number under sqrt(lambda_1 lambda_max) (the dense path's
    Rayleigh-quotient range, where a banded eigenvalue's relative error
    eps lambda_max / lambda exceeds eps sqrt(lambda_max / lambda_1)), at most
    ``cap`` (default :func:`seam_cap`, sqrt(n) + 16: the Lanczos cost grows
    with its square; a 'concentrated' lumped mass, nearly singular, has a huge
    lambda_max). ``lowest``: an estimate of lambda_1 (a Rayleigh quotient
    >= lambda_1). Whether the banded eigenvalues above are good enough is
    checked after the fact (:func:`splice`, :func:`check_refined`);
    :func:`spliced_modes` raises the cap when they are not.
    """
    n = banded.size
    seam = np.sqrt(max(lowest, 0.0) * banded[-1])
    below = max(1, int(np.count_nonzero(banded < seam)))
    below = min(below, seam_cap(n) if cap is None else int(cap))
    return below, min(n, below + max(margin, below // 4))


def splice(banded: np.ndarray, lanczos: np.ndarray, below: int) -> None:
    """Check that the lowest ``below`` Lanczos eigenvalues are the pencil's lowest.

    ``lanczos`` holds the lowest ``run > below`` eigenvalues from the
    shift-invert Lanczos (accurate to ~ eps), ``banded`` all of them from
    :func:`pencil_eigenvalues` (backward stable, so its count below a shift
    far from every eigenvalue is exact, Sylvester's inertia, when the seam's gap
    is wider than the banded error, which (b) checks in effect). The seam sigma
    lies midway between banded ``below - 1`` and ``below``; the check is that
    (a) Lanczos finds exactly ``below`` eigenvalues under sigma and (b) each
    Lanczos eigenvalue above sigma is nearer to the banded one of the same
    index than to its neighbours. Together: no mode lost or doubled.

    Raises
    ------
    SpliceError
        When the two sets do not match (a missed or doubled Lanczos mode).
    """
    run = lanczos.size
    if not 0 < below < run <= banded.size:
        raise ValueError(f"below must lie in 1..{run - 1}, got {below}")
    sigma = 0.5 * (banded[below] + banded[below - 1])
    bad = []
    if int(np.count_nonzero(lanczos < sigma)) != below:
        bad.append(f"{int(np.count_nonzero(lanczos < sigma))} Lanczos eigenvalues below "
                   f"the seam {sigma:.6g}, the banded inertia says {below}")
    i = np.arange(below, run)
    lo = banded[i] - banded[i - 1]
    hi = np.where(i + 1 < banded.size, banded[np.minimum(i + 1, banded.size - 1)] - banded[i],
                  np.inf)
    off = np.abs(lanczos[i] - banded[i])
    far = ~(off < 0.5 * np.minimum(lo, hi))               # NaN is far too
    if not np.all(np.isfinite(lanczos)):
        bad.append("a Lanczos eigenvalue is not finite")
    elif np.any(far):
        k = int(i[np.argmax(far)])
        bad.append(f"Lanczos eigenvalue {k + 1} ({lanczos[k]:.9g}) is not the banded one "
                   f"({banded[k]:.9g})")
    if bad:
        raise SpliceError("the Lanczos and banded spectra do not splice ("
                          + "; ".join(bad) + ")")


def check_dofs(dofs, n_dof: int) -> np.ndarray:
    """``dofs`` as ascending unique 0-based degree-of-freedom indices, else ValueError."""
    try:
        d = np.asarray(dofs)
    except (TypeError, ValueError):
        d = np.asarray([np.nan])
    if d.dtype == bool or not (np.issubdtype(d.dtype, np.integer) or d.size == 0):
        raise ValueError(f"dofs must be degree-of-freedom indices in 0..{n_dof - 1} "
                         f"(integers), got {dofs!r}"[:200])
    d = np.unique(d.astype(np.intp).reshape(-1))
    if d.size == 0:
        raise ValueError(f"dofs must name at least one degree of freedom in 0..{n_dof - 1}, "
                         "got none")
    if d[0] < 0 or d[-1] >= n_dof:
        v = int(d[0] if d[0] < 0 else d[-1])
        raise ValueError(f"dofs must lie in 0..{n_dof - 1} (0-based degree-of-freedom "
                         f"indices of the {n_dof} of the model), got {v}")
    return d


def check_refined(banded: np.ndarray, refined: np.ndarray, start: int) -> None:
    """Check that refined eigenvalues start..start+k-1 stayed with their banded ones.

    A refinement (Rayleigh quotient) that moved an eigenvalue by half a gap
    could have converged to the neighbouring mode (a mode doubled, one lost).

    Raises
    ------
    SpliceError
        Naming the first mode that moved too far.
    """
    i = start + np.arange(refined.size)
    lo = np.where(i > 0, banded[i] - banded[np.maximum(i - 1, 0)], np.inf)
    hi = np.where(i + 1 < banded.size, banded[np.minimum(i + 1, banded.size - 1)] - banded[i],
                  np.inf)
    bad = ~(np.abs(refined - banded[i]) < 0.5 * np.minimum(lo, hi))     # NaN is bad
    if np.any(bad):
        k = int(i[np.argmax(bad)])
        raise SpliceError(f"mode {k + 1} refined from {banded[k]:.9g} to "
                          f"{refined[k - start]:.9g}, more than half its gap")


def upper_bands(A, kd: int) -> np.ndarray:
    """A symmetric sparse matrix in LAPACK upper band storage, shape (kd + 1, n)."""
    n = A.shape[0]
    out = np.zeros((kd + 1, n))
    for k in range(min(kd, n - 1) + 1):
        out[kd - k, k:] = A.diagonal(k)
    return out


def inverse_iteration(stiffness, mass, lam0: np.ndarray, kd: int, dofs: np.ndarray,
                      tip_dof: int, iterations: int = 2, block_rows: int = 200_000):
    """Eigenvalues (Rayleigh quotients) and mass-normalised rows by banded inverse iteration.

    For each shift sigma = lam0[i] (an eigenvalue to within a fraction of its
    gap) ``iterations`` steps ``(K - sigma M) x <- M x`` (LAPACK gbtrf/gbtrs
    with partial pivoting: O(n kd^2) per shift), several shifts at once as one
    block-diagonal banded system of about ``block_rows`` rows (O(n kd) memory
    per mode). The shape's error is ~ eps ||K|| ||M^-1|| / gap_i (backward
    stable solves), the eigenvalue's that squared over the gap.

    Returns
    -------
    lam : ndarray, shape (k,)
    rows : ndarray, shape (len(dofs), k)
        Mass-normalised (v^T M v = 1), ``v[tip_dof]`` >= 0.
    """
    from scipy.linalg.lapack import dgbtrf, dgbtrs

    n = stiffness.shape[0]
    kb, mb = upper_bands(stiffness, kd), upper_bands(mass, kd)
    # general band storage (2 kd + kd + 1 rows) of the symmetric band: row kd + kd + i - j
    def general(ub):
        g = np.zeros((3 * kd + 1, n))
        g[kd:2 * kd + 1] = ub                                # upper part and diagonal
        for k in range(1, kd + 1):
            g[2 * kd + k, :n - k] = ub[kd - k, k:]          # lower part by symmetry
        return g

    gk, gm = general(kb), general(mb)
    lam0 = np.asarray(lam0, dtype=float)
    per = max(1, block_rows // n)
    lam = np.empty(lam0.size)
    rows = np.empty((dofs.size, lam0.size))
    rng = np.random.default_rng(12345)
    eps = np.finfo(float).eps
    for s in range(0, lam0.size, per):
        m = min(per, lam0.size - s)
        # a shift equal to the eigenvalue to the last bit makes U exactly singular (dgbtrf
        # info > 0, then inf and NaN through the whole block): move every shift by a few
        # ulps, far below its gap, and more if a pivot is still zero
        for nudge in (4.0, 64.0, 1024.0):
            sig = lam0[s:s + m] * (1.0 + nudge * eps)
            ab = (gk[:, None, :] - sig[None, :, None] * gm[:, None, :]).reshape(
                3 * kd + 1, m * n)
            lu, piv, info = dgbtrf(ab, kd, kd, overwrite_ab=1)
            if info < 0:
                raise RuntimeError(f"banded inverse iteration: LAPACK dgbtrf failed (info "
                                   f"= {info})")
            if info == 0:
                break
        else:
            raise RuntimeError("banded inverse iteration: a shifted pencil stayed singular "
                               "(an exact zero pivot); use method 'dense'")
        X = rng.standard_normal((n, m))
        for _ in range(iterations):
            rhs = np.asarray(mass @ X).T.reshape(-1)          # block b: M x_b
            y, info = dgbtrs(lu, kd, kd, rhs, piv)
            X = y.reshape(m, n).T
            X /= np.max(np.abs(X), axis=0)
        if info != 0 or not np.all(np.isfinite(X)):
            raise RuntimeError("banded inverse iteration: the solve gave non-finite vectors; "
                               "use method 'dense'")
        KX, MX = np.asarray(stiffness @ X), np.asarray(mass @ X)
        norm = np.einsum("ij,ij->j", X, MX)
        lam[s:s + m] = np.einsum("ij,ij->j", X, KX) / norm
        X /= np.sqrt(norm)
        X *= np.where(X[tip_dof] < 0.0, -1.0, 1.0)
        rows[:, s:s + m] = X[dofs]
    return lam, rows


def spliced_modes(n_dof: int, count: int, dofs: np.ndarray, banded: np.ndarray,
                  lowest: float, lanczos, rest, mass=None, tries: int = SEAM_TRIES):
    """Eigenvalues and rows ``dofs`` of the lowest ``count`` modes: Lanczos below the
    seam, ``rest`` above it.

    The seam lies under sqrt(lambda_1 lambda_max), the Lanczos range capped at
    :func:`seam_cap` modes. When a check fails (:func:`splice`, the Lanczos
    modes' M-orthonormality, :func:`check_refined`: a :class:`SpliceError`)
    and the cap set the seam, the cap grows (x :data:`SEAM_GROWTH`) and the
    splice is redone, ``tries`` ranges in all: the banded eigenvalues'
    absolute error ~ eps lambda_max is a smaller share of the gaps higher up,
    and the Lanczos modes are ~ eps at every range. The last failure raises a
    :class:`SpliceError` naming the ranges tried and the valid methods.

    Parameters
    ----------
    n_dof : int
    count : int
    dofs : ndarray of int
        Rows to keep, ascending (the tip among them).
    banded : ndarray
        Every eigenvalue from :func:`pencil_eigenvalues` [rad^2/s^2].
    lowest : float
        An upper bound of the lowest eigenvalue (a Rayleigh quotient).
    lanczos : callable
        ``lanczos(k) -> Modes``: the lowest k modes (the model's shift-invert
        Lanczos with its exact flexibility).
    rest : callable
        ``rest(lam0) -> (lam, rows)``: the modes above the seam from their banded
        eigenvalues (the model's own row solver).
    mass : callable, optional
        ``mass(X) -> M X``: then the Lanczos vectors' M-orthonormality is
        checked too (a doubled ghost mode below the seam has an O(1) overlap;
        the bound 1e-8 is far above ARPACK's ~ eps run and far below that).
    tries : int
        Lanczos ranges tried, >= 1.

    Returns
    -------
    (ndarray, ndarray) or None
        omega^2 (count,) and the rows (len(dofs), count); None when the seam
        leaves no modes above it (a small model, or a range grown to the whole
        spectrum: the caller solves densely).

    Raises
    ------
    SpliceError
        When the checks fail at the last range (or at one the cap did not set).
    """
    cap = seam_cap(n_dof)
    ranges = []
    for attempt in range(tries):
        below, run = seam_count(banded, lowest, cap=cap)
        if run >= n_dof - 1:
            return None
        ranges.append(run)
        try:
            return _splice_once(count, dofs, banded, below, run, lanczos, rest, mass)
        except SpliceError as error:
            grown, grown_run = seam_count(banded, lowest, cap=cap * SEAM_GROWTH)
            if attempt + 1 < tries and grown > below and _lanczos_fits(n_dof, grown_run):
                cap *= SEAM_GROWTH                         # the cap set the seam: raise it
                continue
            tried = ", ".join(str(r) for r in ranges)
            raise SpliceError(f"{error.reason}, with Lanczos ranges of {tried} modes",
                              "method must be 'dense' or 'auto' (which falls back to it) "
                              "for this model, got 'banded'") from error
    raise AssertionError("unreachable")


def _lanczos_fits(n_dof: int, run: int) -> bool:
    """Whether a Lanczos range of ``run`` modes fits in memory (its vectors and ARPACK's
    work space, ~3 n_dof x run floats): a grown range at N ~ 10^4-10^5 is ~10^3 modes."""
    from .._memory import ResourceError, check_memory, estimate_dense

    try:
        check_memory(f"a Lanczos range of {run} modes", estimate_dense(n_dof, run, copies=3))
    except ResourceError:
        return False
    return True


def _splice_once(count: int, dofs: np.ndarray, banded: np.ndarray, below: int, run: int,
                 lanczos, rest, mass):
    """One splice of :func:`spliced_modes` at the seam ``below``, Lanczos ``run`` modes."""
    low = lanczos(run)
    splice(banded, low.omega ** 2, below)
    if mass is not None:
        V = np.asarray(low.shapes)
        G = V.T @ np.asarray(mass(V))
        if not np.max(np.abs(G - np.eye(G.shape[0]))) < 1e-8:
            raise SpliceError("the Lanczos modes below the seam are not M-orthonormal (a "
                              "mode doubled)")
    lam = np.empty(count)
    rows = np.empty((dofs.size, count))
    k = min(below, count)
    lam[:k] = low.omega[:k] ** 2
    rows[:, :k] = low.shapes[dofs, :k]
    if count > below:
        lam[below:], rows[:, below:] = rest(banded[below:count])
        check_refined(banded, lam[below:], below)
    return lam, rows
