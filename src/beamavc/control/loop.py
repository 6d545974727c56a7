"""The closed loop of Fig. 3-4 and Fig. 8: beam + sensor + controller + actuator.

Sign convention: the actuator force is ``F_q = w - u`` where u is the
controller output and w an external (disturbance) force at the actuator
node: negative feedback, so a positive T_D damps the fundamental (Fig. 7).
:attr:`Realisation.controller` has this sign included (its output *is* the
feedback force ``-u``).

Sampled loops (``sample_time=Ts``): the plant is discretised exactly with a
zero-order hold (expm of the augmented matrix, per modal block), the
controller by Tustin's bilinear rule (``discretisation='tustin'``, default)
or its ZOH equivalent (``'zoh'``); static gains are unchanged. A
computation delay of d samples applies ``F[k] = w[k] - u[k-d]`` through d
extra shift-register states.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .._validation import check_choice, check_node
from ..statespace import QUANTITIES, StateSpace, plant, quantity_order
from ._kernel import DISCRETISATIONS, Kernel, check_loop_timing  # noqa: F401 (loop.DISCRETISATIONS)
from .analysis import LoopAnalysis, ModeDamping, analyse_poles
from .controllers import VelocityFeedback
from .protocol import Controller, GainSplit, LoopContext, gain_split

__all__ = ["LOOP_OPTIONS", "FeedbackLoop", "LoopAnalysis", "ModeDamping", "Realisation",
           "as_loop"]


@dataclass(frozen=True, eq=False)
class Realisation:
    """State-space realisation of a loop.

    Attributes
    ----------
    plant : StateSpace
        Continuous plant, input the actuator force F_q [N], outputs the
        signals the controller reads (``plant.quantity``, e.g. 'velocity';
        'displacement+velocity' for the PD controller).
    controller : StateSpace
        From those signals to the actuator force F_q [N], feedback sign
        included (F_q = controller output); ``dt = Ts`` for a sampled loop
        (Tustin or ZOH-equivalent discretisation).
    delay_samples : int
        Computation delay d [samples] between the controller output and the
        actuator (sampled loops).
    sample_time : float or None
        Ts [s].
    discrete_plant : StateSpace or None
        Exact ZOH equivalent of ``plant`` at Ts (sampled loops).
    """

    plant: StateSpace
    controller: StateSpace
    delay_samples: int = 0
    sample_time: float | None = None
    discrete_plant: StateSpace | None = None


@dataclass(frozen=True, eq=False)
class FeedbackLoop:
    """A single-input single-output AVC loop on a beam model.

    Parameters
    ----------
    model : LumpedBeam (or a model with the same modal interface)
        The structure with its passive damping.
    controller : VelocityFeedback, PDController, LTIController or StructurallyStableController
        A number is taken as ``VelocityFeedback(number)`` (T_D [N s/m]).
    actuator : int or transducer
        Node q of the actuator force (1..N), default 1 (next to the clamp);
        or a transducer (:class:`~beamavc.transducers.PiezoPatch` driven by a
        voltage, :class:`~beamavc.transducers.PointForce`,
        :class:`~beamavc.transducers.PointMoment`).
    sensor : int or transducer, optional
        Node r of the sensor (1..N), default N (the free end); or a
        transducer (a patch's charge read as 'velocity' is the current; an
        :class:`~beamavc.transducers.ActiveStrut`'s force is read as it is,
        with its feed-through k_a, whatever ``sensor_type``).
    sensor_type : {'displacement', 'velocity', 'acceleration'}
        Sensor quantity s^k y_r (section 3.1); it selects R(s) of Table 3.
    sample_time : float, optional
        Sampling period Ts [s] of a digital controller (ZOH); None = analogue.
    delay_samples : int
        Computation delay d >= 0 [samples]; needs ``sample_time``.
    discretisation : {'tustin', 'zoh'}
        How a dynamic controller is discretised (static gains are exact).
    n_modes : int, optional
        Keep only the lowest modes of the plant (default all).

    Notes
    -----
    F_q = w - u: negative feedback (the inverter of Fig. 8); see
    :mod:`beamavc.control.controllers`.

    **MIMO loops**: with lists of actuator and sensor nodes (or a gain
    matrix, a list of decentralised gains, a MIMO controller) the
    constructor returns a :class:`~beamavc.control.mimo.MimoLoop` (same
    argument order; ``sensor_type`` is its ``quantity``): closed-loop
    poles, modal damping, time simulation, sampled loops and delays. The
    SISO loop is unchanged.
    """

    def __new__(cls, model=None, controller=None, actuator=1, sensor=None, *args, **kwargs):
        if mimo_arguments(controller, actuator, sensor):
            from .mimo import MimoLoop

            if "sensor_type" in kwargs:
                kwargs["quantity"] = kwargs.pop("sensor_type")
            return MimoLoop(model, controller, actuator, sensor, *args, **kwargs)
        return super().__new__(cls)

    model: object
    controller: object
    actuator: int = 1
    sensor: int | None = None
    sensor_type: str = "velocity"
    sample_time: float | None = None
    delay_samples: int = 0
    discretisation: str = "tustin"
    n_modes: int | None = None

    def __post_init__(self) -> None:
        from ..model import check_model
        from ..transducers import MotionSensor, is_transducer, reads_own_feedthrough

        n = check_model("model", self.model).n_nodes
        if not is_transducer(self.actuator):
            object.__setattr__(self, "actuator", check_node("actuator", self.actuator, n))
        elif not self.actuator.is_actuator:
            raise ValueError(f"actuator must be a node, PointForce, PointMoment or PiezoPatch, "
                             f"got {type(self.actuator).__name__} {self.actuator.name!r}")
        sensor = n if self.sensor is None else self.sensor
        if not is_transducer(sensor):
            sensor = check_node("sensor", sensor, n)
        elif not sensor.is_sensor:
            raise ValueError(f"sensor must be a node or a sensor transducer, got "
                             f"{type(sensor).__name__} {sensor.name!r}")
        object.__setattr__(self, "sensor", sensor)
        st = self.sensor_type
        st = check_choice("sensor_type", st, QUANTITIES) if isinstance(st, str) else \
            QUANTITIES[quantity_order(st)]
        object.__setattr__(self, "sensor_type", st)
        own_d = reads_own_feedthrough(self.actuator, sensor)
        if own_d:
            st = "displacement"      # a strut's force is read as it is (order 0; D = k_a)
            object.__setattr__(self, "sensor_type", st)
        if isinstance(sensor, MotionSensor) and sensor.quantity != st:
            raise ValueError(f"sensor {sensor.name!r} measures {sensor.quantity}; the loop "
                             f"reads {st} (quantity = {st!r}), set quantity = "
                             f"{sensor.quantity!r} and a controller that reads it")
        if isinstance(self.controller, (int, float, np.floating, np.integer)) \
                and not isinstance(self.controller, bool):
            object.__setattr__(self, "controller", VelocityFeedback(float(self.controller)))
        if not isinstance(self.controller, Controller):
            raise ValueError("controller must be a VelocityFeedback, PDController, "
                             "LTIController or StructurallyStableController, got "
                             f"{type(self.controller).__name__}")
        check_loop_timing(self, " (a computation delay is counted in samples)")
        accepts = getattr(type(self.controller), "accepts", None)
        if accepts is not None and not set(accepts) & set(QUANTITIES) and \
                (not is_transducer(sensor) or isinstance(sensor, MotionSensor)):
            from .damping_laws import check_sensor

            where = sensor.name if is_transducer(sensor) else f"node {sensor}"
            try:                        # a force-type law (IFF) on a motion sensor
                check_sensor(self.controller, st)
            except ValueError as exc:
                raise ValueError(f"sensor {where!r} measures the {st}: {exc}") from None
        if own_d:
            rates = [x for x in gain_split(self.controller, self.context).signals
                     if x in ("velocity", "acceleration")]
            if rates:
                raise ValueError(f"controller {type(self.controller).__name__} reads the "
                                 f"{rates[0]} of sensor {sensor.name!r} "
                                 f"({type(sensor).__name__}): its signal has a feed-through "
                                 "(D = k_a of a strut, 1/C of a charge-driven patch), so its "
                                 "rate is not a proper signal; use IntegralForceFeedback (g/s "
                                 "on the signal)")

    # ------------------------------------------------------------ pieces
    @property
    def sensor_order(self) -> int:
        """k of the sensor transfer function s^k."""
        return quantity_order(self.sensor_type)

    @property
    def is_sampled(self) -> bool:
        return self.sample_time is not None

    @property
    def has_transducers(self) -> bool:
        """True when the actuator or the sensor is a transducer object."""
        from ..transducers import has_transducers

        return has_transducers(self.actuator, self.sensor)

    @property
    def actuator_node(self) -> int:
        """Node of the actuator (0 for a transducer without one, e.g. a patch)."""
        a = self.actuator
        return a if isinstance(a, int) else (getattr(a, "node", None) or 0)

    @property
    def sensor_node(self) -> int:
        """Node of the sensor (0 for a transducer without one)."""
        s = self.sensor
        return s if isinstance(s, int) else (getattr(s, "node", None) or 0)

    @cached_property
    def structure(self):
        """The structure the loop acts on: the model, equipped with its transducers."""
        if not self.has_transducers:
            return self.model
        from ..statespace import plant_matrices

        return plant_matrices(self.model, self.actuator, self.sensor, level=True).model

    @cached_property
    def plant(self) -> StateSpace:
        """Beam from the actuator input (force [N], voltage [V]) to the sensor signal
        s^k y_r (modal form)."""
        return plant(self.model, self.actuator, self.sensor, self.sensor_type,
                     n_modes=self.n_modes)

    @cached_property
    def context(self) -> LoopContext:
        """What the controller may need of the loop (model, nodes, sensor order)."""
        return LoopContext(self.model, self.actuator, self.sensor, self.sensor_order,
                           self.n_modes)

    @cached_property
    def gain_split(self) -> GainSplit:
        """The controller as ``fixed + gain * variable`` on named plant signals.

        With transducers a velocity-feedback gain is in (input unit) s /
        (sensor unit), e.g. V s/C for a patch's voltage from its charge rate.
        """
        parts = gain_split(self.controller, self.context)
        if self.has_transducers and parts.gain_unit == "N s/m":
            P = self.displacement_plant
            parts = parts._replace(gain_unit=f"{P.inputs[0].unit} s/{P.outputs[0].unit}")
        elif self.has_transducers and parts.signals[0] in ("force", "strain", "charge",
                                                            "voltage") and parts.fixed is None \
                and parts.gain_unit == "-" and self.controller.quantity == "force":
            P = self.displacement_plant          # IFF g/s: (input unit) / (signal unit s)
            parts = parts._replace(gain_unit=f"{P.inputs[0].unit}/({P.outputs[0].unit} s)")
        return parts

    @cached_property
    def displacement_plant(self) -> StateSpace:
        """Beam from the actuator force [N] to the sensor node's displacement (modal form)."""
        P = plant(self.model, self.actuator, self.sensor, "displacement",
                  n_modes=self.n_modes, level=True)
        from ..transducers import reads_own_feedthrough

        if np.any(P.D) and not reads_own_feedthrough(self.actuator, self.sensor):
            raise ValueError(f"sensor {self.sensor.name!r} reads the voltage of actuator "
                             f"{self.actuator.name!r} directly (axial coupling of one-face "
                             "patches on a common span); a feedback loop cannot use it: use "
                             "patch pairs (faces=2) or separate spans")
        return P

    @cached_property
    def kernel(self) -> Kernel:
        """The numerical kernel (internal; gain = the controller's gain)."""
        parts = self.gain_split
        return Kernel(self.displacement_plant, parts.signals, self.sensor_type, parts.fixed,
                      parts.variable, self.sample_time, self.delay_samples,
                      self.discretisation)

    @property
    def gain(self) -> float:
        """The controller's scalar gain (T_D for velocity feedback and PD)."""
        return self.gain_split.gain

    def with_gain(self, gain: float) -> FeedbackLoop:
        """The same loop with the controller's gain replaced (shares the kernel)."""
        from dataclasses import replace

        c = self.controller
        if not hasattr(c, "with_gain"):
            raise ValueError(f"the controller {type(c).__name__} has no scalar gain to "
                             "replace (it does not implement ScalableController)")
        new = replace(self, controller=c.with_gain(gain))
        if "kernel" in self.__dict__:
            new.__dict__["kernel"] = self.__dict__["kernel"]
        return new

    # ------------------------------------------------------------ realisations
    def realisation(self) -> Realisation:
        """Plant (force -> controller signals) and controller (signals -> force)."""
        from ._kernel import signal_rows

        K = self.kernel
        Pd = self.displacement_plant
        signals = self.gain_split.signals
        C, D = signal_rows(Pd, signals)
        meta = {"input_nodes": (self.actuator_node,),
                "output_nodes": (self.sensor_node,) * len(signals),
                "inputs": Pd.inputs, "outputs": Pd.outputs,
                    "quantity": "+".join(signals), "modes": Pd.modes,
                    "damping_ratios": Pd.damping_ratios}
        P = StateSpace(Pd.A, Pd.B, C, D, **meta)
        Ak, Bk, Ck, Dk = K.controller(self.gain)
        ctrl = StateSpace(Ak, Bk, -Ck, -Dk, dt=self.sample_time)
        disc = None
        if self.is_sampled:
            disc = StateSpace(K.Ad, K.Bd, C, D, dt=self.sample_time, **meta)
        return Realisation(plant=P, controller=ctrl, delay_samples=self.delay_samples,
                           sample_time=self.sample_time, discrete_plant=disc)

    def closed_loop(self) -> StateSpace:
        """Continuous closed loop: states [plant, controller], input an external force
        at the actuator [N], output the sensor signal.

        Raises
        ------
        ValueError
            For a sampled loop (use :meth:`discrete_closed_loop`).
        """
        if self.is_sampled:
            raise ValueError(f"the loop is sampled (sample_time = {self.sample_time:g} s); "
                             "use discrete_closed_loop()")
        A, B, C, D = self.kernel.system(self.gain)
        return StateSpace(A, B, C, D, input_nodes=(self.actuator_node,),
                          output_nodes=(self.sensor_node,), quantity=self.sensor_type,
                          inputs=self.plant.inputs, outputs=self.plant.outputs)

    def discrete_closed_loop(self) -> StateSpace:
        """Sampled closed loop at Ts: states [ZOH plant, controller, delay line],
        input the external force at the actuator held by the ZOH [N], output the
        sampled sensor signal.
        """
        if not self.is_sampled:
            raise ValueError("the loop is continuous (sample_time = None); use closed_loop()")
        A, B, C, D = self.kernel.system(self.gain)
        return StateSpace(A, B, C, D, dt=self.sample_time, input_nodes=(self.actuator_node,),
                          output_nodes=(self.sensor_node,), quantity=self.sensor_type,
                          inputs=self.plant.inputs, outputs=self.plant.outputs)

    def poles(self) -> np.ndarray:
        """Closed-loop poles: s [rad/s] (continuous) or z (sampled)."""
        return self.kernel.poles(self.gain)

    def open_loop_poles(self) -> np.ndarray:
        """Poles at zero gain (the fixed part of the controller closed, e.g. kp)."""
        return self.kernel.poles(0.0)

    def loop_response(self, frequency_hz) -> np.ndarray:
        """Loop transfer g L0 at the given frequencies [Hz] (complex); the loop is
        unstable where it encircles -1 (Nyquist)."""
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        x = 2 * np.pi * f * (self.sample_time if self.is_sampled else 1.0)
        return self.gain * self.kernel.loop_response(x)

    def analysis(self) -> LoopAnalysis:
        """Per-mode natural frequency and damping ratio, open vs closed loop."""
        return analyse_poles(self, self.poles())

    def _controller_summary(self):
        c = self.controller
        if not hasattr(c, "summary"):
            return c.describe()
        text = c.summary(self.sensor_order)
        if self.has_transducers:
            unit = self.gain_split.gain_unit
            text = text.replace("N s/m", unit)
            if getattr(c, "gain_unit", None) == "-" and unit != "-":   # e.g. IFF on a strut
                g = f"g = {c.gain:.6g}"
                text = text.replace(f"{g} -", f"{g} {unit}", 1)
        return text

    def describe(self) -> dict:
        def what(t):
            return t if isinstance(t, int) else t.as_dict()

        d = {"actuator": what(self.actuator), "sensor": what(self.sensor),
             "sensor_type": self.sensor_type,
             "collocated": self.actuator == self.sensor,
             "controller": self._controller_summary(),
             "sample_time": self.sample_time, "delay_samples": self.delay_samples}
        if self.is_sampled:
            d["discretisation"] = self.discretisation
        return d


def mimo_arguments(controller, actuator, sensor) -> bool:
    """Lists of nodes, a gain matrix / list of gains, or a MIMO system: a MimoLoop."""
    def many(x):
        return isinstance(x, (list, tuple, np.ndarray))

    if many(actuator) or many(sensor) or many(controller):
        return True
    sys = controller if isinstance(controller, StateSpace) else None
    return sys is not None and (sys.n_inputs > 1 or sys.n_outputs > 1)


#: the loop options of the analysis functions' keyword conveniences, with their defaults
LOOP_OPTIONS = {"actuator": 1, "sensor": None, "sensor_type": "velocity", "sample_time": None,
                "delay_samples": 0, "discretisation": "tustin", "n_modes": None}


def as_loop(model_or_loop, *, kp: float = 0.0, controller=None, gain: float = 1.0,
            **options) -> FeedbackLoop:
    """THE keyword-convenience layer of the analysis functions: a FeedbackLoop.

    Parameters
    ----------
    model_or_loop : FeedbackLoop or StructuralModel
        A FeedbackLoop is returned unchanged; an option given explicitly that
        contradicts the loop's own raises ``ValueError`` instead of being
        ignored, and ``controller``/``kp`` cannot be given with it.
    kp : float
        Proportional gain of a PD controller [N/m] (0: velocity feedback).
    controller : Controller, optional
        The controller (else PD/velocity feedback with T_D = ``gain``).
    gain : float
        T_D [N s/m] of the default controller.
    **options
        Any of :data:`LOOP_OPTIONS` (actuator, sensor, sensor_type,
        sample_time, delay_samples, discretisation, n_modes).
    """
    unknown = sorted(set(options) - set(LOOP_OPTIONS))
    if unknown:
        raise TypeError(f"unknown loop option(s) {unknown}; valid: {sorted(LOOP_OPTIONS)}")
    if isinstance(model_or_loop, FeedbackLoop):
        loop = model_or_loop
        for name, default in LOOP_OPTIONS.items():
            value = options.get(name, default)
            own = getattr(loop, name)
            if value != default and value != own:
                raise ValueError(f"{name} = {value!r} conflicts with the FeedbackLoop's "
                                 f"{name} = {own!r}; set it on the loop")
        if controller is not None or kp != 0.0:
            raise ValueError("controller and kp cannot be given with a FeedbackLoop, which has "
                             "its own controller")
        return loop
    if controller is None:
        from .._validation import check_finite
        from .controllers import PDController

        kp = check_finite("kp", kp)
        controller = PDController(kp, gain) if kp != 0.0 else VelocityFeedback(gain)
    opts = {**LOOP_OPTIONS, **options}
    return FeedbackLoop(model_or_loop, controller, **opts)


def make_loop(model, actuator=1, sensor=None, sensor_type="velocity", kp=0.0, controller=None,
              sample_time=None, delay_samples=0, discretisation="tustin", n_modes=None,
              gain=1.0) -> FeedbackLoop:
    """:func:`as_loop` with today's positional order (kept for callers that use it)."""
    return as_loop(model, kp=kp, controller=controller, gain=gain, actuator=actuator,
                   sensor=sensor, sensor_type=sensor_type, sample_time=sample_time,
                   delay_samples=delay_samples, discretisation=discretisation,
                   n_modes=n_modes)
