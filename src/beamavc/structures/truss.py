"""Space trusses: pin-jointed bars carrying axial force only.

Bar e from node i to node j (length L, unit vector n, area A, modulus E,
density rho) adds ``E A / L [[n n^T, -n n^T], [-n n^T, n n^T]]`` to K on the
(ux, uy, uz) of its two nodes and, to M, the consistent mass ``rho A L / 6
[[2 I, I], [I, 2 I]]`` (or the lumped ``rho A L / 2 I`` per node).
"""

from __future__ import annotations

import numpy as np

from .._validation import check_array, check_choice, check_nonnegative, check_positive
from ._assembly import assemble_members, held_dofs, member_layout

__all__ = ["TRUSS_MASS_MODELS", "bar_element", "space_truss"]

TRUSS_MASS_MODELS = ("consistent", "lumped")
_AXES = ("ux", "uy", "uz")


def bar_element(p1, p2, axial_rigidity: float, mass_per_length: float,
                mass_model: str = "consistent") -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and mass (6 x 6) of a bar from ``p1`` to ``p2`` [m] in global axes.

    Local order (ux_1, uy_1, uz_1, ux_2, uy_2, uz_2); ``axial_rigidity`` E A
    [N], ``mass_per_length`` rho A [kg/m].
    """
    d = check_point("p2", p2) - check_point("p1", p1)
    axial_rigidity = check_positive("axial_rigidity", axial_rigidity, "N")
    mass_per_length = check_nonnegative("mass_per_length", mass_per_length, "kg/m")
    mass_model = check_choice("mass_model", mass_model, TRUSS_MASS_MODELS)
    L = float(np.linalg.norm(d))
    if L == 0.0:
        raise ValueError("a bar must join two distinct points, got two nodes at "
                         f"{tuple(np.asarray(p1, dtype=float))}")
    n = d / L
    nn = np.outer(n, n)
    K = axial_rigidity / L * np.block([[nn, -nn], [-nn, nn]])
    m = mass_per_length * L
    I3 = np.eye(3)
    M = (m / 6.0 * np.block([[2 * I3, I3], [I3, 2 * I3]]) if mass_model == "consistent"
         else m / 2.0 * np.eye(6))
    return K, M


def check_point(name: str, p) -> np.ndarray:
    x = check_array(name, p, "a point (x, y, z) of three finite coordinates [m]", ndim=(1,))
    if x.shape != (3,):
        raise ValueError(f"{name} must be a point (x, y, z) of three finite coordinates [m], "
                         f"got {x.size}")
    return x


def space_truss(node_ids, coordinates_m, members, *, area, youngs_modulus, density,
                supports=(), mass_model: str = "consistent", damping=None,
                name: str = "truss"):
    """A space truss as a :class:`~beamavc.models.matrix.MatrixModel` with its geometry.

    Parameters
    ----------
    node_ids : sequence of int
        Node labels.
    coordinates_m : array_like, shape (n_nodes, 3) (or (n_nodes, 2): z = 0)
        Node coordinates [m].
    members : sequence of (int, int)
        The node ids each bar joins.
    area : float or sequence of float
        Cross-section A per bar (or one for all) [m^2].
    youngs_modulus : float or sequence of float
        E [Pa].
    density : float or sequence of float
        rho [kg/m^3].
    supports : sequence of (int, str)
        (node id, direction) pairs held at zero, direction in 'ux', 'uy',
        'uz'; (node id, 'all') holds all three.
    mass_model : {'consistent', 'lumped'}
    damping : optional
        As :class:`~beamavc.models.matrix.MatrixModel`.
    name : str

    Returns
    -------
    MatrixModel
        Sparse M [kg], K [N/m] on (ux, uy, uz) of every node, supports removed.

    Examples
    --------
    >>> t = space_truss([1, 2], [[0, 0, 0], [1, 0, 0]], [(1, 2)], area=1e-4,
    ...                 youngs_modulus=2e11, density=7850.0,
    ...                 supports=[(1, "all"), (2, "uy"), (2, "uz")])
    >>> float(t.stiffness_matrix.toarray()[0, 0])      # E A / L [N/m]
    20000000.0
    """
    from ..models.matrix import MatrixModel

    mass_model = check_choice("mass_model", mass_model, TRUSS_MASS_MODELS)
    ids, xyz, where, members = member_layout(node_ids, coordinates_m, members, planar=True,
                                             what="bar")

    def per_bar(label, v, unit):
        arr = check_array(label, v, f"one value [{unit}] or one per bar", finite=False)
        if arr.ndim > 1 or arr.size not in (1, len(members)):
            raise ValueError(f"{label} must be one value [{unit}] or one per bar "
                             f"({len(members)}), got shape {arr.shape}")
        arr = np.broadcast_to(arr, (len(members),))
        for x in arr:
            check_positive(label, float(x), unit)
        return arr

    A = per_bar("area", area, "m^2")
    E = per_bar("youngs_modulus", youngs_modulus, "Pa")
    rho = per_bar("density", density, "kg/m^3")
    K, M = assemble_members(where, members, 3, lambda e, i, j: bar_element(
        xyz[where[i]], xyz[where[j]], E[e] * A[e], rho[e] * A[e], mass_model))
    table = [(i, d) for i in ids for d in _AXES]
    held = held_dofs(supports, _AXES)
    return MatrixModel.from_fe(M, K, damping, node_ids=ids, coordinates_m=xyz, dofs=table,
                               constrained=held, name=name)
