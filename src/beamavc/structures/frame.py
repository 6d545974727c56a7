"""Space frames: Euler-Bernoulli beam members in 3-D (12 dofs per member).

Member e from node i to node j (length L): local axis x' along the member, y' the
component of the member's ``orientation`` vector normal to x' (as Nastran's beam
orientation vector), z' = x' x y'. I_y and I_z are about y' and z': with the default
orientation (global z), a member along x has y' = z and z' = -y, so its bending in the
horizontal x-y plane is about y' (E I_y) and in the vertical x-z plane about z'
(E I_z). In local axes, per node (u, v, w, theta_x, theta_y, theta_z):

- axial: E A / L [[1, -1], [-1, 1]], mass rho A L / 6 [[2, 1], [1, 2]];
- torsion: G J / L, rotary mass rho I_p L / 6 [[2, 1], [1, 2]] (I_p = I_y + I_z);
- bending in x'-y' (v, theta_z = v'): the Hermite element of
  :func:`beamavc.models.fe_beam.element_stiffness` /
  :func:`beamavc.models.fe_beam.element_mass` with E I_z;
- bending in x'-z' (w, theta_y = -w'): the same element with E I_y, signs of theta_y
  flipped.

Rotated to global axes by T = diag(R, R, R, R) (R: rows x', y', z'). A member along x
bending in y is exactly :class:`beamavc.models.fe_beam.FEBeam`'s element (no shear deformation,
no rotary inertia of bending).
"""

from __future__ import annotations

import numpy as np

from .._validation import check_positive
from ._assembly import assemble_members, held_dofs, member_layout

__all__ = ["DIRECTIONS_6", "frame_element", "space_frame"]

#: the six dofs of a frame node, in order
DIRECTIONS_6 = ("ux", "uy", "uz", "rx", "ry", "rz")


def _rotation(p1, p2, orientation) -> tuple[np.ndarray, float]:
    from .truss import check_point

    d = check_point("p2", p2) - check_point("p1", p1)
    L = float(np.linalg.norm(d))
    if L == 0.0:
        raise ValueError("a member must join two distinct points, got two nodes at "
                         f"{tuple(np.asarray(p1, dtype=float))}")
    ex = d / L
    ref = check_point("orientation", orientation)
    ey = ref - (ref @ ex) * ex
    if np.linalg.norm(ey) < 1e-9 * max(np.linalg.norm(ref), 1e-300):
        raise ValueError(f"orientation must not be parallel to the member, got {tuple(ref)} "
                         f"for a member along {tuple(ex)}")
    ey /= np.linalg.norm(ey)
    return np.vstack([ex, ey, np.cross(ex, ey)]), L


def frame_element(p1, p2, *, axial_rigidity, torsional_rigidity, bending_rigidity_y,
                  bending_rigidity_z, mass_per_length, polar_inertia_per_length,
                  orientation=(0.0, 0.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass (12 x 12) of a frame member in global axes.

    Parameters
    ----------
    p1, p2 : array_like (3,)
        End points [m].
    axial_rigidity : float
        E A [N].
    torsional_rigidity : float
        G J [N m^2].
    bending_rigidity_y, bending_rigidity_z : float
        E I_y, E I_z [N m^2] (about the local y', z').
    mass_per_length : float
        rho A [kg/m].
    polar_inertia_per_length : float
        rho I_p [kg m].
    orientation : array_like (3,)
        A vector (not along the member) whose normal part is the local y'.
    """
    from .._validation import check_nonnegative
    from ..models.fe_beam import element_mass, element_stiffness

    axial_rigidity = check_positive("axial_rigidity", axial_rigidity, "N")
    torsional_rigidity = check_positive("torsional_rigidity", torsional_rigidity, "N m^2")
    bending_rigidity_y = check_positive("bending_rigidity_y", bending_rigidity_y, "N m^2")
    bending_rigidity_z = check_positive("bending_rigidity_z", bending_rigidity_z, "N m^2")
    mass_per_length = check_nonnegative("mass_per_length", mass_per_length, "kg/m")
    polar_inertia_per_length = check_nonnegative("polar_inertia_per_length",
                                                 polar_inertia_per_length, "kg m")
    R, L = _rotation(p1, p2, orientation)
    K = np.zeros((12, 12))
    M = np.zeros((12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    two = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    for idx, k, m in (([0, 6], axial_rigidity / L * bar, mass_per_length * L * two),
                      ([3, 9], torsional_rigidity / L * bar,
                       polar_inertia_per_length * L * two)):
        K[np.ix_(idx, idx)] += k
        M[np.ix_(idx, idx)] += m
    flip = np.diag([1.0, -1.0, 1.0, -1.0])
    for idx, EI, s in (([1, 5, 7, 11], bending_rigidity_z, np.eye(4)),
                       ([2, 4, 8, 10], bending_rigidity_y, flip)):
        K[np.ix_(idx, idx)] += s @ element_stiffness(EI, L) @ s
        M[np.ix_(idx, idx)] += s @ element_mass(mass_per_length, L) @ s
    T = np.kron(np.eye(4), R)
    return T.T @ K @ T, T.T @ M @ T


def space_frame(node_ids, coordinates_m, members, *, youngs_modulus, shear_modulus,
                density, area, second_moment_y, second_moment_z, torsion_constant,
                orientation=(0.0, 0.0, 1.0), supports=(), damping=None,
                name: str = "frame"):
    """A space frame as a :class:`~beamavc.models.matrix.MatrixModel` with its geometry.

    Parameters
    ----------
    node_ids : sequence of int
    coordinates_m : array_like, shape (n_nodes, 3)
        [m].
    members : sequence of (int, int)
        Node ids each member joins.
    youngs_modulus, shear_modulus, density : float
        E [Pa], G [Pa], rho [kg/m^3] (one for all members).
    area, second_moment_y, second_moment_z, torsion_constant : float
        A [m^2], I_y, I_z [m^4] (about the local y', z'), J [m^4].
    orientation : array_like (3,) or sequence of them
        Each member's reference vector for y' (default the global z; give another
        for a member along z).
    supports : sequence of (int, str)
        (node id, direction) held at zero, direction in 'ux' .. 'rz' or 'all'.
    damping : optional
    name : str

    Returns
    -------
    MatrixModel
        Six dofs (ux, uy, uz, rx, ry, rz) per node, supports removed.

    Examples
    --------
    A cantilever of one member along x:

    >>> m = space_frame([1, 2], [[0, 0, 0], [1, 0, 0]], [(1, 2)], youngs_modulus=2e11,
    ...                 shear_modulus=8e10, density=7850.0, area=1e-4,
    ...                 second_moment_y=1e-9, second_moment_z=2e-9, torsion_constant=3e-9,
    ...                 supports=[(1, "all")])
    >>> m.n_dof, m.dof_map.directions[:3]
    (6, ('ux', 'uy', 'uz'))
    """
    from ..models.matrix import MatrixModel

    ids, c, where, members = member_layout(node_ids, coordinates_m, members, planar=False,
                                           what="member")
    E = check_positive("youngs_modulus", youngs_modulus, "Pa")
    G = check_positive("shear_modulus", shear_modulus, "Pa")
    rho = check_positive("density", density, "kg/m^3")
    Ar = check_positive("area", area, "m^2")
    Iy = check_positive("second_moment_y", second_moment_y, "m^4")
    Iz = check_positive("second_moment_z", second_moment_z, "m^4")
    J = check_positive("torsion_constant", torsion_constant, "m^4")
    ori = np.asarray(orientation, dtype=float)
    oris = np.broadcast_to(ori, (len(members), 3)) if ori.ndim == 1 else ori
    if oris.shape != (len(members), 3):
        raise ValueError(f"orientation must be one 3-vector or one per member, got shape "
                         f"{ori.shape}")
    K, M = assemble_members(where, members, 6, lambda e, i, j: frame_element(
        c[where[i]], c[where[j]], axial_rigidity=E * Ar, torsional_rigidity=G * J,
        bending_rigidity_y=E * Iy, bending_rigidity_z=E * Iz, mass_per_length=rho * Ar,
        polar_inertia_per_length=rho * (Iy + Iz), orientation=oris[e]))
    table = [(i, d) for i in ids for d in DIRECTIONS_6]
    held = held_dofs(supports, DIRECTIONS_6)
    return MatrixModel.from_fe(M, K, damping, node_ids=ids, coordinates_m=c, dofs=table,
                               constrained=held, name=name)
