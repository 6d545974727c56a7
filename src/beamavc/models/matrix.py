"""A structure given by its matrices: M u'' + C u' + K u = f (eq. 16).

:class:`MatrixModel` wraps a mass matrix M (symmetric positive definite), a
stiffness matrix K (symmetric positive semidefinite: rigid-body modes are
allowed) and a damping (none, a matrix, Rayleigh or modal) into a
:class:`beamavc.models.protocol.StructuralModel`: degree of freedom i is node i + 1,
so frequency responses, plants, closed loops and simulations take it like a
beam model, with ``actuator=q`` / ``sensor=r`` naming degrees of freedom
1..n.

Numerics
--------
Nothing assumes K invertible. ``modes()`` solves K v = omega^2 M v densely
(``scipy.linalg.eigh``) or, for a few modes of a large model, by Lanczos in
shift-invert mode about sigma with a sparse LU factorisation of K - sigma M:
sigma = 0 when K is nonsingular, sigma < 0 when it is singular, so that
K - sigma M is positive definite and the rigid-body modes come out at 0 Hz.
``static_deflection`` factors K once and raises
:class:`~beamavc.models.protocol.SingularStiffnessError` when K is singular.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .._arrays import as_dense, is_sparse, readonly, readonly_sparse
from .._validation import check_array, check_choices, check_int, check_positive
from .damping import NO_DAMPING, ModalDamping, RayleighDamping
from .modal import Modes, finalise_modes
from .protocol import DOF_KINDS, STANDARD_GRAVITY, DofMap, ModelBase, SingularStiffnessError

__all__ = ["MatrixDamping", "MatrixModel", "SYMMETRY_TOLERANCE"]

#: relative tolerance of the symmetry and definiteness checks [-]
SYMMETRY_TOLERANCE = 1e-10
#: a pivot below this fraction of the largest one marks K as singular [-]
_SINGULAR_PIVOT = 1e-12


@dataclass(frozen=True, eq=False)
class MatrixDamping:
    """A general (possibly non-proportional) damping matrix C [N s/m].

    The modal damping ratios of a model damped by it are taken from the
    diagonal of the modal damping matrix, ``zeta_n = (V^T C V)_nn / (2
    omega_n)`` (exact when C is proportional); the direct solves and the
    physical state space use C itself.
    """

    matrix: object

    @property
    def is_zero(self) -> bool:
        """True when C = 0."""
        C = self.matrix
        return not (C.count_nonzero() if is_sparse(C) else np.any(C))

    def ratios(self, omega):
        raise ValueError("damping given as a matrix has no ratios without the mode shapes; "
                         "use model.damping_ratios(modes)")

    def describe(self) -> str:
        return "damping matrix"

    def as_dict(self) -> dict:
        """Plain data for JSON metadata."""
        return {"kind": "matrix"}


def _square(name: str, a, n: int | None = None):
    """Validate a real, finite, square (n x n) matrix; return it read-only (storage kept)."""
    if is_sparse(a):
        A = a.tocsr().astype(float)
        A.sum_duplicates()
        A.sort_indices()
        data = A.data
    else:
        try:
            A = np.array(a, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a real square matrix, got "
                             f"{type(a).__name__}") from None
        data = A
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty square matrix, got shape "
                         f"{tuple(A.shape)}")
    if n is not None and A.shape != (n, n):
        raise ValueError(f"{name} must have the shape of mass ({n}, {n}), got "
                         f"{tuple(A.shape)}")
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{name} must hold finite numbers only, got a NaN or inf entry")
    return readonly_sparse(A) if is_sparse(A) else readonly(A)


def _check_symmetric(name: str, A) -> None:
    D = A - A.T
    big = abs(A).max()
    asym = abs(D).max()
    if asym > SYMMETRY_TOLERANCE * big:
        raise ValueError(f"{name} must be symmetric, got max |A - A^T| = {float(asym):.3g} "
                         f"for max |A| = {float(big):.3g}")


def _ldl_pivots(A):
    """LU of A with symmetric (diagonal) pivoting: the pivots are the D of A = L D L^T."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    lu = splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    return lu, lu.U.diagonal()


def _jacobi_scaled(A):
    """S A S with S = diag(1 / sqrt(a_ii)) (1 where a_ii <= 0): a congruence, so the
    definiteness is A's, but free of the scale of each coordinate (a plate's twist dof
    has a mass ~ h^4 times its deflection's: unscaled, its eigenvalue sinks below any
    tolerance relative to the largest)."""
    import scipy.sparse as sp

    d = np.asarray(A.diagonal(), dtype=float)
    s = np.where(d > 0, 1.0 / np.sqrt(np.where(d > 0, d, 1.0)), 1.0)
    if is_sparse(A):
        S = sp.diags(s)
        return (S @ A @ S).tocsr()
    return s[:, None] * as_dense(A) * s[None, :]


def _check_definite(name: str, A, semi: bool) -> None:
    """Raise unless A is positive (semi)definite (A symmetric; tested Jacobi-scaled)."""
    n = A.shape[0]
    A = _jacobi_scaled(A)
    if n <= 500:
        lam = np.linalg.eigvalsh(as_dense(A))
        tol = SYMMETRY_TOLERANCE * max(abs(lam).max(), np.finfo(float).tiny)
        ok = lam.min() >= -tol if semi else lam.min() > tol
        if not ok:
            raise ValueError(f"{name} must be positive {'semi' if semi else ''}definite, got "
                             f"smallest eigenvalue {lam.min():.6g} (diagonally scaled)")
        return
    if not is_sparse(A):
        scale = float(np.abs(np.diagonal(A)).max())
        try:
            np.linalg.cholesky(A + (SYMMETRY_TOLERANCE * scale if semi else 0.0) * np.eye(n))
        except np.linalg.LinAlgError:
            raise ValueError(f"{name} must be positive {'semi' if semi else ''}definite, its "
                             "Cholesky factorisation fails") from None
        return
    import scipy.sparse as sp

    scale = float(abs(A.diagonal()).max())
    shift = SYMMETRY_TOLERANCE * scale if semi else 0.0
    try:
        _, d = _ldl_pivots(sp.csr_matrix(A) + shift * sp.identity(n, format="csr"))
    except RuntimeError:
        d = np.array([-1.0])
    if not np.all(d > 0):
        raise ValueError(f"{name} must be positive {'semi' if semi else ''}definite, got a "
                         "negative pivot in its L D L^T factorisation")


@dataclass(frozen=True, eq=False)
class MatrixModel(ModelBase):
    """A structure given by its mass, stiffness and damping matrices.

    Parameters
    ----------
    mass : (n, n) array_like or scipy.sparse matrix
        M, symmetric positive definite [kg] (SI units of the coordinates).
    stiffness : (n, n) array_like or scipy.sparse matrix
        K, symmetric positive semidefinite [N/m]; singular K (rigid-body
        modes) is allowed.
    damping : None, (n, n) matrix, RayleighDamping or ModalDamping
        None: undamped; a matrix C [N s/m]; C = alpha M + beta K; or a
        damping ratio per mode.
    dof_kinds : sequence of str, optional
        'translation' (default), 'rotation' or 'generalised' per degree of
        freedom.
    node_positions_m : array_like, optional
        Position of each node (= degree of freedom) along the structure [m];
        default nan (unknown).
    tip_dof : int, optional
        0-based degree of freedom made positive in every mode shape; default
        n - 1 (the last).
    gravity_direction : array_like, shape (n,), optional
        The rigid-body influence vector r of gravity [-]: the displacement of
        every coordinate under a unit rigid translation *along* gravity (for a
        beam's deflections, -1 on each translation, 0 on each rotation).
        ``gravity_load(g)`` is then the body load ``g M r`` (exact when r is a
        rigid motion of the coordinates given, e.g. lumped masses; for a
        consistent mass matrix of a clamped structure the mass coupled to the
        clamp is missing). Default None: a MatrixModel has no geometry, so
        ``gravity_load`` (and ``simulate(..., gravity=True)``) refuses.
    name : str
        Label for metadata.
    geometry : DofMap, optional
        The node ids, coordinates (x, y, z) [m] and direction of every degree
        of freedom (an FE model's mesh; see :meth:`from_fe`). Then the nodes
        are the map's (1..n_nodes, several dofs each), transducers can be
        placed by node id, point and direction, and ``dof_kinds`` /
        ``node_positions_m`` come from the map.
    interpolation : callable, optional
        ``interpolation(point, direction) -> row or None``: the row (n_dof,)
        that gives the displacement (rotation) along ``direction`` at
        ``point`` (x, y, z) [m] from the shape functions of the model's
        elements, None where the model cannot interpolate (then a transducer
        placed by ``point`` acts on the nearest node). Set by the builders of
        :mod:`beamavc.structures` that know their elements (the plate).

    Notes
    -----
    Without ``geometry``, node i (1..n) is degree of freedom i - 1. Stored matrices are read-only
    and keep their storage (dense or sparse CSR).

    Examples
    --------
    Two unit masses, springs of 1 N/m to ground and between them:

    >>> import numpy as np
    >>> m = MatrixModel(np.eye(2), [[2.0, -1.0], [-1.0, 2.0]])
    >>> m.modes().omega.round(6)
    array([1.      , 1.732051])
    """

    mass: object
    stiffness: object
    damping: object = None
    dof_kinds: tuple | None = field(default=None, kw_only=True)
    node_positions_m: object = field(default=None, kw_only=True)
    tip_dof: int | None = field(default=None, kw_only=True)
    gravity_direction: object = field(default=None, kw_only=True)
    name: str = field(default="matrix", kw_only=True)
    geometry: DofMap | None = field(default=None, kw_only=True)
    interpolation: object = field(default=None, kw_only=True, repr=False)

    MODEL_KIND = "matrix"
    LOAD_ROWS = "one per degree of freedom"

    def __post_init__(self) -> None:
        M = _square("mass", self.mass)
        n = M.shape[0]
        K = _square("stiffness", self.stiffness, n)
        _check_symmetric("mass", M)
        _check_symmetric("stiffness", K)
        _check_definite("mass", M, semi=False)
        _check_definite("stiffness", K, semi=True)
        object.__setattr__(self, "mass", M)
        object.__setattr__(self, "stiffness", K)
        d = self.damping
        if d is None:
            d = NO_DAMPING
        elif isinstance(d, MatrixDamping):
            d = MatrixDamping(_square("damping", d.matrix, n))
        elif not isinstance(d, (RayleighDamping, ModalDamping)):
            if isinstance(d, (str, bytes, int, float)):
                raise ValueError("damping must be None, a matrix, a RayleighDamping or a "
                                 f"ModalDamping, got {type(d).__name__}")
            d = MatrixDamping(_square("damping", d, n))
        object.__setattr__(self, "damping", d)
        g = self.geometry
        if g is not None:
            if not isinstance(g, DofMap):
                raise ValueError(f"geometry must be a DofMap, got {type(g).__name__}")
            if g.n_dof != n:
                raise ValueError(f"geometry must map the {n} degrees of freedom of mass, got "
                                 f"a DofMap of {g.n_dof}")
            if self.dof_kinds is not None and tuple(self.dof_kinds) != g.kinds:
                raise ValueError("dof_kinds must agree with geometry.kinds (or be left out)")
            object.__setattr__(self, "dof_kinds", g.kinds)
            if self.node_positions_m is None:
                object.__setattr__(self, "node_positions_m", np.full(n, np.nan))
        if self.dof_kinds is not None and (isinstance(self.dof_kinds, str) or not isinstance(
                self.dof_kinds, (tuple, list, np.ndarray))):
            raise ValueError(f"dof_kinds must be a sequence of one kind per degree of freedom "
                             f"({', '.join(DOF_KINDS)}), got {self.dof_kinds!r}"[:200])
        kinds = ("translation",) * n if self.dof_kinds is None else tuple(self.dof_kinds)
        if len(kinds) != n:
            raise ValueError(f"dof_kinds must hold one kind per degree of freedom ({n}), got "
                             f"{len(kinds)}")
        kinds = check_choices("dof_kinds", kinds, DOF_KINDS)
        object.__setattr__(self, "dof_kinds", kinds)
        pos = np.full(n, np.nan) if self.node_positions_m is None \
            else np.atleast_1d(check_array("node_positions_m", self.node_positions_m,
                                           "positions [m], one per node", finite=False))
        if pos.shape != (n,):
            raise ValueError(f"node_positions_m must hold one position per node ({n}), got "
                             f"shape {pos.shape}")
        object.__setattr__(self, "node_positions_m", readonly(pos))
        tip = n - 1 if self.tip_dof is None else check_int("tip_dof", self.tip_dof, 0, n - 1)
        object.__setattr__(self, "tip_dof", tip)
        if self.gravity_direction is not None:
            r = check_array("gravity_direction", self.gravity_direction,
                            f"one finite number per degree of freedom ({n})", finite=False)
            if r.shape != (n,) or not np.all(np.isfinite(r)):
                raise ValueError(f"gravity_direction must hold one finite number per degree of "
                                 f"freedom ({n}), got shape {r.shape}")
            object.__setattr__(self, "gravity_direction", readonly(r))
        if not isinstance(self.name, str):
            raise ValueError(f"name must be a string, got {type(self.name).__name__}")

    # ------------------------------------------------------------------ sizes
    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom n."""
        return self.mass.shape[0]

    @property
    def n_nodes(self) -> int:
        """Number of nodes (= n: node i is degree of freedom i - 1; the geometry's nodes)."""
        return self.dof_map.n_nodes

    @cached_property
    def dof_map(self) -> DofMap:
        """The ``geometry`` given; else node i + 1 is degree of freedom i, of kind
        ``dof_kinds[i]``."""
        if self.geometry is not None:
            return self.geometry
        n = self.n_dof
        return DofMap(self.dof_kinds, np.arange(1, n + 1), self.node_positions_m)

    @classmethod
    def from_fe(cls, mass, stiffness, damping=None, *, node_ids, coordinates_m, dofs,
                constrained=(), name: str = "FE model", **options) -> MatrixModel:
        """A model from an FE code's matrices and mesh, constrained dofs removed.

        Parameters
        ----------
        mass, stiffness : (n, n) array_like or scipy.sparse matrix
            M [kg], K [N/m] on the dofs ``dofs`` (SI units: convert an FE
            code's mm, t, N first).
        damping : optional
            As for :class:`MatrixModel` (a matrix on the n dofs is reduced too).
        node_ids : sequence of int
            The mesh's node labels.
        coordinates_m : array_like, shape (n_nodes, 3)
            (x, y, z) of each node [m].
        dofs : sequence of (int, str)
            (node id, direction) of each row of the matrices, directions in
            :data:`~beamavc.models.protocol.DIRECTIONS`.
        constrained : sequence of (int, str) or int
            (node id, direction) pairs, or 0-based row indices, held at zero
            (supports): their rows and columns are removed.
        name : str
        **options
            ``tip_dof``, ``gravity_direction`` (on the kept dofs).

        Examples
        --------
        A bar of two unit-stiffness springs along x, clamped at node 1:

        >>> m = MatrixModel.from_fe(np.eye(3), [[1, -1, 0], [-1, 2, -1], [0, -1, 1]],
        ...                         node_ids=[1, 2, 3], coordinates_m=[[0, 0, 0], [1, 0, 0],
        ...                         [2, 0, 0]], dofs=[(1, "ux"), (2, "ux"), (3, "ux")],
        ...                         constrained=[(1, "ux")])
        >>> m.n_dof, m.dof_map.node_label(m.dof_map.nodes[0])
        (2, 2)
        """
        full = DofMap.from_nodes(node_ids, coordinates_m, dofs)
        keys = [(full.node_label(int(nd)), d) for nd, d in zip(full.nodes, full.directions)]
        drop = set()
        index = {k: i for i, k in enumerate(keys)}
        for i, c in enumerate(constrained):
            if isinstance(c, (int, np.integer)) and not isinstance(c, bool):
                if not 0 <= c < full.n_dof:
                    raise ValueError(f"constrained[{i}] must be a row in 0..{full.n_dof - 1}, "
                                     f"got {c}")
                drop.add(int(c))
                continue
            try:
                key = (int(c[0]), None if c[1] is None else str(c[1]))
            except (TypeError, ValueError, IndexError):
                raise ValueError(f"constrained[{i}] must be a (node id, direction) pair or a "
                                 f"row index, got {c!r}") from None
            if key not in index:
                raise ValueError(f"constrained[{i}] = {key} is not one of the dofs")
            drop.add(index[key])
        keep = np.array([i for i in range(full.n_dof) if i not in drop], dtype=int)
        if keep.size == 0:
            raise ValueError("constrained must leave at least one degree of freedom free")

        def reduce(A, name):
            if A is None or isinstance(A, (RayleighDamping, ModalDamping, MatrixDamping)):
                return A
            if is_sparse(A):
                return A.tocsr()[keep][:, keep]
            A = check_array(name, A, f"a {full.n_dof} x {full.n_dof} matrix" + (
                " or a damping model" if name == "damping" else ""), finite=False)
            if A.shape != (full.n_dof, full.n_dof):
                raise ValueError(f"matrices must be {full.n_dof} x {full.n_dof} (one row per "
                                 f"entry of dofs), got {A.shape}")
            return A[np.ix_(keep, keep)]

        geometry = DofMap(tuple(full.kinds[i] for i in keep), full.nodes[keep],
                          full.node_positions_m, tuple(full.directions[i] for i in keep),
                          full.coordinates_m, full.node_ids)
        return cls(reduce(mass, "mass"), reduce(stiffness, "stiffness"),
                   reduce(damping, "damping"), geometry=geometry,
                   name=name, **options)

    # --------------------------------------------------------------- matrices
    @property
    def mass_matrix(self):
        """M [kg] (read-only, the storage given)."""
        return self.mass

    @property
    def stiffness_matrix(self):
        """K [N/m] (read-only, the storage given)."""
        return self.stiffness

    @cached_property
    def damping_matrix(self):
        """C [N s/m]: the matrix given, alpha M + beta K, or the modal-damping matrix."""
        if isinstance(self.damping, MatrixDamping):
            return self.damping.matrix
        return ModelBase.damping_matrix.func(self)

    def damping_ratios(self, modes: Modes | None = None) -> np.ndarray:
        """Damping ratio zeta_n of each mode [-] (all modes unless ``modes`` given).

        For a damping matrix, ``(V^T C V)_nn / (2 omega_n)`` (exact when C is
        proportional). Rigid-body modes (omega_n = 0) get ratio 0 when
        undamped.

        Raises
        ------
        ValueError
            A rigid-body mode is damped (e.g. Rayleigh alpha > 0): its ratio
            is undefined and the modal forms (zeta, omega) cannot hold it; use
            ``method='direct'`` responses or ``form='physical'`` plants.
        """
        modes = self.modes() if modes is None else modes
        w = modes.omega
        rigid = w == 0
        if isinstance(self.damping, MatrixDamping):
            from .modal import require_complete

            V = require_complete(modes, "the damping ratios of a damping matrix C "
                                        "(diag V^T C V)")
            c = np.einsum("ij,ij->j", V, self.damping.matrix @ V)
        elif isinstance(self.damping, RayleighDamping):
            c = self.damping.alpha + self.damping.beta * w ** 2
        else:
            return self.damping.ratios(w)
        if np.any(c[rigid] != 0):
            j = int(np.flatnonzero(rigid & (c != 0))[0])
            raise ValueError(f"damping of the rigid-body mode {j + 1} (0 Hz) has no damping "
                             f"ratio (modal damping coefficient {c[j]:.3g} 1/s); use "
                             "method='direct' or form='physical', or damping without a "
                             "mass-proportional part")
        z = np.zeros_like(w)
        z[~rigid] = c[~rigid] / (2.0 * w[~rigid])
        return z

    # ------------------------------------------------------------------ loads
    @cached_property
    def _stiffness_lu(self):
        """LU of K with diagonal pivoting, or None when K is singular."""
        try:
            lu, d = _ldl_pivots(self.stiffness)
        except RuntimeError:          # exactly singular
            return None
        if np.min(np.abs(d)) <= _SINGULAR_PIVOT * np.max(np.abs(d)):
            return None
        return lu

    def _snap_rigid(self, lam: np.ndarray) -> np.ndarray:
        """Eigenvalues within round-off of 0 of a singular K set to 0 exactly (rigid modes)."""
        if not self.is_singular:
            return lam
        K, M = self.stiffness, self.mass
        scale = float(np.max(np.abs(K.diagonal())) / np.max(np.abs(M.diagonal())))
        return np.where(np.abs(lam) <= 100 * np.finfo(float).eps * scale, 0.0, lam)

    @property
    def is_singular(self) -> bool:
        """True when K is singular (the structure has rigid-body modes)."""
        return self._stiffness_lu is None

    def flexibility(self, load: np.ndarray) -> np.ndarray:
        """K^-1 applied to ``load`` (shape (n,) or (n, m)) from one LU factorisation [m].

        Raises
        ------
        SingularStiffnessError
            K is singular (rigid-body modes): there is no static solution.
        """
        lu = self._stiffness_lu
        if lu is None:
            raise SingularStiffnessError(
                f"stiffness is singular (rigid-body modes): model '{self.name}' has no static "
                "deflection; restrain it (add a support) or use modes()")
        return lu.solve(self.check_load(load))

    # ------------------------------------------------------------------ modes
    def dense_modes(self) -> Modes:
        """All n modes from ``scipy.linalg.eigh(K, M)`` (solver hook)."""
        import scipy.linalg as sla

        lam, V = sla.eigh(as_dense(self.stiffness), as_dense(self.mass))
        return finalise_modes(self._snap_rigid(lam), V, self.mass, self.tip_dof)

    def sparse_modes(self, count: int) -> Modes:
        """The lowest ``count`` modes by shift-invert Lanczos (solver hook).

        About sigma = 0 with the LU of K, or, when K is singular, about
        sigma < 0 (K - sigma M positive definite) so that rigid-body modes
        converge to 0 Hz.
        """
        import scipy.sparse as sp
        from scipy.sparse.linalg import LinearOperator, eigsh

        n = self.n_dof
        M = sp.csr_matrix(self.mass)
        K = sp.csr_matrix(self.stiffness)
        lu, sigma = self._stiffness_lu, 0.0
        if lu is None:
            # a shift well below the lowest elastic eigenvalue, above round-off
            scale = float(np.max(np.abs(K.diagonal())) / np.max(np.abs(M.diagonal())))
            sigma = -1e-6 * scale
            lu, _ = _ldl_pivots(K - sigma * M)
        op = LinearOperator((n, n), matvec=lu.solve, matmat=lu.solve, dtype=float)
        lam, V = eigsh(K, k=count, M=M, sigma=sigma, which="LM", OPinv=op, tol=0.0,
                       v0=np.ones(n), ncv=min(n, max(2 * count + 1, count + 20)))
        return finalise_modes(self._snap_rigid(lam), V, self.mass, self.tip_dof)

    def modes(self, count: int | None = None, method: str = "auto", *, dofs=None) -> Modes:
        """Natural frequencies and mass-normalised mode shapes (eq. 18).

        Parameters
        ----------
        count : int, optional
            Number of lowest modes; default all n.
        method : {'auto', 'dense', 'sparse'}
            'dense': ``scipy.linalg.eigh(K, M)``; 'sparse': Lanczos in
            shift-invert mode (see the module notes); 'auto': 'sparse' for
            fewer than half the modes of a model with more than 400 degrees of
            freedom.
        dofs : sequence of int, optional
            The mode-shape rows needed (accepted for the protocol; the modes
            are complete).

        Returns
        -------
        Modes
            Ascending; rigid-body modes at omega = 0; ``shapes[tip_dof]`` >= 0.
        """
        return ModelBase.modes(self, count, method, dofs=dofs)

    # ------------------------------------------------------------------ loads
    def gravity_load(self, gravity: float = STANDARD_GRAVITY) -> np.ndarray:
        """Body load of the weight, ``g M r`` (r = ``gravity_direction``) [N].

        Raises
        ------
        ValueError
            Naming gravity when the model was given no ``gravity_direction``.
        """
        if self.gravity_direction is None:
            raise ValueError("gravity needs gravity_direction: a MatrixModel has no geometry, "
                             "so give MatrixModel(..., gravity_direction=r) (r: the displacement "
                             "of each coordinate under a unit rigid translation along gravity)")
        g = check_positive("gravity", gravity, "m/s^2")
        return g * np.asarray(self.mass @ self.gravity_direction, dtype=float).ravel()

    # ------------------------------------------------------------------ misc
    def describe_parameters(self) -> dict:
        """name, n_dof, storage, dof kinds (for :meth:`describe`)."""
        out = {"name": self.name, "n_dof": self.n_dof,
               "storage": "sparse" if is_sparse(self.mass) else "dense",
               "dof_kinds": list(self.dof_kinds)}
        if self.geometry is not None:
            out["n_nodes"] = self.n_nodes
        return out
