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

from ._validation import check_choice, check_int, check_nodes

__all__ = ["StateSpace", "plant", "transmission_zeros", "QUANTITIES", "quantity_order"]

QUANTITIES = ("displacement", "velocity", "acceleration")
FORMS = ("modal", "physical")


def quantity_order(quantity: str | int) -> int:
    """Sensor exponent k of s^k: 0, 1, 2 for displacement, velocity, acceleration."""
    if isinstance(quantity, (int, np.integer)) and not isinstance(quantity, bool):
        return check_int("quantity", quantity, 0, 2)
    return QUANTITIES.index(check_choice("quantity", quantity, QUANTITIES))


def _ro(a) -> np.ndarray:
    a = np.array(a, dtype=float, order="C")
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class StateSpace:
    """A continuous (``dt=None``) or discrete LTI system x' = A x + B u, y = C x + D u.

    Attributes
    ----------
    A, B, C, D : ndarray
        Read-only system matrices (SI units: inputs in N, outputs in m,
        m/s or m/s^2 as the sensor quantity says).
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

    def __post_init__(self) -> None:
        for name in "ABCD":
            object.__setattr__(self, name, _ro(np.atleast_2d(getattr(self, name))))
        n, m, p = self.A.shape[0], self.B.shape[1], self.C.shape[0]
        if self.A.shape != (n, n) or self.B.shape != (n, m) or self.C.shape != (p, n) \
                or self.D.shape != (p, m):
            raise ValueError(f"inconsistent state-space shapes A{self.A.shape} B{self.B.shape} "
                             f"C{self.C.shape} D{self.D.shape}")

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    @property
    def is_discrete(self) -> bool:
        return self.dt is not None

    def poles(self) -> np.ndarray:
        """Eigenvalues of A (rad/s for continuous, z for discrete systems)."""
        return np.linalg.eigvals(self.A)

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """G(j omega) = C (j omega I - A)^-1 B + D, shape (len(omega), p, m).

        Solved through an eigen-decomposition of A when it is well
        conditioned, else by one linear solve per frequency.

        Parameters
        ----------
        omega : array_like
            Angular frequencies [rad/s].
        """
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        s = np.exp(1j * w * self.dt) if self.is_discrete else 1j * w
        lam, X = np.linalg.eig(self.A)
        if np.linalg.cond(X) < 1e8:
            Bt = np.linalg.solve(X, self.B)
            Ct = self.C @ X
            G = np.einsum("pk,fk,km->fpm", Ct, 1.0 / (s[:, None] - lam[None, :]), Bt)
        else:  # pragma: no cover - defective or near-defective A
            n = self.n_states
            G = np.stack([self.C @ np.linalg.solve(si * np.eye(n) - self.A, self.B) for si in s])
        return G + self.D[None, :, :]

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
        return control.ss(self.A, self.B, self.C, self.D, *(() if self.dt is None else (self.dt,)))


def plant(model, actuator=1, sensor=None, quantity: str | int = "displacement",
          n_modes: int | None = None, form: str = "modal") -> StateSpace:
    """State-space model of the beam from actuator force(s) to sensor output(s).

    Parameters
    ----------
    model : LumpedBeam or FE model
        The structure (with its damping).
    actuator : int or sequence of int
        Node(s) q where a force acts (1..N); default 1, next to the clamp.
    sensor : int or sequence of int, optional
        Node(s) r that are measured (1..N); default N, the free end.
    quantity : {'displacement', 'velocity', 'acceleration'} or {0, 1, 2}
        Measured quantity s^k y_r.
    n_modes : int, optional
        Keep only the lowest ``n_modes`` modes (``form='modal'``); default all.
    form : {'modal', 'physical'}
        Realisation; see the module docstring.

    Returns
    -------
    StateSpace
        Inputs: forces [N]; outputs: displacement [m], velocity [m/s] or
        acceleration [m/s^2].
    """
    n_nodes = model.n_nodes
    q_nodes = check_nodes("actuator", actuator, n_nodes)
    r_nodes = check_nodes("sensor", n_nodes if sensor is None else sensor, n_nodes)
    k = quantity_order(quantity)
    form = check_choice("form", form, FORMS)
    qi = [model.dof(q) for q in q_nodes]
    ri = [model.dof(r) for r in r_nodes]
    meta = dict(input_nodes=q_nodes, output_nodes=r_nodes, quantity=QUANTITIES[k])
    if form == "modal":
        m = model.n_dof if n_modes is None else check_int("n_modes", n_modes, 1, model.n_dof)
        modes = model.modes(m)
        w = modes.omega
        z = model.damping.ratios(w)
        Vq = modes.shapes[qi, :]                       # (n_in, m)
        Vr = modes.shapes[ri, :]                       # (n_out, m)
        I, Z0 = np.eye(m), np.zeros((m, m))
        A = np.block([[Z0, I], [-np.diag(w ** 2), -np.diag(2 * z * w)]])
        B = np.vstack([np.zeros((m, len(qi))), Vq.T])
        if k == 0:
            C, D = np.hstack([Vr, np.zeros_like(Vr)]), np.zeros((len(ri), len(qi)))
        elif k == 1:
            C, D = np.hstack([np.zeros_like(Vr), Vr]), np.zeros((len(ri), len(qi)))
        else:
            C, D = np.hstack([-Vr * w ** 2, -Vr * (2 * z * w)]), Vr @ Vq.T
        return StateSpace(A, B, C, D, modes=modes, damping_ratios=z, **meta)
    if n_modes is not None:
        raise ValueError("n_modes applies to form 'modal' only")
    import scipy.linalg as sla

    n = model.n_dof
    M = _dense(model.mass_matrix)
    K = _dense(model.stiffness_matrix)
    Cd = _dense(model.damping_matrix)
    Minv_K = sla.solve(M, K, assume_a="pos")
    Minv_C = sla.solve(M, Cd, assume_a="pos")
    F = np.zeros((n, len(qi)))
    F[qi, np.arange(len(qi))] = 1.0
    Minv_F = sla.solve(M, F, assume_a="pos")
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_C]])
    B = np.vstack([np.zeros((n, len(qi))), Minv_F])
    S = np.zeros((len(ri), n))
    S[np.arange(len(ri)), ri] = 1.0
    if k == 0:
        C, D = np.hstack([S, np.zeros_like(S)]), np.zeros((len(ri), len(qi)))
    elif k == 1:
        C, D = np.hstack([np.zeros_like(S), S]), np.zeros((len(ri), len(qi)))
    else:
        C, D = S @ A[n:, :], S @ Minv_F
    return StateSpace(A, B, C, D, **meta)


def transmission_zeros(system: StateSpace, tol: float = 1e-9) -> np.ndarray:
    """Finite transmission zeros of a square system [rad/s].

    Finite generalised eigenvalues of the Rosenbrock pencil
    ``[[A, B], [C, D]] - s [[I, 0], [0, 0]]``; no transfer-function
    polynomials are formed, so this stays accurate for hundreds of states.

    Parameters
    ----------
    system : StateSpace
        Square (as many inputs as outputs), continuous.
    tol : float
        Generalised eigenvalues alpha/beta with ``|beta| <= tol |alpha|``
        (i.e. ``|s| >= 1/tol``) count as infinite.
    """
    import scipy.linalg as sla

    n, m, p = system.n_states, system.n_inputs, system.n_outputs
    if m != p:
        raise ValueError(f"transmission zeros need a square system, got {p} outputs "
                         f"x {m} inputs")
    P = np.block([[system.A, system.B], [system.C, system.D]])
    Q = np.zeros_like(P)
    Q[:n, :n] = np.eye(n)
    alpha, beta = sla.eigvals(P, Q, homogeneous_eigvals=True)
    finite = np.abs(beta) > tol * np.abs(alpha)
    return alpha[finite] / beta[finite]


def _dense(a) -> np.ndarray:
    return a.toarray() if hasattr(a, "toarray") else np.asarray(a)
