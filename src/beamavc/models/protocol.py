"""The structural-model protocol: what every consumer may ask of a model.

A structural model is the linear mechanical system

    M u'' + C u' + K u = f                                          (eq. 16)

on ``n_dof`` generalised coordinates u, with symmetric mass M (positive
definite), stiffness K (positive semidefinite: rigid-body modes allowed) and
damping C. Transducers act at *nodes*, numbered 1..n_nodes (for a beam: 1 next
to the clamp, N at the free end); :class:`DofMap` says which degree of freedom
is a translation or a rotation of which node, and where the node lies.

Frequency responses, state-space plants, closed loops and simulations use only
the members of :class:`StructuralModel` (never a model's own attributes), so
:class:`~beamavc.models.lumped.LumpedBeam`, :class:`~beamavc.models.fe_beam.FEBeam`,
:class:`~beamavc.models.matrix.MatrixModel` and any user object implementing
the protocol go through the same code. :class:`ModelBase` holds the
implementation the three share.

A force (moment) on a node enters through ``input_vector(node, kind)`` (the
generalised load of a unit force or moment), a sensor through
``output_vector(node, kind)`` (the row that picks the displacement or the
rotation); both are plain vectors, so a combination such as the difference of
two rotations (a strain sensor) is ``out(b, 'rotation') - out(a, 'rotation')``.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np

from .._arrays import is_sparse, readonly, readonly_sparse
from .._validation import check_choice, check_choices, check_node
from .damping import ModalDamping, RayleighDamping
from .modal import Modes, solve_modes

__all__ = [
    "DIRECTIONS",
    "DOF_KINDS",
    "STANDARD_GRAVITY",
    "TRANSDUCER_KINDS",
    "DofMap",
    "ExactStiffness",
    "ModelBase",
    "PhysicalParameters",
    "SECTION_PARAMETERS",
    "SingularStiffnessError",
    "StructuralModel",
    "BeamParameters",
    "check_damping",
    "check_model",
    "check_physical_parameters",
    "rayleigh_coefficients",
]

#: kinds of degree of freedom held by a :class:`DofMap`
DOF_KINDS = ("translation", "rotation", "generalised")
#: what a transducer acts on (``input_vector`` / ``output_vector``; a direction too)
TRANSDUCER_KINDS = ("translation", "rotation")
#: the axes of a degree of freedom: translations along, rotations about x, y, z
DIRECTIONS = ("ux", "uy", "uz", "rx", "ry", "rz")
#: standard acceleration of gravity g_n [m/s^2]
STANDARD_GRAVITY = 9.80665
#: the section and material parameters of :class:`PhysicalParameters`
SECTION_PARAMETERS = ("youngs_modulus", "density", "thickness", "width", "length")


class SingularStiffnessError(ValueError):
    """K is singular (rigid-body modes): a static solution K^-1 F does not exist."""


# ------------------------------------------------------------------ dof map
def _direction_kind(direction: str) -> str:
    return "translation" if direction[0] == "u" else "rotation"


@dataclass(frozen=True, eq=False)
class DofMap:
    """Which degree of freedom is what, at which node, where, along which axis.

    Attributes
    ----------
    kinds : tuple of str
        Per degree of freedom: 'translation', 'rotation' or 'generalised'
        (a coordinate without a geometric meaning; on a map without
        directions it counts as the node's translation for transducers).
    nodes : ndarray of int, shape (n_dof,)
        Per degree of freedom: the 1-based node it belongs to.
    node_positions_m : ndarray, shape (n_nodes,)
        Position of nodes 1..n_nodes along the structure [m]; nan if unknown.
    directions : tuple of str or None, optional
        Per degree of freedom: its axis, one of :data:`DIRECTIONS` ('ux',
        'uy', 'uz' translations, 'rx', 'ry', 'rz' rotations; must agree with
        ``kinds``), or None (unknown; always None for 'generalised'). Default
        all None. A beam's deflection is 'uy', its rotation 'rz' (the beam
        along x, gravity along -y).
    coordinates_m : array_like, shape (n_nodes, 3), optional
        (x, y, z) of each node [m] ((n_nodes, 2) means z = 0). Default
        (``node_positions_m``, 0, 0).
    node_ids : array_like of int, shape (n_nodes,), optional
        The user's (or the FE code's) label of each node, e.g. a Nastran GRID
        id; default 1..n_nodes. ``node_index(node_id)`` maps back.

    Examples
    --------
    >>> m = DofMap(("translation", "rotation"), [1, 1], [0.5])
    >>> m.translation_dof(1), m.rotation_dof(1)
    (0, 1)
    >>> g = DofMap.from_nodes([10, 20], [[0, 0, 0], [1, 0, 0]],
    ...                       [(10, "uz"), (20, "uz"), (20, "ry")])
    >>> g.direction_dof(g.node_index(20), "ry"), g.nearest_node([0.9, 0.1, 0.0])
    (2, 2)
    """

    kinds: tuple[str, ...]
    nodes: np.ndarray
    node_positions_m: np.ndarray
    directions: tuple | None = None
    coordinates_m: object = None
    node_ids: object = None

    def __post_init__(self) -> None:
        kinds = check_choices("kinds", self.kinds, DOF_KINDS)
        nodes = np.asarray(self.nodes)
        pos = np.atleast_1d(np.asarray(self.node_positions_m, dtype=float))
        if nodes.shape != (len(kinds),) or (nodes.size and not np.issubdtype(nodes.dtype,
                                                                           np.integer)):
            raise ValueError(f"nodes must hold one integer node number per degree of "
                             f"freedom ({len(kinds)}), got shape {nodes.shape}")
        if nodes.size and (nodes.min() < 1 or nodes.max() > pos.size):
            raise ValueError(f"nodes must lie in 1..{pos.size} (one position per node), got "
                             f"{int(nodes.min())}..{int(nodes.max())}")
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(self, "nodes", readonly(nodes, dtype=np.int64))
        object.__setattr__(self, "node_positions_m", readonly(pos))
        n_nodes = pos.size
        dirs = (None,) * len(kinds) if self.directions is None else tuple(self.directions)
        if len(dirs) != len(kinds):
            raise ValueError(f"directions must hold one direction (or None) per degree of "
                             f"freedom ({len(kinds)}), got {len(dirs)}")
        present = set(dirs) - {None}
        if not present <= set(DIRECTIONS):
            for i, d in enumerate(dirs):
                if d is not None:
                    check_choice(f"directions[{i}]", d, DIRECTIONS)
        if present:
            # per DOF by table look-up (100,000 DOFs: one C-level pass each, not a Python
            # expression per DOF)
            lut = {None: -1, **{d: i for i, d in enumerate(DIRECTIONS)}}
            code = np.fromiter(map(lut.__getitem__, dirs), dtype=np.int64, count=len(dirs))
            kind = {"translation": 0, "rotation": 1}
            want = np.fromiter((kind.get(k, 2) for k in kinds), dtype=np.int64,
                               count=len(kinds))
            bad = np.flatnonzero((code >= 0) & (want != code // 3))
            if bad.size:
                i = int(bad[0])
                raise ValueError(f"directions[{i}] must be a {kinds[i]} (kinds[{i}] = "
                                 f"{kinds[i]!r}), got {dirs[i]!r}")
            keyed = nodes[code >= 0].astype(np.int64) * 8 + code[code >= 0]
            keyed = np.sort(keyed)                 # a repeat: equal neighbours once sorted
            rep = np.flatnonzero(keyed[1:] == keyed[:-1])
            if rep.size:
                key = int(keyed[rep[0]])           # the smallest repeated (node, direction)
                raise ValueError(f"directions: node {key // 8} has two degrees of freedom "
                                 f"along {DIRECTIONS[key % 8]!r}")
        object.__setattr__(self, "directions", dirs)
        if self.coordinates_m is None:
            xyz = np.zeros((n_nodes, 3))
            xyz[:, 0] = pos
            xyz[~np.isfinite(pos)] = np.nan
        else:
            c = np.asarray(self.coordinates_m, dtype=float)
            if c.ndim != 2 or c.shape[0] != n_nodes or not 1 <= c.shape[1] <= 3:
                raise ValueError(f"coordinates_m must have shape ({n_nodes}, 3) (x, y, z per "
                                 f"node), got {c.shape}")
            xyz = np.zeros((n_nodes, 3))
            xyz[:, :c.shape[1]] = c
        object.__setattr__(self, "coordinates_m", readonly(xyz))
        ids = np.arange(1, n_nodes + 1) if self.node_ids is None else np.asarray(self.node_ids)
        if ids.shape != (n_nodes,) or (ids.size and not np.issubdtype(ids.dtype, np.integer)):
            raise ValueError(f"node_ids must hold one integer id per node ({n_nodes}), got "
                             f"shape {ids.shape}")
        if self.node_ids is not None and ids.size > 1:   # the default 1..n is unique
            srt = np.sort(ids)
            if np.any(srt[1:] == srt[:-1]):
                raise ValueError("node_ids must be unique, got a repeated id")
        object.__setattr__(self, "node_ids", readonly(ids, dtype=np.int64))

    @classmethod
    def from_nodes(cls, node_ids, coordinates_m, dofs) -> DofMap:
        """A geometric map from the node table and the (node id, direction) of each dof.

        Parameters
        ----------
        node_ids : sequence of int, shape (n_nodes,)
            The nodes' labels (any unique integers).
        coordinates_m : array_like, shape (n_nodes, 3) or (n_nodes, 2)
            (x, y, z) of each node [m].
        dofs : sequence of (int, str or None)
            Per degree of freedom, in the order of the matrices: its node id
            and its direction (one of :data:`DIRECTIONS`), or None for a
            generalised coordinate of the node (e.g. a plate's twist w_xy).
        """
        ids = np.asarray(node_ids)
        index = {int(n): i + 1 for i, n in enumerate(ids.tolist())}
        nodes, dirs = [], []
        for i, entry in enumerate(dofs):
            try:
                nid, d = entry
            except (TypeError, ValueError):
                raise ValueError(f"dofs[{i}] must be a (node id, direction) pair, got "
                                 f"{entry!r}") from None
            if int(nid) not in index:
                raise ValueError(f"dofs[{i}] names node {nid}, which is not in node_ids")
            nodes.append(index[int(nid)])
            dirs.append(None if d is None else check_choice(f"dofs[{i}] direction", d,
                                                            DIRECTIONS))
        return cls(tuple("generalised" if d is None else _direction_kind(d) for d in dirs),
                   np.asarray(nodes, dtype=np.int64),
                   np.full(ids.size, np.nan), tuple(dirs), coordinates_m, ids)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return len(self.kinds)

    @property
    def n_nodes(self) -> int:
        """Number of nodes (1..n_nodes)."""
        return int(self.node_positions_m.size)

    @property
    def extent_m(self) -> float:
        """Largest finite node position [m] (the beam length); nan if none is known."""
        p = self.node_positions_m[np.isfinite(self.node_positions_m)]
        return float(p.max()) if p.size else float("nan")

    @property
    def has_geometry(self) -> bool:
        """True when every node has finite coordinates and every dof a direction."""
        return bool(np.all(np.isfinite(self.coordinates_m))
                    and all(d is not None for d in self.directions))

    def _find(self, node: int, kinds: tuple[str, ...]) -> int | None:
        node = check_node("node", node, self.n_nodes)
        for i in np.flatnonzero(self.nodes == node):
            if self.kinds[i] in kinds:
                return int(i)
        return None

    def translation_dof(self, node: int) -> int:
        """0-based index of the translation of ``node`` (1..n_nodes).

        Raises
        ------
        ValueError
            Naming ``node`` when it has no translational degree of freedom.
        """
        # a generalised coordinate stands in for the translation only on a map without
        # directions (a plain MatrixModel); on a geometric map (a plate's twist) it does not
        geometric = any(d is not None for d in self.directions)
        i = self._find(node, ("translation",) if geometric else ("translation", "generalised"))
        if i is None:
            raise ValueError(f"node must have a translational degree of freedom, node {node} "
                             "has none")
        return i

    def rotation_dof(self, node: int) -> int | None:
        """0-based index of the rotation of ``node`` (1..n_nodes), None if it has none."""
        return self._find(node, ("rotation",))

    def direction_dof(self, node: int, direction: str) -> int:
        """0-based index of the dof of ``node`` (1..n_nodes) along ``direction``.

        Raises
        ------
        ValueError
            Naming the direction when the node has no dof along it.
        """
        direction = check_choice("direction", direction, DIRECTIONS)
        node = check_node("node", node, self.n_nodes)
        for i in np.flatnonzero(self.nodes == node):
            if self.directions[i] == direction:
                return int(i)
        have = [self.directions[i] for i in np.flatnonzero(self.nodes == node)
                if self.directions[i] is not None]
        raise ValueError(f"direction must be a degree of freedom of node "
                         f"{self.node_label(node)}, got {direction!r} (it has "
                         f"{', '.join(map(repr, have)) or 'no known direction'}; a support "
                         "may have removed it)")

    def dof(self, node: int, kind: str = "translation") -> int:
        """0-based index of the ``kind`` dof of ``node``: 'translation', 'rotation' or a
        direction ('ux', ..., 'rz')."""
        if isinstance(kind, str) and kind in DIRECTIONS:
            return self.direction_dof(node, kind)
        kind = check_choice("kind", kind, TRANSDUCER_KINDS + DIRECTIONS)
        if kind == "translation":
            return self.translation_dof(node)
        i = self.rotation_dof(node)
        if i is None:
            raise ValueError(f"node must have a rotational degree of freedom for kind "
                             f"'rotation', node {node} has none")
        return i

    # ------------------------------------------------------------- geometry
    def node_index(self, node_id: int) -> int:
        """The node (1..n_nodes) labelled ``node_id``.

        Raises
        ------
        ValueError
            Naming node_id when no node carries it.
        """
        hit = np.flatnonzero(self.node_ids == node_id) if isinstance(
            node_id, (int, np.integer)) and not isinstance(node_id, bool) else []
        if len(hit) != 1:
            lo, hi = int(self.node_ids.min()), int(self.node_ids.max())
            raise ValueError(f"node_id must be the id of a node of the model ({self.n_nodes} "
                             f"nodes, ids {lo}..{hi}), got {node_id!r}")
        return int(hit[0]) + 1

    def node_label(self, node: int) -> int:
        """The id of node ``node`` (1..n_nodes)."""
        return int(self.node_ids[node - 1])

    def nearest_node(self, point) -> int:
        """The node (1..n_nodes) nearest to ``point`` = (x, y, z) [m] (Euclidean).

        Raises
        ------
        ValueError
            Naming point when it is not 1 to 3 finite numbers, or when the
            model has no node coordinates.
        """
        p = np.zeros(3)
        try:
            q = np.atleast_1d(np.asarray(point, dtype=float))
        except (TypeError, ValueError):
            q = np.array([np.nan])
        if q.ndim != 1 or not 1 <= q.size <= 3 or not np.all(np.isfinite(q)):
            raise ValueError(f"point must be 1 to 3 finite coordinates (x, y, z) [m], got "
                             f"{point!r}")
        p[:q.size] = q
        xyz = self.coordinates_m
        ok = np.all(np.isfinite(xyz), axis=1)
        if not ok.any():
            raise ValueError("point needs node coordinates, and this model has none (give "
                             "the DofMap coordinates_m, or place the transducer by node)")
        d = np.where(ok, np.linalg.norm(xyz - p, axis=1), np.inf)
        return int(np.argmin(d)) + 1

    def nodal(self, values) -> np.ndarray:
        """Per node and direction: ``values`` (n_dof,) or (n_dof, k) -> (n_nodes, 6[, k]).

        Column j is direction ``DIRECTIONS[j]``; nan where the node has no dof
        along it (removed by a support, or direction unknown). Mode shapes:
        ``dof_map.nodal(modes.shapes)``.
        """
        v = np.asarray(values)
        if v.shape[:1] != (self.n_dof,):
            raise ValueError(f"values must have {self.n_dof} rows (one per degree of "
                             f"freedom), got shape {v.shape}")
        out = np.full((self.n_nodes, len(DIRECTIONS)) + v.shape[1:], np.nan,
                      dtype=np.result_type(v.dtype, float))
        for i, d in enumerate(self.directions):
            if d is not None:
                out[self.nodes[i] - 1, DIRECTIONS.index(d)] = v[i]
        return out

    def displaced(self, values, scale: float = 1.0) -> np.ndarray:
        """Node coordinates moved by ``scale`` times the translations in ``values``.

        ``values`` (n_dof,) holds a displacement (a mode shape, a static
        deflection) [m]; returns (n_nodes, 3) [m]: ``coordinates_m + scale *
        (ux, uy, uz)``, a translation the node lacks taken as 0. Nodes without
        coordinates stay nan.
        """
        t = self.nodal(np.real(np.asarray(values)))
        if t.ndim != 2:
            raise ValueError(f"values must be one vector of {self.n_dof} entries, got shape "
                             f"{np.shape(values)}")
        return self.coordinates_m + float(scale) * np.nan_to_num(t[:, :3], nan=0.0)

    @classmethod
    def translations(cls, positions_m) -> DofMap:
        """One translation (along y) per node, nodes 1..n at ``positions_m`` [m] along x."""
        pos = np.atleast_1d(np.asarray(positions_m, dtype=float))
        return cls(("translation",) * pos.size, np.arange(1, pos.size + 1), pos,
                   ("uy",) * pos.size)

    @classmethod
    def beam_nodes(cls, positions_m) -> DofMap:
        """(w, theta) per node, order [w_1, theta_1, ..., w_n, theta_n], at ``positions_m``
        along x (w along y, theta about z)."""
        pos = np.atleast_1d(np.asarray(positions_m, dtype=float))
        return cls(("translation", "rotation") * pos.size,
                   np.repeat(np.arange(1, pos.size + 1), 2), pos, ("uy", "rz") * pos.size)


# ------------------------------------------------------------------ protocol
class _StaticProtocolMeta(type(Protocol)):
    """isinstance() by static attribute lookup: never evaluates a (cached) property."""

    def __instancecheck__(cls, obj) -> bool:
        members = getattr(cls, "_static_members", None)
        if members is None:
            return super().__instancecheck__(obj)
        missing = object()
        return all(inspect.getattr_static(obj, m, missing) is not missing for m in members)


@runtime_checkable
class StructuralModel(Protocol, metaclass=_StaticProtocolMeta):
    """What a structural model provides (SI units throughout).

    Attributes
    ----------
    n_dof, n_nodes : int
        Degrees of freedom, transducer nodes (numbered 1..n_nodes).
    tip_dof : int
        0-based degree of freedom made positive in every mode shape (the
        free end for a beam).
    dof_map : DofMap
    mass_matrix, stiffness_matrix, damping_matrix : ndarray or scipy.sparse
        M [kg], K [N/m], C [N s/m] (read-only; SI units of the coordinates).
    damping : RayleighDamping or ModalDamping
        The damping specification (a :class:`~beamavc.models.matrix.MatrixModel`
        may hold a general matrix instead; :meth:`damping_ratios` always works).

    Methods
    -------
    modes(count=None, method='auto', *, dofs=None) -> Modes
        ``dofs``: only these mode-shape rows are needed (the result may hold
        more; ``Modes.rows``/``Modes.project`` read them either way).
    damping_ratios(modes=None) -> ndarray
    static_deflection(load) -> ndarray
        K^-1 F; a clear error when K is singular.
    input_vector(node, kind='translation'), output_vector(node, kind='translation')
        (n_dof,) generalised load of a unit force (moment) at the node; row that
        picks its displacement (rotation).
    dof(node) -> int
    point_load(node, force) -> ndarray
    gravity_load(gravity=STANDARD_GRAVITY) -> ndarray
        (n_dof,) generalised load of the structure's weight [N, N m], gravity
        along -y (down) for a beam; a model without a known direction of
        gravity raises a one-line ValueError naming gravity.
    describe() -> dict
    replace(**changes)
    """

    n_dof: int
    n_nodes: int
    tip_dof: int
    dof_map: DofMap
    mass_matrix: object
    stiffness_matrix: object
    damping_matrix: object
    damping: object

    def modes(self, count: int | None = None, method: str = "auto", *,
              dofs=None) -> Modes: ...

    def damping_ratios(self, modes: Modes | None = None) -> np.ndarray: ...

    def static_deflection(self, load: np.ndarray) -> np.ndarray: ...

    def input_vector(self, node: int, kind: str = "translation") -> np.ndarray: ...

    def output_vector(self, node: int, kind: str = "translation") -> np.ndarray: ...

    def dof(self, node: int) -> int: ...

    def point_load(self, node: int, force: float) -> np.ndarray: ...

    def gravity_load(self, gravity: float = STANDARD_GRAVITY) -> np.ndarray: ...

    def describe(self) -> dict: ...

    def replace(self, **changes): ...


StructuralModel._static_members = (
    "n_dof", "n_nodes", "tip_dof", "dof_map", "mass_matrix", "stiffness_matrix",
    "damping_matrix", "damping", "modes", "damping_ratios", "static_deflection",
    "input_vector", "output_vector", "dof", "point_load", "gravity_load", "describe",
    "replace")


@runtime_checkable
class ExactStiffness(Protocol):
    """Optional hook: ``stiffness_factors() -> (scale, pattern) or None``.

    When known, K = scale * pattern with an exactly representable (integer)
    pattern; :func:`beamavc.lti.plant.second_order` uses it for the
    extended-precision residual of its direct solve.
    """

    def stiffness_factors(self): ...


@runtime_checkable
class PhysicalParameters(Protocol):
    """Optional hook: the section and material parameters of a model (SI units).

    ``physical_parameter(name) -> float`` and ``with_physical_parameter(name,
    value) -> model`` for ``name`` in :data:`SECTION_PARAMETERS`
    (``youngs_modulus`` [Pa], ``density`` [kg/m^3], ``thickness``, ``width``,
    ``length`` [m]); a parameter the model cannot express raises a one-line
    ValueError naming it. Implemented by the beam models
    (:class:`~beamavc.models.lumped.LumpedBeam`, :class:`~beamavc.models.fe_beam.FEBeam`,
    :class:`~beamavc.models.fe_structure.FEStructure`); a
    :class:`~beamavc.models.matrix.MatrixModel` has none. Model updating and
    the robust critical gain reach the parameters only through this hook.
    """

    def physical_parameter(self, name: str) -> float: ...

    def with_physical_parameter(self, name: str, value: float): ...


def check_physical_parameters(name: str, model, parameter: str):
    """Return ``model`` if it implements :class:`PhysicalParameters`, else raise ValueError."""
    if isinstance(model, PhysicalParameters):
        return model
    raise ValueError(f"{name} {parameter!r} needs a model with section and material parameters "
                     f"(LumpedBeam, FEBeam, FEStructure), got a {type(model).__name__}, which "
                     "has none")


class BeamParameters:
    """:class:`PhysicalParameters` of a model with a uniform ``beam`` field (a mixin)."""

    def physical_parameter(self, name: str) -> float:
        """The ``name`` parameter (:data:`SECTION_PARAMETERS`) of the model's beam [SI]."""
        return float(getattr(self.beam, check_choice("parameter", name, SECTION_PARAMETERS)))

    def with_physical_parameter(self, name: str, value: float):
        """A copy with the beam's ``name`` parameter set to ``value`` [SI]."""
        from .._validation import check_positive

        name = check_choice("parameter", name, SECTION_PARAMETERS)
        return self.replace(beam=replace(self.beam, **{name: check_positive(name, value)}))


def check_model(name: str, obj) -> StructuralModel:
    """Return ``obj`` if it implements :class:`StructuralModel`, else raise TypeError.

    Examples
    --------
    >>> check_model("model", "beam")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: model must be a structural model (LumpedBeam, FEBeam, MatrixModel or ...), got str
    """
    if isinstance(obj, (ModelBase, StructuralModel)):
        return obj
    raise TypeError(f"{name} must be a structural model (LumpedBeam, FEBeam, MatrixModel or "
                    "an object implementing beamavc.models.protocol.StructuralModel), got "
                    f"{type(obj).__name__}")


def rayleigh_coefficients(model) -> tuple[float, float] | None:
    """(alpha, beta) when the model's damping is Rayleigh (C = alpha M + beta K), else None."""
    d = model.damping
    return (float(d.alpha), float(d.beta)) if isinstance(d, RayleighDamping) else None


def check_damping(value):
    """Return ``value`` if it is a RayleighDamping or ModalDamping, else raise ValueError."""
    if not isinstance(value, (RayleighDamping, ModalDamping)):
        raise ValueError("damping must be a RayleighDamping or ModalDamping, got "
                         f"{type(value).__name__}")
    return value


# ------------------------------------------------------------------ base
@dataclass(frozen=True, eq=False)
class ModelBase:
    """Shared implementation of :class:`StructuralModel` (a frozen dataclass mixin).

    A subclass (a frozen dataclass) provides ``n_dof``, ``n_nodes``,
    ``tip_dof``, ``dof_map``, ``mass_matrix``, ``stiffness_matrix``,
    ``damping``, ``dense_modes()`` (all modes), ``sparse_modes(count)`` (the
    lowest ``count``), ``flexibility(load)`` (K^-1 applied) and
    ``describe_parameters()``; it may override ``mass_operator`` (M for the
    iterative solvers). Solved modes are cached per instance in a private
    field that takes no part in ``__init__``, ``repr``, equality, hashing or
    ``dataclasses.replace`` (a replaced copy starts with an empty cache).
    """

    _modes_cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    #: ``describe()['model']``
    MODEL_KIND = "model"
    #: how the rows of a load vector are described in error messages
    LOAD_ROWS = "one per degree of freedom"

    # ---------------------------------------------------------------- nodes
    def dof(self, node: int) -> int:
        """0-based index of the translation (displacement) of node ``node`` (1..n_nodes)."""
        return self.dof_map.translation_dof(node)

    def rotation_dof(self, node: int) -> int | None:
        """0-based index of the rotation of node ``node``; None if the model has none there."""
        return self.dof_map.rotation_dof(node)

    def input_vector(self, node: int, kind: str = "translation") -> np.ndarray:
        """Generalised load (n_dof,) of a unit force [N] (kind 'translation') or unit
        moment [N m] (kind 'rotation') on node ``node``."""
        b = np.zeros(self.n_dof)
        b[self.dof_map.dof(node, kind)] = 1.0
        return b

    def output_vector(self, node: int, kind: str = "translation") -> np.ndarray:
        """Row (n_dof,) that picks the displacement [m] (kind 'translation') or the
        rotation [rad] (kind 'rotation') of node ``node`` from u."""
        return self.input_vector(node, kind)

    def point_load(self, node: int, force: float) -> np.ndarray:
        """Load vector with ``force`` [N] on the translation of node ``node``, zero elsewhere."""
        from .._validation import check_finite

        f = np.zeros(self.n_dof)
        f[self.dof(node)] = check_finite("force", force)
        return f

    def gravity_load(self, gravity: float = STANDARD_GRAVITY) -> np.ndarray:
        """Generalised load of the weight [N, N m] (subclasses that know it override this).

        Raises
        ------
        ValueError
            Naming gravity: this model does not know the direction of gravity.
        """
        raise ValueError(f"gravity needs the direction of gravity in the coordinates of the "
                         f"model, which a {type(self).__name__} does not know (its "
                         "gravity_load is not implemented)")

    # ------------------------------------------------------------- damping
    @cached_property
    def damping_matrix(self):
        """C (eq. 16) [N s/m]: alpha M + beta K (storage of M, K) or, for modal
        damping, the dense M V diag(2 zeta omega) V^T M from every mode."""
        if isinstance(self.damping, ModalDamping):
            return readonly(self.damping.matrix(self.mass_matrix, self.stiffness_matrix,
                                                self.modes()))
        C = self.damping.matrix(self.mass_matrix, self.stiffness_matrix)
        return readonly_sparse(C.tocsr()) if is_sparse(C) else readonly(C)

    def damping_ratios(self, modes: Modes | None = None) -> np.ndarray:
        """Damping ratio zeta_n of each mode [-] (all modes unless ``modes`` given)."""
        modes = self.modes() if modes is None else modes
        return self.damping.ratios(modes.omega)

    # ---------------------------------------------------------------- loads
    @property
    def mass_operator(self):
        """M as used by the iterative eigen-solvers (default: ``mass_matrix``)."""
        return self.mass_matrix

    def static_deflection(self, load: np.ndarray) -> np.ndarray:
        """Static displacement u = K^-1 F under the generalised forces ``load`` [m]."""
        return self.flexibility(self.check_load(load))

    def check_load(self, load) -> np.ndarray:
        """``load`` as a float array of shape (n_dof,) or (n_dof, m), finite; else ValueError."""
        from .._validation import check_array

        n = self.n_dof
        want = f"finite generalised forces, {n} rows ({self.LOAD_ROWS}), shape ({n},) or ({n}, m)"
        f = check_array("load", load, want, ndim=(1, 2))
        if f.shape[0] != n:
            raise ValueError(f"load must have {n} rows ({self.LOAD_ROWS}), got {f.shape[0]}")
        return f

    # ---------------------------------------------------------------- modes
    def modes(self, count: int | None = None, method: str = "auto", *, dofs=None) -> Modes:
        """Natural frequencies and mass-normalised mode shapes (eq. 18).

        ``dofs`` (0-based degree-of-freedom indices): only these mode-shape
        rows are needed, so a large model may return :class:`Modes` holding
        just them (and more). See :func:`beamavc.models.modal.solve_modes`;
        results are cached per model.
        """
        return solve_modes(self, count, method, cache=self._modes_cache, dofs=dofs)

    # ---------------------------------------------------------------- misc
    def stiffness_factors(self):
        """(scale, pattern) with K = scale * pattern exactly, or None (unknown)."""
        return None

    def replace(self, **changes):
        """A copy with some parameters changed (``dataclasses.replace``)."""
        return replace(self, **changes)

    def describe_parameters(self) -> dict:
        """The model's own parameters for :meth:`describe` (subclasses extend)."""
        return {}

    def describe(self) -> dict:
        """The model's parameters as plain data (for JSON metadata)."""
        return {"model": self.MODEL_KIND, **self.describe_parameters(),
                "damping": self.damping.as_dict()}
