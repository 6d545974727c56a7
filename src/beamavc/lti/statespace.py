"""State-space form of the beam (eq. 25) with actuators and sensors at nodes.

Two realisations of the same plant:

* ``form='modal'`` (default): states ``[q_1..q_m, q_1'..q_m']`` of the
  mass-normalised modal coordinates y = V q (eq. 18). For proportional
  damping (Rayleigh or modal) this is exact, block-structured and well
  conditioned at any N; truncation to the lowest m modes is natural.
* ``form='physical'``: states ``[y, y']`` as in eq. 25,
  ``x1' = x2, x2' = M^-1 F - M^-1 C x2 - M^-1 K x1`` (dense; for small N,
  Simulink-style comparisons and tests).

Sensor quantity k (section 3.1): displacement (k = 0), velocity (k = 1) or
acceleration (k = 2) of the sensor node(s). The acceleration output has a
direct feed-through D = V_r V_q^T (= (M^-1)_{rq} for the full modal set).

Nodes are numbered as in the paper: 1 next to the clamp, N at the free end.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._arrays import readonly
from .._display import displayed
from .._validation import check_choice, check_int

__all__ = [
    "QUANTITIES",
    "StateSpace",
    "quantity_order",
]

QUANTITIES = ("displacement", "velocity", "acceleration")
FORMS = ("modal", "physical")


def quantity_order(quantity: str | int) -> int:
    """Sensor exponent k of s^k: 0, 1, 2 for displacement, velocity, acceleration."""
    if isinstance(quantity, (int, np.integer)) and not isinstance(quantity, bool):
        return check_int("quantity", quantity, 0, 2)
    return QUANTITIES.index(check_choice("quantity", quantity, QUANTITIES))


def _statespace_summary(s) -> list:
    """A summary of a plant (no matrices: a notebook shows this, not arrays)."""
    modes = getattr(s, "modes", None)
    f = None if modes is None else np.asarray(modes.omega) / (2 * np.pi)
    return [
        ("time", "continuous" if s.dt is None else f"discrete, dt = {s.dt:g} s"),
        ("states", s.n_states), ("inputs", s.n_inputs), ("outputs", s.n_outputs),
        ("input_names", list(s.input_names) if s.input_names else None),
        ("output_names", list(s.output_names) if s.output_names else None),
        ("quantity", s.quantity or None),
        ("modes", None if f is None else len(f)),
        ("lowest_mode_hz", None if f is None or not len(f) else float(f[0])),
        ("highest_mode_hz", None if f is None or not len(f) else float(f[-1])),
    ]


@displayed(_statespace_summary)
@dataclass(frozen=True, eq=False)
class StateSpace:
    """A continuous (``dt=None``) or discrete LTI system x' = A x + B u, y = C x + D u.

    Attributes
    ----------
    A, B, C, D : ndarray
        Read-only system matrices (SI units: inputs in N, outputs in m,
        m/s or m/s^2 as the sensor quantity says). ``A=None`` with ``modes``
        and ``damping_ratios``: the modal state matrix ``[[0, I], [-Omega^2,
        -2 Z Omega]]``, kept implicit (:attr:`modal_form`) and formed only when
        ``A`` is read; the modal paths (:meth:`evaluate`, :meth:`times_state`,
        the loop kernels) never form it, so a plant of 10^4 modes holds
        O(modes) numbers besides B and C, not 4 10^8.
    dt : float or None
        Sampling period [s] for a discrete system, None if continuous.
    input_nodes, output_nodes : tuple of int
        1-based nodes of the actuators and sensors (empty if not a beam plant).
    quantity : str
        Sensor quantity of the outputs.
    modes : Modes or None
        The modal data of a ``form='modal'`` realisation (states
        ``[q, q']``), else None.
    damping_ratios : ndarray or None
        zeta_n of those modes.
    inputs, outputs : tuple of Channel
        Name, quantity and unit of each input and output (empty when not
        known); see :class:`beamavc.transducers.Channel`.
    input_names, output_names, state_names : tuple of str
        Signal names (default: ``F1`` for a force at node 1, ``y5``/``v5``/
        ``a5`` for the displacement/velocity/acceleration of node 5, ``q1``
        ... ``dq1`` ... for modal states, ``u1``/``y1``/``x1`` otherwise).
    input_units, output_units : tuple of str
        SI units of the signals (default from the quantity: N in, m, m/s or
        m/s^2 out; empty when unknown).
    parameters : dict or None
        Description of the model the plant came from (``model.describe()``),
        written into exported files.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float | None = None
    input_nodes: tuple[int, ...] = ()
    output_nodes: tuple[int, ...] = ()
    quantity: str = ""
    modes: object = None
    damping_ratios: np.ndarray | None = field(default=None, repr=False)
    inputs: tuple = field(default=(), repr=False)
    outputs: tuple = field(default=(), repr=False)
    input_names: tuple[str, ...] | None = field(default=None, repr=False)
    output_names: tuple[str, ...] | None = field(default=None, repr=False)
    input_units: tuple[str, ...] | None = field(default=None, repr=False)
    output_units: tuple[str, ...] | None = field(default=None, repr=False)
    state_names: tuple[str, ...] | None = field(default=None, repr=False)
    parameters: dict | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        implicit = self.__dict__.get("_A") is None
        if implicit:
            if self.modes is None or self.damping_ratios is None or self.dt is not None:
                raise ValueError("A must be a square matrix (A=None only for a continuous "
                                 "modal realisation: give modes and damping_ratios)")
            w = np.asarray(self.modes.omega, dtype=float)
            z = np.asarray(self.damping_ratios, dtype=float)
            if z.shape != w.shape:
                raise ValueError(f"damping_ratios must have one entry per mode ({w.size}), "
                                 f"got {z.size}")
            object.__setattr__(self, "damping_ratios", readonly(z))
        for name in "BCD" if implicit else "ABCD":
            object.__setattr__(self, name, readonly(np.atleast_2d(getattr(self, name))))
        n = 2 * self.modes.count if implicit else self.A.shape[0]
        m, p = self.B.shape[1], self.C.shape[0]
        a_shape = (n, n) if implicit else self.A.shape
        if a_shape != (n, n) or self.B.shape != (n, m) or self.C.shape != (p, n) \
                or self.D.shape != (p, m):
            raise ValueError(f"inconsistent state-space shapes A{a_shape} B{self.B.shape} "
                             f"C{self.C.shape} D{self.D.shape}")
        from .._signals import default_signals

        for name, value in default_signals(self).items():
            if value is not None and len(value) != {"input": m, "output": p,
                                                    "state": n}[name.split("_")[0]]:
                raise ValueError(f"{name} must have one entry per "
                                 f"{name.split('_')[0]}, got {len(value)}")
            object.__setattr__(self, name, value)

    def replace(self, **changes) -> StateSpace:
        """A copy with some fields changed (``dataclasses.replace``); an implicit modal
        state matrix (:attr:`modal_form`) stays implicit unless ``A`` is changed."""
        from dataclasses import replace

        if self.modal_form and "A" not in changes:
            changes["A"] = None
        return replace(self, **changes)

    def select(self, inputs=None, outputs=None) -> StateSpace:
        """The subsystem from some inputs to some outputs (the same states).

        Parameters
        ----------
        inputs, outputs : int, str or sequence of them, optional
            Channels, 1-based numbers or names (:attr:`input_names` /
            :attr:`output_names`), in the order wanted; default all.

        Returns
        -------
        StateSpace
            B, C, D and every per-channel tuple (nodes, channels, names,
            units) cut to the channels chosen; states, modes and parameters
            kept.
        """
        qi = _channel_indices("inputs", inputs, self.n_inputs, self.input_names)
        ri = _channel_indices("outputs", outputs, self.n_outputs, self.output_names)

        def cut(values, idx):
            return values if not values else tuple(values[i] for i in idx)

        return self.replace(B=self.B[:, qi], C=self.C[ri], D=self.D[np.ix_(ri, qi)],
                            input_nodes=cut(self.input_nodes, qi),
                            output_nodes=cut(self.output_nodes, ri),
                            inputs=cut(self.inputs, qi), outputs=cut(self.outputs, ri),
                            input_names=cut(self.input_names, qi),
                            output_names=cut(self.output_names, ri),
                            input_units=cut(self.input_units, qi),
                            output_units=cut(self.output_units, ri))

    def to_mat(self, path, **kwargs):
        """Write the plant to a MATLAB .mat file (see :func:`beamavc.io.plant_export.write_mat`)."""
        from ..io.plant_export import write_mat

        return write_mat(self, path, **kwargs)

    def to_npz(self, path, **kwargs):
        """Write the plant to a NumPy .npz file (see :func:`beamavc.io.plant_export.write_npz`)."""
        from ..io.plant_export import write_npz

        return write_npz(self, path, **kwargs)

    @property
    def modal_form(self) -> bool:
        """True when A is the implicit modal state matrix of ``modes`` and
        ``damping_ratios`` (built with ``A=None``; formed only when read)."""
        return "_implicit_A" in self.__dict__ or self.__dict__.get("_A") is None

    @property
    def n_states(self) -> int:
        if self.modal_form:
            return 2 * self.modes.count
        return self.A.shape[0]

    def times_state(self, X) -> np.ndarray:
        """X A for rows X (r, n_states), without forming A in modal form [1/s]."""
        X = np.asarray(X)
        if not self.modal_form:
            return X @ self.A
        w = np.asarray(self.modes.omega, dtype=float)
        c = 2.0 * self.damping_ratios * w
        m = w.size
        X1, X2 = X[:, :m], X[:, m:]
        return np.hstack([-X2 * w ** 2, X1 - X2 * c])

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    @property
    def is_discrete(self) -> bool:
        return self.dt is not None

    def _modal_structure(self) -> bool:
        """A is the modal state matrix of ``modes`` and ``damping_ratios`` (implicit, or
        given and equal to it exactly, e.g. a modal plant read back from its file)."""
        if self.modal_form:
            return True
        if "_modal_A" not in self.__dict__:
            ok = False
            if self.dt is None and self.modes is not None and self.damping_ratios is not None \
                    and self.n_states == 2 * self.modes.count \
                    and np.size(self.damping_ratios) == self.modes.count:
                ok = bool(np.array_equal(self.A, StateSpace(
                    None, self.B, self.C, self.D, modes=self.modes,
                    damping_ratios=self.damping_ratios).A))
            self.__dict__["_modal_A"] = ok
        return self.__dict__["_modal_A"]

    def _modal_evaluate(self, s: np.ndarray) -> np.ndarray:
        """C (s I - A)^-1 B for the implicit modal A: per mode the 2 x 2 resolvent
        ``[[s + c, 1], [-w^2, s]] / (s^2 + c s + w^2)`` (c = 2 zeta w), O(modes) per
        point and channel pair, shape (len(s), p, m)."""
        w = np.asarray(self.modes.omega, dtype=float)
        c = 2.0 * self.damping_ratios * w
        k = w.size
        C1, C2 = self.C[:, :k], self.C[:, k:]
        B1, B2 = self.B[:k], self.B[k:]
        out = np.empty((s.size, self.C.shape[0], self.B.shape[1]), dtype=complex)
        for lo in range(0, s.size, 64):
            si = s[lo:lo + 64, None]
            inv = 1.0 / (si * si + c * si + w * w)                        # (F, k)
            # C1 x1 + C2 x2, x1 = ((s + c) B1 + B2) / d, x2 = (s B2 - w^2 B1) / d
            t11 = (si + c) * inv
            t22 = si * inv
            out[lo:lo + 64] = (np.einsum("pk,fk,km->fpm", C1, t11, B1)
                               + np.einsum("pk,fk,km->fpm", C1, inv, B2)
                               + np.einsum("pk,fk,km->fpm", C2, t22, B2)
                               - np.einsum("pk,fk,km->fpm", C2, inv * w * w, B1))
        return out

    def poles(self) -> np.ndarray:
        """Eigenvalues of A (rad/s for continuous, z for discrete systems)."""
        return np.linalg.eigvals(self.A)

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """G(j omega) = C (j omega I - A)^-1 B + D, shape (len(omega), p, m).

        ``G(e^{j omega dt})`` for a discrete system; see :meth:`evaluate`.

        Parameters
        ----------
        omega : array_like
            Angular frequencies [rad/s].
        """
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        return self.evaluate(np.exp(1j * w * self.dt) if self.is_discrete else 1j * w)

    def evaluate(self, s) -> np.ndarray:
        """G(s) = C (s I - A)^-1 B + D at complex points s, shape (len(s), p, m).

        Solved through an eigen-decomposition of A when it is well
        conditioned, else by one linear solve per point. A system without
        states gives D at every point.

        Parameters
        ----------
        s : array_like, complex
            Laplace variable [rad/s] (or z for a discrete system).
        """
        s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
        G = np.broadcast_to(self.D, (s.size,) + self.D.shape).astype(complex)
        n = self.n_states
        if n == 0:
            return G
        if self._modal_structure():
            return G + self._modal_evaluate(s)
        lam, X = np.linalg.eig(self.A)
        if np.linalg.cond(X) < 1e8:
            Bt = np.linalg.solve(X, self.B)
            Ct = self.C @ X
            return G + np.einsum("pk,fk,km->fpm", Ct, 1.0 / (s[:, None] - lam[None, :]), Bt)
        # defective or near-defective A
        return G + np.stack([self.C @ np.linalg.solve(si * np.eye(n) - self.A, self.B)
                             for si in s])

    def to_scipy(self):
        """``scipy.signal.StateSpace`` (``dlti`` when discrete)."""
        from scipy import signal

        if self.is_discrete:
            return signal.StateSpace(self.A, self.B, self.C, self.D, dt=self.dt)
        return signal.StateSpace(self.A, self.B, self.C, self.D)

    def to_control(self):
        """``control.StateSpace`` (python-control must be installed: ``pip install control``)."""
        try:
            import control
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("to_control() needs python-control: pip install 'beamavc[control]'"
                              ) from exc
        return control.ss(self.A, self.B, self.C, self.D, *(() if self.dt is None else (self.dt,)),
                          inputs=_control_names(self.input_names),
                          outputs=_control_names(self.output_names),
                          states=_control_names(self.state_names))


class _StateMatrix:
    """``StateSpace.A``: the matrix given, or the modal state matrix of ``modes`` and
    ``damping_ratios`` (given ``A=None``), formed and kept on first read."""

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        A = obj.__dict__.get("_A")
        if A is None:
            from .._memory import check_memory, estimate_dense

            w = np.asarray(obj.modes.omega, dtype=float)
            z = np.asarray(obj.damping_ratios, dtype=float)
            m = w.size
            check_memory(f"the dense state matrix A of a modal plant of {2 * m} states",
                         estimate_dense(2 * m, copies=2),
                         "use the modal paths (frequency responses, loop analyses, .npz "
                         "plant files), which never form it, or fewer modes (n_modes)")
            A = np.block([[np.zeros((m, m)), np.eye(m)],
                          [-np.diag(w ** 2), -np.diag(2 * z * w)]])
            obj.__dict__["_A"] = readonly(A)
            obj.__dict__["_implicit_A"] = True
        return obj.__dict__["_A"]

    def __set__(self, obj, value):
        obj.__dict__["_A"] = value


#: set after the dataclass is made, so that the generated __init__ and
#: dataclasses.replace go through it (A=None: implicit modal state matrix)
StateSpace.A = _StateMatrix()


def _control_names(names) -> list[str]:
    """Signal names python-control accepts: a '.' (its subsystem separator, e.g. in
    'force at 0.25 m') becomes '_'; a name made equal to another gets a '#k' suffix.
    Our own names (``input_names`` ...) are unchanged."""
    out, seen = [], set()
    for n in names:
        c = str(n).replace(".", "_")
        base, k = c, 2
        while c in seen:
            c, k = f"{base}#{k}", k + 1
        seen.add(c)
        out.append(c)
    return out


#: moved to :mod:`.plant`, :mod:`.second_order` and :mod:`.zeros` (issue 27); still
#: importable from here
_MOVED_NAMES = {
    **dict.fromkeys(("PlantMatrices", "plant", "plant_matrices", "second_order",
                     "second_order_system", "transducer_matrices"), "plant"),
    **dict.fromkeys(("SecondOrderSystem", "REFINED_BYTES", "SPLIT_MIN_DOF"), "second_order"),
    **dict.fromkeys(("transmission_zeros", "PoleZeroMap", "pole_zero_map", "zero_residuals",
                     "ZERO_RESIDUAL_LIMIT"), "zeros"),
}


def __getattr__(name: str):
    if name in _MOVED_NAMES:
        import importlib

        return getattr(importlib.import_module(f".{_MOVED_NAMES[name]}", __package__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _channel_indices(name: str, chosen, count: int, names) -> list[int]:
    """0-based indices of the channels ``chosen`` (1-based numbers or names; None: all)."""
    if chosen is None:
        return list(range(count))
    items = [chosen] if isinstance(chosen, (int, str, np.integer)) else list(chosen)
    if not items:
        raise ValueError(f"{name} must name at least one of the {count} channels, got none")
    out = []
    for v in items:
        if isinstance(v, str):
            if not names or v not in names:
                raise ValueError(f"{name}: no channel named {v!r}; the channels are "
                                 f"{', '.join(names or ()) or 'unnamed'}"[:240])
            out.append(list(names).index(v))
        elif isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 1 <= v <= count:
            out.append(int(v) - 1)
        else:
            raise ValueError(f"{name} must be channel numbers 1..{count} or channel names, "
                             f"got {v!r}")
    if len(set(out)) != len(out):
        raise ValueError(f"{name}: each channel once, got {items!r}")
    return out
