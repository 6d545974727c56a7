"""Input resolution of :func:`~beamavc.simulation.simulate` (package-internal).

The controller argument (None, a FeedbackLoop, a controller, a number or a
StateSpace) becomes a :class:`ResolvedLoop`: the plant signal rows the
controller reads and the controller with the feedback sign included
(``F = ctrl(y)``); the initial state becomes an :class:`InitialCondition`;
the sample-time grid and the sensor-noise samples are checked and drawn here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import check_int
from .initial import InitialCondition, release_state, rest_state

__all__ = [
    "ResolvedLoop",
    "check_controller_shape",
    "check_loop_settings",
    "check_nodes",
    "modal_state_matrix",
    "output_steps_per_sample",
    "resolve_initial",
    "resolve_loop",
    "sensor_noise_samples",
]


@dataclass
class ResolvedLoop:
    """The resolved loop: plant signal rows and the controller (internal)."""

    Cs: np.ndarray           # (p, 2m) signal rows on [q, q']
    Ds: np.ndarray           # (p, 1) feedthrough from the actuator force
    ctrl: object             # StateSpace-like (A, B, C, D, dt) or None
    delay: int
    actuator: int | None
    sensor: int | None
    sensor_type: str | None
    labels: tuple
    input_vector: np.ndarray | None = None   # load per unit command (transducer actuators)


def check_loop_settings(loop, explicit):
    """A FeedbackLoop carries its own loop settings: a different explicit one is an error."""
    from ..lti.statespace import QUANTITIES, quantity_order

    for name, value in explicit.items():
        if value is None:
            continue
        own = getattr(loop, name, None)
        if name == "quantity":
            same = own is not None and quantity_order(value) == quantity_order(own)
            value = QUANTITIES[quantity_order(value)]
        elif name == "sample_time":
            same = own is not None and math.isclose(float(value), float(own), rel_tol=1e-12)
        else:
            same = own is not None and int(value) == int(own)
        if not same:
            raise ValueError(f"{name} = {value!r} differs from the FeedbackLoop's {name} = "
                             f"{own!r}; set it on the FeedbackLoop (or omit it)")


def resolve_loop(model, controller, actuator, sensor, sensor_type, sample_time,
                  delay_samples) -> ResolvedLoop:
    from ..control.loop import FeedbackLoop
    from ..lti.plant import plant
    from ..lti.statespace import QUANTITIES, quantity_order

    explicit = {"actuator": actuator, "sensor": sensor, "quantity": sensor_type,
                "sample_time": sample_time, "delay_samples": delay_samples}
    actuator = 1 if actuator is None else actuator
    sensor_type = "velocity" if sensor_type is None else sensor_type
    delay_samples = 0 if delay_samples is None else delay_samples
    modes = model.modes()
    m = modes.count
    if controller is None:
        return ResolvedLoop(np.zeros((0, 2 * m)), np.zeros((0, 1)), None, 0, None, None, None, ())
    if hasattr(controller, "A") and hasattr(controller, "D") \
            and not isinstance(controller, FeedbackLoop):
        # a StateSpace from the sensor signal to the actuator force (sign included)
        k = quantity_order(sensor_type)
        P = plant(model, actuator, sensor, QUANTITIES[k], form="modal")
        if P.n_inputs != 1:
            raise ValueError("simulate handles one actuator; got "
                             f"{P.n_inputs} actuator nodes")
        ctrl = controller
        if sample_time is not None and ctrl.dt is None:
            raise ValueError("sample_time applies to a FeedbackLoop; pass a discrete "
                             "StateSpace (dt = Ts) for a sampled controller")
        d = check_int("delay_samples", delay_samples, 0)
        if d and ctrl.dt is None:
            raise ValueError(f"delay_samples = {d} needs a sampled controller (dt = Ts)")
        check_controller_shape(ctrl, P.n_outputs)
        return ResolvedLoop(np.asarray(P.C), np.asarray(P.D), ctrl, d, P.input_nodes[0],
                     P.output_nodes[0], QUANTITIES[k], (QUANTITIES[k],))
    loop = controller
    if not isinstance(loop, FeedbackLoop):
        loop = FeedbackLoop(model, controller, actuator=actuator, sensor=sensor,
                            quantity=sensor_type, sample_time=sample_time,
                            delay_samples=delay_samples)
    else:
        check_loop_settings(loop, explicit)
    own = getattr(loop, "structure", getattr(loop, "model", model))
    if own is not model and own != model:
        raise ValueError("the FeedbackLoop was built on a different model than the one "
                         "simulated")
    r = loop.realization()
    P = r.plant
    if P.n_states != 2 * m or not _is_modal_state_matrix(np.asarray(P.A), model):
        raise ValueError("simulate needs the loop's plant in modal form with all "
                         f"{m} modes (n_modes=None)")
    check_controller_shape(r.controller, P.n_outputs, P.n_inputs)
    b = None
    if getattr(loop, "is_mimo", False):        # m actuators: one load column each
        from ..lti.plant import plant_matrices

        b = plant_matrices(loop.model, loop.actuators, loop.sensors, level=True).input_matrix
        return ResolvedLoop(np.asarray(P.C), np.asarray(P.D), r.controller,
                            int(r.delay_samples), tuple(loop.actuators), tuple(loop.sensors),
                            loop.quantity, tuple(c.name for c in P.outputs), b)
    if getattr(loop, "has_transducers", False):
        from ..lti.plant import plant_matrices

        b = plant_matrices(loop.model, loop.actuator, loop.sensor, level=True).input_matrix[:, 0]
    return ResolvedLoop(np.asarray(P.C), np.asarray(P.D), r.controller, int(r.delay_samples),
                        int(P.input_nodes[0]), int(P.output_nodes[0]),
                        getattr(loop, "quantity", P.quantity), tuple(P.quantity.split("+")),
                        b)


def check_controller_shape(ctrl, p, m=1):
    D = np.atleast_2d(np.asarray(ctrl.D, dtype=float))
    if D.shape != (m, p):
        what = "one actuator force" if m == 1 else f"{m} actuator inputs"
        raise ValueError(f"the controller must map {p} sensor signal(s) to {what}, got D "
                         f"of shape {D.shape}")
    for name in "ABCD":
        if not np.all(np.isfinite(np.asarray(getattr(ctrl, name), dtype=float))):
            raise ValueError(f"controller matrix {name} must be finite (NaN gain?)")


def _is_modal_state_matrix(A, model):
    """``A == modal_state_matrix(model)`` to rtol 1e-12, in O(N^2) without forming it."""
    modes = model.modes()
    w = modes.omega
    z = model.damping_ratios(modes)
    m = w.size
    if A.shape != (2 * m, 2 * m):
        return False
    i = np.arange(m)
    blocks = ((A[i, m + i], np.ones(m)), (A[m + i, i], -(w ** 2)),
              (A[m + i, m + i], -2 * z * w))
    if not all(np.allclose(a, ref, rtol=1e-12, atol=0.0) for a, ref in blocks):
        return False
    # nothing else: at most the 3 m entries checked above are nonzero
    mask_count = np.count_nonzero(A) - sum(np.count_nonzero(a) for a, _ in blocks)
    return mask_count == 0


def modal_state_matrix(model):
    modes = model.modes()
    w = modes.omega
    z = model.damping_ratios(modes)
    m = w.size
    return np.block([[np.zeros((m, m)), np.eye(m)], [-np.diag(w ** 2), -np.diag(2 * z * w)]])


def resolve_initial(model, initial) -> InitialCondition:
    if isinstance(initial, InitialCondition):
        ic = initial
    elif initial is None or (isinstance(initial, str) and initial == "rest"):
        ic = rest_state(model)
    elif isinstance(initial, str) and initial == "release":
        ic = release_state(model)
    elif isinstance(initial, str):
        raise ValueError(f"initial must be 'release', 'rest', an InitialCondition or a state "
                         f"vector [y, y'], got {initial!r}")
    else:
        ic = InitialCondition.from_state(initial)
    if ic.displacement.size != model.n_dof:
        raise ValueError(f"initial state must have {model.n_dof} displacements (one per degree "
                         "of freedom), "
                         f"got {ic.displacement.size}")
    return ic



def output_steps_per_sample(sample_time: float, h: float,
                            what: str = "sample_time * sample_rate") -> int:
    """Output samples per controller period, Ts / h, which must be a positive integer.

    ``what`` names the product in the error message (the CLI passes its option names).
    """
    ratio = float(sample_time) / h
    if not math.isfinite(ratio):
        raise ValueError(f"{what} must be a positive integer (the output grid must contain "
                         f"the controller instants), got {ratio}")
    msteps = round(ratio)
    if msteps < 1 or abs(ratio - msteps) > 1e-6 * max(1.0, ratio):
        raise ValueError(f"{what} must be a positive integer (the output grid must contain "
                         f"the controller instants), got {ratio:.6g}")
    return msteps


def sensor_noise_samples(n, p, sigma, seed):
    if sigma == 0.0 or p == 0:
        return np.zeros((n, p))
    return sigma * np.random.default_rng(seed).standard_normal((n, p))


def check_nodes(model, nodes):
    """The ``nodes`` argument: None, or a tuple of valid 1-based nodes (ascending)."""
    if nodes is None:
        return None
    from .._validation import check_node

    vals = np.atleast_1d(np.asarray(nodes, dtype=object)).tolist()
    if not vals:
        raise ValueError("nodes must name at least one node (1..N), got an empty list")
    return tuple(sorted({check_node("nodes", v, model.n_nodes) for v in vals}))
