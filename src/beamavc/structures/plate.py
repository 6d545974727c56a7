"""Kirchhoff plates: the conforming Bogner-Fox-Schmit (BFS) rectangle.

A thin isotropic plate of thickness h, Young's modulus E, Poisson's ratio nu
and density rho, bending rigidity ``D = E h^3 / (12 (1 - nu^2))``, lies in
the x-y plane; its deflection w (along z) is interpolated on each a x b
rectangle by the tensor product of the beam's Hermite cubics, with four
dofs per node: w, w_x, w_y, w_xy (C^1 across elements, so the element is
conforming and its frequencies converge from above, the error falling as
h^4). The strain energy ``D/2 int w_xx^2 + w_yy^2 + 2 nu w_xx w_yy + 2 (1 -
nu) w_xy^2 dA`` and the kinetic energy ``rho h/2 int w'^2 dA`` (rotary
inertia neglected) are integrated exactly (5-point Gauss per direction).

Dofs and directions
-------------------
At every node: 'uz' = w [m], 'rx' = w_y [rad], 'ry' = -w_x [rad] (right-hand
rotations) and the twist w_xy [1/m] (a generalised coordinate). Nodes are
numbered 1.. along x first, then y: node ``1 + i + j (nx + 1)`` is at
``(i a, j b, 0)``.

Edges
-----
``edges`` is four letters for the edges x = 0, y = 0, x = Lx, y = Ly in this
order (Leissa's notation): 'S' simply supported (w and its tangential slope
removed), 'C' clamped (w, w_x, w_y, w_xy removed), 'F' free.

Points
------
A transducer placed by ``point`` acts at that point through the element's
shape functions (:class:`PlateInterpolation`: the consistent load of a
point force, the row of a point sensor), not at the nearest node.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_int, check_positive
from ._assembly import assemble

__all__ = ["EDGE_KINDS", "PlateInterpolation", "bfs_element", "hermite_1d",
           "rectangular_plate"]

EDGE_KINDS = ("S", "C", "F")
#: BFS dof types at a node: (order of d/dx, order of d/dy)
_TYPES = ((0, 0), (1, 0), (0, 1), (1, 1))


def hermite_1d(length: float, part: tuple[float, float] = (0.0, 1.0)
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """1-D Hermite-cubic matrices on [0, L]: (int N N, int N' N', int N'' N'', int N'' N).

    Local order (w_0, w_0', w_1, w_1'); exact (5-point Gauss-Legendre). ``part``
    = (xi_a, xi_b) in [0, 1]: the integrals over [xi_a L, xi_b L] only (a patch
    covering part of the element).
    """
    L = float(length)
    g, wt = np.polynomial.legendre.leggauss(5)
    lo, hi = float(part[0]), float(part[1])
    xi = lo + (hi - lo) * 0.5 * (g + 1.0)
    wt = 0.5 * wt * L * (hi - lo)
    N = np.array([1 - 3 * xi ** 2 + 2 * xi ** 3, L * (xi - 2 * xi ** 2 + xi ** 3),
                  3 * xi ** 2 - 2 * xi ** 3, L * (-xi ** 2 + xi ** 3)])
    N1 = np.array([-6 * xi + 6 * xi ** 2, L * (1 - 4 * xi + 3 * xi ** 2),
                   6 * xi - 6 * xi ** 2, L * (-2 * xi + 3 * xi ** 2)]) / L
    N2 = np.array([-6 + 12 * xi, L * (-4 + 6 * xi), 6 - 12 * xi, L * (-2 + 6 * xi)]) / L ** 2
    return (N * wt) @ N.T, (N1 * wt) @ N1.T, (N2 * wt) @ N2.T, (N2 * wt) @ N.T


def bfs_element(a: float, b: float, rigidity: float, poisson: float,
                mass_per_area: float, part=((0.0, 1.0), (0.0, 1.0))
                ) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and mass (16 x 16) of the BFS rectangle a x b [m].

    Local dofs in tensor order ``4 i + j`` (i: the x-Hermite function of
    (w_0, w_0', w_1, w_1'), j: the y one), i.e. dof type
    (i % 2, j % 2) of corner (i // 2, j // 2); types (0, 0) w, (1, 0) w_x,
    (0, 1) w_y, (1, 1) w_xy.

    Parameters
    ----------
    a, b : float
        Side lengths along x, y [m].
    rigidity : float
        D [N m].
    poisson : float
        nu [-].
    mass_per_area : float
        rho h [kg/m^2].
    part : ((float, float), (float, float))
        The sub-rectangle integrated over, in the element's coordinates
        (xi, eta) in [0, 1]; default the whole element.
    """
    a = _side("a", a)
    b = _side("b", b)
    from .._validation import check_array

    part = check_array("part", part, "((xi0, xi1), (eta0, eta1)) in [0, 1]", ndim=(2,))
    if part.shape != (2, 2) or np.any(part < -1e-9) or np.any(part > 1 + 1e-9) or \
            np.any(part[:, 1] < part[:, 0]):
        raise ValueError(f"part must be ((xi0, xi1), (eta0, eta1)) with 0 <= lo <= hi <= 1, "
                         f"got {part.tolist()}")
    rigidity = check_positive("rigidity", rigidity, "N m")
    poisson = _poisson(poisson)
    mass_per_area = check_positive("mass_per_area", mass_per_area, "kg/m^2")
    M0x, K1x, K2x, Cx = hermite_1d(a, part[0])
    M0y, K1y, K2y, Cy = hermite_1d(b, part[1])
    X = np.kron(Cx, Cy.T)                    # int phi_xx psi_yy
    with np.errstate(over="ignore", invalid="ignore"):
        K = rigidity * (np.kron(K2x, M0y) + np.kron(M0x, K2y) + poisson * (X + X.T)
                        + 2.0 * (1.0 - poisson) * np.kron(K1x, K1y))
        M = mass_per_area * np.kron(M0x, M0y)
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(M))):
        raise ValueError(f"the element matrices of an {a:g} m x {b:g} m element (rigidity "
                         f"{rigidity:g} N m, mass_per_area {mass_per_area:g} kg/m^2) overflow: "
                         "the values are beyond floating point")
    return 0.5 * (K + K.T), M


#: the longest side of a plate or an element [m] (beyond it the Hermite matrices, with
#: L^3 terms, leave floating point)
MAX_SIDE = 1e6


def _side(name: str, value) -> float:
    x = check_positive(name, value, "m")
    if not 1e-9 <= x <= MAX_SIDE:
        raise ValueError(f"{name} must be a length in 1e-09..{MAX_SIDE:g} m, got {value!r}")
    return x


def _poisson(value) -> float:
    from .._validation import check_finite

    nu = check_finite("poisson", value)
    if not -1.0 < nu < 0.5:
        raise ValueError(f"poisson must be in (-1, 0.5), got {value!r}")
    return nu


def _hermite_values(xi: float, length: float, derivative: int) -> np.ndarray:
    """The four 1-D Hermite cubics (w_0, w_0', w_1, w_1') or their first derivative at xi."""
    L = length
    if derivative == 0:
        return np.array([1 - 3 * xi ** 2 + 2 * xi ** 3, L * (xi - 2 * xi ** 2 + xi ** 3),
                         3 * xi ** 2 - 2 * xi ** 3, L * (-xi ** 2 + xi ** 3)])
    return np.array([-6 * xi + 6 * xi ** 2, L * (1 - 4 * xi + 3 * xi ** 2),
                     6 * xi - 6 * xi ** 2, L * (-2 * xi + 3 * xi ** 2)]) / L


@dataclass(frozen=True, eq=False)
class PlateInterpolation:
    """w, rx = w_y and ry = -w_x anywhere on a BFS plate, from its shape functions.

    Called as ``interp(point, direction)`` (direction 'uz', 'rx', 'ry' or None =
    'uz'): the row (n_dof,) of the model's free dofs, or None outside the
    plate or for another direction. A picklable object (models travel to
    worker processes).
    """

    lx: float
    ly: float
    nx: int
    ny: int
    free: np.ndarray            # full dof index -> free dof index, -1 where removed
    n_dof: int
    thickness: float = float("nan")     # the plate's h [m] (a patch's lever arm)

    def _element_row(self, ex: int, ey: int, coef: np.ndarray) -> np.ndarray:
        """Row (n_dof,) of element (ex, ey)'s 16 tensor coefficients coef[i, j]."""
        row = np.zeros(self.n_dof)
        for i in range(4):
            for j in range(4):
                t = _TYPES.index((i % 2, j % 2))
                k = self.free[4 * ((ey + j // 2) * (self.nx + 1) + ex + i // 2) + t]
                if k >= 0:
                    # the model's dof of type w_x is ry = -w_x
                    row[k] += coef[i, j] * (-1.0 if t == 1 else 1.0)
        return row

    def patch_load(self, x, y) -> np.ndarray:
        """int over [x0, x1] x [y0, y1] of (phi_xx + phi_yy) dA per free dof (n_dof,).

        Exact: ``int N_i'' dx = N_i'(x1) - N_i'(x0)`` and the cubic ``int N_j dy`` by
        3-point Gauss on each element's part of the rectangle.

        Raises
        ------
        ValueError
            Naming the patch's x or y when the rectangle leaves the plate.
        """
        for name, (a, b), L in (("x", x, self.lx), ("y", y, self.ly)):
            if a < -1e-12 * L or b > L * (1 + 1e-12):
                raise ValueError(f"{name} of the patch must lie on the plate, 0..{L:g} m, "
                                 f"got {a:g}..{b:g} m")
        ha, hb = self.lx / self.nx, self.ly / self.ny
        g, wg = np.polynomial.legendre.leggauss(3)
        row = np.zeros(self.n_dof)

        def pieces(lo, hi, h, n):
            for e in range(n):
                a, b = max(lo, e * h), min(hi, (e + 1) * h)
                if b > a:
                    yield e, (a - e * h) / h, (b - e * h) / h

        for ex, xa, xb in pieces(x[0], x[1], ha, self.nx):
            dNx = _hermite_values(xb, ha, 1) - _hermite_values(xa, ha, 1)
            xs = xa + (xb - xa) * 0.5 * (g + 1)
            iNx = (sum(w * _hermite_values(q, ha, 0) for q, w in zip(xs, wg))
                   * 0.5 * (xb - xa) * ha)
            for ey, ya, yb in pieces(y[0], y[1], hb, self.ny):
                dNy = _hermite_values(yb, hb, 1) - _hermite_values(ya, hb, 1)
                ys = ya + (yb - ya) * 0.5 * (g + 1)
                iNy = (sum(w * _hermite_values(q, hb, 0) for q, w in zip(ys, wg))
                       * 0.5 * (yb - ya) * hb)
                row += self._element_row(ex, ey, np.outer(dNx, iNy) + np.outer(iNx, dNy))
        return row

    def __call__(self, point, direction=None):
        p = np.zeros(3)
        q = np.atleast_1d(np.asarray(point, dtype=float))
        p[:q.size] = q
        direction = "uz" if direction is None else direction
        if direction not in ("uz", "rx", "ry"):
            return None
        tol = 1e-12 * max(self.lx, self.ly)
        if not (-tol <= p[0] <= self.lx + tol and -tol <= p[1] <= self.ly + tol):
            return None
        a, b = self.lx / self.nx, self.ly / self.ny
        ex = min(int(np.clip(p[0], 0, self.lx) // a), self.nx - 1)
        ey = min(int(np.clip(p[1], 0, self.ly) // b), self.ny - 1)
        xi = min(max(p[0] / a - ex, 0.0), 1.0)
        eta = min(max(p[1] / b - ey, 0.0), 1.0)
        dx, dy, scale = {"uz": (0, 0, 1.0), "rx": (0, 1, 1.0), "ry": (1, 0, -1.0)}[direction]
        fx, fy = _hermite_values(xi, a, dx), _hermite_values(eta, b, dy)
        return scale * self._element_row(ex, ey, np.outer(fx, fy))


def _patch_layers(patches, Lx, Ly, h, nx, ny, local, sign):
    """Sparse K, M (4 n_nodes) of the patches' layers (see :func:`rectangular_plate`)."""
    a, b = Lx / nx, Ly / ny
    blocks_k, blocks_m, where = [], [], []

    def pieces(lo, hi, size, n):
        for e in range(n):
            p, q = max(lo, e * size), min(hi, (e + 1) * size)
            if q > p:
                yield e, ((p - e * size) / size, (q - e * size) / size)

    for i, pt in enumerate(patches):
        for name, (lo, hi), L in (("x", pt.x, Lx), ("y", pt.y, Ly)):
            if lo < -1e-12 * L or hi > L * (1 + 1e-12):
                raise ValueError(f"patches[{i}].{name} must lie on the plate, 0..{L:g} m, "
                                 f"got {lo:g}..{hi:g} m")
        Ep, nup, hp = pt.youngs_modulus, pt.poisson, pt.thickness
        Dp = Ep / (1.0 - nup ** 2) * ((0.5 * h + hp) ** 3 - (0.5 * h) ** 3) / 3.0
        for ex, px in pieces(pt.x[0], pt.x[1], a, nx):
            for ey, py in pieces(pt.y[0], pt.y[1], b, ny):
                Kp, Mp = bfs_element(a, b, Dp, nup, pt.density * hp, (px, py))
                blocks_k.append(sign[:, None] * Kp * sign)
                blocks_m.append(sign[:, None] * Mp * sign)
                where.append([4 * ((ey + q) * (nx + 1) + ex + p) + t for p, q, t in local])
    n = 4 * (nx + 1) * (ny + 1)
    if not where:
        raise ValueError("patches must cover part of the plate, got patches of zero area "
                         "on it")
    idx = np.array(where)
    return assemble(n, idx, np.array(blocks_k)), assemble(n, idx, np.array(blocks_m))


def rectangular_plate(length_x: float, length_y: float, thickness: float, *,
                      youngs_modulus: float, poisson: float, density: float,
                      nx: int, ny: int, edges: str = "SSSS", damping=None,
                      patches=(), name: str = "plate"):
    """A rectangular Kirchhoff plate meshed by nx x ny BFS rectangles.

    Parameters
    ----------
    length_x, length_y, thickness : float
        Lx, Ly, h [m].
    youngs_modulus : float
        E [Pa].
    poisson : float
        nu [-], in (-1, 0.5).
    density : float
        rho [kg/m^3].
    nx, ny : int
        Elements along x, y (>= 1).
    edges : str
        Four of 'S', 'C', 'F' for the edges x = 0, y = 0, x = Lx, y = Ly.
    damping : optional
        As :class:`~beamavc.models.matrix.MatrixModel`.
    patches : sequence of PlatePatch
        Piezoelectric patches whose stiffness and mass the plate carries: each
        adds, over its rectangle, the bending stiffness of its layer about the
        plate's mid-plane, ``D_p = E_p / (1 - nu_p^2) ((h/2 + h_p)^3 - (h/2)^3)
        / 3`` (with its own nu_p), and the mass ``rho_p h_p`` per area
        (integrated exactly on each element's part). Exact for a pair on both
        faces; for one face it neglects the shift of the neutral plane (an
        upper bound of the stiffness).
    name : str

    Returns
    -------
    MatrixModel
        Sparse M [kg], K [N/m] on the free dofs, with the geometric dof map
        (node ids, coordinates, directions; see the module notes).

    Examples
    --------
    >>> p = rectangular_plate(1.0, 1.0, 0.01, youngs_modulus=70e9, poisson=0.3,
    ...                       density=2700.0, nx=2, ny=2)
    >>> p.n_nodes, p.n_dof
    (9, 16)
    """
    from .._memory import check_count
    from ..models.matrix import MatrixModel

    Lx = _side("length_x", length_x)
    Ly = _side("length_y", length_y)
    h = _side("thickness", thickness)
    E = check_positive("youngs_modulus", youngs_modulus, "Pa")
    rho = check_positive("density", density, "kg/m^3")
    nu = _poisson(poisson)
    nx = check_int("nx", nx, 1)
    ny = check_int("ny", ny, 1)
    # 4 dofs per node, 16 x 16 entries per element (assembly triplets) before anything
    check_count("nx", nx, 16.0 * 16 * 24 * ny, "the plate mesh", "use fewer elements (nx, ny)")
    check_count("ny", ny, 16.0 * 16 * 24 * nx, "the plate mesh", "use fewer elements (nx, ny)")
    if not (isinstance(edges, str) and len(edges) == 4 and set(edges.upper()) <= set(EDGE_KINDS)):
        raise ValueError(f"edges must be four of 'S', 'C', 'F' (edges x=0, y=0, x=Lx, y=Ly), "
                         f"got {edges!r}")
    edges = edges.upper()
    D = E * h * h * h / (12.0 * (1.0 - nu * nu))
    a, b = Lx / nx, Ly / ny
    Ke, Me = bfs_element(a, b, D, nu, rho * h)
    # local tensor index 4 i + j -> (corner dx, corner dy, type)
    local = [(i // 2, j // 2, _TYPES.index((i % 2, j % 2))) for i in range(4) for j in range(4)]
    # ry = -w_x: flip the sign of the w_x dofs
    sign = np.array([-1.0 if t == 1 else 1.0 for _, _, t in local])
    Ke, Me = sign[:, None] * Ke * sign, sign[:, None] * Me * sign
    ex, ey = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    ex, ey = ex.ravel(), ey.ravel()
    dofs = np.array([4 * ((ey + q) * (nx + 1) + ex + p) + t for p, q, t in local]).T
    n_nodes = (nx + 1) * (ny + 1)
    K = assemble(4 * n_nodes, dofs, Ke)
    M = assemble(4 * n_nodes, dofs, Me)
    # duck-typed (transducers sit above structures): a PlatePatch has its x and y spans
    if isinstance(patches, (str, bytes)) or not isinstance(patches, (list, tuple)) or \
            not all(hasattr(pt, "x") and hasattr(pt, "y") for pt in patches):
        raise ValueError(f"patches must be a sequence of PlatePatch, got {patches!r}"[:200])
    if patches:
        Kp, Mp = _patch_layers(patches, Lx, Ly, h, nx, ny, local, sign)
        K, M = (K + Kp).tocsr(), (M + Mp).tocsr()
    ii, jj = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="xy")
    ii, jj = ii.ravel(), jj.ravel()
    xyz = np.column_stack([ii * a, jj * b, np.zeros(n_nodes)])
    ids = np.arange(1, n_nodes + 1)
    table = [(int(k), d) for k in ids for d in ("uz", "ry", "rx", None)]
    # supports: per edge the dof types held at zero (0 w, 1 w_x, 2 w_y, 3 w_xy)
    held = {("x", "S"): (0, 2), ("y", "S"): (0, 1), ("x", "C"): (0, 1, 2, 3),
            ("y", "C"): (0, 1, 2, 3)}
    on_edge = (ii == 0, jj == 0, ii == nx, jj == ny)
    drop = set()
    for e, (kind, where) in enumerate(zip(edges, on_edge)):
        for t in held.get(("x" if e in (0, 2) else "y", kind), ()):
            drop.update(4 * np.flatnonzero(where) + t)
    free = np.full(4 * n_nodes, -1, dtype=np.int64)
    kept = np.array([i for i in range(4 * n_nodes) if i not in drop], dtype=np.int64)
    free[kept] = np.arange(kept.size)
    interp = PlateInterpolation(Lx, Ly, nx, ny, free, int(kept.size), h)
    return MatrixModel.from_fe(M, K, damping, node_ids=ids, coordinates_m=xyz, dofs=table,
                               constrained=sorted(int(i) for i in drop), name=name,
                               interpolation=interp)
