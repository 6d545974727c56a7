"""The result object of a time simulation."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .._display import displayed

__all__ = ["SimulationResult"]


def _ro(a) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.flags.writeable = False
    return a


def _simulationresult_summary(r) -> list:
    return [
        ("duration_s", float(r.time_s[-1] - r.time_s[0]) if len(r.time_s) else None),
        ("n_samples", len(r.time_s)),
        ("method", r.method),
        ("stable", r.stable),
        ("growth_rate_per_s", r.growth_rate_per_s),
        ("diverged", r.diverged),
        ("actuator_node", r.actuator_node),
        ("sensor_node", r.sensor_node),
        ("sensor_type", r.sensor_type),
        ("outputs", list(r.output_names) if r.is_bare_plant else None),
        ("gain", r.gain),
    ]


def _simulationresult_frame(r) -> list[dict]:
    """One row per sample: time, force, command, the sensor signal(s), node deflections
    (a bare plant: time and its named outputs)."""
    if r.is_bare_plant:
        y = np.asarray(r.outputs)
        names = [str(n) for n in r.output_names] or [f"y{j + 1}" for j in range(y.shape[1])]
        return [{"time_s": float(t), **{n: float(y[k, j]) for j, n in enumerate(names)}}
                for k, t in enumerate(r.time_s)]
    sens = np.asarray(r.sensor_signal)
    sens = sens.reshape(sens.shape[0], -1) if sens.size else np.zeros((len(r.time_s), 0))
    y = np.asarray(r.displacements)
    names = r.nodes or range(1, y.shape[1] + 1)
    rows = []
    for k, t in enumerate(r.time_s):
        row = {"time_s": float(t), "force": float(r.force[k]), "command": float(r.command[k])}
        row.update({f"sensor_{j + 1}": float(sens[k, j]) for j in range(sens.shape[1])})
        row.update({f"y{n}": float(y[k, j]) for j, n in enumerate(names)})
        rows.append(row)
    return rows


@displayed(_simulationresult_summary, frame=_simulationresult_frame)
@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time response of the beam (open or closed loop).

    Arrays are read-only and evaluated on first access (the simulator keeps
    the exact solution in a compact modal form).

    Attributes
    ----------
    time_s : ndarray, shape (K,)
        Sample times ``t_k = k / fs`` [s] (exact multiples of the sample period).
    method : str
        How the response was computed, e.g. ``'modal'`` (eigen-decomposition
        of the closed loop), ``'stepping'`` (matrix-exponential recurrence,
        used when the eigenvectors are ill conditioned: the reason is
        appended), ``'rk4'`` (nonlinear actuator path).
    stable : bool
        False when the loop has a growing mode.
    growth_rate_per_s : float
        Largest real part of the loop's poles [1/s] (``ln|z| / Ts`` for a
        sampled loop); > 0 means unstable.
    diverged : bool
        True when the simulation was stopped early because the response of
        an unstable loop exceeded ``displacement_limit``; ``time_s`` then
        ends at ``stop_time_s``.
    actuator_node, sensor_node : int or None
        1-based nodes of the loop (None in open loop).
    sensor_type : str or None
    initial : InitialCondition
    metadata : dict
        Parameters of the run (plain data).
    poles : ndarray or None
        Eigenvalues of the simulated continuous-time state matrix [rad/s],
        both of each conjugate pair, as the simulator computed them for the
        response (the closed loop's poles, e.g. for
        :func:`beamavc.control.analysis.modal_damping.analyse_poles` without a second
        eigenvalue problem); None for sampled loops and the nonlinear path.
    outputs, states : ndarray or None
        A bare plant (``simulate`` of a StateSpace, a ``(plant, controller)``
        pair or a loop on a plant, which have no nodes): its outputs y, shape
        (K, p) (units ``output_units``), and states x, shape (K, n). None for
        a structural model, whose record is the node displacements etc.
    output_names, output_units : tuple of str
        A bare plant's output channels (empty for a structural model).
    gain : float or None
        A bare plant: the feedback gain g of ``u = w - g y`` (0 open loop; 1
        with a controller given as a system, ``u = w - K y``); None for a
        structural model (its loop is in ``metadata``).
    nodes : tuple of int
        The nodes (1-based, ascending) of the columns of ``displacements``,
        ``velocities`` and ``accelerations`` when only some are recorded
        (``simulate(..., nodes=...)``, or row-only modes of a large model);
        empty: every node 1..N.

    One record type for every ``simulate``: a bare plant's record was the
    separate ``PlantResponse`` (kept as an alias of this class); it holds
    ``outputs``/``states`` and ``is_bare_plant`` is True, and the node
    quantities (displacements, energies, force) raise AttributeError naming
    what it has instead.

    Notes
    -----
    Energies (section 4, eq. 16 and 25): kinetic ``T = 1/2 y'^T M y'``,
    potential ``V = 1/2 y^T K y``, dissipated ``int y'^T C y' dt``, supplied
    by the actuator ``int F_q y_q' dt``, and the work of the disturbances;
    ``T + V + dissipated = T(0) + V(0) + supplied + disturbance work``.
    The integrals are exact for the held inputs (Van Loan), not quadrature.
    """

    time_s: np.ndarray
    method: str
    stable: bool
    growth_rate_per_s: float
    diverged: bool
    stop_time_s: float | None
    actuator_node: int | None
    sensor_node: int | None
    sensor_type: str | None
    initial: object
    metadata: dict = field(default_factory=dict, repr=False)
    poles: np.ndarray | None = field(default=None, repr=False)
    _source: object = field(default=None, repr=False)
    outputs: np.ndarray | None = field(default=None, repr=False)
    states: np.ndarray | None = field(default=None, repr=False)
    output_names: tuple = ()
    output_units: tuple = ()
    gain: float | None = None
    nodes: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "time_s", _ro(self.time_s))
        if self.poles is not None:
            poles = np.array(self.poles, dtype=complex)
            poles.flags.writeable = False
            object.__setattr__(self, "poles", poles)
        for name in ("outputs", "states"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _ro(getattr(self, name)))
        object.__setattr__(self, "output_names", tuple(self.output_names))
        object.__setattr__(self, "output_units", tuple(self.output_units))
        object.__setattr__(self, "nodes", tuple(int(n) for n in self.nodes))

    @property
    def is_bare_plant(self) -> bool:
        """True for the record of a bare plant (``outputs`` and ``states``, no nodes)."""
        return self.outputs is not None and self._source is None

    @property
    def time(self) -> np.ndarray:
        """The sample instants [s]: ``time_s`` (the name of the earlier PlantResponse)."""
        return self.time_s

    # ------------------------------------------------------------- responses
    def _get(self, name):
        if self._source is None:
            raise AttributeError(f"the record of a bare plant has no {name} (no structural "
                                 "model: no nodes, masses or actuator force): read outputs "
                                 f"{list(self.output_names)} and states")
        val = self._source.get(name)
        if self.nodes and name in ("displacement", "velocity", "acceleration") and \
                np.shape(val)[1] != len(self.nodes):     # every node computed: keep some
            val = np.asarray(val)[:, [n - 1 for n in self.nodes]]
        return _ro(val)

    @property
    def n_samples(self) -> int:
        return int(self.time_s.size)

    @cached_property
    def displacements(self) -> np.ndarray:
        """y_1..y_N [m], shape (K, N) (the columns of :attr:`nodes` when only some are
        recorded)."""
        return self._get("displacement")

    @cached_property
    def velocities(self) -> np.ndarray:
        """y_1'..y_N' [m/s], shape (K, N)."""
        return self._get("velocity")

    @cached_property
    def accelerations(self) -> np.ndarray:
        """y_1''..y_N'' [m/s^2], shape (K, N) (impulses excluded)."""
        return self._get("acceleration")

    @cached_property
    def force(self) -> np.ndarray:
        """Force the actuator applies to the beam [N], shape (K,) (zero in open loop)."""
        return self._get("force")

    @cached_property
    def command(self) -> np.ndarray:
        """Controller output (actuator command) [N], shape (K,)."""
        return self._get("command")

    @cached_property
    def sensor_signal(self) -> np.ndarray:
        """Signal the controller reads (with sensor noise, if any), shape (K,)."""
        return self._get("sensor")

    @cached_property
    def tip_displacement(self) -> np.ndarray:
        """y_N [m], shape (K,)."""
        return self._get("tip_displacement")

    @property
    def tip_velocity(self) -> np.ndarray:
        """y_N' [m/s]."""
        if hasattr(self._source, "tip_velocity"):          # row-only modes: the tip's row
            return _ro(self._source.tip_velocity())
        if self.nodes:
            return self.velocities[:, self.nodes.index(int(self.metadata["tip_node"]))]
        return self.velocities[:, -1]

    @cached_property
    def kinetic_energy(self) -> np.ndarray:
        """1/2 y'^T M y' [J]."""
        return self._get("kinetic")

    @cached_property
    def potential_energy(self) -> np.ndarray:
        """1/2 y^T K y [J]."""
        return self._get("potential")

    @cached_property
    def dissipated_energy(self) -> np.ndarray:
        """int_0^t y'^T C y' dt [J] (passive damping)."""
        return self._get("dissipated")

    @cached_property
    def supplied_energy(self) -> np.ndarray:
        """int_0^t F_q y_q' dt [J]: work of the actuator on the beam (negative = it damps)."""
        return self._get("supplied")

    @cached_property
    def disturbance_work(self) -> np.ndarray:
        """Work of the disturbance forces (incl. gravity and impulses) [J]."""
        return self._get("disturbance_work")

    @property
    def energy(self) -> np.ndarray:
        """Mechanical energy T + V [J]."""
        return self.kinetic_energy + self.potential_energy

    @property
    def energy_balance_error(self) -> np.ndarray:
        """``T + V + dissipated - (E(0) + supplied + disturbance work)`` [J] (should be ~0).

        E(0) is the energy before any impulse at t = 0 (that impulse's work
        is part of ``disturbance_work[0]``).
        """
        e, work = self.energy, self.disturbance_work
        return e + self.dissipated_energy - (e[0] - work[0] + self.supplied_energy + work)

    # ----------------------------------------------------------------- export
    def csv_header(self) -> list[str]:
        """``time_s, y1_m..yN_m, force_N, v1_mps..vN_mps, ..., energies`` (a loop with m
        actuators: ``force1_N..forcem_N``, in the order of its actuators)."""
        nodes = self.nodes or range(1, self.displacements.shape[1] + 1)
        f = np.asarray(self.force)
        forces = ["force_N"] if f.ndim == 1 else [f"force{j}_N" for j in range(1, f.shape[1] + 1)]
        return (["time_s"] + [f"y{i}_m" for i in nodes] + forces
                + [f"v{i}_m_per_s" for i in nodes]
                + [f"a{i}_m_per_s2" for i in nodes]
                + ["kinetic_J", "potential_J", "dissipated_J", "supplied_J"])

    def to_csv_rows(self):
        """Rows matching :meth:`csv_header` (floats)."""
        return [row for rows in self.iter_csv_rows() for row in rows]

    def iter_csv_rows(self, chunk: int = 4096):
        """Blocks of at most ``chunk`` rows of :meth:`to_csv_rows` (to stream a long record)."""
        cols = (self.time_s, self.displacements, self.force, self.velocities,
                self.accelerations, self.kinetic_energy, self.potential_energy,
                self.dissipated_energy, self.supplied_energy)
        for i in range(0, self.time_s.size, chunk):
            yield np.column_stack([c[i:i + chunk] for c in cols]).tolist()

    def summary(self, threshold: float = 0.05) -> dict:
        """Metrics of the tip response and the force (see :mod:`beamavc.metrics`)."""
        from ..metrics import response_summary

        return response_summary(self, threshold=threshold)

    def plot(self, ax=None, **kwargs):
        """Tip displacement vs time (:func:`beamavc.plots.simulation.plot_response`)."""
        from ..plots.simulation import plot_response

        return plot_response(self, ax=ax, **kwargs)
