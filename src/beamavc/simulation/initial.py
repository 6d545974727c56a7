"""Initial conditions (eq. 26) and the modal participation of eq. 27.

The paper's release test bends the beam with a static tip force of 10 N and
lets it go from rest (eq. 26): ``y(0) = y0 = -K^-1 [0, ..., 0, 10]^T``,
``y'(0) = 0``. ``y0`` is computed with the exact flexibility of the model
(:meth:`LumpedBeam.static_deflection`), never by factoring K.

Participation (eq. 27)
----------------------
``y0 = sum_n alpha_n v_n`` with mass-normalised modes, so
``alpha_n = v_n^T M y0`` (:func:`beamavc.models.modal.participation_factors`). The
paper prints "relative influence factors" 97.2 %, 2.4 %, 0.3 %, 0.008 %,
0.003 % without a definition. :data:`PARTICIPATION_DEFINITIONS` holds the
candidates; ``'amplitude'`` (``|alpha_n| / sum_m |alpha_m|``) reproduces the
first three printed values to the printed digit and is the default. For
N = 5 every candidate gives about 0.08 % and 0.02-0.03 % for modes 4 and 5,
ten times the printed 0.008 % and 0.003 % (see the report).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import check_choice, check_finite, check_int
from ..models.protocol import check_model

__all__ = [
    "PARTICIPATION_DEFINITIONS",
    "TIP_FORCE",
    "InitialCondition",
    "mode_state",
    "participation",
    "participation_candidates",
    "release_state",
    "rest_state",
    "static_load",
]

#: The paper's release force [N] (eq. 26), acting downward at the tip.
TIP_FORCE = 10.0

PARTICIPATION_DEFINITIONS = {
    "amplitude": "|alpha_n| / sum |alpha_m| (modal amplitude share; default)",
    "squared": "alpha_n^2 / sum alpha_m^2 (share of |q(0)|^2)",
    "energy": "alpha_n^2 omega_n^2 / sum (share of the potential energy)",
    "tip": "alpha_n v_{N,n} / y_N(0) (share of the tip deflection)",
    "norm": "|| alpha_n v_n ||_2 / sum_m || alpha_m v_m ||_2 (share of the deflected shape)",
}


def _ro(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class InitialCondition:
    """Displacement and velocity of every node at t = 0.

    Attributes
    ----------
    displacement : ndarray, shape (n_dof,)
        Generalised displacements at t = 0: y_1..y_N [m] for the lumped model;
        (w, theta) per node for the FE model.
    velocity : ndarray, shape (n_dof,)
        Their rates [m/s, rad/s].
    label : str
        A short description (for metadata and plots).
    tip_dof : int
        Index of the free-end displacement in ``displacement`` (default: the last).
    """

    displacement: np.ndarray
    velocity: np.ndarray
    label: str = "given state"
    details: dict = field(default_factory=dict, repr=False)
    tip_dof: int = -1

    def __post_init__(self) -> None:
        from .._validation import check_array

        y = np.atleast_1d(check_array("displacement", self.displacement,
                                      "initial displacements [m]", finite=False))
        v = np.zeros_like(y) if self.velocity is None else \
            np.atleast_1d(check_array("velocity", self.velocity, "initial velocities [m/s]",
                                      finite=False))
        if y.ndim != 1 or v.shape != y.shape:
            raise ValueError(f"initial displacement and velocity must be vectors of the same "
                             f"length, got shapes {y.shape} and {v.shape}")
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(v))):
            raise ValueError("initial displacement and velocity must be finite")
        if not isinstance(self.label, str):
            raise ValueError(f"label must be a string, got {self.label!r}"[:200])
        if not isinstance(self.details, dict):
            raise ValueError(f"details must be a dict, got {type(self.details).__name__}")
        object.__setattr__(self, "tip_dof", check_int("tip_dof", self.tip_dof, -y.size,
                                                      y.size - 1))
        object.__setattr__(self, "displacement", _ro(y))
        object.__setattr__(self, "velocity", _ro(v))

    @property
    def tip_displacement(self) -> float:
        """y_N(0) [m]."""
        return float(self.displacement[self.tip_dof])

    @classmethod
    def from_state(cls, state, label: str = "given state") -> InitialCondition:
        """From ``[y_1..y_N, y_1'..y_N']`` (2N values) or a displacement (N values)."""
        from .._validation import check_array

        s = np.atleast_1d(check_array("initial", state, "a state [y, y'] (2N values) or a "
                                      "displacement (N values) [m, m/s]", finite=False))
        if s.ndim != 1:
            raise ValueError(f"initial state must be a vector, got shape {s.shape}")
        if s.size % 2 == 0 and s.size >= 2:
            n = s.size // 2
            return cls(s[:n], s[n:], label)
        raise ValueError(f"initial state must hold 2N values [y, y'], got {s.size}; "
                         "pass InitialCondition(displacement, velocity) for a displacement")


def rest_state(model) -> InitialCondition:
    """The beam at rest in its undeformed position."""
    model = check_model("model", model)
    z = np.zeros(model.n_dof)
    return InitialCondition(z, z, "at rest", tip_dof=model.tip_dof)


def release_state(model, tip_force: float = TIP_FORCE, node: int | None = None
                  ) -> InitialCondition:
    """Static deflection under a point force, released from rest (eq. 26).

    Parameters
    ----------
    model : LumpedBeam
    tip_force : float
        Magnitude of the *downward* force [N] (eq. 26: ``y0 = -K^-1 [0..0, F]``);
        default 10 N. A negative value bends the beam upward.
    node : int, optional
        Node where the force acts (1..N); default the node of ``model.tip_dof``
        (N, the free end of a cantilever; the right-most node whose deflection is
        free for another structure).

    Notes
    -----
    Eq. 26: ``y'(0) = 0``, ``y(0) = -K^-1 F e_node``, computed with the exact
    flexibility of the model.
    """
    model = check_model("model", model)
    F = check_finite("tip_force", tip_force)
    node = int(model.dof_map.nodes[model.tip_dof]) if node is None else node
    y0 = model.static_deflection(model.point_load(node, -F))
    if not np.all(np.isfinite(y0)):
        raise ValueError(f"tip_force = {F:g} N deflects the model beyond floating point (the "
                         "static deflection overflows); give a smaller force")
    return InitialCondition(y0, np.zeros_like(y0),
                            f"released from the static deflection under {F:g} N "
                            f"(downward) at node {node}",
                            {"kind": "release", "force_N": F, "node": int(node)},
                            tip_dof=model.tip_dof)


def mode_state(model, mode: int = 1, tip_displacement: float = -1e-3) -> InitialCondition:
    """Mode shape ``n`` scaled to a given tip displacement, released from rest.

    Parameters
    ----------
    mode : int
        1-based mode number.
    tip_displacement : float
        y_N(0) [m] (the shapes have a positive tip; default -1 mm).
    """
    modes = check_model("model", model).modes()
    n = check_int("mode", mode, 1, modes.count)
    a = check_finite("tip_displacement", tip_displacement)
    v = modes.shapes[:, n - 1]
    y0 = v * (a / v[model.tip_dof])
    return InitialCondition(y0, np.zeros_like(y0), f"mode {n} with tip displacement {a:g} m",
                            {"kind": "mode", "mode": n, "tip_displacement_m": a},
                            tip_dof=model.tip_dof)


def static_load(model, ic: InitialCondition) -> np.ndarray | None:
    """The point load whose static deflection released from rest ``ic`` is (a
    :func:`release_state`, checked against the model's exact flexibility), zeros for
    a state at rest, None for any other state.

    Such a state needs only the load's mode-shape row: with mass-normalised modes
    ``alpha = V^T M K^-1 f = V^T f / omega^2``.
    """
    if np.any(ic.velocity != 0):
        return None
    if not np.any(ic.displacement != 0):
        return np.zeros(model.n_dof)
    d = ic.details if isinstance(ic.details, dict) else {}
    if d.get("kind") != "release":
        return None
    try:
        f = model.point_load(int(d["node"]), -float(d["force_N"]))
        y0 = model.static_deflection(f)
    except (KeyError, TypeError, ValueError):
        return None
    return f if np.array_equal(np.asarray(y0), ic.displacement) else None


def participation_candidates(model, displacement, *, load=None,
                             rows=()) -> dict[str, np.ndarray]:
    """Participation of each mode in ``displacement`` [%] for every definition.

    Parameters
    ----------
    model : StructuralModel
    displacement : array_like, shape (n_dof,)
    load : array_like, optional
        The force whose static deflection ``displacement`` is (:func:`static_load`):
        then a large model's row-only modes serve (``alpha = V^T f / omega^2``, the
        load's and the tip's rows), and 'norm', which needs every row, is NaN.
    rows : sequence of int
        Further degrees of freedom whose rows the modes should hold (with ``load``:
        one all-mode solve for the caller's later needs too).

    Returns
    -------
    dict
        definition name (keys of :data:`PARTICIPATION_DEFINITIONS`) -> shares
        [%] of modes 1..N.

    Notes
    -----
    eq. 27 with alpha_n = v_n^T M y (mass-normalised v_n, eq. 18).
    """
    from .._validation import check_array
    from ..models.modal import modes_with_rows, participation_factors

    model = check_model("model", model)

    def vector(name, value, what):
        want = f"{model.n_dof} finite {what}, one per dof"
        v = check_array(name, value, want, ndim=(1,))
        if v.shape != (model.n_dof,):
            raise ValueError(f"{name} must be {want}, got {v.size}")
        return v

    y = vector("displacement", displacement, "displacements [m]")
    modes = None
    if load is not None:
        f = vector("load", load, "forces [N]")
        if not np.array_equal(np.asarray(model.static_deflection(f)), y):
            raise ValueError("load must be the force whose static deflection displacement "
                             "is (model.static_deflection(load) == displacement), or None")
        if np.ndim(rows) > 1:
            raise ValueError(f"rows must be a sequence of degree-of-freedom indices "
                             f"(0 .. {model.n_dof - 1}), got {np.ndim(rows)} dimensions")
        extra = [check_int("rows", r, 0, model.n_dof - 1)
                 for r in np.ravel(np.asarray(rows, dtype=object))]
        dofs = np.union1d(np.union1d(np.flatnonzero(f), [model.tip_dof]),
                          np.asarray(extra, dtype=np.intp))
        modes = modes_with_rows(model, None, dofs)
    if modes is not None and not modes.complete:
        w = modes.omega
        a = modes.project(f) / w ** 2
        tip = modes.rows([model.tip_dof])[0]
        norms = np.full(a.shape, np.nan)             # ||v_n||_2 needs every row
    else:
        modes = model.modes()
        a = participation_factors(modes, model.mass_matrix, displacement)
        V, w = modes.shapes, modes.omega
        tip = V[model.tip_dof, :]
        norms = np.abs(a) * np.linalg.norm(V, axis=0)

    def share(x):
        s = np.sum(x)
        return 100.0 * x / s if s != 0 else np.full_like(x, np.nan)

    return {
        "amplitude": share(np.abs(a)),
        "squared": share(a ** 2),
        "energy": share(a ** 2 * w ** 2),
        "tip": (100.0 * a * tip / y[model.tip_dof]) if y[model.tip_dof] != 0
        else np.full_like(a, np.nan),
        "norm": share(norms),
    }


def participation(model, displacement, definition: str = "amplitude") -> np.ndarray:
    """Relative influence of each mode on a displacement field (eq. 27) [%].

    Parameters
    ----------
    model : LumpedBeam
    displacement : array_like, shape (N,)
        y [m], e.g. ``release_state(model).displacement``.
    definition : str
        One of :data:`PARTICIPATION_DEFINITIONS`; default ``'amplitude'``,
        ``|alpha_n| / sum |alpha_m|``, which reproduces the paper's
        97.2 / 2.4 / 0.3 %.
    """
    definition = check_choice("definition", definition, tuple(PARTICIPATION_DEFINITIONS))
    return participation_candidates(model, displacement)[definition]
