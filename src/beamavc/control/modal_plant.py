"""A plant given in modal form: natural frequencies, damping ratios, residues.

    G(s) = s^k sum_i c_i b_i^T / (s^2 + 2 zeta_i omega_i s + omega_i^2) + D

with b_i (n_in) the modal participation of the actuators and c_i (n_out)
the modal sensor coefficients of mode i (for a mass-normalised model
``b_i = phi_i^T f`` and ``c_i = s_out^T phi_i``), k = 0, 1, 2 for a
displacement-, velocity- or acceleration-type sensor. Force-type signals
(a force sensor in series with the actuator, the strain or charge of a
piezoelectric patch) are displacement-type (k = 0) with a feed-through D.

This is what the damping laws (:mod:`.damping_laws`), optimal control
(:mod:`.optimal`) and the robust analysis (:mod:`.robust`) work on; a beam
gives one with :meth:`ModalPlant.from_model`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .._validation import check_choice, check_int
from ..lti.statespace import StateSpace

__all__ = [
    "FORCE_QUANTITIES",
    "KINEMATIC_QUANTITIES",
    "PLANT_QUANTITIES",
    "ModalPlant",
]

KINEMATIC_QUANTITIES = ("displacement", "velocity", "acceleration")
#: force-type signals (integral force feedback needs one of these)
FORCE_QUANTITIES = ("force", "strain", "charge", "voltage")
PLANT_QUANTITIES = KINEMATIC_QUANTITIES + FORCE_QUANTITIES


def _ro(a) -> np.ndarray:
    a = np.array(a, dtype=float, order="C")
    a.flags.writeable = False
    return a


def _feedthrough(value, p: int, m: int) -> np.ndarray:
    from .._validation import check_array

    D = check_array("feedthrough", value, f"a {p} x {m} feedthrough matrix", finite=False)
    if D.size != p * m:
        raise ValueError(f"feedthrough must be a {p} x {m} matrix (outputs x inputs), got "
                         f"shape {D.shape}")
    return D.reshape(p, m)


@dataclass(frozen=True, eq=False)
class ModalPlant:
    """A structure seen from its actuators and sensors, in modal form.

    Parameters
    ----------
    omega : array_like, shape (m,)
        Undamped natural frequencies omega_i [rad/s] (> 0).
    damping_ratios : array_like, shape (m,)
        Modal damping ratios zeta_i [-] (>= 0).
    input_matrix : array_like, shape (m, n_in)
        Row i: b_i, the modal force of each actuator's unit command.
    output_matrix : array_like, shape (n_out, m)
        Column i: c_i, the sensor signal per unit modal coordinate q_i.
    feedthrough : array_like, shape (n_out, n_in), optional
        D (quasi-static contribution of omitted modes, the stiffness of a
        force sensor, the capacitance term of a piezo patch); default 0.
    quantity : str
        Sensor quantity: 'displacement', 'velocity', 'acceleration' (k = 0,
        1, 2) or a force-type signal 'force', 'strain', 'charge', 'voltage'
        (k = 0).
    """

    omega: np.ndarray
    damping_ratios: np.ndarray
    input_matrix: np.ndarray
    output_matrix: np.ndarray
    feedthrough: np.ndarray | None = None
    quantity: str = "displacement"
    names: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        from .._validation import check_array

        w = np.atleast_1d(check_array("omega", self.omega, "natural frequencies > 0 rad/s",
                                      ndim=(0, 1), finite=False))
        m = w.size
        if m == 0 or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ValueError(f"omega must be natural frequencies > 0 rad/s, got {w.tolist()} "
                             "(a non-positive stiffness gives omega^2 <= 0)")
        z = check_array("damping_ratios", self.damping_ratios, f"one damping ratio or {m}",
                        ndim=(0, 1), finite=False)
        if z.size not in (1, m):
            raise ValueError(f"damping_ratios must be one ratio or {m} (one per mode), got "
                             f"{z.size}")
        z = np.broadcast_to(z, (m,))
        if not np.all(np.isfinite(z)) or np.any(z < 0):
            raise ValueError(f"damping_ratios must be >= 0, got {z.tolist()}")
        B = check_array("input_matrix", self.input_matrix, "a modal input matrix (modes x "
                        "inputs)", finite=False)
        B = B.reshape(m, -1) if B.ndim < 2 else B
        C = check_array("output_matrix", self.output_matrix, "a modal output matrix "
                        "(outputs x modes)", finite=False)
        C = C.reshape(-1, m) if C.ndim < 2 else C
        if B.shape[0] != m:
            raise ValueError(f"input_matrix must have {m} rows (one per mode), got shape "
                             f"{B.shape}")
        if C.shape[1] != m:
            raise ValueError(f"output_matrix must have {m} columns (one per mode), got "
                             f"shape {C.shape}")
        D = np.zeros((C.shape[0], B.shape[1])) if self.feedthrough is None else \
            _feedthrough(self.feedthrough, C.shape[0], B.shape[1])
        for name, a in (("input_matrix", B), ("output_matrix", C), ("feedthrough", D)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be finite")
        object.__setattr__(self, "omega", _ro(w))
        object.__setattr__(self, "damping_ratios", _ro(z))
        object.__setattr__(self, "input_matrix", _ro(B))
        object.__setattr__(self, "output_matrix", _ro(C))
        object.__setattr__(self, "feedthrough", _ro(D))
        object.__setattr__(self, "quantity",
                           check_choice("quantity", self.quantity, PLANT_QUANTITIES))

    # ------------------------------------------------------------ constructors
    @classmethod
    def from_residues(cls, residues, omega, damping_ratios, feedthrough: float = 0.0,
                      quantity: str = "displacement") -> ModalPlant:
        """SISO plant ``G(s) = s^k sum_i r_i / (s^2 + 2 zeta_i omega_i s + omega_i^2) + D``.

        Parameters
        ----------
        residues : array_like, shape (m,)
            r_i = c_i b_i [signal per N per (rad/s)^2 for k = 0].
        omega, damping_ratios : array_like, shape (m,)
            [rad/s], [-].
        feedthrough : float
            D.
        quantity : str
            See the class.
        """
        r = np.atleast_1d(np.asarray(residues, dtype=float))
        b = np.sqrt(np.abs(r))
        c = np.where(r < 0, -b, b)
        return cls(omega, damping_ratios, b[:, None], c[None, :], [[feedthrough]], quantity)

    @classmethod
    def from_model(cls, model, actuator=1, sensor=None, quantity: str = "displacement",
                   n_modes: int | None = None) -> ModalPlant:
        """Point forces at ``actuator`` node(s), ``quantity`` at ``sensor`` node(s).

        Mass-normalised modes of the model (eq. 18): ``b_i = phi_i(q)``,
        ``c_i = phi_i(r)``; damping ratios from the model's damping. Without
        a feed-through (truncation is the caller's choice of ``n_modes``).
        """
        from .._validation import check_nodes
        from ..models.protocol import check_model

        check_choice("quantity", quantity, KINEMATIC_QUANTITIES)
        n = check_model("model", model).n_nodes
        q = check_nodes("actuator", actuator, n)
        r = check_nodes("sensor", n if sensor is None else sensor, n)
        from ..models.modal import modes_with_rows

        dq, dr = [model.dof(a) for a in q], [model.dof(s) for s in r]
        modes = modes_with_rows(model, None, np.unique(dq + dr))   # only these rows needed
        if n_modes is not None:
            modes = modes[: check_int("n_modes", n_modes, 1, modes.count)]
        B = modes.rows(dq).T                                          # (m, n_in)
        C = modes.rows(dr)                                            # (n_out, m)
        zeta = np.asarray(model.damping_ratios(modes), dtype=float)
        return cls(modes.omega, zeta, B, C, None, quantity)

    @classmethod
    def from_state_space(cls, system: StateSpace, quantity: str | None = None) -> ModalPlant:
        """A modal-form StateSpace (states ``[q, q']``, e.g. :func:`beamavc.lti.plant.plant`,
        with transducers too) as a ModalPlant.

        Parameters
        ----------
        system : StateSpace
            Continuous, with ``modes`` and ``damping_ratios`` (modal form),
            a displacement-type output (C acts on q only) plus feed-through.
        quantity : str, optional
            The output's quantity; default the force-type quantity of its
            output channels ('force' of an
            :class:`~beamavc.transducers.ActiveStrut`, 'charge' of a patch),
            else ``system.quantity``.
        """
        if not isinstance(system, StateSpace) or system.modes is None or system.is_discrete:
            raise ValueError("system must be a continuous modal-form StateSpace (states "
                             "[q, q'], with modes), e.g. beamavc.lti.plant.plant(...)")
        w = np.asarray(system.modes.omega, dtype=float)
        m = w.size
        C = np.asarray(system.C)
        if np.any(C[:, m:] != 0):
            raise ValueError("system must have a displacement-type output (C on q only); "
                             "build it with quantity='displacement' and differentiate with "
                             "with_quantity()")
        if quantity is None:
            # a force-type sensor (an active strut's force, a patch's charge) keeps its word
            kinds = {getattr(c, "quantity", None) for c in (system.outputs or ())}
            q = kinds.pop() if len(kinds) == 1 and kinds <= set(FORCE_QUANTITIES) else \
                system.quantity
        else:
            q = quantity
        return cls(w, np.asarray(system.damping_ratios, dtype=float), np.asarray(system.B)[m:],
                   C[:, :m], np.asarray(system.D), q if q in PLANT_QUANTITIES else
                   "displacement")

    # ------------------------------------------------------------ properties
    @property
    def n_modes(self) -> int:
        return int(self.omega.size)

    @property
    def n_inputs(self) -> int:
        return int(self.input_matrix.shape[1])

    @property
    def n_outputs(self) -> int:
        return int(self.output_matrix.shape[0])

    @property
    def sensor_order(self) -> int:
        """k of s^k: 0 for displacement- and force-type, 1 velocity, 2 acceleration."""
        return KINEMATIC_QUANTITIES.index(self.quantity) \
            if self.quantity in KINEMATIC_QUANTITIES else 0

    @property
    def residues(self) -> np.ndarray:
        """r_i = c_i b_i^T, shape (m, n_out, n_in) (displacement-type)."""
        return np.einsum("pi,im->ipm", self.output_matrix, self.input_matrix)

    def replace(self, **changes) -> ModalPlant:
        return replace(self, **changes)

    def with_quantity(self, quantity: str) -> ModalPlant:
        """The same modes seen by a sensor of another kinematic quantity.

        Raises
        ------
        ValueError
            If the plant has a feed-through (its derivative s D would make
            the plant improper) or is force-type.
        """
        q = check_choice("quantity", quantity, KINEMATIC_QUANTITIES)
        if q == self.quantity:
            return self
        if self.quantity in FORCE_QUANTITIES or np.any(self.feedthrough != 0):
            raise ValueError(f"quantity {q!r}: a {self.quantity} plant with a feed-through "
                             "cannot be differentiated into a proper plant")
        return replace(self, quantity=q)

    # ------------------------------------------------------------ responses
    def state_space(self, quantity: str | None = None) -> StateSpace:
        """Modal realisation, states ``[q_1..q_m, q_1'..q_m']``.

        ``quantity`` reads the same sensor as another kinematic quantity
        (see :meth:`with_quantity`).
        """
        if quantity is not None and quantity != self.quantity:
            return self.with_quantity(quantity).state_space()
        q = self.quantity
        k = KINEMATIC_QUANTITIES.index(q) if q in KINEMATIC_QUANTITIES else 0
        w, z = self.omega, self.damping_ratios
        m = w.size
        A = np.block([[np.zeros((m, m)), np.eye(m)],
                      [-np.diag(w ** 2), -np.diag(2 * z * w)]])
        B = np.vstack([np.zeros_like(self.input_matrix), self.input_matrix])
        Cm = self.output_matrix
        D = np.array(self.feedthrough)
        if k == 0:
            C = np.hstack([Cm, np.zeros_like(Cm)])
        elif k == 1:
            C = np.hstack([np.zeros_like(Cm), Cm])
        else:
            C = np.hstack([-Cm * w ** 2, -Cm * 2 * z * w])
            D = D + Cm @ self.input_matrix
        return StateSpace(A, B, C, D, quantity=q)

    def evaluate(self, s) -> np.ndarray:
        """G(s) at complex points, shape (len(s), n_out, n_in), from the modal sum."""
        s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
        w, z = self.omega, self.damping_ratios
        h = 1.0 / (s[:, None] ** 2 + 2 * z * w * s[:, None] + w ** 2)       # (F, m)
        G = np.einsum("fi,ipm->fpm", h, self.residues) * (s ** self.sensor_order)[:, None,
                                                                                  None]
        return G + self.feedthrough[None]

    def frequency_response(self, omega) -> np.ndarray:
        """G(j omega), shape (len(omega), n_out, n_in); omega [rad/s]."""
        return self.evaluate(1j * np.atleast_1d(np.asarray(omega, dtype=float)))

    def poles(self) -> np.ndarray:
        w, z = self.omega, self.damping_ratios
        r = np.sqrt((z * z - 1.0).astype(complex))
        return np.concatenate([w * (-z + r), w * (-z - r)])

    def undamped_zeros(self) -> np.ndarray:
        """Positive frequencies z [rad/s] of the zeros of the undamped SISO G (k = 0 part).

        ``D + sum_i r_i / (omega_i^2 - w^2) = 0`` solved as the finite
        transmission zeros of the undamped realisation (the factor s^k adds
        zeros at s = 0 only, not listed).
        """
        if self.n_inputs != 1 or self.n_outputs != 1:
            raise ValueError("undamped_zeros needs a SISO plant, got "
                             f"{self.n_outputs} x {self.n_inputs}")
        from ..lti.zeros import transmission_zeros

        und = replace(self, damping_ratios=np.zeros(self.n_modes), quantity="displacement"
                      if self.quantity in KINEMATIC_QUANTITIES else self.quantity)
        zz = transmission_zeros(und.state_space())
        scale = float(np.max(self.omega))
        zz = zz[np.abs(zz.real) <= 1e-7 * scale]
        pos = np.sort(np.abs(zz.imag[zz.imag > 1e-9 * scale]))
        return pos

    def describe(self) -> dict:
        return {"kind": "modal plant", "n_modes": self.n_modes, "n_inputs": self.n_inputs,
                "n_outputs": self.n_outputs, "quantity": self.quantity,
                "frequencies_hz": (self.omega / (2 * np.pi)).tolist(),
                "damping_ratios": self.damping_ratios.tolist()}

