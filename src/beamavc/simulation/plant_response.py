"""Time response of a bare plant (e.g. one read from a file), open or closed loop.

:func:`beamavc.simulate` of a StateSpace, a ``(plant, controller)`` pair or a
FeedbackLoop on a bare plant comes here (:func:`simulate_plant`): a
first-order plant from :func:`beamavc.io.plants.read_plant` has no structural
model. The loop ``u = w - K y`` (a static gain g: the paper's velocity
feedback for a velocity output and g = T_D; or any controller) is closed by
the one closed-loop assembly
(:func:`beamavc.control.closed_loop.assemble_closed_loop`) and propagated by
the exact zero-order-hold discretisation (:func:`beamavc.lti.discretise.zoh`):
exact at the samples for inputs held constant over each step, stepped by the
one recurrence of the simulation engine (:func:`._engine.propagate`).
:func:`plant_response` is the earlier name (deprecated; it takes the time
grid itself and a static gain). The record is the one of every simulation,
:class:`~beamavc.simulation.result.SimulationResult` (``PlantResponse``, its
earlier type here, is an alias).
"""

from __future__ import annotations

import numpy as np

from .._arrays import readonly
from .result import SimulationResult

__all__ = ["PlantResponse", "plant_response", "simulate_bare_plant", "simulate_plant"]


#: the earlier name of a bare plant's record: it is the one record of ``simulate``
#: (:class:`~beamavc.simulation.result.SimulationResult`, ``outputs`` and ``states``
#: set, ``is_bare_plant`` True; ``time`` is ``time_s``)
PlantResponse = SimulationResult


def plant_response(system, time, inputs=None, initial_state=None, gain: float = 0.0
                   ) -> SimulationResult:
    """Deprecated: :func:`beamavc.simulate` of the plant (``simulate(system, duration,
    sample_rate, initial=x0, controller=gain, inputs=w)``); here the time grid itself.

    Parameters
    ----------
    system : StateSpace
        Continuous.
    time : array_like, shape (F,)
        Uniformly spaced instants [s], increasing.
    inputs : array_like, shape (F, m), optional
        External inputs w (held over each step); default zero.
    initial_state : array_like, shape (n,), optional
        x(0); default zero.
    gain : float
        Static output feedback ``u = w - gain y`` (SISO or a scalar times the
        identity for square plants); 0 = open loop.

    Returns
    -------
    SimulationResult
    """
    import warnings

    from .._validation import check_finite

    warnings.warn("plant_response is deprecated; use beamavc.simulate(plant, duration, "
                  "sample_rate, initial=x0, controller=gain, inputs=w)", DeprecationWarning,
                  stacklevel=2)
    from .._validation import check_array

    t = check_array("time", time, "instants [s]", finite=False).ravel()
    if t.size < 2 or not np.all(np.isfinite(t)):
        raise ValueError("time must hold at least two finite instants [s]")
    h = t[1] - t[0]
    if not h > 0 or np.max(np.abs(np.diff(t) - h)) > 1e-9 * max(abs(h), 1e-300) * t.size:
        raise ValueError("time must be uniformly spaced and increasing")
    g = check_finite("gain", gain)
    return simulate_plant(system, t, inputs, initial_state, g if g != 0.0 else None)


def simulate_plant(system, t, inputs=None, initial_state=None, controller=None
                   ) -> SimulationResult:
    """Response of a continuous plant on the uniform grid ``t`` [s] (behind
    :func:`beamavc.simulate` of a bare plant).

    Parameters
    ----------
    system : StateSpace
        Continuous.
    t : ndarray, shape (F,)
        Uniformly spaced instants [s] from 0 (checked by the caller).
    inputs : array_like, shape (F, m), optional
        External inputs w (held over each step); default zero.
    initial_state : array_like, shape (n,), optional
        x(0) of the plant (the controller starts at rest); default zero.
    controller : float, StateSpace or None
        ``u = w - K y``: a number g is K = g I (square plants), a StateSpace
        any controller from the p outputs to the m inputs; None = open loop.

    Returns
    -------
    SimulationResult
    """
    from ..control.closed_loop import assemble_closed_loop
    from ..control.protocol import static_gain
    from ..lti.discretise import zoh
    from ..lti.stability import LOOP_MARGIN, boundary_distance, is_stable
    from ..lti.statespace import StateSpace
    from ._engine import propagate

    if not isinstance(system, StateSpace):
        raise TypeError(f"system must be a StateSpace, got {type(system).__name__}")
    if system.dt is not None:
        raise ValueError(f"system must be continuous, got dt = {system.dt!r}")
    h = float(t[1] - t[0])
    n, m, p = system.n_states, system.n_inputs, system.n_outputs
    from .._validation import check_array

    w = np.zeros((t.size, m)) if inputs is None else check_array(
        "inputs", inputs, f"inputs, shape ({t.size}, {m})")
    if w.ndim == 1 and m == 1:
        w = w[:, None]
    if w.shape != (t.size, m):
        raise ValueError(f"inputs must have shape ({t.size}, {m}), got {w.shape}")
    x0 = np.zeros(n) if initial_state is None else check_array(
        "initial_state", initial_state, f"{n} finite states").ravel()
    if x0.shape != (n,):
        raise ValueError(f"initial_state must have {n} entries, got {x0.size}")
    g = 0.0
    if isinstance(controller, (int, float, np.floating, np.integer)):
        g = float(controller)
        if m != p:
            raise ValueError(f"feedback needs as many inputs as outputs, got {m} x {p}")
        controller = static_gain(g * np.eye(p)) if g != 0.0 else None
    elif controller is not None:
        g = 1.0
    if controller is not None:
        from ..control.closed_loop import check_finite_state_matrix

        cl = assemble_closed_loop(system, controller)
        A, B, C, D = cl.select(("w",), ("y",))
        check_finite_state_matrix(A, g)
    else:
        A, B, C, D = system.A, system.B, system.C, system.D
    Phi, Gam = zoh(A, B, h)
    start = np.concatenate([x0, np.zeros(A.shape[0] - n)])
    X = propagate(Phi, start, [(w[:-1], Gam)], {}, t.size).states()   # the one recurrence
    Y = X @ C.T + w @ D.T
    poles = np.linalg.eigvals(np.asarray(A, dtype=float)) if A.size else np.zeros(0, complex)
    return SimulationResult(
        time_s=readonly(t), method="zoh", stable=bool(is_stable(poles, None, LOOP_MARGIN)),
        growth_rate_per_s=boundary_distance(poles), diverged=False, stop_time_s=None,
        actuator_node=None, sensor_node=None, sensor_type=None, initial=readonly(x0),
        metadata={"plant": "bare", "n_states": n, "closed_loop": controller is not None},
        poles=readonly(poles, dtype=complex), outputs=readonly(Y),
        states=readonly(X[:, :n]), output_names=tuple(system.output_names),
        output_units=tuple(system.output_units), gain=g)


def simulate_bare_plant(obj, t, initial, controller, inputs, **structural) -> SimulationResult:
    """:func:`beamavc.simulate` of a bare plant: a continuous StateSpace (e.g. from
    :func:`~beamavc.io.plants.read_plant`), a ``(plant, controller)`` pair or a
    FeedbackLoop on a plant, which have no structural model.

    ``t`` is simulate's output grid ``k / sample_rate`` [s]; ``initial`` the
    plant's state x(0) (n values, or 'rest'); ``controller`` a gain g (``u = w -
    g y``), a StateSpace or None (a pair and a loop bring their own); ``inputs``
    the held plant inputs (K, m). The structural options (``structural``:
    disturbances, gravity, noise, actuator model, the loop's nodes and sampling)
    are refused in one line. Returns the :class:`SimulationResult` of
    :func:`simulate_plant`.
    """
    from ..control.loop import FeedbackLoop

    if t.size < 2:
        raise ValueError(f"duration * sample_rate must give at least 2 samples, got "
                         f"{t.size}")
    given = [k for k, v in structural.items() if v not in (None, (), [], False, 0.0)]
    if given:
        raise ValueError(f"simulate of a bare plant: {', '.join(given)} need a structural "
                         "model (nodes, mass matrix, modes); give the controller, initial "
                         "state and inputs only")
    if isinstance(obj, tuple):
        if controller is not None:
            raise ValueError("simulate((plant, controller)): the pair has its controller; do "
                             "not give controller= as well")
        from ..control.pair import pair_systems

        system, controller = pair_systems(obj)
    elif isinstance(obj, FeedbackLoop):
        if controller is not None:
            raise ValueError("simulate(loop): the FeedbackLoop is the controller; do not "
                             "give controller= as well")
        system, controller = obj.plant, obj.scaled_controller()
    else:
        system = obj
    if isinstance(initial, str):
        if initial.strip().lower() != "rest":
            raise ValueError(f"initial = {initial!r}: a bare plant has no structural release "
                             "state; give initial=x0 (its n states) or 'rest'")
        initial = None
    return simulate_plant(system, t, inputs, initial, controller)
