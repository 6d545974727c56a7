"""The closed loop of Fig. 3-4 and Fig. 8: beam + sensor + controller + actuator.

Sign convention: the actuator force is ``F_q = w - u`` where u is the
controller output and w an external (disturbance) force at the actuator
node: negative feedback, so a positive T_D damps the fundamental (Fig. 7).
:attr:`Realization.controller` has this sign included (its output *is* the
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

from .._validation import check_choice, check_finite, check_node
from ..lti.plant import plant
from ..lti.statespace import QUANTITIES, StateSpace, quantity_order
from ._kernel import DISCRETISATIONS, Kernel, check_loop_timing  # noqa: F401 (loop.DISCRETISATIONS)
from .analysis.modal_damping import LoopAnalysis, ModeDamping, analyse_poles
from .controllers import VelocityFeedback
from .protocol import Controller, GainSplit, LoopContext, gain_split

__all__ = ["LOOP_OPTIONS", "FeedbackLoop", "LoopAnalysis", "ModeDamping", "Realisation",
           "Realization",
           "as_loop"]


@dataclass(frozen=True, eq=False)
class Realization:
    """State-space realization of a loop (:meth:`FeedbackLoop.realization`).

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


#: the earlier spelling (kept one release)
Realisation = Realization


@dataclass(frozen=True, eq=False, init=False)
class FeedbackLoop:
    """An AVC loop on a structural model: p sensors, m actuators, one controller.

    SISO (one actuator, one sensor) is the 1 x 1 case; lists of actuators
    and sensors (nodes, positions [m] given as floats, transducer objects),
    a gain matrix (m x p), a list of m decentralised gains or a MIMO
    controller make a p x m loop of the same class. Every analysis
    (:func:`~beamavc.control.critical_gain`, :func:`~beamavc.control.root_locus`,
    :func:`~beamavc.control.best_damping_gain`, :func:`~beamavc.control.all_margins`,
    :func:`~beamavc.simulate`) takes either; the algebra underneath is
    chosen by what the loop is (:attr:`backend`).

    Parameters
    ----------
    model : LumpedBeam (or a model with the same modal interface)
        The structure with its passive damping.
    controller : controller, number, gain matrix, list of gains or StateSpace
        SISO: a number is taken as ``VelocityFeedback(number)`` (T_D [N s/m]);
        any :class:`~beamavc.control.Controller`. MIMO: a gain matrix (m x p),
        decentralised gains (m = p), a MIMO StateSpace (p inputs, m outputs)
        or a controller with ``realization()`` of those dimensions.
    actuator : int, float, transducer or a sequence of them
        Node q of the actuator force (1..N), default 1 (next to the clamp);
        or a transducer (:class:`~beamavc.transducers.PiezoPatch` driven by a
        voltage, :class:`~beamavc.transducers.PointForce`,
        :class:`~beamavc.transducers.PointMoment`); a list: one per channel
        (a float is a position x [m] from the clamp: the nearest node).
    sensor : int, float, transducer or a sequence of them, optional
        Node r of the sensor (1..N), default N (the free end; MIMO: default
        collocated with the actuators); or a transducer (a patch's charge
        read as 'velocity' is the current; an
        :class:`~beamavc.transducers.ActiveStrut`'s force is read as it is,
        with its feed-through k_a, whatever the quantity).
    quantity : {'displacement', 'velocity', 'acceleration'}
        Sensor quantity s^k y_r (section 3.1); it selects R(s) of Table 3
        (default 'velocity'; what every sensor measures).
    sample_time : float, optional
        Sampling period Ts [s] of a digital controller (ZOH); None = analogue.
    delay_samples : int
        Computation delay d >= 0 [samples]; needs ``sample_time``.
    discretisation : {'tustin', 'zoh'}
        How a dynamic controller is discretised (static gains are exact).
    n_modes : int, optional
        Keep only the lowest modes of the plant (default all).
    sensor_type : str, optional
        Deprecated keyword spelling of ``quantity`` (one DeprecationWarning).
    gain : float, optional
        MIMO: a scalar multiplier of the whole controller (``K -> gain K``),
        default 1; the ray along which the analyses scan a MIMO loop.

    Notes
    -----
    F_q = w - u: negative feedback (the inverter of Fig. 8); see
    :mod:`beamavc.control.controllers`. For MIMO loops ``u = w - g K y``.

    The scalar **gain** of a loop (:attr:`gain`, what critical gain, root
    locus, best damping and the margins scan) is the controller's gain of a
    SISO loop (T_D for velocity feedback) and a **common multiplier of the
    gain matrix** (the whole controller) of a MIMO loop.
    """

    model: object
    controller: object
    actuator: object = 1
    sensor: object = None
    quantity: str = "velocity"
    sample_time: float | None = None
    delay_samples: int = 0
    discretisation: str = "tustin"
    n_modes: int | None = None
    multiplier: float = 1.0

    def __init__(self, model, controller=None, actuator=1, sensor=None, *more,
                 quantity=None, sample_time=None, delay_samples=0, discretisation="tustin",
                 n_modes=None, sensor_type=None, gain=None, multiplier=None):
        if more:    # positional (quantity, sample_time, delay_samples, discretisation, n_modes)
            quantity, sample_time, delay_samples, discretisation, n_modes = _positional(
                more, quantity, (sample_time, delay_samples, discretisation, n_modes))
        if sensor_type is not None:             # the old keyword: one DeprecationWarning
            import warnings

            warnings.warn("FeedbackLoop(sensor_type=...) is deprecated; use quantity= (the "
                          "same setting)", DeprecationWarning, stacklevel=2)
            if quantity is not None and sensor_type != quantity:
                raise ValueError(f"sensor_type = {sensor_type!r} and quantity = {quantity!r} "
                                 "name the same setting; give quantity")
        q = quantity if quantity is not None else sensor_type
        if gain is not None:
            gain = check_finite("gain", gain)
        if multiplier is not None:
            multiplier = check_finite("multiplier", multiplier)
        if gain is not None and multiplier is not None and gain != multiplier:
            raise ValueError("gain and multiplier name the same MIMO multiplier; give one")
        k = multiplier if multiplier is not None else gain
        for name, value in (("model", model), ("controller", controller),
                            ("actuator", actuator), ("sensor", sensor),
                            ("quantity", "velocity" if q is None else q),
                            ("sample_time", sample_time), ("delay_samples", delay_samples),
                            ("discretisation", discretisation), ("n_modes", n_modes),
                            ("multiplier", 1.0 if k is None else k)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_on_plant", isinstance(model, StateSpace))
        if self._on_plant:                 # a bare plant: the loop u = w - g K y on it
            from .pair import setup_plant_loop

            object.__setattr__(self, "_is_mimo", False)
            setup_plant_loop(self)
        elif mimo_arguments(controller, actuator, sensor):
            object.__setattr__(self, "_is_mimo", True)
            from ._mimo_parts import setup_mimo

            setup_mimo(self)
        else:
            object.__setattr__(self, "_is_mimo", False)
            self.__post_init__()

    def __post_init__(self) -> None:
        from ..models.protocol import check_model
        from ..transducers import MotionSensor, is_transducer, reads_own_feedthrough

        n = check_model("model", self.model).n_nodes
        if self.multiplier != 1.0:
            raise ValueError(f"gain = {self.multiplier!r}: a SISO loop's gain is its "
                             "controller's (give the controller that gain, or use "
                             "with_gain)")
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
        st = self.quantity
        st = check_choice("quantity", st, QUANTITIES) if isinstance(st, str) else \
            QUANTITIES[quantity_order(st)]
        object.__setattr__(self, "quantity", st)
        own_d = reads_own_feedthrough(self.actuator, sensor)
        if own_d:
            st = "displacement"      # a strut's force is read as it is (order 0; D = k_a)
            object.__setattr__(self, "quantity", st)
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

    # ------------------------------------------------------------ structure
    @property
    def on_plant(self) -> bool:
        """True for a loop on a bare plant (a StateSpace: an imported or identified
        plant) instead of a structural model; its gain is a multiplier of the
        controller and the analyses run on the (plant, controller) pair."""
        return self._on_plant

    @property
    def is_mimo(self) -> bool:
        """True for a loop built with lists of channels, a gain matrix, a list of gains or
        a MIMO controller (even 1 x 1): its gain is a multiplier of the controller."""
        return self._is_mimo

    @property
    def sensor_type(self) -> str:
        """Deprecated alias of :attr:`quantity` (what the sensors measure)."""
        import warnings

        warnings.warn("FeedbackLoop.sensor_type is deprecated; read quantity (the same "
                      "value)", DeprecationWarning, stacklevel=2)
        return self.quantity

    @property
    def actuators(self) -> tuple:
        """The actuator channels (nodes or transducers), one per controller output."""
        return self.actuator if self._is_mimo else (self.actuator,)

    @property
    def sensors(self) -> tuple:
        """The sensor channels (nodes or transducers), one per controller input."""
        return self.sensor if self._is_mimo else (self.sensor,)

    @property
    def n_actuators(self) -> int:
        return len(self.actuators)

    @property
    def n_sensors(self) -> int:
        return len(self.sensors)

    @property
    def backend(self) -> str:
        """The algebra the analyses use, chosen by what the loop is: 'secular' (static
        SISO feedback on a modal plant: the rank-one secular equation), 'modal' (a SISO
        modal plant with a dynamic controller or a sampled loop), 'low-rank' (MIMO
        static feedback: m x m return ratio, characteristic loci), 'dense' (MIMO with a
        dynamic controller: the assembled closed-loop state matrix)."""
        if self._on_plant:
            return "dense"
        if self._is_mimo:
            K = self.controller_system
            return "low-rank" if K.n_states == 0 else "dense"
        K = self.kernel
        return "secular" if K.rank_one and not K.is_discrete else "modal"

    @property
    def input_channels(self) -> tuple:
        """The actuator channels (:class:`~beamavc.transducers.Channel`: name, quantity,
        unit), in the order of the controller's outputs."""
        return tuple(self.plant.inputs)

    @property
    def output_channels(self) -> tuple:
        """The sensor channels, in the order of the controller's inputs."""
        return tuple(self.plant.outputs)

    @property
    def channel_names(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(actuator names, sensor names)."""
        if self._on_plant and not self.plant.inputs:        # an imported plant: its names
            P = self.plant
            return (tuple(P.input_names or (f"u{i}" for i in range(1, P.n_inputs + 1))),
                    tuple(P.output_names or (f"y{i}" for i in range(1, P.n_outputs + 1))))
        return (tuple(c.name for c in self.input_channels),
                tuple(c.name for c in self.output_channels))

    def gain_units(self) -> np.ndarray:
        """Unit of each gain-matrix entry (m x p strings); see
        :func:`beamavc.control.mimo.gain_units`."""
        from ._mimo_parts import gain_units

        return gain_units(self)

    # ------------------------------------------------------------ pieces
    @property
    def sensor_order(self) -> int:
        """k of the sensor transfer function s^k."""
        return quantity_order(self.quantity)

    @property
    def is_sampled(self) -> bool:
        return self.sample_time is not None

    @property
    def has_transducers(self) -> bool:
        """True when an actuator or a sensor is a transducer object."""
        from ..transducers import has_transducers

        return has_transducers(self.actuators, self.sensors) if self._is_mimo else \
            has_transducers(self.actuator, self.sensor)

    @property
    def actuator_node(self) -> int:
        """Node of the actuator (0 for a transducer without one, e.g. a patch); the
        first actuator's of a MIMO loop."""
        a = self.actuators[0]
        return a if isinstance(a, int) else (getattr(a, "node", None) or 0)

    @property
    def sensor_node(self) -> int:
        """Node of the sensor (0 for a transducer without one); the first sensor's of a
        MIMO loop."""
        s = self.sensors[0]
        return s if isinstance(s, int) else (getattr(s, "node", None) or 0)

    @cached_property
    def structure(self):
        """The structure the loop acts on: the model, equipped with its transducers."""
        if not self.has_transducers:
            return self.model
        return self.plant_matrices.model

    @cached_property
    def plant_matrices(self):
        """The loop's plant in physical coordinates (:class:`~beamavc.lti.plant.PlantMatrices`,
        displacement level): ``model`` (the structure, equipped with its transducers),
        ``input_matrix`` B (n_dof x m: what each actuator input does to the DOFs, a
        patch's moment couple per volt included) and ``output_matrix`` C (p x n_dof: what
        each sensor reads of them), for node and transducer loops alike."""
        from ..lti.plant import plant_matrices

        return plant_matrices(self.model, self.actuators, self.sensors, level=True)

    @cached_property
    def plant(self) -> StateSpace:
        """Beam from the actuator inputs (forces [N], moments [N m], voltages [V]) to the
        sensor signals s^k y_r (modal form; channels named in ``inputs``/``outputs``).

        MIMO: a sensor read by integral force feedback (an active strut's force, a
        charge-driven patch's own voltage: a feed-through D) is read as it is, the
        others at ``quantity`` (:func:`beamavc.control.mimo.mimo_plant`)."""
        if self._on_plant:                   # the bare plant, cut to the loop's channels
            return self.__dict__.get("_selected_plant", self.model)
        if self._is_mimo:
            from ._mimo_parts import mimo_plant

            return mimo_plant(self)
        return plant(self.model, self.actuator, self.sensor, self.quantity,
                     n_modes=self.n_modes)

    @cached_property
    def controller_system(self) -> StateSpace:
        """The controller as one StateSpace from the p sensor signals to the m actuator
        inputs, ``u = w - K y`` (MIMO loops; a static gain matrix has no states)."""
        if self._is_mimo or self._on_plant:
            return self.__dict__["_controller_system"]
        from .protocol import realize

        return realize(self.gain_split)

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
        if self._is_mimo:
            from ._mimo_parts import mimo_displacement_plant

            return mimo_displacement_plant(self)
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
        """The numerical kernel of a SISO loop (gain = the controller's gain)."""
        if self._is_mimo or self._on_plant:
            raise TypeError("a MIMO loop or a loop on a bare plant has no modal kernel: its "
                            "algebra is algebra() (LoopAlgebra / PairKernel)")
        parts = self.gain_split
        return Kernel(self.displacement_plant, parts.signals, self.quantity, parts.fixed,
                      parts.variable, self.sample_time, self.delay_samples,
                      self.discretisation)

    def algebra(self):
        """The algebra of the loop as a function of its scalar gain g: the SISO kernel
        (``poles(g)``, ``loop_response``, ``growth``) or, MIMO, the
        :class:`~beamavc.control.analysis.mimo_entry_points.LoopAlgebra` of ``u = w - g K y``
        (``poles(g)``, ``L0``, ``crossings``). Cached with the loop."""
        if self._on_plant and not self._is_mimo:
            if "_algebra" not in self.__dict__:
                from .pair import PairKernel

                self.__dict__["_algebra"] = PairKernel(self.model, self.controller_system)
            return self.__dict__["_algebra"]
        if not self._is_mimo:
            return self.kernel
        if "_algebra" not in self.__dict__:
            from .mimo_algebra import LoopAlgebra

            self.__dict__["_algebra"] = LoopAlgebra(self)
        return self.__dict__["_algebra"]

    @property
    def gain(self) -> float:
        """The loop's scalar gain: the controller's (T_D for velocity feedback and PD)
        of a SISO loop; the common multiplier of the controller (gain matrix) of a MIMO
        loop."""
        if self._is_mimo or self._on_plant:
            return float(self.multiplier)
        return self.gain_split.gain

    def scaled_controller(self, g: float | None = None) -> StateSpace:
        """MIMO: the controller times the multiplier g (default :attr:`gain`)."""
        K = self.controller_system
        g = self.gain if g is None else float(g)
        return StateSpace(K.A, K.B, g * K.C, g * K.D, dt=K.dt)

    def with_gain(self, gain: float) -> FeedbackLoop:
        """The same loop with the controller's gain (MIMO: the multiplier) replaced
        (shares the kernel / plant)."""
        from dataclasses import replace

        if self._is_mimo:
            new = replace(self, multiplier=float(gain))
            for k in ("plant", "displacement_plant", "structure", "_algebra"):
                if k in self.__dict__:
                    new.__dict__[k] = self.__dict__[k]
            return new
        c = self.controller
        if not hasattr(c, "with_gain"):
            raise ValueError(f"the controller {type(c).__name__} has no scalar gain to "
                             "replace (it does not implement ScalableController)")
        new = replace(self, controller=c.with_gain(gain))
        # the plants do not depend on the gain (margin rebuilt them for the operating loop)
        for k in ("kernel", "plant", "displacement_plant"):
            if k in self.__dict__:
                new.__dict__[k] = self.__dict__[k]
        return new

    # ------------------------------------------------------------ realisations
    def realization(self) -> Realization:
        """Plant (force -> controller signals) and controller (signals -> force)."""
        from ._kernel import signal_rows

        if self._is_mimo or self._on_plant:
            K = self.scaled_controller()
            if self.is_sampled and not K.is_discrete:
                from ..lti.discretise import tustin, zoh_system

                K = (tustin if self.discretisation == "tustin" else zoh_system)(
                    K, self.sample_time)
            ctrl = StateSpace(K.A, K.B, -np.asarray(K.C), -np.asarray(K.D), dt=K.dt)
            return Realization(plant=self.plant,
                               controller=ctrl,
                               delay_samples=self.delay_samples, sample_time=self.sample_time)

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
        return Realization(plant=P, controller=ctrl, delay_samples=self.delay_samples,
                           sample_time=self.sample_time, discrete_plant=disc)

    def realisation(self) -> Realization:
        """The British spelling of :meth:`realization` (deprecated alias)."""
        import warnings

        warnings.warn("FeedbackLoop.realisation() is deprecated; use realization() (the "
                      "spelling of Controller.realization)", DeprecationWarning, stacklevel=2)
        return self.realization()

    def assembled(self, gain: float | None = None):
        """MIMO: the :class:`~beamavc.control.closed_loop.ClosedLoop` (u = w - g K y)."""
        from .closed_loop import assemble_closed_loop

        return assemble_closed_loop(self.plant, self.scaled_controller(gain),
                                    sample_time=self.sample_time,
                                    delay_samples=self.delay_samples,
                                    method=self.discretisation)

    def is_stable(self, gain: float | None = None) -> bool:
        """Closed loop at the gain (default :attr:`gain`) asymptotically stable."""
        from ..lti import stability

        return stability.is_stable(self.poles(gain), self.sample_time)

    def closed_loop(self) -> StateSpace:
        """Continuous closed loop: states [plant, controller], input an external force
        at the actuator [N], output the sensor signal (MIMO: from the external actuator
        inputs w to the sensor signals y).

        Raises
        ------
        ValueError
            For a sampled loop (use :meth:`discrete_closed_loop`).
        """
        if self._on_plant:
            from .closed_loop import assemble_closed_loop

            return assemble_closed_loop(self.plant, self.scaled_controller()).system(
                ("w",), ("y",))
        if self._is_mimo:
            return self.assembled().system(("w",), ("y",), input_nodes=self.actuators,
                                           output_nodes=self.sensors,
                                           quantity=self.quantity)
        if self.is_sampled:
            raise ValueError(f"the loop is sampled (sample_time = {self.sample_time:g} s); "
                             "use discrete_closed_loop()")
        A, B, C, D = self.kernel.system(self.gain)
        return StateSpace(A, B, C, D, input_nodes=(self.actuator_node,),
                          output_nodes=(self.sensor_node,), quantity=self.quantity,
                          inputs=self.plant.inputs, outputs=self.plant.outputs)

    def discrete_closed_loop(self) -> StateSpace:
        """Sampled closed loop at Ts: states [ZOH plant, controller, delay line],
        input the external force at the actuator held by the ZOH [N], output the
        sampled sensor signal.
        """
        if not self.is_sampled:
            raise ValueError("the loop is continuous (sample_time = None); use closed_loop()")
        if self._is_mimo:
            return self.closed_loop()
        A, B, C, D = self.kernel.system(self.gain)
        return StateSpace(A, B, C, D, dt=self.sample_time, input_nodes=(self.actuator_node,),
                          output_nodes=(self.sensor_node,), quantity=self.quantity,
                          inputs=self.plant.inputs, outputs=self.plant.outputs)

    def poles(self, gain: float | None = None) -> np.ndarray:
        """Closed-loop poles at the gain (default :attr:`gain`): s [rad/s] (continuous)
        or z (sampled)."""
        return self.algebra().poles(self.gain if gain is None else check_finite("gain", gain))

    def open_loop_poles(self) -> np.ndarray:
        """Poles at zero gain (the fixed part of the controller closed, e.g. kp)."""
        return self.algebra().poles(0.0)

    def loop_response(self, frequency_hz) -> np.ndarray:
        """Loop transfer g L0 at the given frequencies [Hz] (complex); the loop is
        unstable where it encircles -1 (Nyquist)."""
        from .._validation import check_array

        f = np.atleast_1d(check_array("frequency_hz", frequency_hz, "frequencies [Hz], shape (F,)",
                                      ndim=(0, 1)))
        x = 2 * np.pi * f * (self.sample_time if self.is_sampled else 1.0)
        if self._is_mimo:          # the m x m return ratio at the actuator inputs
            return self.gain * self.algebra().L0(x)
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
        if self._on_plant:
            P = self.plant
            return {"plant": {"states": P.n_states, "inputs": list(P.input_names or ()),
                              "outputs": list(P.output_names or ()),
                              "input_channels": list(np.atleast_1d(self.actuator).tolist()),
                              "output_channels": list(np.atleast_1d(self.sensor).tolist())},
                    "controller": (self.controller.describe()
                                   if hasattr(self.controller, "describe") else
                                   {"states": self.controller_system.n_states}),
                    "gain": self.gain}
        if self._is_mimo:
            from ._mimo_parts import describe_mimo

            return describe_mimo(self)

        def what(t):
            return t if isinstance(t, int) else t.as_dict()

        d = {"actuator": what(self.actuator), "sensor": what(self.sensor),
             "sensor_type": self.quantity,
             "collocated": self.actuator == self.sensor,
             "controller": self._controller_summary(),
             "sample_time": self.sample_time, "delay_samples": self.delay_samples}
        if self.is_sampled:
            d["discretisation"] = self.discretisation
        return d


def mimo_arguments(controller, actuator, sensor) -> bool:
    """Lists of nodes, a gain matrix / list of gains, or a MIMO system: a MIMO loop."""
    def many(x):
        return isinstance(x, (list, tuple, np.ndarray))

    if many(actuator) or many(sensor) or many(controller):
        return True
    sys = controller if isinstance(controller, StateSpace) else None
    return sys is not None and (sys.n_inputs > 1 or sys.n_outputs > 1)


def _positional(more: tuple, quantity, rest: tuple) -> tuple:
    """FeedbackLoop's loop settings given by position after ``sensor`` (the quantity,
    formerly the ``sensor_type`` slot, then sample_time, delay_samples,
    discretisation, n_modes); a quantity given twice is refused in one line."""
    if len(more) > 5:
        raise TypeError(f"FeedbackLoop takes at most 9 positional arguments, got "
                        f"{4 + len(more)}")
    if quantity is not None and quantity != more[0]:
        raise ValueError(f"the quantity is given twice: {more[0]!r} by position and "
                         f"quantity = {quantity!r}; give it once")
    return (*more, *rest[len(more) - 1:])


#: the loop options of the analysis functions' keyword conveniences, with their defaults
LOOP_OPTIONS = {"actuator": 1, "sensor": None, "quantity": "velocity", "sample_time": None,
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
        Any of :data:`LOOP_OPTIONS` (actuator, sensor, quantity,
        sample_time, delay_samples, discretisation, n_modes); ``sensor_type``
        is the deprecated spelling of ``quantity``.
    """
    if "sensor_type" in options:
        from .analysis.modal_damping import quantity_argument

        options["quantity"] = quantity_argument(options.pop("quantity", None),
                                                options.pop("sensor_type"))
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
                   sensor=sensor, quantity=sensor_type, sample_time=sample_time,
                   delay_samples=delay_samples, discretisation=discretisation,
                   n_modes=n_modes)


def mimo_loop_of(model, actuator=1, sensor=None, controller=None, *, kp: float = 0.0,
                 sensor_type: str = "velocity", **options):
    """The MIMO FeedbackLoop an analysis function was given, or None for a SISO analysis.

    A MIMO :class:`~beamavc.control.FeedbackLoop` is returned as it is; lists of
    actuators or sensors, or a gain matrix / list of gains as ``controller``,
    build one (``controller`` None: the identity, i.e. unit decentralised
    gains, scanned by the multiplier g). Anything else is SISO (None).
    """
    if isinstance(model, FeedbackLoop):
        return model if model.is_mimo else None
    if isinstance(model, tuple):                 # (plant, controller): MIMO plants only
        plant, ctrl = model if len(model) == 2 else (None, None)
        if isinstance(plant, StateSpace) and (plant.n_inputs, plant.n_outputs) != (1, 1):
            return FeedbackLoop(plant, ctrl)
        return None
    if isinstance(model, StateSpace) and (model.n_inputs, model.n_outputs) != (1, 1):
        # a bare MIMO plant: unit output feedback u = w - g y unless a controller is given
        return FeedbackLoop(model, np.eye(model.n_inputs, model.n_outputs)
                            if controller is None else controller)
    if not mimo_arguments(controller, actuator, sensor):
        return None
    if kp:
        raise ValueError(f"kp = {kp!r} is the proportional gain of a SISO PD loop; a MIMO "
                         "loop takes a gain matrix or a state-space controller")
    if controller is None:
        n = len(actuator) if isinstance(actuator, (list, tuple, np.ndarray)) else 1
        controller = np.eye(n)
    options = {k: v for k, v in options.items() if k in (
        "sample_time", "delay_samples", "discretisation", "n_modes")}
    return FeedbackLoop(model, controller, actuator, sensor, quantity=sensor_type, **options)
