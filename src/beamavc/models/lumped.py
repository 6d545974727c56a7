"""The lumped-parameter cantilever of section 2 (eq. 1-13).

N rigid elements of length dL = L/N are joined by torsion springs of
stiffness K_delta = eta E I / dL (eq. 13); the first spring ties element 1
to the clamp. The generalised coordinates are the vertical displacements
y_1..y_N of the element ends (node 1 next to the clamp, node N the free
end), with y_0 = 0 and zero slope at the clamp.

Derivation (from the energies, eq. 4-6)
---------------------------------------
Element slopes delta_n = (y_n - y_{n-1}) / dL (eq. 2), delta_0 = 0. The
spring n (n = 0..N-1) sits between elements n and n+1 and turns by
Delta delta_n = delta_{n+1} - delta_n, so with the curvature operator
D (N x N, (D y)_n = y_{n+1} - 2 y_n + y_{n-1}, y_0 = y_{-1} = 0)

    V = 1/2 K_delta / dL^2 |D y|^2   =>   K = (K_delta / dL^2) D^T D
                                          = (eta E I / dL^3) D^T D.

The printed prefactor of eq. 8, K_delta / dL^3, is dimensionally wrong
(it must be K_delta / dL^2, i.e. eta E I / dL^3). D^T D has the stencil
1 -4 6 -4 1 inside, first row 6 -4 1 and the free-end rows
[1 -4 5 -2] and [1 -2 1].

Element n moves its centre at Y_n = (y_n + y_{n-1}) / 2 (eq. 3) and turns
at delta_n, so T = sum 1/2 dm Y_n'^2 + 1/2 dJ delta_n'^2 (eq. 5) gives the
element mass matrix ``dm/4 [[1, 1], [1, 1]] + dJ/dL^2 [[1, -1], [-1, 1]]``
on (y_{n-1}, y_n); assembled, M is tridiagonal with B on the diagonal
(B/2 at node N) and A off it, with A, B as printed in eq. 9-11.

Stiffness factor eta (Table 1)
------------------------------
A tip force P bends spring n by P (N - n) dL / K_delta, hence the tip
deflection ``P dL^2 / K_delta * sum_{m=1}^{N} m^2``. Equating it to the
continuum value P L^3 / (3 E I) (eq. 12) gives the closed form

    eta(N) = (N + 1) (2 N + 1) / (2 N^2),

which reproduces every entry of Table 1 (3, 1.875, 1.32, 1.155, ...).

Numerics
--------
K is ill-conditioned (cond ~ N^4) and forming it loses the cancellation
that makes its lowest eigenvalues small. The solvers never factor K:
K^-1 is applied exactly as four cumulative sums
``K^-1 = (dL^2 / K_delta) S^-1 S^-1 S^-T S^-T`` (S the first-difference
matrix), and the dense eigen-solver works on the singular values of
``D L^-T`` (M = L L^T), which keeps relative accuracy ~ eps N^2 instead of
eps N^4. See :meth:`LumpedBeam.modes`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .._arrays import readonly, readonly_sparse
from .._validation import check_choice, check_int, check_positive
from .beam import Beam
from .damping import PAPER_DAMPING, ModalDamping, RayleighDamping
from .modal import Modes, finalise_modes, shift_invert_modes
from .protocol import STANDARD_GRAVITY, BeamParameters, DofMap, ModelBase, check_damping

__all__ = ["LumpedBeam", "MASS_MODELS", "stiffness_factor", "STANDARD_GRAVITY"]

MASS_MODELS = ("uniform", "concentrated")


def stiffness_factor(n_elements: int) -> float:
    """Closed-form stiffness factor eta(N) = (N+1)(2N+1) / (2 N^2) (Table 1).

    It makes the static tip deflection of the lumped model under a tip force
    equal P L^3 / (3 E I) exactly.

    Examples
    --------
    >>> [round(stiffness_factor(n), 4) for n in (1, 2, 5, 10)]
    [3.0, 1.875, 1.32, 1.155]
    """
    N = check_int("n_elements", n_elements, 1)
    if N > 1 << 26:   # the same value factored: no int -> float overflow at N = 1e308
        return (1.0 + 1.0 / N) * (1.0 + 0.5 / N)
    return (N + 1) * (2 * N + 1) / (2.0 * N * N)



def _curvature_bands(N: int) -> list[tuple[np.ndarray, int]]:
    """The bands (values, offset) of D: (D y)_n = y_{n+1} - 2 y_n + y_{n-1} (x dL)."""
    bands = [(np.ones(N), 0), (-2.0 * np.ones(N - 1), -1), (np.ones(max(N - 2, 0)), -2)]
    return [(v, k) for v, k in bands if v.size]


def _dense_curvature(N: int) -> np.ndarray:
    """D as a dense array (the entries of :attr:`LumpedBeam.curvature_matrix`)."""
    D = np.zeros((N, N))
    for v, k in _curvature_bands(N):
        i = np.arange(v.size)
        D[i - k, i] = v
    return D


def _lattice_rows(N: int, scale: float, dm: float, j: float, lam0: np.ndarray,
                  dofs: np.ndarray, passes: int = 2,
                  chunk: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (Rayleigh quotients) and mass-normalised rows of the lumped beam's modes.

    :func:`_lattice_chunk` on ``chunk`` modes at a time (its work arrays hold
    ~ 8 sqrt(N) numbers per mode).
    """
    lam0 = np.asarray(lam0, dtype=float)
    lam = np.empty(lam0.size)
    rows = np.empty((np.size(dofs), lam0.size))
    for i in range(0, lam0.size, chunk):
        lam[i:i + chunk], rows[:, i:i + chunk] = _lattice_chunk(
            N, scale, dm, j, lam0[i:i + chunk], dofs, passes)
    return lam, rows


def _lattice_chunk(N: int, scale: float, dm: float, j: float, lam0: np.ndarray,
                   dofs: np.ndarray, passes: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (Rayleigh quotients) and mass-normalised rows of the lumped beam's modes.

    Inside the beam the equation of mode lambda is the uniform recurrence
    ``s (v_{n-2} - 4 v_{n-1} + 6 v_n - 4 v_{n+1} + v_{n+2}) = lambda (A v_{n-1} +
    B v_n + A v_{n+1})`` (s = K_delta / dL^2, A and B of eq. 9), solved by
    ``rho^n`` with ``u = rho + 1/rho - 2`` a root of ``s u^2 = lambda (A u + dm)``:
    one root u1 in (-4, 0) (a wave cos(n theta), sin(n theta), u1 = -4
    sin^2(theta/2)), one u2 > 0 (decaying from either end, e^{-kappa (n + 2)},
    e^{kappa (n - N)}, u2 = 4 sinh^2(kappa/2)). The clamp (v_{-1} = v_{-2} = 0)
    and the free end (zero curvature beyond the tip, the last row of M) give
    four conditions on the four amplitudes: their 4 x 4 matrix is singular at
    an eigenvalue, its null vector (SVD) gives the shape at any node in O(1).
    The roots are formed without cancellation (the products of the roots
    -lambda dm / s and 16 - 4 lambda j / s, with 2A + B = dm and B - 2A = 4 j),
    and so is the curvature ``(D v)_n = sum_c u_c a_c phi_c(n - 1)``.

    The sums over the nodes of v^T M v = dm/4 |T v|^2 + j |S v|^2 and
    |D v|^2 are taken in blocks of R ~ sqrt(N) nodes: on a block the four
    components are the same four functions of the offset (rotated and scaled
    by the block's anchor), so each block adds a 4 x 4 quadratic form with
    Gram matrices computed once per mode: O(N^(1/2)) per mode in all. Each
    pass replaces lambda by the Rayleigh quotient ``s |D v|^2 / v^T M v`` of
    the shape it gives (an error delta in lambda leaves ~ delta^2 / gap).

    Parameters
    ----------
    N : int
    scale : float
        s = K_delta / dL^2 [N/m].
    dm, j : float
        Element mass [kg] and dJ / dL^2 [kg].
    lam0 : ndarray, shape (k,)
        Eigenvalues (omega^2) to within a fraction of their gaps [rad^2/s^2].
    dofs : ndarray of int
        Rows to keep, ascending (0-based, in 0..N-1).
    passes : int
        Rayleigh-quotient passes (each O(sqrt(N)) per mode).

    Returns
    -------
    lam : ndarray, shape (k,)
    rows : ndarray, shape (len(dofs), k)
        Mass-normalised, the tip (node N) displacement positive.
    """
    lam = np.asarray(lam0, dtype=float)
    A = 0.25 * dm - j
    R = max(8, int(np.sqrt(N)))
    starts = np.arange(0, N, R)
    for done in range(passes):
        q = lam / scale
        root = np.sqrt((q * A) ** 2 + 4.0 * q * dm)
        if A >= 0.0:
            u2 = 0.5 * (q * A + root)
            u1 = -q * dm / u2
        else:
            u1 = 0.5 * (q * A - root)
            u2 = -q * dm / u1
        w1 = (16.0 - 4.0 * q * j) / (u2 + 4.0)             # u1 + 4 = 4 cos^2(theta/2)
        if np.any(w1 <= 0.0) or np.any(u1 >= 0.0):
            raise RuntimeError("banded all-mode solve: a mode outside the lattice's wave "
                               "band (a localised end mode); use method 'dense'")
        s2, c2 = -0.25 * u1, 0.25 * w1
        s2, c2 = s2 / (s2 + c2), c2 / (s2 + c2)
        theta = 2.0 * np.arctan2(np.sqrt(s2), np.sqrt(c2))
        kappa = 2.0 * np.arcsinh(0.5 * np.sqrt(u2))
        ucol = np.stack([u1, u1, u2, u2])                   # (4, k): u per component

        def basis(n, theta=theta, kappa=kappa):             # (len(n), 4, k)
            return _lattice_basis(n, theta, kappa, N)

        ends = basis([-2, -1, N - 2, N - 1])
        last = (scale * ucol * ends[2]
                - lam * (0.25 * dm * (ends[2] + ends[3]) + j * (ends[3] - ends[2])))
        system = np.stack([ends[0], ends[1], ucol * ends[3], last])   # (conditions, 4, k)
        system = np.moveaxis(system, 2, 0)                  # (k, conditions, amplitudes)
        system /= np.max(np.abs(system), axis=2, keepdims=True)
        a = np.linalg.svd(system)[2][:, -1, :].T            # (4, k): the null vectors
        # block sums: v_{n0+r} = sum_c beta_c(n0) f_c(r), f = (cos r theta, sin r theta,
        # e^{-kappa r}, e^{-kappa (R - 1 - r)}), beta the amplitudes rotated/scaled to n0
        mass = np.zeros(lam.size)
        stiff = np.zeros(lam.size)
        full = starts[starts + R <= N]
        for n0, size in ((full, R), (starts[starts + R > N], N - starts[-1])):
            if n0.size == 0:
                continue
            r = np.arange(-1, size, dtype=float)[:, None]
            f = np.stack([np.cos(r * theta), np.sin(r * theta),
                          np.exp(np.maximum(-kappa * r, -60.0)),
                          np.exp(np.maximum(-kappa * (size - 1 - r), -60.0))], axis=1)
            plus, minus = f[1:] + f[:-1], f[1:] - f[:-1]
            g = n0[:, None].astype(float)                   # (blocks, 1)
            cn, sn = np.cos(g * theta), np.sin(g * theta)
            beta = np.stack([a[0] * cn + a[1] * sn, a[1] * cn - a[0] * sn,
                             a[2] * np.exp(np.maximum(-kappa * (g + 2.0), -60.0)),
                             a[3] * np.exp(np.maximum(kappa * (g + size - 1.0 - N), -60.0))],
                            axis=2)                         # (blocks, k, 4)
            outer = np.einsum("bkc,bkd->kcd", beta, beta)   # sum over the blocks
            for x, w in ((plus, 0.25 * dm), (minus, j)):
                if w:
                    mass += w * np.einsum("kcd,kcd->k", outer, np.einsum("rck,rdk->kcd", x, x))
            gb = np.einsum("rck,rdk->kcd", f[:-1], f[:-1])
            stiff += np.einsum("kcd,kcd->k", outer * (ucol.T[:, :, None] * ucol.T[:, None, :]),
                               gb)
        # the lattice extends past the clamp, the beam does not: rows 0 and 1 of D v and
        # element 1 of T v, S v see v_{-1} = v_{-2} = 0, not the lattice's values there (which
        # vanish only at an exact eigenvalue; this keeps the quotient's error quadratic)
        ext = np.einsum("rck,ck->rk", basis([-2, -1, 0, 1]), a)     # v_{-2}, v_{-1}, v_0, v_1
        lat = np.einsum("rck,ck->rk", basis([-1, 0]), a * ucol)     # lattice b_0, b_1
        v0, v1, vm = ext[2], ext[3], ext[1]
        stiff += v0 ** 2 - lat[0] ** 2 + (v1 - 2.0 * v0) ** 2 - lat[1] ** 2
        mass += (0.25 * dm * (v0 ** 2 - (v0 + vm) ** 2) + j * (v0 ** 2 - (v0 - vm) ** 2))
        new = scale * stiff / mass
        if done + 1 < passes:
            lam = new
    rows = np.einsum("rck,ck->rk", basis(dofs), a)
    tip = np.einsum("ck,ck->k", basis([N - 1])[0], a)
    rows *= np.where(tip < 0.0, -1.0, 1.0) / np.sqrt(mass)
    return new, rows


def _lattice_basis(n, theta: np.ndarray, kappa: np.ndarray, N: int) -> np.ndarray:
    """cos(n theta), sin(n theta), e^{-kappa (n + 2)}, e^{kappa (n - N)}: (len(n), 4, k)."""
    n = np.asarray(n, dtype=float)[:, None]
    ea = np.exp(np.maximum(-kappa * (n + 2.0), -60.0))     # e^-60: below round-off
    eb = np.exp(np.maximum(kappa * (n - N), -60.0))
    return np.stack([np.cos(n * theta), np.sin(n * theta), ea, eb], axis=1)


class _Product:
    """``op @ x`` = ``apply(x)``: M for :func:`finalise_modes` without a LinearOperator.

    The dense path needs only the product; ``scipy.sparse.linalg`` (which
    ``mass_operator`` imports for the iterative solvers) stays unimported.
    """

    __slots__ = ("apply",)

    def __init__(self, apply) -> None:
        self.apply = apply

    def __matmul__(self, x):
        return self.apply(x)

@dataclass(frozen=True)
class LumpedBeam(BeamParameters, ModelBase):
    """Lumped-parameter model of a cantilever (paper, section 2).

    Parameters
    ----------
    beam : Beam
        Geometry and material; default: the paper's specimen.
    n_elements : int
        Number N of rigid elements (and of nodes/degrees of freedom), >= 1.
    mass_model : {'uniform', 'concentrated'}
        Fig. 1: 'uniform' (A) spreads each element's mass along it, with
        rotary inertia dJ = dm (dL^2 + h^2) / 12; 'concentrated' (B) puts it
        at the element's centre of gravity (dJ = 0).
    stiffness_factor : float or None
        Factor eta of eq. 13. None (default, "auto") uses the closed form
        :func:`stiffness_factor` so that the static tip deflection is exact;
        a number overrides it (1.0 gives K_delta = E I / dL).
    damping : RayleighDamping or ModalDamping
        Passive damping; default: the paper's Rayleigh damping
        (alpha = 0.159 1/s, beta = 4.11e-5 s). Use ``NO_DAMPING`` for the
        undamped beam of section 2.4.

    Notes
    -----
    Implements :class:`beamavc.models.protocol.StructuralModel`: one translation y_n
    per node n = 1..N at n dL from the clamp (no rotational degree of
    freedom).

    Examples
    --------
    >>> model = LumpedBeam(Beam(), n_elements=5)
    >>> model.modes().frequencies_hz.round(1)
    array([ 16.1, 103. , 291.9, 563.9, 839.4])
    """

    beam: Beam = field(default_factory=Beam)
    n_elements: int = 5
    mass_model: str = "uniform"
    stiffness_factor: float | None = None
    damping: RayleighDamping | ModalDamping = PAPER_DAMPING

    def __post_init__(self) -> None:
        if not isinstance(self.beam, Beam):
            raise ValueError(f"beam must be a Beam, got {type(self.beam).__name__}")
        object.__setattr__(self, "n_elements", check_int("n_elements", self.n_elements, 1))
        from .._memory import check_count, estimate_sparse_model

        check_count("n_elements", self.n_elements, estimate_sparse_model(1),
                    "the model", "use fewer elements")
        object.__setattr__(self, "mass_model",
                           check_choice("mass_model", self.mass_model, MASS_MODELS))
        if isinstance(self.stiffness_factor, str) and self.stiffness_factor.lower() == "auto":
            object.__setattr__(self, "stiffness_factor", None)
        if self.stiffness_factor is not None:
            object.__setattr__(self, "stiffness_factor",
                               check_positive("stiffness_factor", self.stiffness_factor))
        check_damping(self.damping)

    # ------------------------------------------------------------------ sizes
    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom (= N)."""
        return self.n_elements

    @property
    def n_nodes(self) -> int:
        """Number of nodes that carry sensors and actuators (= N)."""
        return self.n_elements

    @property
    def tip_dof(self) -> int:
        """0-based index of the free-end displacement y_N."""
        return self.n_elements - 1

    @cached_property
    def dof_map(self) -> DofMap:
        """One translation per node 1..N, at n dL from the clamp."""
        return DofMap.translations(self.node_positions)

    @property
    def node_positions(self) -> np.ndarray:
        """Distance of nodes 1..N from the clamp, n dL [m]."""
        return self.element_length * np.arange(1, self.n_elements + 1)

    # ------------------------------------------------------------- parameters
    @property
    def element_length(self) -> float:
        """dL = L / N [m]."""
        return self.beam.length / self.n_elements

    @property
    def eta(self) -> float:
        """The stiffness factor in use (closed form unless overridden) [-]."""
        if self.stiffness_factor is None:
            return stiffness_factor(self.n_elements)
        return float(self.stiffness_factor)

    @property
    def joint_stiffness(self) -> float:
        """K_delta = eta E I / dL of each torsion spring [N m/rad] (eq. 13)."""
        return self.eta * self.beam.flexural_rigidity / self.element_length

    @property
    def element_mass(self) -> float:
        """dm = rho S dL [kg]."""
        return self.beam.mass_per_length * self.element_length

    @property
    def element_rotary_inertia(self) -> float:
        """dJ_x [kg m^2]: dm (dL^2 + h^2) / 12 ('uniform') or 0 ('concentrated')."""
        if self.mass_model == "concentrated":
            return 0.0
        dL, h = self.element_length, self.beam.thickness
        return self.element_mass * (dL * dL + h * h) / 12.0

    @property
    def mass_coefficients(self) -> tuple[float, float]:
        """(A, B) of eq. 9: off-diagonal and diagonal entries of M [kg]."""
        dm, j = self.element_mass, self.element_rotary_inertia / self.element_length ** 2
        return dm / 4.0 - j, 2.0 * (dm / 4.0 + j)

    @property
    def _stiffness_scale(self) -> float:
        """K_delta / dL^2 = eta E I / dL^3 [N/m]."""
        return self.joint_stiffness / self.element_length ** 2

    # --------------------------------------------------------------- matrices
    @cached_property
    def curvature_matrix(self):
        """D (sparse, N x N): (D y)_n = y_{n+1} - 2 y_n + y_{n-1}, spring rotations x dL."""
        import scipy.sparse as sp

        bands = _curvature_bands(self.n_elements)
        N = self.n_elements
        D = sp.diags([v for v, _ in bands], [k for _, k in bands], shape=(N, N), format="csr")
        return readonly_sparse(D)

    @cached_property
    def stiffness_matrix(self):
        """K = (eta E I / dL^3) D^T D (sparse CSR, pentadiagonal) [N/m]."""
        D = self.curvature_matrix
        K = (self._stiffness_scale * (D.T @ D)).tocsr()
        K.sort_indices()
        return readonly_sparse(K)

    def _mass_bands(self) -> tuple[np.ndarray, np.ndarray]:
        """(off-diagonal, diagonal) of M (eq. 8-11) [kg]."""
        N = self.n_elements
        A, B = self.mass_coefficients
        diag = np.full(N, B)
        diag[-1] = B / 2.0
        return np.full(N - 1, A), diag

    def _dense_mass(self) -> np.ndarray:
        """M as a dense array (the entries of :attr:`mass_matrix`) [kg]."""
        off, diag = self._mass_bands()
        M = np.diag(diag)
        i = np.arange(off.size)
        M[i + 1, i] = M[i, i + 1] = off
        return M

    @cached_property
    def mass_matrix(self):
        """M (sparse CSR, tridiagonal; eq. 8-11) [kg]."""
        import scipy.sparse as sp

        N = self.n_elements
        off, diag = self._mass_bands()
        if N == 1:
            return readonly_sparse(sp.csr_matrix(diag.reshape(1, 1)))
        M = sp.diags([off, diag, off], [-1, 0, 1], shape=(N, N), format="csr")
        return readonly_sparse(M)

    def mass_product(self, x: np.ndarray) -> np.ndarray:
        """M x from the energy's two positive parts, without cancellation [kg m].

        ``M = (dm/4) T^T T + (dJ/dL^2) S^T S`` with (T x)_n = x_n + x_{n-1} and
        (S x)_n = x_n - x_{n-1} (x_0 = 0), the centre and the slope of element n
        (eq. 3, 2). Equal to ``mass_matrix @ x``, but when dL << h the entries
        A and B of eq. 9 are dominated by the rotary inertia and their sum
        B + 2A = dm is a difference of large numbers; the factored form keeps
        the translational mass exact.

        Parameters
        ----------
        x : ndarray, shape (N,) or (N, m)
        """
        x = np.asarray(x, dtype=float)
        prev = np.concatenate([np.zeros((1,) + x.shape[1:]), x[:-1]], axis=0)
        c, s = x + prev, x - prev                           # T x, S x
        nxt = np.concatenate([c[1:], np.zeros((1,) + x.shape[1:])], axis=0)
        out = (0.25 * self.element_mass) * (c + nxt)       # T^T T x
        j = self.element_rotary_inertia / self.element_length ** 2
        if j:
            nxt = np.concatenate([s[1:], np.zeros((1,) + x.shape[1:])], axis=0)
            out = out + j * (s - nxt)                      # S^T S x
        return out

    @cached_property
    def mass_operator(self):
        """M as a ``LinearOperator`` applying :meth:`mass_product` (for the solvers)."""
        from scipy.sparse.linalg import LinearOperator

        N = self.n_dof
        return LinearOperator((N, N), matvec=self.mass_product, matmat=self.mass_product,
                              rmatvec=self.mass_product, dtype=float)

    # ------------------------------------------------------------------ loads
    def flexibility(self, load: np.ndarray) -> np.ndarray:
        """Apply K^-1 exactly: the static displacement under ``load`` [m].

        Uses ``K^-1 = (dL^2/K_delta) S^-1 S^-1 S^-T S^-T`` (cumulative sums),
        which is free of the round-off that factoring the ill-conditioned K
        would bring.

        Parameters
        ----------
        load : ndarray, shape (N,) or (N, m)
            Generalised forces on y_1..y_N [N].
        """
        f = self.check_load(load)
        z = np.cumsum(np.cumsum(f[::-1], axis=0), axis=0)[::-1]   # S^-T S^-T f
        return np.cumsum(np.cumsum(z, axis=0), axis=0) / self._stiffness_scale

    def gravity_load(self, gravity: float = STANDARD_GRAVITY) -> np.ndarray:
        """Generalised forces of the beam's weight, horizontal beam, -y down [N].

        Each element's weight dm g acts at its centre (y_{n-1} + y_n)/2, so by
        virtual work node n < N receives -dm g and node N receives -dm g / 2.
        """
        g = check_positive("gravity", gravity, "m/s^2")
        f = np.full(self.n_dof, -self.element_mass * g)
        f[-1] *= 0.5
        return f

    # ------------------------------------------------------------------ modes
    def modes(self, count: int | None = None, method: str = "auto", *, dofs=None) -> Modes:
        """Natural frequencies and mass-normalised mode shapes (section 2.2, eq. 18).

        Parameters
        ----------
        count : int, optional
            Number of lowest modes; default all N.
        method : {'auto', 'dense', 'sparse', 'banded'}
            'dense' computes all modes from the SVD of D L^-T (M = L L^T)
            (relative accuracy ~ eps N^2), the lower half of the spectrum
            refined by Rayleigh quotients with the exact flexibility (~ eps).
            'sparse' computes
            the lowest ``count`` by Lanczos (ARPACK) in shift-invert mode about
            0 with the exact flexibility operator: O(N) per iteration and the
            lowest modes to ~ eps. 'banded' computes the lowest ``count`` with
            the rows ``dofs`` only in O(N^2) time and O(N) memory per mode
            (:meth:`banded_modes`). 'auto' picks 'sparse' when a few modes of
            a large model (N > 400) are asked for, 'banded' when more are and
            ``dofs`` is given, 'dense' otherwise.
        dofs : sequence of int, optional
            0-based degrees of freedom (node n is dof n - 1) whose mode-shape
            rows are needed; the result may hold more (``Modes.rows(dofs)``).

        Returns
        -------
        Modes
            Sorted ascending; the tip displacement is positive in every mode.
        """
        return ModelBase.modes(self, count, method, dofs=dofs)

    def dense_modes(self) -> Modes:
        """All N modes (solver hook of :func:`beamavc.models.modal.solve_modes`)."""
        # numpy only (no scipy import: ``beamavc modes`` at small N starts in a fraction of
        # the time). M is tridiagonal, so its Cholesky factor L is lower bidiagonal and the
        # two triangular solves are substitutions; multiplied by the reciprocal diagonal, as
        # LAPACK's trsm does, they give its results bit for bit (checked up to N = 1000)
        N = self.n_elements
        L = np.linalg.cholesky(self._dense_mass())
        inv, e = 1.0 / np.diag(L), np.diag(L, -1).copy()
        Bt = _dense_curvature(N).T.copy()                      # (D L^-T)^T = L^-1 D^T
        Bt[0] *= inv[0]
        for i in range(1, N):
            Bt[i] = (Bt[i] - e[i - 1] * Bt[i - 1]) * inv[i]
        _, s, Wt = np.linalg.svd(Bt.T, full_matrices=False)    # LAPACK gesdd
        lam = self._stiffness_scale * s ** 2
        V = Wt.T.copy(order="F")               # v = L^-T w (LAPACK's layout, as trsm returns it)
        V[N - 1] *= inv[N - 1]
        for i in range(N - 2, -1, -1):
            V[i] = (V[i] - e[i] * V[i + 1]) * inv[i]
        # The singular values carry an absolute error ~ eps s_max, i.e. a relative
        # error ~ eps N^2 in the lowest modes. Their Rayleigh quotients with the exact
        # flexibility, 1/lambda = v^T M K^-1 M v / v^T M v, are accurate to ~ eps
        # (the quotient's error is quadratic in the eigenvector's); use them for the
        # lower part of the spectrum, where K^-1 M v does not cancel.
        MV = self.mass_product(V)
        rq = np.einsum("ij,ij->j", V, MV) / np.einsum("ij,ij->j", MV, self.flexibility(MV))
        low = lam < np.sqrt(lam.min() * lam.max())
        lam = np.where(low, rq, lam)
        return finalise_modes(lam, V, _Product(self.mass_product), self.tip_dof)

    def sparse_modes(self, count: int) -> Modes:
        """The lowest ``count`` modes (solver hook of :func:`beamavc.models.modal.solve_modes`)."""
        start = self.flexibility(np.ones(self.n_dof))          # smooth start: static shape
        return shift_invert_modes(self, count, start)

    def banded_modes(self, count: int, dofs: np.ndarray) -> Modes:
        """The lowest ``count`` modes, rows ``dofs`` (and the tip) only: O(N^2), O(N) memory.

        Solver hook of :func:`beamavc.models.modal.solve_modes` (method
        'banded', see :mod:`beamavc.models.banded_eigen`): the eigenvalues of
        the pentadiagonal/tridiagonal pencil (pattern D^T D, M / dm) from
        LAPACK dsbgv; the lowest ones, below sqrt(lambda_1 lambda_max) plus a
        margin, with their shapes from the shift-invert Lanczos of
        :meth:`sparse_modes` (exact flexibility, ~ eps); the rest from the
        closed-form solution of the uniform lattice (:func:`_lattice_rows`),
        whose eigenvalues are refined by the Rayleigh quotient
        ``K_delta/dL^2 |D v|^2 / v^T M v`` with D v and v^T M v formed without
        cancellation.

        Accuracy (mode i above the seam, lambda_max the largest eigenvalue,
        gap_i the distance to the nearest other eigenvalue): the shape has a
        normwise error ~ eps lambda_max / gap_i (the banded eigenvalue's
        error over the gap), the eigenvalue a relative error
        ~ eps sqrt(lambda_max / lambda_i) (as the dense path's). No mode is
        lost or doubled: checked at the seam and after the refinement
        (:func:`~beamavc.models.banded_eigen.spliced_modes`); when a check
        fails the Lanczos range grows (x 4, twice) before the error.
        """
        from .banded_eigen import pencil_eigenvalues, spliced_modes

        N = self.n_elements
        dofs = np.union1d(np.asarray(dofs, dtype=np.intp), [self.tip_dof])
        dm = self.element_mass
        j = self.element_rotary_inertia / self.element_length ** 2
        # K / scale = D^T D (integers), M / dm: upper band storage, O(1) entries
        P = self.stiffness_factors()[1]
        pattern = np.zeros((3, N))
        for k in range(min(3, N)):
            pattern[2 - k, k:] = P.diagonal(k)
        off, diag = self._mass_bands()
        mass = np.zeros((2, N))
        mass[1] = diag / dm
        mass[0, 1:] = off / dm
        lam0 = (self._stiffness_scale / dm) * pencil_eigenvalues(pattern, mass)
        u = self.flexibility(self.mass_product(np.ones(N)))     # static shape: RQ >= lambda_1
        Mu = self.mass_product(u)
        lowest = float(u @ self.mass_product(np.ones(N))) / float(u @ Mu)
        out = spliced_modes(N, count, dofs, lam0, lowest, self.sparse_modes,
                            lambda lam: _lattice_rows(N, self._stiffness_scale, dm, j, lam,
                                                      dofs), mass=self.mass_product)
        if out is None:                                      # a small model: all dense
            return self.dense_modes()
        lam, rows = out
        return Modes(readonly(np.sqrt(np.maximum(lam, 0.0))), readonly(rows), self.tip_dof,
                     dofs)

    # ------------------------------------------------------------------ misc
    MODEL_KIND = "lumped"
    LOAD_ROWS = "one per node"

    def stiffness_factors(self):
        """(K_delta / dL^2, D^T D): K = scale * pattern with an integer pattern (eq. 8)."""
        D = self.curvature_matrix
        return self._stiffness_scale, (D.T @ D).tocsr()

    def describe_parameters(self) -> dict:
        """beam, n_elements, mass_model, stiffness_factor (for :meth:`describe`)."""
        return {
            "beam": self.beam.as_dict(),
            "n_elements": self.n_elements,
            "mass_model": self.mass_model,
            "stiffness_factor": self.eta,
            "stiffness_factor_mode": "auto" if self.stiffness_factor is None else "user",
        }
