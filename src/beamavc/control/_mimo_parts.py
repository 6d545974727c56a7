"""The MIMO parts of a FeedbackLoop (package-internal): channels, controller, plants.

:class:`~beamavc.control.FeedbackLoop` built with lists of channels, a gain
matrix, decentralised gains or a MIMO controller validates and resolves its
settings here (``u = w - K y``: m actuator inputs u, p sensor signals y):

* a gain matrix (m x p): ``u = -G y``;
* a list of m gains (decentralised, m = p): channel i reads sensor i only,
  ``G = diag(g_1..g_m)``;
* a MIMO :class:`~beamavc.lti.statespace.StateSpace` (p inputs, m outputs), or
  any controller with ``realization(sample_time)`` of those dimensions
  (e.g. :class:`~beamavc.control.optimal.LQGController`).
"""

from __future__ import annotations

import numpy as np

from .._validation import check_choice, check_node
from ..lti.plant import plant
from ..lti.statespace import QUANTITIES, StateSpace
from ._kernel import check_loop_timing

__all__ = ["decentralised_controller", "describe_mimo", "gain_units", "mimo_displacement_plant",
           "mimo_plant", "setup_mimo"]


def decentralised_controller(gains, actuators, sensors):
    """Decentralised gains, integral force feedback on the force-type channels.

    Channel i closes sensor i -> actuator i with gain g_i: ``g_i / s`` (IFF,
    :class:`~beamavc.control.damping_laws.IntegralForceFeedback`) when sensor i
    is an active strut's force or a charge-driven patch's own voltage (a
    feed-through: a static gain on it is not what a velocity-feedback gain
    means; the SISO loops close IFF there too), the static gain g_i otherwise.

    Parameters
    ----------
    gains : sequence of float
        g_i, one per channel (m = p).
    actuators, sensors : sequence
        The loop's channels (nodes or transducer objects).

    Returns
    -------
    StateSpace or ndarray
        The MIMO controller (p inputs, m outputs; one integrator state per IFF
        channel), or the gains themselves when no channel reads a force.
    """
    from ..transducers import is_transducer, reads_own_feedthrough

    g = np.asarray(gains, dtype=float).ravel()
    iff = [i for i, s in enumerate(sensors) if is_transducer(s)
           and any(reads_own_feedthrough(a, s) for a in actuators)]
    if not iff or len(actuators) != len(sensors) or g.size != len(sensors):
        return g
    m, nf = g.size, len(iff)
    B = np.zeros((nf, m))
    C = np.zeros((m, nf))
    D = np.diag(g)
    for k, i in enumerate(iff):
        B[k, i] = 1.0
        C[i, k] = g[i]
        D[i, i] = 0.0
    return StateSpace(np.zeros((nf, nf)), B, C, D)


def _static(G) -> StateSpace:
    G = np.atleast_2d(np.asarray(G, dtype=float))
    m, p = G.shape
    return StateSpace(np.zeros((0, 0)), np.zeros((0, p)), np.zeros((m, 0)), G)


def setup_mimo(loop) -> None:
    """Validate and normalise the MIMO settings of a FeedbackLoop (in place, frozen).

    Channels (nodes, positions, transducers), the quantity, the timing and
    the controller (stored as ``controller_system``).
    """
    from ..models.protocol import check_model

    check_model("model", loop.model)
    acts = _channels(loop, "actuators", loop.actuator)
    object.__setattr__(loop, "actuator", acts)
    sensors = acts if loop.sensor is None else loop.sensor
    object.__setattr__(loop, "sensor", _channels(loop, "sensors", sensors))
    object.__setattr__(loop, "quantity", check_choice("quantity", loop.quantity, QUANTITIES))
    from .._validation import check_finite
    from ..transducers import MotionSensor

    object.__setattr__(loop, "multiplier", check_finite("gain", loop.multiplier))
    for s in loop.sensors:
        if isinstance(s, MotionSensor) and s.quantity != loop.quantity:
            raise ValueError(f"sensors: {s.name!r} measures {s.quantity}; the loop reads "
                             f"{loop.quantity} (quantity = {loop.quantity!r}), set "
                             f"quantity = {s.quantity!r}")
    check_loop_timing(loop)
    loop.__dict__["_controller_system"] = _normalise(loop, loop.controller)


def _channels(loop, name: str, items) -> tuple:
    """Nodes, positions [m] (floats: the nearest node) and transducers of one side.

    An int is a node (1..N); a float a position x [m] from the clamp
    (:func:`~beamavc.models.positions.node_for`: the nearest node, with a
    :class:`~beamavc.models.positions.PositionWarning` when it is not a node);
    a transducer object (:mod:`beamavc.transducers`) is kept as it is.
    """
    from ..models.positions import node_for
    from ..transducers import is_transducer

    items = [items] if (np.isscalar(items) or is_transducer(items)) else list(items)
    if not items:
        raise ValueError(f"{name} must name at least one channel, got none")
    n = loop.model.n_nodes
    role = "is_actuator" if name == "actuators" else "is_sensor"
    out = []
    for i, v in enumerate(items):
        label = f"{name}[{i}]"
        if is_transducer(v):
            if not getattr(v, role):
                what = "an actuator" if role == "is_actuator" else "a sensor"
                raise ValueError(f"{label} must be a node, a position [m] or {what} "
                                 f"transducer, got {type(v).__name__} {v.name!r}")
            out.append(v)
        elif isinstance(v, (float, np.floating)):
            out.append(node_for(loop.model, float(v), f"{label} position x"))
        else:
            out.append(check_node(label, v, n))
    return tuple(out)



def _normalise(loop, c) -> StateSpace:
    m, p = len(loop.actuators), len(loop.sensors)
    shape = f"{m} x {p} (actuators x sensors)"
    if isinstance(c, StateSpace):
        sys = c
    elif hasattr(c, "realization"):
        if getattr(c, "sample_time", None) is not None:
            if loop.sample_time is None or not np.isclose(c.sample_time, loop.sample_time):
                raise ValueError(f"controller is discrete at {c.sample_time:g} s; the "
                                 f"loop's sample_time must be the same, got "
                                 f"{loop.sample_time!r}")
            sys = c.realization(loop.sample_time)
        else:
            sys = c.realization()
    else:
        try:
            arr = np.asarray(c, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"controller of a MIMO loop must be a {shape} gain matrix, a "
                             f"gain per channel, a scalar gain, a StateSpace or a controller "
                             f"object, got {type(c).__name__} {c!r}"[:240]) from None
        if arr.ndim == 1:                     # decentralised: one gain per channel
            if m != p or arr.size != m:
                raise ValueError(f"controller: {arr.size} decentralised gains need as "
                                 f"many actuators as sensors, one gain each; the loop "
                                 f"has {m} actuators and {p} sensors")
            arr = np.diag(arr)
        elif arr.ndim == 0:
            if m != p:
                raise ValueError(f"controller: a scalar gain needs m = p, the loop is "
                                 f"{shape}; give a {m} x {p} gain matrix")
            arr = arr * np.eye(m)
        if arr.shape != (m, p):
            raise ValueError(f"controller gain matrix must be {shape}, got "
                             f"{arr.shape[0]} x {arr.shape[1] if arr.ndim > 1 else 1}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("controller gains must be finite")
        return _static(arr)
    if sys.n_inputs != p or sys.n_outputs != m:
        raise ValueError(f"controller must have {p} inputs (sensors) and {m} outputs "
                         f"(actuators), got {sys.n_inputs} inputs and {sys.n_outputs} "
                         "outputs")
    if sys.is_discrete and (loop.sample_time is None
                            or not np.isclose(sys.dt, loop.sample_time)):
        raise ValueError(f"controller is discrete at {sys.dt:g} s but the loop's "
                         f"sample_time is {loop.sample_time!r}")
    return sys



def mimo_plant(loop) -> StateSpace:
    """The plant of a MIMO loop: actuator inputs -> the sensor signals of ``quantity``.

    A sensor read by integral force feedback (an active strut's force, a
    charge-driven patch's own voltage: a feed-through D) is read as it is,
    the others at ``quantity``: struts mix with velocity channels (e.g.
    IFF on a strut beside DVF on a node).
    """
    own = _own_feedthrough(loop)
    if any(own) and loop.quantity != "displacement":
        return _mixed_plant(loop, own)
    return plant(loop.model, loop.actuators, loop.sensors, loop.quantity,
                 n_modes=loop.n_modes)


def mimo_displacement_plant(loop) -> StateSpace:
    """Actuator inputs -> the sensors' displacement-level outputs (modal form)."""
    P = plant(loop.model, loop.actuators, loop.sensors, "displacement",
              n_modes=loop.n_modes, level=True)
    from ..transducers import reads_own_feedthrough

    bad = [(i, j) for i, j in np.argwhere(np.asarray(P.D) != 0)
           if not reads_own_feedthrough(loop.actuators[j], loop.sensors[i])]
    if bad:                    # a strut's own force (D = k_a) is the IFF signal
        i, j = bad[0]
        raise ValueError(f"sensors: {P.outputs[i].name!r} reads the voltage of actuator "
                         f"{P.inputs[j].name!r} directly (axial coupling of one-face "
                         "patches on a common span); a feedback loop cannot use it: use "
                         "patch pairs (faces=2) or separate spans")
    return P


def _own_feedthrough(loop) -> tuple[bool, ...]:
    from ..transducers import is_transducer, reads_own_feedthrough

    return tuple(is_transducer(s) and any(reads_own_feedthrough(a, s)
                                          for a in loop.actuators)
                 for s in loop.sensors)

def _mixed_plant(loop, own) -> StateSpace:
    """The displacement-level plant, the rows of the other sensors differentiated
    k times in the modal form (C A^k, D = C A^(k-1) B: the rows of :func:`plant`)."""
    from ..lti.statespace import quantity_order
    from ..transducers import Channel

    P0 = plant(loop.model, loop.actuators, loop.sensors, "displacement",
               n_modes=loop.n_modes, level=True)
    k = quantity_order(loop.quantity)
    B = np.asarray(P0.B)
    C, D = np.array(P0.C, dtype=float), np.array(P0.D, dtype=float)
    outs = list(P0.outputs)
    for i, s in enumerate(loop.sensors):
        if own[i]:
            continue
        if np.any(D[i]):
            j = int(np.flatnonzero(D[i])[0])
            raise ValueError(f"sensors: {outs[i].name!r} reads actuator "
                             f"{P0.inputs[j].name!r} directly (a feed-through); its "
                             f"{loop.quantity} is not a proper signal: use quantity = "
                             "'displacement'")
        ci = C[i].copy()
        ciA = P0.times_state(ci[None, :])[0]            # c A, no modal A formed
        C[i] = ciA if k == 1 else P0.times_state(ciA[None, :])[0]
        D[i] = 0.0 if k == 1 else ciA @ B
        if isinstance(s, (int, np.integer)):
            outs[i] = Channel(f"{loop.quantity} at node {s}", loop.quantity,
                              ("m", "m/s", "m/s^2")[k])
        else:
            outs[i] = s.output_channel(k)
    return P0.replace(C=C, D=D, outputs=tuple(outs), quantity=loop.quantity,
                      output_names=tuple(c.signal for c in outs),
                      output_units=tuple(c.unit for c in outs))


def gain_units(loop) -> np.ndarray:
    """Unit of each gain-matrix entry (m x p strings): input unit / sensor unit,
    e.g. 'N/(m/s)' = N s/m for a force from a velocity.

    An entry the controller closes as a pure integral ``g / s`` (a continuous
    controller whose states are integrators, A = 0, with D_ij = 0 and
    (C B)_ij != 0: integral force feedback, :func:`decentralised_controller`)
    is in input unit / (sensor unit s), as the SISO loop's gain unit:
    'm/(N s)' for an active strut's elongation from its force, 'C/(V s)' for
    a charge-driven patch's charge from its voltage. Other entries (static
    gains, other dynamic controllers) give the static ratio.
    """
    def ratio(a, s):
        if s in ("", "-", "1"):
            return a
        if s == "1/s":
            return f"{a} s"
        return f"{a}/({s})" if ("/" in s or " " in s) else f"{a}/{s}"

    def integral(a, s):
        if s in ("", "-", "1"):
            return f"{a}/s"
        if s == "1/s":
            return a
        return f"{a}/({s} s)"

    K = loop.controller_system
    integ = np.zeros((loop.n_actuators, loop.n_sensors), dtype=bool)
    if K.n_states and not K.is_discrete and not np.any(np.asarray(K.A)):
        CB = np.asarray(K.C) @ np.asarray(K.B)
        integ = (np.asarray(K.D) == 0) & (CB != 0)
    return np.array([[(integral if integ[i, j] else ratio)(a.unit, s.unit)
                      for j, s in enumerate(loop.output_channels)]
                     for i, a in enumerate(loop.input_channels)], dtype=object)



def describe_mimo(loop) -> dict:
    K = loop.controller_system

    def what(t):
        return t if isinstance(t, (int, np.integer)) else t.as_dict()

    inputs, outputs = loop.channel_names
    d = {"actuators": [what(a) for a in loop.actuators],
         "sensors": [what(s) for s in loop.sensors],
         "actuator_channels": [{"name": c.name, "unit": c.unit}
                               for c in loop.input_channels],
         "sensor_channels": [{"name": c.name, "unit": c.unit}
                             for c in loop.output_channels],
         "quantity": loop.quantity, "gain": loop.gain,
         "controller": (loop.controller.describe() if hasattr(loop.controller, "describe")
                        else {"states": K.n_states, "matrix": K.D.tolist()
                              if K.n_states == 0 else None}),
         "collocated": loop.actuators == loop.sensors,
         "sample_time": loop.sample_time, "delay_samples": loop.delay_samples}
    if loop.is_sampled:
        d["discretisation"] = loop.discretisation
    return d
