"""A modal model on measurement points: identified (or UFF 55) modes as a plant.

:class:`ModalModel` holds what a modal test gives: natural frequencies,
damping ratios, real mode shapes at the measured points and the real modal
constants (residues) of the measured FRFs::

    H_oi(j omega) = sum_n A_oi,n / (omega_n^2 - omega^2 + 2 j zeta_n omega_n omega)

with ``A_oi,n = phi_o,n phi_i,n`` when the shapes are mass-normalised
[1/sqrt(kg)], which needs a driving-point FRF (response at the reference).

Design decision: the model *is* a structural model whose degrees of freedom
are the measurement points (point p = "node" p, 1-based in the order of
:attr:`points`), in modal coordinates. ``modes()`` returns the identified
modes, ``damping`` is a :class:`~beamavc.models.damping.ModalDamping`, and the
point-space matrices are the ones the modal data imply on the span of the
shapes Phi (n_points x k, full column rank)::

    M = P^T P,   K = P^T diag(omega^2) P,   C = P^T diag(2 zeta omega) P,
    P = pinv(Phi)          so that Phi^T M Phi = I, Phi^T K Phi = diag(omega^2)

(singular when there are more points than modes: a modal model has no
stiffness outside the measured modes). Because ``plant``, ``FeedbackLoop``,
``critical_gain`` and ``simulate`` work from ``modes()``, ``damping`` and the
node numbering, they work on this model unchanged; the realisation is the
modal state space with states ``[q, q']``. Residual terms (out-of-band modes)
are not part of the plant: its transfer functions hold the identified modes
only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .._arrays import readonly as _ro
from .._display import displayed
from .._validation import check_int
from ..models.damping import ModalDamping
from ..models.modal import Modes
from ..models.protocol import STANDARD_GRAVITY, DofMap

__all__ = ["ModalModel"]


@displayed(lambda m: [("modes", m.omega.size), ("points", len(m.points)),
                      ("mass_normalised", m.mass_normalised), ("name", m.name or None)],
           frame=lambda m: [{"mode": k + 1, "frequency_hz": float(w / (2 * np.pi)),
                             "damping": float(z)}
                            for k, (w, z) in enumerate(zip(m.omega, m.zeta))])
@dataclass(frozen=True, eq=False)
class ModalModel:
    """Modes at measurement points; usable as a plant (see the module docstring).

    Parameters
    ----------
    omega : array_like, shape (k,)
        Undamped natural frequencies, ascending [rad/s].
    zeta : array_like, shape (k,)
        Modal damping ratios zeta_n >= 0 [-].
    shapes : array_like, shape (n_points, k)
        Real mode shapes at the points, as columns. Mass-normalised
        [1/sqrt(kg)] when ``mass_normalised`` (else scaled to max |phi| = 1).
    points : sequence of (node, direction)
        UFF node number and direction code (1..3 = +X..+Z, 4..6 rotations)
        of each row of ``shapes``.
    references : sequence of (node, direction), optional
        Excitation points of the FRFs the model was identified from.
    residues : array_like, shape (n_points, n_refs, k), optional
        Real modal constants A_oi,n of the receptance [m/(N s^2)] = [1/kg].
    mass_normalised : bool
        Whether ``shapes`` are mass-normalised (driving point available).
    upper_residuals, lower_residuals : array_like, shape (n_points, n_refs), optional
        Residual compliance [m/N] and residual inertance term [m s^-2 / N]^-1
        of the receptance fit (``UR - LR / omega^2``), for FRF synthesis only.
    source : dict
        Metadata (file, method, model orders...).
    name : str
        Label.
    positions_m : array_like, shape (n_points,), optional
        Position of each point along the structure [m] (for ``dof_map``).
    """

    omega: np.ndarray
    zeta: np.ndarray
    shapes: np.ndarray
    points: tuple = ()
    references: tuple = ()
    residues: np.ndarray | None = field(default=None, repr=False)
    mass_normalised: bool = True
    upper_residuals: np.ndarray | None = field(default=None, repr=False)
    lower_residuals: np.ndarray | None = field(default=None, repr=False)
    source: dict = field(default_factory=dict, repr=False)
    name: str = "modal model"
    positions_m: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        w = np.atleast_1d(np.asarray(self.omega, dtype=float)).ravel()
        z = np.atleast_1d(np.asarray(self.zeta, dtype=float)).ravel()
        V = np.asarray(self.shapes, dtype=float)
        if V.ndim == 1:
            V = V[:, None]
        if w.size == 0:
            raise ValueError("omega must hold at least one natural frequency, got none")
        if z.shape != w.shape or V.ndim != 2 or V.shape[1] != w.size:
            raise ValueError(f"omega ({w.size}), zeta ({z.size}) and the columns of "
                             f"shapes {V.shape} must agree (one per mode)")
        for name, a in (("omega", w), ("zeta", z), ("shapes", V)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be finite, got NaN or infinite values")
        if np.any(w <= 0) or np.any(np.diff(w) < 0):
            raise ValueError(f"omega must be > 0 rad/s and ascending, got {w.tolist()}")
        if np.any(z < 0):
            raise ValueError(f"zeta must be >= 0, got {z.tolist()}")
        pts = tuple((int(n), int(d)) for n, d in self.points) if self.points else \
            tuple((i + 1, 3) for i in range(V.shape[0]))
        if len(pts) != V.shape[0]:
            raise ValueError(f"points must name one (node, direction) per row of shapes "
                             f"({V.shape[0]}), got {len(pts)}")
        refs = tuple((int(n), int(d)) for n, d in self.references)
        object.__setattr__(self, "omega", _ro(w))
        object.__setattr__(self, "zeta", _ro(z))
        object.__setattr__(self, "shapes", _ro(V))
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "references", refs)
        if self.positions_m is not None:
            pos = np.asarray(self.positions_m, dtype=float).ravel()
            if pos.size != len(pts):
                raise ValueError(f"positions_m must hold one position per point ({len(pts)}), "
                                 f"got {pos.size}")
            object.__setattr__(self, "positions_m", _ro(pos))
        for name in ("residues", "upper_residuals", "lower_residuals"):
            a = getattr(self, name)
            if a is not None:
                object.__setattr__(self, name, _ro(a))
        if self.residues is not None and self.residues.shape != (len(pts), len(refs), w.size):
            raise ValueError(f"residues must have shape {(len(pts), len(refs), w.size)} "
                             f"(points, references, modes), got {self.residues.shape}")

    # ------------------------------------------------------------ modal data
    @property
    def count(self) -> int:
        """Number of modes."""
        return int(self.omega.size)

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies f_n [Hz]."""
        return self.omega / (2.0 * math.pi)

    def point(self, node: int, direction: int = 3) -> int:
        """The 1-based point number ("node" of this model) of a UFF (node, direction)."""
        try:
            return self.points.index((int(node), int(direction))) + 1
        except ValueError:
            raise ValueError(f"node {node} direction {direction} is not a measured point; "
                             f"points: {list(self.points)}") from None

    # ------------------------------------------------------------ model protocol
    @property
    def n_nodes(self) -> int:
        """Number of measurement points."""
        return len(self.points)

    @property
    def n_dof(self) -> int:
        """Degrees of freedom = measurement points."""
        return len(self.points)

    @property
    def tip_dof(self) -> int:
        """0-based point made positive in every mode (the last point: the free end of a
        cantilever measured from clamp to tip)."""
        return self.n_dof - 1

    @property
    def damping(self) -> ModalDamping:
        """The identified damping ratios as modal damping."""
        return ModalDamping(tuple(float(x) for x in self.zeta))

    @cached_property
    def dof_map(self) -> DofMap:
        """One degree of freedom per point: a translation (UFF directions 1..3) or a
        rotation (4..6); positions unknown (nan) unless given."""
        kinds = tuple("rotation" if abs(d) > 3 else "translation" for _, d in self.points)
        pos = np.full(self.n_dof, np.nan) if self.positions_m is None else self.positions_m
        return DofMap(kinds, np.arange(1, self.n_dof + 1), pos)

    def dof(self, node: int) -> int:
        """0-based degree of freedom of point ``node`` (1-based), a translation."""
        return self.dof_map.translation_dof(node)

    def input_vector(self, node: int, kind: str = "translation") -> np.ndarray:
        """Unit force (moment for a rotation point) at point ``node``, shape (n_dof,)."""
        e = np.zeros(self.n_dof)
        e[self.dof_map.dof(node, kind)] = 1.0
        return e

    def output_vector(self, node: int, kind: str = "translation") -> np.ndarray:
        """Picks the response of point ``node``, shape (n_dof,)."""
        return self.input_vector(node, kind)

    def point_load(self, node: int, force: float) -> np.ndarray:
        """Load vector with ``force`` [N] at point ``node``."""
        return float(force) * self.input_vector(node)

    def gravity_load(self, gravity: float = STANDARD_GRAVITY) -> np.ndarray:
        """Refused: an identified modal model knows neither its mass distribution nor
        the direction of gravity at its points.

        Raises
        ------
        ValueError
            Always, naming gravity.
        """
        raise ValueError("gravity needs the mass distribution and the direction of gravity, "
                         "which an identified ModalModel does not know (its modes span only "
                         "the measured points); simulate it without gravity")

    def _require_mass_normalised(self) -> None:
        if not self.mass_normalised:
            raise ValueError("the mode shapes are not mass-normalised (no driving-point FRF "
                             "was measured): the modal model cannot act as a plant; measure "
                             "the response at the reference point too")

    @cached_property
    def _modes(self) -> Modes:
        self._require_mass_normalised()
        V = np.array(self.shapes)
        V *= np.where(V[self.tip_dof] < 0, -1.0, 1.0)
        return Modes(_ro(self.omega), _ro(V), self.tip_dof)

    def modes(self, count: int | None = None, method: str = "auto", *, dofs=None) -> Modes:
        """The identified modes (``count`` lowest; more than held gives all) as :class:`Modes`.

        ``method`` and ``dofs`` are accepted for the protocol and ignored: the
        identified modes are complete (they hold every row).

        Raises
        ------
        ValueError
            If the shapes are not mass-normalised.
        """
        m = self._modes
        if count is None:
            return m
        c = check_int("count", count, 1, self.n_dof)
        return m if c >= m.count else m[:c]

    def damping_ratios(self, modes=None) -> np.ndarray:
        """Damping ratio of each mode (of ``modes`` if given) [-]."""
        return np.array(self.zeta[:self.count if modes is None else modes.count])

    @cached_property
    def _projector(self) -> np.ndarray:
        self._require_mass_normalised()
        return np.linalg.pinv(self._modes.shapes)

    @property
    def mass_matrix(self) -> np.ndarray:
        """pinv(Phi)^T pinv(Phi) [kg] (module docstring)."""
        P = self._projector
        return _ro(P.T @ P)

    @property
    def stiffness_matrix(self) -> np.ndarray:
        """pinv(Phi)^T diag(omega^2) pinv(Phi) [N/m]."""
        P = self._projector
        return _ro(P.T @ (self.omega[:, None] ** 2 * P))

    @property
    def damping_matrix(self) -> np.ndarray:
        """pinv(Phi)^T diag(2 zeta omega) pinv(Phi) [N s/m]."""
        P = self._projector
        return _ro(P.T @ ((2 * self.zeta * self.omega)[:, None] * P))

    def static_deflection(self, load) -> np.ndarray:
        """Modal flexibility Phi diag(1/omega^2) Phi^T F [m] (identified modes only)."""
        V = self.modes().shapes
        return V @ ((V.T @ np.asarray(load, dtype=float)) / self.omega ** 2)

    def to_matrix_model(self):
        """The equivalent :class:`~beamavc.models.matrix.MatrixModel` (as many points as modes).

        With a square, invertible shape matrix the point-space matrices of the
        module docstring are regular: M, K and modal damping define an ordinary
        structural model on the points, with the same modes.

        Raises
        ------
        ValueError
            If the number of points differs from the number of modes.
        """
        from ..models.matrix import MatrixModel

        if self.n_dof != self.count:
            raise ValueError(f"to_matrix_model needs as many points as modes, got "
                             f"{self.n_dof} points and {self.count} modes")
        M, K = np.array(self.mass_matrix), np.array(self.stiffness_matrix)
        return MatrixModel(0.5 * (M + M.T), 0.5 * (K + K.T), self.damping,
                           dof_kinds=self.dof_map.kinds, tip_dof=self.tip_dof,
                           node_positions_m=self.positions_m, name=self.name)

    def replace(self, **changes) -> ModalModel:
        """A copy with some fields changed (``dataclasses.replace``)."""
        if "damping" in changes:   # structural.py replaces the damping by NO_DAMPING
            d = changes.pop("damping")
            changes["zeta"] = np.asarray(d.ratios(self.omega), dtype=float)
        return replace(self, **changes)

    def describe(self) -> dict:
        """Plain metadata for JSON output."""
        return {"kind": "modal", "name": self.name, "n_modes": self.count,
                "n_points": self.n_dof, "mass_normalised": self.mass_normalised,
                "frequencies_hz": self.frequencies_hz.tolist(),
                "damping_ratios": self.zeta.tolist(),
                "source": dict(self.source)}

    # ------------------------------------------------------------ responses
    def receptance(self, omega, response: int, reference: int,
                   residuals: bool = True) -> np.ndarray:
        """H_oi(j omega) [m/N] from the modal constants (FRF synthesis).

        Parameters
        ----------
        omega : array_like
            Angular frequencies [rad/s].
        response : int
            Row of :attr:`residues` (0-based point index).
        reference : int
            Column of :attr:`residues` (0-based reference index).
        residuals : bool
            Add the fitted upper/lower residual terms.
        """
        if self.residues is None:
            raise ValueError("this modal model has no residues (modal constants)")
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        A = self.residues[response, reference]
        den = (self.omega ** 2)[None, :] - (w ** 2)[:, None] \
            + 2j * (self.zeta * self.omega)[None, :] * w[:, None]
        H = (A[None, :] / den).sum(axis=1)
        if residuals and self.upper_residuals is not None:
            H = H + self.upper_residuals[response, reference]
        if residuals and self.lower_residuals is not None:
            with np.errstate(divide="ignore"):
                H = H - self.lower_residuals[response, reference] / w ** 2
        return H

    def to_dict(self) -> dict:
        """JSON-ready modal data (keys frequencies_hz, damping_ratios, mode_shapes)."""
        return {"frequencies_hz": self.frequencies_hz.tolist(),
                "damping_ratios": self.zeta.tolist(),
                "mode_shapes": self.shapes.T.tolist(),
                "points": [list(p) for p in self.points],
                "references": [list(p) for p in self.references],
                "mass_normalised": self.mass_normalised,
                "source": dict(self.source)}
