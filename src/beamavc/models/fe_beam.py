"""Euler-Bernoulli finite elements: the independent reference for the lumped model.

N Hermite cubic beam elements of length h = L/N; each node i = 1..N carries
two degrees of freedom, the deflection w_i and the slope theta_i = w'(x_i)
(node 0, the clamp, is removed). Degree-of-freedom order
``[w_1, theta_1, w_2, theta_2, ..., w_N, theta_N]``, so ``dof(node) =
2 (node - 1)`` is the deflection that actuators and sensors use.

Element matrices (local dofs ``[w_a, theta_a, w_b, theta_b]``)
--------------------------------------------------------------
Stiffness, from the bending energy ``1/2 int EI w''^2 dx``::

    k_e = EI/h^3 [[ 12,   6h,  -12,   6h ],
                  [ 6h,  4h^2, -6h,  2h^2],
                  [-12,  -6h,   12,  -6h ],
                  [ 6h,  2h^2, -6h,  4h^2]]

Consistent mass, from the kinetic energy ``1/2 int rho S (dw/dt)^2 dx``
with the same shape functions::

    m_e = rho S h / 420 [[156,   22h,   54,  -13h ],
                         [22h,   4h^2,  13h,  -3h^2],
                         [ 54,   13h,  156,  -22h ],
                         [-13h, -3h^2, -22h,  4h^2]]

The optional lumped (diagonal) mass is the HRZ lumping of m_e: the diagonal
of m_e scaled so that the translational entries sum to the element mass,
i.e. ``diag(rho S h) * [1/2, h^2/78, 1/2, h^2/78]``: positive definite,
so no static condensation of the slopes is needed.

Convergence (consistent mass): the frequencies are upper bounds and their
relative error falls as h^4 (Strang & Fix); with lumped mass as h^2.

Numerics
--------
The cantilever is statically determinate, so K^-1 is applied exactly
without factoring the ill-conditioned K: the bending moment follows from
the loads by two reverse cumulative sums, and the slopes and deflections
by integrating M/EI over each element (exact, M is linear on an element).
Hermite elements are nodally exact for nodal loads, so this *is* K^-1.
Eigen-solvers reuse the two ideas of :mod:`beamavc.models.lumped`: the dense
solver takes the singular values of ``G L^-T`` with ``K = G^T G`` (G the
curvature at the two Gauss points of every element, a square 2N x 2N
matrix) and ``M = L L^T``; the sparse solver runs Lanczos in shift-invert
mode about 0 with the exact flexibility as the inverse operator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .._arrays import readonly, readonly_sparse
from .._validation import check_choice, check_int, check_positive
from .beam import Beam
from .damping import PAPER_DAMPING, ModalDamping, RayleighDamping
from .modal import Modes, finalise_modes, shift_invert_modes
from .protocol import STANDARD_GRAVITY, BeamParameters, DofMap, ModelBase, check_damping

__all__ = ["FE_MASS_MODELS", "FEBeam", "element_mass", "element_stiffness"]

FE_MASS_MODELS = ("consistent", "lumped")
_G = (0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0))  # Gauss points on [0, 1]


def element_stiffness(flexural_rigidity: float, h: float) -> np.ndarray:
    """Hermite beam element stiffness matrix k_e (4 x 4) [N/m, N, N m].

    Parameters
    ----------
    flexural_rigidity : float
        EI [N m^2].
    h : float
        Element length [m].
    """
    return flexural_rigidity / h ** 3 * np.array([
        [12.0, 6 * h, -12.0, 6 * h],
        [6 * h, 4 * h * h, -6 * h, 2 * h * h],
        [-12.0, -6 * h, 12.0, -6 * h],
        [6 * h, 2 * h * h, -6 * h, 4 * h * h]])


def element_mass(mass_per_length: float, h: float, lumped: bool = False) -> np.ndarray:
    """Consistent (or HRZ-lumped) Hermite element mass matrix m_e (4 x 4) [kg, kg m, kg m^2].

    Parameters
    ----------
    mass_per_length : float
        rho S [kg/m].
    h : float
        Element length [m].
    lumped : bool
        HRZ diagonal lumping instead of the consistent matrix.
    """
    c = mass_per_length * h
    if lumped:
        return c * np.diag([0.5, h * h / 78.0, 0.5, h * h / 78.0])
    return c / 420.0 * np.array([
        [156.0, 22 * h, 54.0, -13 * h],
        [22 * h, 4 * h * h, 13 * h, -3 * h * h],
        [54.0, 13 * h, 156.0, -22 * h],
        [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])


@dataclass(frozen=True)
class FEBeam(BeamParameters, ModelBase):
    """Euler-Bernoulli finite-element cantilever (Hermite cubic elements).

    Implements :class:`beamavc.models.protocol.StructuralModel` like
    :class:`beamavc.LumpedBeam`, so :func:`beamavc.lti.plant.plant`,
    frequency responses, control and simulation accept either model.
    Actuators and sensors act on the deflection of nodes 1..N
    (``dof(node)``); the slopes are the rotational degrees of freedom
    (``dof_map``, ``rotation_dof(node)``, ``input_vector(node, 'rotation')``).

    Parameters
    ----------
    beam : Beam
        Geometry and material; default: the paper's specimen.
    n_elements : int
        Number N of elements (N nodes besides the clamp, 2N dofs), >= 1.
    mass_model : {'consistent', 'lumped'}
        Consistent mass matrix (default), or HRZ-lumped diagonal mass.
    damping : RayleighDamping or ModalDamping
        Passive damping; default: the paper's Rayleigh damping.

    Examples
    --------
    >>> model = FEBeam(Beam(), n_elements=10)
    >>> model.modes(3).frequencies_hz.round(2)
    array([ 16.87, 105.72, 296.08])
    """

    beam: Beam = field(default_factory=Beam)
    n_elements: int = 10
    mass_model: str = "consistent"
    damping: RayleighDamping | ModalDamping = PAPER_DAMPING

    def __post_init__(self) -> None:
        if not isinstance(self.beam, Beam):
            # boundary errors are ValueError everywhere (the CLI turns them into exit 2)
            raise ValueError(f"beam must be a Beam, got {type(self.beam).__name__}")
        object.__setattr__(self, "n_elements", check_int("n_elements", self.n_elements, 1))
        from .._memory import check_count, estimate_sparse_model

        check_count("n_elements", self.n_elements, estimate_sparse_model(2),
                    "the model", "use fewer elements")
        object.__setattr__(self, "mass_model",
                           check_choice("mass_model", self.mass_model, FE_MASS_MODELS))
        check_damping(self.damping)

    # ------------------------------------------------------------------ sizes
    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom (= 2N: w and theta at nodes 1..N)."""
        return 2 * self.n_elements

    @property
    def n_nodes(self) -> int:
        """Number of nodes that carry sensors and actuators (= N)."""
        return self.n_elements

    @property
    def tip_dof(self) -> int:
        """0-based index of the free-end deflection w_N."""
        return 2 * self.n_elements - 2

    @cached_property
    def dof_map(self) -> DofMap:
        """(w, theta) per node 1..N, order [w_1, theta_1, ..., w_N, theta_N], at n h."""
        return DofMap.beam_nodes(self.node_positions)

    def rotation_dof(self, node: int) -> int:
        """0-based index of the slope theta of node ``node`` (1..N)."""
        return self.dof(node) + 1

    @property
    def element_length(self) -> float:
        """h = L / N [m]."""
        return self.beam.length / self.n_elements

    @property
    def node_positions(self) -> np.ndarray:
        """Distance of nodes 1..N from the clamp, n h [m]."""
        return self.element_length * np.arange(1, self.n_elements + 1)

    # --------------------------------------------------------------- matrices
    def _assemble(self, ke: np.ndarray):
        import scipy.sparse as sp

        N = self.n_elements
        e = np.arange(N)
        # global dof of local dof j of element e (nodes e, e+1; node 0 clamped -> -1)
        gdof = np.stack([2 * e - 2, 2 * e - 1, 2 * e, 2 * e + 1], axis=1)
        rows = np.repeat(gdof, 4, axis=1).ravel()
        cols = np.tile(gdof, (1, 4)).ravel()
        vals = np.tile(ke.ravel(), N)
        keep = (rows >= 0) & (cols >= 0)
        A = sp.coo_matrix((vals[keep], (rows[keep], cols[keep])),
                          shape=(self.n_dof, self.n_dof)).tocsr()
        A.sum_duplicates()
        A.sort_indices()
        return readonly_sparse(A)

    @cached_property
    def stiffness_matrix(self):
        """K (sparse CSR, banded, symmetric positive definite) [SI]."""
        return self._assemble(element_stiffness(self.beam.flexural_rigidity,
                                                self.element_length))

    @cached_property
    def mass_matrix(self):
        """M (sparse CSR): consistent or HRZ-lumped [SI]."""
        return self._assemble(element_mass(self.beam.mass_per_length, self.element_length,
                                           lumped=self.mass_model == "lumped"))

    @cached_property
    def curvature_matrix(self) -> np.ndarray:
        """G (2N x 2N, dense) with K = G^T G: sqrt(EI h/2) w'' at 2 Gauss points per element."""
        N, h = self.n_elements, self.element_length
        scale = math.sqrt(self.beam.flexural_rigidity * h / 2.0)
        G = np.zeros((2 * N, 2 * N))
        for g, xi in enumerate(_G):
            d2 = np.array([(-6 + 12 * xi) / h ** 2, (-4 + 6 * xi) / h,
                           (6 - 12 * xi) / h ** 2, (-2 + 6 * xi) / h]) * scale
            for e in range(N):
                r = 2 * e + g
                if e > 0:
                    G[r, 2 * e - 2:2 * e] = d2[:2]
                G[r, 2 * e:2 * e + 2] = d2[2:]
        return readonly(G)

    # ------------------------------------------------------------------ loads
    def flexibility(self, load: np.ndarray) -> np.ndarray:
        """Apply K^-1 exactly: the static displacement under nodal ``load``.

        The bending moment M(x) follows from the loads by statics (the
        cantilever is statically determinate); slopes and deflections are
        its exact integrals. Nodally exact, so identical to K^-1 up to
        round-off, and free of the round-off of factoring K (cond ~ N^4).

        Parameters
        ----------
        load : ndarray, shape (2N,) or (2N, m)
            Nodal forces (even rows) [N] and moments (odd rows) [N m].

        Returns
        -------
        ndarray
            Deflections [m] (even rows) and slopes [rad] (odd rows).
        """
        f = self.check_load(load)
        h, EI = self.element_length, self.beam.flexural_rigidity
        F, Mo = f[0::2], f[1::2]
        shear = np.cumsum(F[::-1], axis=0)[::-1]            # S_j = sum_{i>=j} F_i
        nxt = np.zeros_like(shear)
        nxt[:-1] = shear[1:]                                 # S_{j+1}
        # moment at the right end of element j (inside): m_j = m_{j+1} + h S_{j+1} + Mo_j
        Mb = np.cumsum((h * nxt + Mo)[::-1], axis=0)[::-1]
        Ma = Mb + h * shear                                  # left end of element j
        dtheta = h * (Ma + Mb) / (2.0 * EI)
        theta = np.cumsum(dtheta, axis=0)
        theta_prev = theta - dtheta
        dw = h * theta_prev + h * h * (Ma / 3.0 + Mb / 6.0) / EI
        w = np.cumsum(dw, axis=0)
        out = np.empty_like(f)
        out[0::2], out[1::2] = w, theta
        return out

    def gravity_load(self, gravity: float = STANDARD_GRAVITY) -> np.ndarray:
        """Consistent nodal loads of the beam's weight, horizontal beam, -y down.

        A uniform load q = -rho S g gives ``q h [1/2, h/12, 1/2, -h/12]`` per element.
        """
        g = check_positive("gravity", gravity, "m/s^2")
        q, h = -self.beam.mass_per_length * g, self.element_length
        f = np.zeros(self.n_dof)
        f[0::2] = q * h
        f[-2] = q * h / 2.0
        f[-1] = -q * h * h / 12.0
        return f

    # ------------------------------------------------------------------ modes
    def modes(self, count: int | None = None, method: str = "auto", *, dofs=None) -> Modes:
        """Natural frequencies and mass-normalised mode shapes (2N modes in all).

        Parameters
        ----------
        count : int, optional
            Number of lowest modes; default all 2N.
        method : {'auto', 'dense', 'sparse', 'banded'}
            'dense': all modes from the SVD of ``G L^-T`` (K = G^T G,
            M = L L^T); omega_n to relative accuracy ~ eps omega_max/omega_n.
            'sparse': the lowest ``count`` by Lanczos (ARPACK) in
            shift-invert mode about 0 with the exact flexibility operator;
            the lowest modes to ~ eps (about 1e-15 at N = 1000).
            'auto' picks 'sparse' when fewer than half the modes of a model
            with more than 400 dofs are asked for, else 'dense'.
        dofs : sequence of int, optional
            0-based degrees of freedom (w of node n: 2n - 2, theta: 2n - 1)
            whose mode-shape rows are needed; the result may hold more. With
            ``method`` 'banded' (or 'auto' for all modes of more than 500
            dofs) only these are kept (:meth:`banded_modes`).

        Returns
        -------
        Modes
            Sorted ascending; ``shapes`` (2N, k) hold w and theta rows, the
            tip deflection is positive in every mode.
        """
        return ModelBase.modes(self, count, method, dofs=dofs)

    def dense_modes(self) -> Modes:
        """All 2N modes (solver hook of :func:`beamavc.models.modal.solve_modes`)."""
        import scipy.linalg as sla

        M = self.mass_matrix.toarray()
        L = np.linalg.cholesky(M)
        Bt = sla.solve_triangular(L, self.curvature_matrix.T, lower=True)   # (G L^-T)^T
        _, s, Wt = sla.svd(Bt.T, full_matrices=False, lapack_driver="gesdd",
                           check_finite=False)
        V = sla.solve_triangular(L.T, Wt.T, lower=False)
        return finalise_modes(s ** 2, V, self.mass_matrix, self.tip_dof)

    def sparse_modes(self, count: int) -> Modes:
        """The lowest ``count`` modes (solver hook of :func:`beamavc.models.modal.solve_modes`)."""
        start = self.flexibility(self.gravity_load())          # smooth start: static shape
        return shift_invert_modes(self, count, start)

    def banded_modes(self, count: int, dofs: np.ndarray) -> Modes:
        """The lowest ``count`` modes, rows ``dofs`` (and the tip) only: O(N^2), O(N) memory.

        Solver hook of :func:`beamavc.models.modal.solve_modes` (method
        'banded', :mod:`beamavc.models.banded_eigen`): the slopes scaled by h
        (so that K and M have entries of one size), every eigenvalue from
        LAPACK dsbgv on the bandwidth-3 pencil; the lowest (below
        sqrt(lambda_1 lambda_max), plus a margin) with their shapes from
        the shift-invert Lanczos of :meth:`sparse_modes` (exact flexibility),
        the rest by banded inverse iteration (two steps, the eigenvalue its
        Rayleigh quotient). Shape error ~ eps lambda_max / gap_i. When a
        check of the splice fails the Lanczos range grows (x 4, twice) before
        the error (:func:`~beamavc.models.banded_eigen.spliced_modes`).
        """
        import scipy.sparse as sp

        from .banded_eigen import (
            inverse_iteration,
            pencil_eigenvalues,
            spliced_modes,
            upper_bands,
        )

        n = self.n_dof
        dofs = np.union1d(np.asarray(dofs, dtype=np.intp), [self.tip_dof])
        scale = np.ones(n)
        scale[1::2] = self.element_length                   # theta h: a length, as w
        S = sp.diags(scale)
        K = (S @ self.stiffness_matrix @ S).tocsr()
        M = (S @ self.mass_matrix @ S).tocsr()
        ks, ms = float(K.diagonal().max()), float(M.diagonal().max())
        lam0 = (ks / ms) * pencil_eigenvalues(upper_bands(K, 3) / ks, upper_bands(M, 3) / ms)
        g = self.gravity_load()
        u = self.flexibility(g)
        lowest = float(u @ g) / float(u @ (self.mass_matrix @ u))

        def rest(lam):
            values, rows = inverse_iteration(K, M, lam, 3, dofs, self.tip_dof)
            return values, rows * scale[dofs, None]

        out = spliced_modes(n, count, dofs, lam0, lowest, self.sparse_modes, rest,
                            mass=lambda X: self.mass_matrix @ X)
        if out is None:                                      # a small model: all dense
            return self.dense_modes()
        lam, rows = out
        return Modes(readonly(np.sqrt(np.maximum(lam, 0.0))), readonly(rows), self.tip_dof,
                     dofs)

    # ------------------------------------------------------------------ misc
    MODEL_KIND = "fe"
    LOAD_ROWS = "w and theta per node"

    def describe_parameters(self) -> dict:
        """beam, n_elements, mass_model (for :meth:`describe`)."""
        return {
            "beam": self.beam.as_dict(),
            "n_elements": self.n_elements,
            "mass_model": self.mass_model,
        }
