"""Modal data: natural frequencies and mass-normalised mode shapes (eq. 18).

:class:`Modes` is the result object every model returns from ``modes()``;
the eigen-solvers themselves live with the models (they exploit each model's
structure). This module holds what is common: sorting, normalisation, the
sign convention and the modal participation of eq. 27.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._arrays import readonly
from .._display import displayed

__all__ = ["Modes", "finalise_modes", "modes_with_rows", "participation_factors",
           "require_complete", "solve_modes", "takes_rows", "EIGEN_METHODS"]

EIGEN_METHODS = ("auto", "dense", "sparse", "banded")
#: above this many degrees of freedom ``modes(count=k)`` uses the sparse solver
DENSE_LIMIT = 400
#: above this many degrees of freedom ``modes(dofs=...)`` of all (more than half the)
#: modes uses a model's banded solver, when it has one: measured, it is faster than the
#: dense solve from ~250 (LumpedBeam) and ~550 (FEBeam) degrees of freedom on
#: (benchmarks/cases_modes.py ``modes_all_rows_*``)
BANDED_LIMIT = 500
#: ... and up to this many: the banded solve of all modes is O(n_dof^2) (N = 10^4: 2-5 s,
#: 3 x 10^4: ~30 s); beyond, 'auto' leaves it to an explicit ``method='banded'`` (N = 10^5
#: would take minutes), and the dense path's memory check answers with what to change
BANDED_AUTO_MAX = 30_000


def _modes_summary(r) -> list:
    return [
        ("count", r.count),
        ("frequencies_hz", [float(f) for f in r.frequencies_hz]),
    ]


@displayed(_modes_summary, frame=lambda m: [
    {"mode": i + 1, "frequency_hz": float(f), "omega": float(w)}
    for i, (f, w) in enumerate(zip(m.frequencies_hz, m.omega))])
@dataclass(frozen=True, eq=False)
class Modes:
    """Natural frequencies and mass-normalised mode shapes of a model.

    Attributes
    ----------
    omega : ndarray, shape (k,)
        Undamped natural frequencies, ascending [rad/s].
    shapes : ndarray, shape (n_dof, k)
        Mode shapes as columns, normalised so that V^T M V = I (eq. 18)
        [1/sqrt(kg)]. Sign convention: the displacement of the free end
        (node N) is positive in every mode.
    tip_dof : int
        Index of the free-end translational degree of freedom of the model
        (a global degree-of-freedom index, as in ``dofs``).
    dofs : ndarray of int or None
        The global degrees of freedom whose rows ``shapes`` holds, ascending;
        None (default): every degree of freedom, ``shapes`` has ``n_dof``
        rows. A large model's all-mode solve keeps only the rows of its
        transducers (O(n_dof) memory per mode instead of O(n_dof^2)); use
        :meth:`rows` and :meth:`project`, which work with either.

    Notes
    -----
    ``omega_n^2`` are the eigenvalues of M^-1 K (section 2.2), and
    ``f_n = omega_n / (2 pi)``.
    """

    omega: np.ndarray
    shapes: np.ndarray
    tip_dof: int
    dofs: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.dofs is not None:
            d = np.asarray(self.dofs, dtype=np.intp).reshape(-1)
            if d.size != self.shapes.shape[0] or np.any(np.diff(d) <= 0):
                raise ValueError(f"dofs must be {self.shapes.shape[0]} ascending degree-of-"
                                 f"freedom indices (one per row of shapes), got {d.size}")
            object.__setattr__(self, "dofs", readonly(d, dtype=np.intp))

    @property
    def complete(self) -> bool:
        """True when ``shapes`` holds every degree of freedom's row."""
        return self.dofs is None

    def holds(self, dofs) -> bool:
        """True when the rows of the global degrees of freedom ``dofs`` are held."""
        d = np.atleast_1d(np.asarray(dofs, dtype=np.intp))
        if self.dofs is None:
            return bool(np.all((d >= 0) & (d < self.shapes.shape[0])))
        return bool(np.all(np.isin(d, self.dofs)))

    def _positions(self, dofs, what: str) -> np.ndarray:
        d = np.atleast_1d(np.asarray(dofs, dtype=np.intp))
        if self.dofs is None:
            n = self.shapes.shape[0]
            if d.size and (d.min() < 0 or d.max() >= n):
                raise ValueError(f"{what} must be degree-of-freedom indices in 0..{n - 1}, "
                                 f"got {int(d.min() if d.min() < 0 else d.max())}")
            return d
        pos = np.searchsorted(self.dofs, d)
        ok = (pos < self.dofs.size) & (self.dofs[np.minimum(pos, self.dofs.size - 1)] == d)
        if not np.all(ok):
            missing = sorted({int(x) for x in d[~ok]})[:5]
            raise ValueError(f"{what} reaches degrees of freedom {missing} whose mode-shape "
                             f"rows these modes do not hold (they hold {self.dofs.size} rows: "
                             f"ask model.modes(..., dofs=...) for them)")
        return pos

    def rows(self, dofs) -> np.ndarray:
        """Mode-shape rows of the global degrees of freedom ``dofs``, shape (len, k)."""
        return self.shapes[self._positions(dofs, "dofs")]

    def project(self, vectors) -> np.ndarray:
        """V^T B for force distributions B (n_dof, m), dense or sparse: shape (k, m).

        For a sensor selection S (p, n_dof), ``S V = project(S.T).T``. With
        held rows only (``dofs``), B must vanish outside them.
        """
        if hasattr(vectors, "tocsr"):                       # scipy.sparse
            B = vectors.tocsr()
            nz = np.unique(B.nonzero()[0])
            if self.dofs is None:
                return np.asarray(B.T @ self.shapes).T
            return self.rows(nz).T @ np.asarray(B[nz].toarray())
        B = np.asarray(vectors, dtype=float)
        if B.ndim == 1:
            return self.project(B[:, None])[:, 0]
        if self.dofs is None:
            return self.shapes.T @ B
        nz = np.flatnonzero(np.any(B != 0, axis=1))
        return self.shapes[self._positions(nz, "a force or sensor vector")].T @ B[nz]

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies f_n [Hz]."""
        return self.omega / (2.0 * math.pi)

    @property
    def count(self) -> int:
        """Number of modes held."""
        return int(self.omega.size)

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, index) -> Modes:
        """A subset of modes, e.g. ``modes[:3]``."""
        idx = np.arange(self.count)[index]
        idx = np.atleast_1d(idx)
        return Modes(readonly(self.omega[idx]), readonly(self.shapes[:, idx]), self.tip_dof,
                     self.dofs)

    def __repr__(self) -> str:
        f = ", ".join(f"{x:.4g}" for x in self.frequencies_hz[:6])
        more = ", ..." if self.count > 6 else ""
        return f"Modes(count={self.count}, frequencies_hz=[{f}{more}])"

    def _repr_html_(self) -> str:
        rows = "".join(f"<tr><td>{i + 1}</td><td>{f:.6g}</td></tr>"
                       for i, f in enumerate(self.frequencies_hz[:50]))
        more = f"<tr><td colspan=2>... {self.count - 50} more</td></tr>" if self.count > 50 else ""
        return ("<table><thead><tr><th>mode</th><th>frequency [Hz]</th></tr></thead>"
                f"<tbody>{rows}{more}</tbody></table>")


def modes_with_rows(model, count: int | None, dofs) -> Modes:
    """``model.modes(count, dofs=dofs)``: the lowest ``count`` modes, of whose shapes
    only the rows of the global degrees of freedom ``dofs`` are needed.

    A model whose ``modes`` takes the ``dofs`` request may return a
    :class:`Modes` holding those rows only (a large model's all-mode solve);
    a model without it returns its complete modes, which serve as well. Use
    the result through :meth:`Modes.rows` and :meth:`Modes.project`.
    """
    if not takes_rows(model):
        return model.modes(count)
    return model.modes(count, dofs=np.asarray(dofs, dtype=np.intp))


def takes_rows(model) -> bool:
    """Whether ``model.modes`` takes the ``dofs`` request (may hold only those rows)."""
    import inspect

    try:
        return "dofs" in inspect.signature(model.modes).parameters
    except (TypeError, ValueError):       # a builtin or an odd callable: no rows request
        return False


def require_complete(modes: Modes, what: str) -> np.ndarray:
    """The complete mode shapes (n_dof, k) of ``modes``, or a one-line ValueError saying
    that ``what`` needs every row and these modes hold only some."""
    if modes.dofs is not None:
        raise ValueError(f"{what} needs the complete mode shapes, but these modes hold the "
                         f"rows of {modes.dofs.size} degrees of freedom only (a large model's "
                         "all-mode solve keeps its transducers' rows): ask model.modes() "
                         "without dofs")
    return modes.shapes


def finalise_modes(eigenvalues: np.ndarray, vectors: np.ndarray, mass, tip_dof: int) -> Modes:
    """Sort, mass-normalise and sign eigenpairs, returning :class:`Modes`.

    Parameters
    ----------
    eigenvalues : ndarray, shape (k,)
        omega^2 [rad^2/s^2].
    vectors : ndarray, shape (n_dof, k)
        Eigenvectors (any scaling).
    mass : sparse matrix or ndarray
        Mass matrix M used for the normalisation v^T M v = 1 (eq. 18).
    tip_dof : int
        Degree of freedom made positive in every mode.
    """
    eigenvalues = np.asarray(eigenvalues, dtype=float)
    order = np.argsort(eigenvalues)
    lam = eigenvalues[order]
    V = np.array(vectors[:, order], dtype=float)
    norms = np.sqrt(np.einsum("ij,ij->j", V, mass @ V))
    V /= norms
    tip = V[tip_dof, :]
    # a clamped-free mode always moves its free end; guard anyway
    ref = np.where(np.abs(tip) > 1e-12 * np.abs(V).max(axis=0), tip,
                   V[np.argmax(np.abs(V), axis=0), np.arange(V.shape[1])])
    V *= np.where(ref < 0, -1.0, 1.0)
    lam = np.maximum(lam, 0.0)
    return Modes(readonly(np.sqrt(lam)), readonly(V), int(tip_dof))


def solve_modes(model, count: int | None, method: str, cache: dict | None = None,
                dofs=None) -> Modes:
    """Validate ``count``/``method``/``dofs``, pick the solver and cache its result.

    ``model`` provides ``n_dof`` and the solver hooks of the structural-model
    protocol: ``dense_modes()`` (all modes), ``sparse_modes(count)`` (the
    lowest ``count``) and optionally ``banded_modes(count, dofs)`` (the lowest
    ``count`` with the mode-shape rows of ``dofs`` only, O(n_dof^2) time and
    O(n_dof) memory per mode; :mod:`beamavc.models.banded_eigen`).

    ``dofs`` (0-based degree-of-freedom indices) is a request: only these
    rows are needed; the result may hold more (a complete :class:`Modes`
    serves every request). 'auto' chooses 'sparse' when fewer than half the
    modes of a model with more than :data:`DENSE_LIMIT` degrees of freedom
    are asked for; else 'banded' when ``dofs`` is given, the model has the
    hook and more than :data:`BANDED_LIMIT` degrees of freedom; else 'dense'.
    When the banded solve fails (its seam checks, after the larger Lanczos
    ranges of :func:`beamavc.models.banded_eigen.spliced_modes`), 'auto' takes
    the dense path and an explicit 'banded' raises the solver's error.
    Results are kept in ``cache`` (a dict owned by the model, e.g.
    :class:`beamavc.models.protocol.ModelBase`'s private cache field) when one is given;
    a dense solve serves every count and every ``dofs``, a sparse one every
    smaller count, a banded one every smaller count whose rows it holds.
    """
    from .._validation import check_choice, check_int

    n = model.n_dof
    count = n if count is None else check_int("count", count, 1, n)
    method = check_choice("method", method, EIGEN_METHODS)
    if dofs is not None:
        from .banded_eigen import check_dofs

        dofs = check_dofs(dofs, n)
    hook = getattr(model, "banded_modes", None)
    chosen = method == "auto"
    if method == "auto":
        if n > DENSE_LIMIT and count < n // 2:
            method = "sparse"
        elif dofs is not None and hook is not None and BANDED_LIMIT < n <= BANDED_AUTO_MAX:
            method = "banded"
        else:
            method = "dense"
    if method == "sparse" and count >= n - 1:
        raise ValueError(f"count must be < {n - 1} for method 'sparse' ({n} degrees of "
                         f"freedom), got {count}; use method 'dense'")
    cache = {} if cache is None else cache
    if method == "banded":
        if hook is None:
            raise ValueError(f"method must be 'auto', 'dense' or 'sparse' for a "
                             f"{type(model).__name__} (it has no banded solver), got 'banded'")
        if dofs is None:
            raise ValueError("dofs must be given for method 'banded' (it keeps only the "
                             "mode-shape rows of dofs); use method 'dense' for every row")
        full = cache.get(("dense", n))
        if full is not None:                                # a complete solve serves all
            return full if count == n else full[:count]
        for (m, key), held in cache.items():
            if m == "banded" and key[0] >= count and held.holds(dofs):
                return held if key[0] == count else held[:count]
        try:
            solved = hook(count, dofs)
        except RuntimeError:
            if not chosen:                       # method='banded' asked for: say why
                raise
            return solve_modes(model, count, "dense", cache)   # 'auto': the dense path
        cache[("banded", (count, dofs.tobytes()))] = solved
        return solved
    key = (method, count)
    if key not in cache:
        if method == "dense":
            full = cache.get(("dense", n))
            if full is None:
                from .._memory import check_memory, estimate_dense_eigen

                check_memory(f"a dense eigen-solve of {n} degrees of freedom",
                             estimate_dense_eigen(n),
                             "ask for fewer modes (count, --count) so that the sparse solver "
                             "is used, or use fewer elements"
                             + ("" if hook is None else "; all modes with a few mode-shape "
                                "rows: method 'banded' with dofs (O(n^2) time)"))
                from .._blas import small_problem_threads

                with small_problem_threads(n):       # dense SVD/eig: 1 BLAS thread if small
                    full = cache[("dense", n)] = model.dense_modes()
            cache[key] = full if count == n else full[:count]
        else:
            # the lowest modes of a larger sparse solve already cached serve a smaller
            # count (the same Lanczos accuracy, ~ eps): one solve per model, not per caller
            more = [c for m, c in cache if m == "sparse" and c > count]
            if more:
                cache[key] = cache[("sparse", min(more))][:count]
            else:
                ahead = _sparse_count(count, n)
                cache[("sparse", ahead)] = solved = model.sparse_modes(ahead)
                cache[key] = solved if ahead == count else solved[:count]
    return cache[key]


#: a sparse solve computes up to this many modes ahead of a small request (see below)
SPARSE_AHEAD = 16


def _sparse_count(count: int, n: int) -> int:
    """Modes a sparse solve computes for a request of ``count``: a few ahead.

    The Lanczos cost grows with its basis, ``max(2k + 1, k + 20)`` vectors, so
    up to doubling k (at most :data:`SPARSE_AHEAD`) costs little, and callers
    that ask for a few modes more one after the other (the default frequency
    range, the frequency guard, the grid's resonances: 11, 12, 16 modes at
    N = 10^5) share one solve. Never past the sparse range (< n / 2).
    """
    top = n // 2 - 1
    if count >= top:
        return count
    return max(count, min(2 * count, SPARSE_AHEAD, top))


def shift_invert_modes(model, count: int, start: np.ndarray, sigma: float = 0.0,
                       inverse=None) -> Modes:
    """Lowest ``count`` modes by Lanczos (ARPACK) in shift-invert mode about ``sigma``.

    Protocol hooks used: ``stiffness_matrix``, ``mass_operator`` (M, or an
    operator applying it exactly), ``tip_dof``, and as the inverse
    (K - sigma M)^-1 either ``inverse`` (a callable) or, by default, the
    model's exact ``flexibility`` (sigma = 0; never a factorisation of the
    ill-conditioned K), so the lowest modes converge to ~ eps at O(n_dof) per
    iteration. ``start`` is a smooth starting vector (e.g. a static shape).
    """
    from scipy.sparse.linalg import LinearOperator, eigsh

    n = model.n_dof
    apply = model.flexibility if inverse is None else inverse
    op = LinearOperator((n, n), matvec=apply, matmat=apply, dtype=float)
    mass = model.mass_operator
    lam, V = eigsh(model.stiffness_matrix, k=count, M=mass, sigma=float(sigma),
                   which="LM", OPinv=op, tol=0.0, v0=start,
                   ncv=min(n, max(2 * count + 1, count + 20)))
    return finalise_modes(lam, V, mass, model.tip_dof)


def participation_factors(modes: Modes, mass, displacement: np.ndarray) -> np.ndarray:
    """Modal coordinates alpha_n of a displacement field (eq. 27).

    ``y = sum_n alpha_n v_n`` with ``alpha_n = v_n^T M y`` (exact for the full
    modal set because V^T M V = I).

    Parameters
    ----------
    modes : Modes
    mass : sparse matrix or ndarray
        Mass matrix M.
    displacement : ndarray, shape (n_dof,)
        Displacement field y [m].

    Returns
    -------
    ndarray, shape (k,)
        alpha_n [m sqrt(kg)].
    """
    from .._validation import check_array, check_instance

    check_instance("modes", modes, Modes, "a Modes (model.modes())")
    require_complete(modes, "the modal participation alpha = V^T M y (eq. 27)")
    n = modes.shapes.shape[0]
    want = f"{n} finite displacements [m], one per dof"
    y = check_array("displacement", displacement, want, ndim=(1,))
    if y.shape != (n,):
        raise ValueError(f"displacement must be {want}, got {y.size}")
    if tuple(getattr(mass, "shape", ())) != (n, n):
        raise ValueError(f"mass must be the {n} x {n} mass matrix, got "
                         f"{getattr(mass, 'shape', type(mass).__name__)}")
    return modes.shapes.T @ (mass @ y)
