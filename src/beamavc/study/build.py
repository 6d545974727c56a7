"""The :class:`Study` and THE constructors of a study's model, structure and loop.

:func:`model_from_values` / :func:`structure_from_values` build the structural
model of validated study values (CLI, study files, sweeps, the app);
:func:`study_from_values`, :func:`study_from_dict`, :func:`load_study` the whole
:class:`Study`, whose :meth:`~Study.build_model` / :meth:`~Study.build_loop` are
the one place models and loops are built from user input.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from .. import defaults as D
from .._validation import suggest
from .schema import ARRAY_TABLES, SCHEMA, value_of
from .tables import (
    ControllerSettings,
    FrequencyRange,
    ImportedModel,
    Loop,
    Output,
    PatchMaterial,
    Sampling,
    Simulation,
    Uncertain,
)
from .toml import MAX_FILE_BYTES, parse_toml, read_toml, to_toml
from .validate import LAW_QUANTITY, channel_ends, iff_sensor, patch_material, validate_values


def _default_model():
    from ..models.lumped import LumpedBeam

    return LumpedBeam()


@dataclass(frozen=True)
class Study:
    """A whole study: the model (beam, discretisation, damping) and what to do with it.

    Attributes
    ----------
    model : LumpedBeam or FEBeam
        Beam, N, mass model, stiffness factor and damping (an
        :class:`~beamavc.models.fe_beam.FEBeam` when ``model.kind = 'fe'``).
    loop, controller, sampling, simulation, frequency, output
        The other tables of the study file.

    Notes
    -----
    The one object that CLI options (through the CLI's option table), study
    files (:meth:`from_toml`) and the explorer app map to. Structure options
    to come (boundary, tip and point masses, segments, transducers, MIMO
    loops) become new schema keys and fields of these tables, built in
    :func:`model_from_values` and :meth:`build_loop`.

    Examples
    --------
    >>> s = Study.from_dict({"model": {"n_elements": 10}, "loop": {"quantity": "velocity"}})
    >>> s.build_model().n_elements, s.build_loop().sensor
    (10, 10)
    """

    model: object = field(default_factory=_default_model)
    loop: Loop = field(default_factory=Loop)
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    sampling: Sampling = field(default_factory=Sampling)
    simulation: Simulation = field(default_factory=Simulation)
    frequency: FrequencyRange = field(default_factory=FrequencyRange)
    output: Output = field(default_factory=Output)
    patch: PatchMaterial = field(default_factory=PatchMaterial)
    transducers: tuple = ()
    channels: tuple = ()
    uncertain: Uncertain = field(default_factory=Uncertain)
    source: ImportedModel | None = None

    @property
    def beam(self):
        """The :class:`~beamavc.models.beam.Beam` of the model (its first segment's for a
        structure).

        Raises
        ------
        ValueError
            The model is imported (``[import]``): it has no beam.
        """
        beam = getattr(self.model, "beam", None)
        if beam is not None:
            return beam
        if self.source is not None:
            raise ValueError(f"an imported model ({self.source.matrices}) has no beam")
        from ..models.beam import Beam

        st = self.model.structure
        s0 = st.segments[0]
        return Beam(st.length, s0.width, s0.thickness, s0.youngs_modulus, s0.density)

    @property
    def structure(self):
        """The :class:`~beamavc.models.structure.Structure` of the model (segments, masses,
        ends)."""
        from ..models.build import structure_of

        return structure_of(self.model)

    @property
    def actuator_node(self) -> int:
        """The actuator node: ``loop.actuator``, or the node at ``loop.actuator_x``."""
        if self.loop.actuator_x is None:
            return self.loop.actuator
        from ..models.positions import node_for

        return node_for(self.model, self.loop.actuator_x, "loop.actuator_x")

    @property
    def model_kind(self) -> str:
        """'lumped', 'fe', or 'imported' (an ``[import]`` model)."""
        from ..models.lumped import LumpedBeam

        if self.source is not None:
            return "imported"
        return "lumped" if isinstance(self.model, LumpedBeam) else "fe"

    @property
    def n_elements(self) -> int:
        """Number N of elements of the model."""
        return self.model.n_elements

    @property
    def damping(self):
        """The passive damping of the model."""
        return self.model.damping

    @property
    def quantity(self) -> str:
        """The sensor quantity ('displacement', 'velocity' or 'acceleration')."""
        return self.loop.quantity

    @property
    def sensor(self):
        """The sensor node: ``loop.sensor``, the node at ``loop.sensor_x``, else the tip
        (a ``[[transducer]]`` name or ``sensor_patch``: the transducer, see
        :meth:`build_sensor`)."""
        if isinstance(self.loop.sensor, str) or self.loop.sensor_patch is not None:
            return self.build_sensor()
        if self.loop.sensor_x is not None:
            from ..models.positions import node_for

            return node_for(self.model, self.loop.sensor_x, "loop.sensor_x")
        return self.model.n_nodes if self.loop.sensor is None else self.loop.sensor

    def transducer(self, name: str):
        """The ``[[transducer]]`` named ``name``."""
        for t in self.transducers:
            if t.name == name:
                return t
        names = [t.name for t in self.transducers]
        raise ValueError(f"no [[transducer]] named {name!r} (names: "
                         f"{', '.join(map(repr, names)) or 'none'}){suggest(name, names)}")

    def build_actuator(self):
        """The loop's actuator: a node number or a transducer object."""
        lp = self.loop
        if lp.actuator_patch is not None:
            from ..transducers import PiezoPatch

            return PiezoPatch(*lp.actuator_patch, **self.patch.parameters(),
                              name="actuator patch")
        if isinstance(lp.actuator, str):
            return self.transducer(lp.actuator)
        return self.actuator_node

    def build_sensor(self):
        """The loop's sensor: a node number (the tip N unless set) or a transducer object.

        A ``sensor_patch`` on the span of the ``actuator_patch`` is the same
        patch (self-sensing, collocated).
        """
        lp = self.loop
        if lp.sensor_patch is not None:
            if lp.actuator_patch is not None and list(lp.sensor_patch) == list(
                    lp.actuator_patch):
                return self.build_actuator()
            from ..transducers import PiezoPatch

            return PiezoPatch(*lp.sensor_patch, **self.patch.parameters(), name="sensor patch")
        if isinstance(lp.sensor, str):
            return self.transducer(lp.sensor)
        return self.sensor

    def to_dict(self) -> dict[str, dict[str, object]]:
        """The study as nested plain data (tables -> keys; unset keys omitted)."""
        from ..models.lumped import LumpedBeam

        m, d = self.model, self.model.damping
        if self.source is not None:
            out = {"import": {k: v for k, v in vars(self.source).items() if v is not None}}
            return self._tables_dict(out, d)
        if isinstance(m, LumpedBeam):
            model = {"kind": "lumped", "n_elements": m.n_elements, "mass_model": m.mass_model,
                     "stiffness_factor": ("auto" if m.stiffness_factor is None
                                          else m.stiffness_factor)}
        else:
            model = {"kind": "fe", "n_elements": m.n_elements, "fe_mass": m.mass_model}
        out: dict[str, dict[str, object]] = {"beam": self.beam.as_dict(), "model": model}
        st = getattr(m, "structure", None)
        if st is not None:
            _structure_keys(st, out)
        return self._tables_dict(out, d)

    def _tables_dict(self, out: dict, d) -> dict[str, dict[str, object]]:
        """``out`` (the model's tables) with the damping and the other tables."""
        from ..models.damping import ModalDamping

        if isinstance(d, ModalDamping):
            out["damping"] = {"kind": "modal", "ratios": list(d.values)}
        elif d.is_zero:
            out["damping"] = {"kind": "none"}
        else:
            out["damping"] = {"kind": "rayleigh", "alpha": d.alpha, "beta": d.beta}
        for name in ("loop", "patch", "controller", "sampling", "simulation", "frequency",
                     "output"):
            if name == "output" and self.uncertain.ranges():
                out["uncertain"] = self.uncertain.ranges()
            obj = getattr(self, name)
            out[name] = {k: v for k, v in vars(obj).items() if v is not None}
        for node in ("actuator", "sensor"):          # a position or a patch replaces the node
            if out["loop"].get(f"{node}_x") is not None \
                    or out["loop"].get(f"{node}_patch") is not None:
                out["loop"].pop(node, None)
        if self.transducers:
            out["transducer"] = [{k: v for k, v in t.as_dict().items() if v is not None}
                                 for t in self.transducers]
        if self.channels:             # the channels are the loop's actuators and sensors
            out["loop"].pop("actuator", None)
            out["loop"].pop("sensor", None)
            out["channel"] = [{k: v for k, v in c.items() if v is not None}
                              for c in self.channels]
        return out

    def to_toml(self) -> str:
        """The study as a TOML study file (loads back to an equal study)."""
        return to_toml(self.to_dict())

    # ---------------------------------------------------------------- constructors
    @classmethod
    def from_dict(cls, data: Mapping) -> Study:
        """Validate nested plain data (TOML tables -> keys) into a Study.

        Raises
        ------
        ValueError
            One line naming the key path, the value and the valid range.
        """
        return study_from_dict(data)

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> Study:
        """Read a TOML study file (see :func:`load_study`)."""
        return load_study(path)

    @classmethod
    def from_text(cls, text: str) -> Study:
        """Parse a study given as TOML text."""
        if not isinstance(text, str):
            raise TypeError(f"text must be a str of TOML, got {type(text).__name__}")
        if len(text) > MAX_FILE_BYTES:
            raise ValueError(f"a study is at most {MAX_FILE_BYTES} characters, got "
                             f"{len(text)}")
        return study_from_dict(parse_toml(text, ""))

    def replace(self, **tables) -> Study:
        """A copy with whole tables replaced, e.g. ``study.replace(loop=Loop(sensor=3))``."""
        return replace(self, **tables)

    # ---------------------------------------------------------------- builders
    def build_model(self):
        """The structural model of the study (LumpedBeam or FEBeam; frozen, shared)."""
        return self.model

    def build_controller(self, gain: float | None = None):
        """The controller: velocity feedback T_D, or PD (k_P, T_D) if ``controller.kp``;
        a damping law of :mod:`beamavc.control.damping_laws` for the other
        ``controller.law`` values (tuned on ``controller.target_mode`` if set).

        ``gain`` overrides ``controller.gain`` (e.g. 1.0 for a unit-gain loop).
        """
        from ..control import PDController, VelocityFeedback

        c = self.controller
        td = c.gain if gain is None else gain
        if c.law == "iff" or (c.law == "velocity" and self._reads_force()):
            if c.kp:
                raise ValueError(f"controller.kp applies to velocity/PD feedback; a strut's "
                                 f"force sensor closes integral force feedback "
                                 f"(controller.gain g), got controller.kp = {c.kp:g}")
            from ..control.damping_laws import IntegralForceFeedback

            return IntegralForceFeedback(td)
        if c.law == "velocity":
            kp = c.kp
            return PDController(kp, td) if kp else VelocityFeedback(td)
        if c.law == "lqg":
            return self._lqg_controller(td)
        from ..control import damping_laws as dl

        if c.target_mode is not None:
            plant = self._modal_plant(LAW_QUANTITY[c.law])
            tune = {"dvf": dl.tune_dvf, "ppf": dl.tune_ppf, "resonant": dl.tune_resonant,
                    "irc": dl.tune_irc}[c.law]
            kwargs = {"feedthrough": c.feedthrough} if c.law == "irc" else {}
            return tune(plant, c.target_mode, **kwargs).controller
        if c.law == "dvf":
            return dl.DirectVelocityFeedback(td)
        if c.law in ("ppf", "resonant"):
            cls = dl.PositivePositionFeedback if c.law == "ppf" else dl.ResonantController
            return cls.from_hz(td, c.frequency, c.filter_damping)
        return dl.IntegralResonantControl(td, c.feedthrough)

    def _lqg_controller(self, gain: float):
        """``law = 'lqg'``: :func:`~beamavc.control.optimal.design_lqg` on the lowest
        ``controller.lqg_modes`` modes of the loop's plant (its quantity), its compensator
        K(s) times ``gain`` (1: the design) as an :class:`~beamavc.control.LTIController`
        (the one loop type: margins, root locus and simulation scan that multiplier)."""
        from ..control import LTIController
        from ..control.optimal import design_lqg

        if self._reads_force():
            raise ValueError("controller.law = 'lqg' designs on the modal plant of a "
                             "motion-type signal (a node's motion, a voltage-driven patch's "
                             "charge); a strut's force or a charge-driven patch's voltage "
                             "carries a feed-through that model does not hold: use "
                             "controller.law = 'iff' there")
        plant = self._modal_plant(self.loop.quantity)
        design = self.controller.lqg_design()
        if len(design["modes"]) > plant.n_modes:
            raise ValueError(f"controller.lqg_modes must be at most the model's "
                             f"{plant.n_modes} modes, got {len(design['modes'])}")
        from numpy.linalg import LinAlgError

        try:
            lqg = design_lqg(plant, **design)
        except (ValueError, LinAlgError) as exc:    # scipy's Riccati solvers
            raise ValueError(f"controller.law = 'lqg': the design on modes 1.."
                             f"{len(design['modes'])} failed ({exc}); fewer controller."
                             "lqg_modes or other weights may give a solvable Riccati "
                             "equation") from None
        return LTIController(lqg.realization(), gain)

    def _mimo_lqg_loop(self, model, actuators, sensors, gain):
        """``law = 'lqg'`` on a MIMO loop: one LQG design on the loop's m x p modal plant
        (its quantity; node or transducer channels), the loop's multiplier ``gain``
        (``controller.gain``; 1: the design)."""
        from ..control import FeedbackLoop
        from ..control.modal_plant import ModalPlant
        from ..control.optimal import design_lqg
        from ..lti.plant import plant

        lp, sp = self.loop, self.sampling
        import numpy as np

        P = plant(model, list(actuators), list(sensors), "displacement")
        if np.any(P.D):
            raise ValueError("controller.law = 'lqg' designs on the modal plant of "
                             "motion-type signals; a strut's force or a charge-driven "
                             "patch's voltage carries a feed-through that model does not "
                             "hold: use decentralised IFF (controller.gains) there")
        modal = ModalPlant.from_state_space(P, quantity=lp.quantity)
        design = self.controller.lqg_design()
        if len(design["modes"]) > modal.n_modes:
            raise ValueError(f"controller.lqg_modes must be at most the model's "
                             f"{modal.n_modes} modes, got {len(design['modes'])}")
        from numpy.linalg import LinAlgError

        try:
            lqg = design_lqg(modal, **design)
        except (ValueError, LinAlgError) as exc:    # scipy's Riccati solvers
            raise ValueError(f"controller.law = 'lqg': the MIMO design on modes 1.."
                             f"{len(design['modes'])} failed ({exc}); fewer controller."
                             "lqg_modes or other weights may give a solvable Riccati "
                             "equation") from None
        g = self.controller.gain if gain is None else gain
        return FeedbackLoop(model, lqg.realization(), actuators, sensors, lp.quantity,
                            sp.sample_time, sp.delay_samples, gain=g)

    def _modal_plant(self, quantity: str):
        """The SISO loop's plant in modal form (``quantity`` applied to its
        displacement-level output), which the ``tune_*`` functions take: node
        forces and sensors (:meth:`ModalPlant.from_model`), or the loop's
        transducers (patches, named transducers) through
        :func:`beamavc.lti.plant.plant`."""
        from ..control.modal_plant import ModalPlant

        act = self.build_actuator()
        lp = self.loop
        sen = None if (lp.sensor is None and lp.sensor_x is None and lp.sensor_patch is None) \
            else self.build_sensor()
        if isinstance(act, int) and (sen is None or isinstance(sen, int)):
            return ModalPlant.from_model(self.model, act, sen, quantity)
        from ..lti.plant import plant

        return ModalPlant.from_state_space(plant(self.model, act, sen, "displacement"),
                                           quantity=quantity)

    def _reads_force(self) -> bool:
        """The SISO loop's sensor is an active strut or a charge-driven patch (IFF)."""
        lp = self.loop
        if not isinstance(lp.sensor, str):
            return False
        return iff_sensor(self.build_actuator(), self.build_sensor())

    def build_loop(self, gain: float | None = None):
        """The feedback loop of the study (:class:`~beamavc.control.FeedbackLoop`, or a
        a MIMO :class:`~beamavc.control.FeedbackLoop` when ``loop.actuators`` / ``loop.sensors``
        are given: decentralised ``controller.gains``, else ``controller.gain`` on every
        channel).

        Parameters
        ----------
        gain : float, optional
            T_D [N s/m] instead of ``controller.gain`` (a MIMO loop: a multiplier of
            ``controller.gains``).
        """
        from ..control import FeedbackLoop
        from ..control.mimo import decentralised_controller

        lp, sp = self.loop, self.sampling
        if self.channels:
            model = self.build_model()

            def pick(v):
                return self.transducer(v) if isinstance(v, str) else v

            ends = [channel_ends(ch) for ch in self.channels]
            acts = tuple(pick(a) for a, _ in ends)
            sens = tuple(pick(s) for _, s in ends)
            if self.controller.law == "lqg":
                return self._mimo_lqg_loop(model, acts, sens, gain)
            if self.channels[0]["gain"] is not None:
                ctrl = [ch["gain"] * (1.0 if gain is None else gain) for ch in self.channels]
            else:
                ctrl = [self.controller.gain if gain is None else gain] * len(acts)
            return FeedbackLoop(model, decentralised_controller(ctrl, acts, sens), acts, sens,
                                lp.quantity, sp.sample_time, sp.delay_samples)
        if lp.is_mimo:
            c = self.controller
            acts = lp.actuators if lp.actuators is not None else [lp.actuator]
            sens = lp.sensors if lp.sensors is not None else acts
            if c.law == "lqg":
                return self._mimo_lqg_loop(self.build_model(), tuple(acts), tuple(sens), gain)
            if c.gains is not None:
                ctrl = [g * (1.0 if gain is None else gain) for g in c.gains]
            else:
                ctrl = c.gain if gain is None else gain
            return FeedbackLoop(self.build_model(), ctrl, tuple(acts), tuple(sens),
                                lp.quantity, sp.sample_time, sp.delay_samples)
        if lp.sensor is None and lp.sensor_x is None and lp.sensor_patch is None:
            sensor = None
        else:
            sensor = self.build_sensor()
        return FeedbackLoop(self.build_model(), self.build_controller(gain),
                            self.build_actuator(), sensor, lp.quantity, sp.sample_time,
                            sp.delay_samples)

    def frequency_grid_hz(self):
        """The study's frequency grid [Hz] (log-spaced, dense at the resonances)."""
        import math

        from ..lti.frf import frequency_grid

        f = self.frequency
        w = frequency_grid(2 * math.pi * f.fmin, 2 * math.pi * f.fmax, f.points,
                           model=self.build_model())
        return w / (2 * math.pi)


def _structure_keys(st, out: dict) -> None:
    """Study keys of a Structure (elastic ends are written as springs at the ends)."""
    import math as _m

    from ..models.structure import ElasticSupport

    model, beam = out["model"], out["beam"]
    ends = []
    for x, e in ((0.0, st.left), (st.length, st.right)):
        if isinstance(e, ElasticSupport):
            ends.append("free")
            if e.translational or e.rotational:
                beam.setdefault("spring", []).append(
                    {"position": x, "translational": e.translational, "rotational": e.rotational})
        else:
            ends.append(e)
    model["boundary"] = "-".join(ends)
    if not st.is_uniform or st.n_segments > 1:
        beam["segment"] = [sg.as_dict() for sg in st.segments]
    if st.point_masses:
        beam["point_mass"] = [p.as_dict() for p in st.point_masses]
    for sp in st.springs:
        beam.setdefault("spring", []).append(sp.as_dict())
    if st.allow_rigid_body:
        model["allow_rigid_body"] = True
    del _m


def model_from_values(values: Mapping[str, object], positions=()):
    """THE constructor of a study's structural model (CLI, study files, sweeps, app).

    Parameters
    ----------
    values : mapping
        ``{"section.key": value}`` of the ``beam``, ``model`` and ``damping``
        tables (absent keys take their defaults; the model classes validate
        the values and name their own parameters in errors).
    positions : sequence of float
        More transducer positions [m] the FE mesh must hold (e.g. the
        candidates of a placement study), besides ``loop.actuator_x``/``sensor_x``.

    Returns
    -------
    LumpedBeam or FEBeam

    Notes
    -----
    A loop with piezoelectric patches (``loop.actuator_patch``/``sensor_patch``
    or a ``[[transducer]]`` of kind 'patch' named by the loop) on a study that
    does not choose the model (no ``model.kind``, ``mass_model`` or
    ``stiffness_factor``) gets the FE model of :func:`patch_model_choice`: the
    lumped model's patch coupling is the exact one divided by eta.
    """
    from ..models.beam import Beam
    from ..models.lumped import LumpedBeam

    if "import.matrices" in values:
        return imported_model(values)
    if "model.kind" not in values:
        lumped_keys = any(k in values for k in ("model.mass_model", "model.stiffness_factor"))
        values, _, _ = patch_model_choice(values, study_patch_spans(values),
                                          kind_given=lumped_keys,
                                          n_given="model.n_elements" in values)

    def g(path):
        return value_of(values, path)

    beam_keys = {k.name: g(k.path) for k in SCHEMA if k.section == "beam"}
    eta = g("model.stiffness_factor")
    structure = structure_from_values(values)
    damping = damping_from_values(values, structure)
    length = structure.length if structure is not None else beam_keys["length"]
    positions = _mesh_positions(values, length, positions)
    if structure is None:
        beam = Beam(**beam_keys)
        if g("model.kind") == "fe" and not positions:
            from ..models.fe_beam import FEBeam

            return FEBeam(beam, n_elements=g("model.n_elements"), mass_model=g("model.fe_mass"),
                          damping=damping)
        if g("model.kind") == "lumped":
            model = LumpedBeam(beam, n_elements=g("model.n_elements"),
                               mass_model=g("model.mass_model"),
                               stiffness_factor=None if eta in ("auto", None) else eta,
                               damping=damping)
            from ..models.guards import check_element_length

            check_element_length(model)  # user input: warn when elements are thicker than long
            return model
        from ..models.structure import Structure

        structure = Structure.from_beam(beam)
    from ..models.build import build_model

    lumped = g("model.kind") == "lumped"
    mass = g("model.mass_model") if lumped else g("model.fe_mass")
    try:
        return build_model(structure, g("model.kind"), g("model.n_elements"), damping=damping,
                           positions=positions, mass_model=mass,
                           stiffness_factor=None if (not lumped or eta in ("auto", None))
                           else eta)
    except ValueError as exc:
        raise _study_error(exc) from None


def imported_model(values: Mapping[str, object]):
    """The ``[import]`` model of validated study values, with the ``[damping]`` keys.

    A Matrix Market directory (:func:`beamavc.structures.read_matrix_market`),
    or a Nastran ``.op2`` / ``.op4`` / ``.pch`` (DMIG) file and its bulk data
    (:func:`~beamavc.structures.read_op2`, :func:`~beamavc.structures.read_op4`,
    :func:`~beamavc.structures.read_dmig`);
    relative paths from the working directory, as the output paths.
    """
    from dataclasses import replace as _replace

    from ..structures import read_dmig, read_matrix_market, read_op2, read_op4

    def g(path):
        return value_of(values, path)

    path, unit = str(g("import.matrices")), g("import.length_unit")
    try:
        if path.lower().endswith(".op2"):
            model = read_op2(path, bulk=g("import.bulk"), mass=g("import.mass") or "MGG",
                             stiffness=g("import.stiffness") or "KGG", spc=g("import.spc"),
                             length_unit=unit)
        elif path.lower().endswith(".pch"):
            model = read_dmig(path, bulk=g("import.bulk"), mass=g("import.mass") or "MAAX",
                              stiffness=g("import.stiffness") or "KAAX", spc=g("import.spc"),
                              length_unit=unit)
        elif path.lower().endswith(".op4"):
            model = read_op4(path, bulk=g("import.bulk"), mass=g("import.mass") or "MAA",
                             stiffness=g("import.stiffness") or "KAA", spc=g("import.spc"),
                             length_unit=unit)
        else:
            model = read_matrix_market(path, length_unit=unit)
    except ValueError as exc:
        raise ValueError(f"import.matrices = {path!r}: {exc}") from None
    return _replace(model, damping=damping_from_values(values))


def damping_from_values(values: Mapping[str, object], structure=None):
    """The passive damping of the ``[damping]`` keys (Rayleigh, modal or none).

    A ``structure`` with rigid-body modes gets alpha = 0 unless the study gives
    alpha (:func:`beamavc.models.damping.default_damping`: alpha M is a dashpot to the
    ground).
    """
    from ..models.damping import NO_DAMPING, ModalDamping, RayleighDamping

    kind = values.get("damping.kind") or ("modal" if "damping.ratios" in values else "rayleigh")
    if kind == "none":
        return NO_DAMPING
    if kind == "modal":
        ratios = value_of(values, "damping.ratios")
        return ModalDamping(tuple(ratios) if isinstance(ratios, (list, tuple)) else (ratios,))
    if "damping.rayleigh_ratios" in values:
        z1, f1, z2, f2 = values["damping.rayleigh_ratios"]
        try:
            return RayleighDamping.from_ratios(z1, f1, z2, f2)
        except ValueError as exc:
            raise ValueError(f"damping.rayleigh_ratios: {exc}") from None
    free = structure is not None and structure.n_rigid_body_modes > 0
    alpha = value_of(values, "damping.alpha") if "damping.alpha" in values or not free else 0.0
    return RayleighDamping(alpha, value_of(values, "damping.beta"))


def _mesh_positions(values: Mapping[str, object], length: float, more=()) -> list[float]:
    """The transducer positions [m] the FE mesh must hold (each checked on the beam)."""
    for p in ("loop.actuator_x", "loop.sensor_x"):
        x = values.get(p)
        if x is not None and not 0.0 <= x <= length * (1 + 1e-12):
            raise ValueError(f"{p} must be in [0, {length:g}] m (0 = the left end, the clamp; "
                             f"{length:g} = the right end), got {x:g}")
    return [values[p] for p in ("loop.actuator_x", "loop.sensor_x") if p in values] \
        + [float(x) for x in more] \
        + [float(c[k]) for c in values.get("channel", ()) for k in ("actuator_x", "sensor_x")
           if c.get(k) is not None]


#: elements of the FE model a loop with piezoelectric patches gets when neither the study
#: nor the command line chooses the model (the guide's example, actuator 0..0.1 m and
#: sensor 0.4..0.5 m: critical gain 98,807.87 V s/C, within 1.1e-7 of N = 100 and 400)
PATCH_FE_ELEMENTS = 50


def study_patch_spans(values: Mapping[str, object]) -> list[tuple[float, float]]:
    """(start, end) [m] of every piezoelectric patch the study's loop uses.

    The spans ``loop.actuator_patch``/``loop.sensor_patch`` and the
    ``[[transducer]]`` patches named by ``loop.actuator``/``sensor``, the MIMO
    lists ``loop.actuators``/``sensors`` or a ``[[channel]]``.
    """
    from ..transducers import PiezoPatch

    spans = [(float(values[p][0]), float(values[p][1]))
             for p in ("loop.actuator_patch", "loop.sensor_patch")
             if values.get(p) is not None]
    patches = {t.name: t for t in values.get("transducer", ()) or ()
               if isinstance(t, PiezoPatch)}
    names: list[object] = []
    for p in ("loop.actuator", "loop.sensor", "loop.actuators", "loop.sensors"):
        v = values.get(p)
        names += list(v) if isinstance(v, (list, tuple)) else [v]
    for c in values.get("channel", ()) or ():
        names += [c.get("actuator"), c.get("sensor")]
    spans += [(patches[n].start, patches[n].end) for n in names
              if isinstance(n, str) and n in patches]
    return spans


def lumped_patch_error(n_elements: int, stiffness_factor=None) -> float:
    """Relative error of the lumped model's patch coupling, ``1/eta - 1`` [-].

    A patch loads the lumped beam through its torsion springs, each of
    stiffness ``eta E I / dL`` (eq. 13) where the continuum segment has
    ``E I / dL``: one volt bends each spring by ``1/eta`` of the exact
    rotation, so the charge per volt (actuator and sensor alike) is the exact
    one divided by eta, by construction; eta -> 1 only like 1 + 3/(2N).

    Examples
    --------
    >>> round(100 * lumped_patch_error(14), 1), round(100 * lumped_patch_error(100), 2)
    (-9.9, -1.48)
    """
    from ..models.lumped import stiffness_factor as closed_form

    eta = closed_form(n_elements) if stiffness_factor in (None, "auto") \
        else float(stiffness_factor)
    return 1.0 / eta - 1.0


def patch_model_choice(values: Mapping[str, object], spans, *, kind_given: bool,
                       n_given: bool) -> tuple[dict, str | None, int]:
    """The model of a loop with piezoelectric patches: (values, note, node factor).

    Without patches (``spans`` empty) the values are returned as they are.
    When the model kind was not chosen (``kind_given`` False), the model
    becomes FE (its patch coupling converges; the lumped one is exact/eta,
    :func:`lumped_patch_error`): with the given N if ``n_given``, else with
    the smallest multiple of the default N from :data:`PATCH_FE_ELEMENTS` on
    that puts every patch end on a node; node numbers of the default mesh
    map to the FE mesh times the returned factor (the same points). A chosen
    lumped model stays, with a note stating its patch error.

    Parameters
    ----------
    values : mapping
        ``{"section.key": value}`` of the study.
    spans : sequence of (float, float)
        The patches' (start, end) [m] (:func:`study_patch_spans`).
    kind_given, n_given : bool
        Whether the user chose the model kind (or a lumped-only key) and N.

    Returns
    -------
    values : dict
    note : str or None
        One line for stderr (CLI wording), None without patches.
    factor : int
        Node q of the default mesh is node ``factor * q`` of the returned one.
    """
    values = dict(values)
    if not spans:
        return values, None, 1
    n = int(value_of(values, "model.n_elements"))
    eta = value_of(values, "model.stiffness_factor")
    err = lumped_patch_error(n, eta)
    kind = values.get("model.kind", D.MODEL_KIND)
    if kind_given:
        if kind != "lumped":
            return values, None, 1
        return values, (f"the lumped model's patch coupling (charge per volt) is the exact "
                        f"one divided by its stiffness factor eta, {100 * err:+.1f} % at "
                        f"N = {n} by construction; --model fe (model.kind = 'fe') converges "
                        "to the exact value"), 1
    factor = 1
    if not n_given:
        from ..transducers.instrument import refinement_factor

        structure = structure_from_values(values)
        length = structure.length if structure is not None else value_of(values, "beam.length")
        factor = -(-PATCH_FE_ELEMENTS // n)                     # ceil
        ends = [x for span in spans for x in span]
        factor *= refinement_factor(factor * n, length, ends) or 1
    values.update({"model.kind": "fe", "model.n_elements": factor * n})
    for key in ("model.mass_model", "model.stiffness_factor"):
        values.pop(key, None)
    return values, (f"patches need the FE model: using --model fe -N {factor * n} "
                    f"(model.kind = 'fe'; the lumped model's patch charge per volt is the "
                    f"exact one / eta, {100 * err:+.1f} % at N = {n}; give --model lumped "
                    f"to keep it)"), factor


def _study_error(exc: ValueError) -> ValueError:
    """A structure error re-phrased with study keys (segments -> beam.segment, ...)."""
    msg = str(exc)
    for param, key in (("segments[", "beam.segment["), ("point_masses[", "beam.point_mass["),
                       ("springs[", "beam.spring["), ("positions[", "loop position["),
                       ("segments must add up", "beam.segment lengths must add up"),
                       ("pass allow_rigid_body=True (study key model.allow_rigid_body)",
                        "set model.allow_rigid_body = true"),
                       ("model='fe' (CLI: --model fe; study key model.kind)",
                        "model.kind = 'fe' (CLI: --model fe)")):
        msg = msg.replace(param, key)
    return ValueError(msg)


def structure_from_values(values: Mapping[str, object]):
    """The :class:`~beamavc.models.structure.Structure` of a study, or None for the plain
    cantilever.

    None when no structure key is set (boundary, tip mass, point masses,
    segments, springs, rigid-body consent): the paper's uniform clamped-free
    beam of the ``[beam]`` table, built as today.
    """
    structural = ("model.boundary", "model.tip_mass", "model.tip_rotary_inertia",
                  "model.allow_rigid_body", *ARRAY_TABLES)
    if not any(p in values and values[p] not in (None, [], 0.0, False, "clamped-free")
               for p in structural):
        return None
    from ..models.structure import PointMass, Segment, Spring, Structure

    def g(path):
        return value_of(values, path)

    beam = {k.name: g(k.path) for k in SCHEMA if k.section == "beam"}
    rows = values.get("beam.segment") or [{"length": beam["length"]}]
    segments = tuple(Segment(**{**{k: beam[k] for k in ("width", "thickness", "youngs_modulus",
                                                           "density")}, **row})
                     for row in rows)
    length = beam["length"] if ("beam.length" in values or "beam.segment" not in values) \
        else None
    total = sum(sg.length for sg in segments)
    masses = [PointMass(r["position"], r["mass"], r["rotary_inertia"])
              for r in values.get("beam.point_mass", [])]
    tip, tip_j = g("model.tip_mass"), g("model.tip_rotary_inertia")
    if tip or tip_j:
        end = length if length is not None else total
        for i, p in enumerate(masses):
            if abs(p.position - end) <= 1e-9 * end:
                raise ValueError(f"model.tip_mass and beam.point_mass[{i}] are both at the "
                                 f"right end x = {end:g} m; give one (add the masses)")
        masses.append(PointMass(end, tip, tip_j))
    springs = [Spring(r["position"], r["translational"], r["rotational"])
               for r in values.get("beam.spring", [])]
    left, right = g("model.boundary").split("-")
    if tip or tip_j:
        _check_tip_mass(right, tip, tip_j)
    try:
        return Structure(segments, tuple(masses), left, right, tuple(springs), length=length,
                         allow_rigid_body=g("model.allow_rigid_body"))
    except ValueError as exc:
        raise _study_error(exc) from None


#: what each end condition fixes: (deflection, rotation)
_END_FIXES = {"clamped": (True, True), "pinned": (True, False), "sliding": (False, True),
              "free": (False, False)}


def _check_tip_mass(right: str, mass: float, inertia: float) -> None:
    """A tip mass whose motion the right-end support fixes would do nothing: refused."""
    fixes_w, fixes_theta = _END_FIXES[right]
    if mass and fixes_w:
        raise ValueError(f"model.tip_mass = {mass:g} kg sits on a {right} right end, which "
                         "fixes its deflection (the mass would do nothing); remove it, or "
                         "give model.boundary a free or sliding right end")
    if inertia and fixes_theta:
        raise ValueError(f"model.tip_rotary_inertia = {inertia:g} kg m^2 sits on a {right} "
                         "right end, which fixes its rotation (it would do nothing); remove "
                         "it, or give model.boundary a free or pinned right end")


def study_from_values(values: Mapping[str, object], model=None) -> Study:
    """Build a :class:`Study` from validated ``{"section.key": value}`` (defaults elsewhere).

    ``model``: the structural model already built from these values (the CLI
    builds it once for every loop of a command); default built here.
    """
    def g(path):
        return value_of(values, path)

    def part(cls, section):
        return cls(**{k.name: g(k.path) for k in SCHEMA if k.section == section})

    controller = part(ControllerSettings, "controller")
    if controller.law == "lqg" and "controller.gain" not in values:   # the design itself
        controller = replace(controller, gain=1.0)
    source = None
    if "import.matrices" in values:
        source = part(ImportedModel, "import")
    return Study(model=model_from_values(values) if model is None else model,
                 source=source, loop=part(Loop, "loop"),
                 controller=controller,
                 sampling=part(Sampling, "sampling"), simulation=part(Simulation, "simulation"),
                 frequency=part(FrequencyRange, "frequency"), output=part(Output, "output"),
                 patch=patch_material(values),
                 transducers=tuple(values.get("transducer", ())),
                 channels=tuple(values.get("channel", ())),
                 uncertain=part(Uncertain, "uncertain"))


def study_from_dict(data: Mapping) -> Study:
    """Validate a study given as nested mapping (as parsed from TOML) into a :class:`Study`.

    Examples
    --------
    >>> study_from_dict({"model": {"n_elements": 10}}).model.n_elements
    10
    >>> study_from_dict({"beam": {"length": -1}})
    Traceback (most recent call last):
    ...
    ValueError: beam.length must be a finite number > 0 m, got -1
    """
    return study_from_values(validate_values(data))


def read_study_values(path: str | os.PathLike, ignore=()) -> dict[str, object]:
    """Read and validate a study file; return the keys it sets (see :func:`validate_values`).

    ``ignore``: top-level tables left out (the commands' ``--config`` ignores the
    ``[sweep]`` table, which ``beamavc sweep`` reads).

    Raises
    ------
    ValueError
        ``"FILE: <message>"`` for a missing or unreadable file, invalid TOML or
        an invalid key.
    """
    p = Path(path)
    data = read_toml(p)
    data = {k: v for k, v in data.items() if k not in ignore}
    try:
        return validate_values(data)
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None


def load_study(path: str | os.PathLike) -> Study:
    """Read a TOML study file into a validated :class:`Study`.

    Parameters
    ----------
    path : str or path-like
        The study file (UTF-8 TOML).

    Raises
    ------
    ValueError
        One line: ``"FILE: beam.length must be a finite number > 0 m, got -1"``.
    """
    values = read_study_values(path)
    try:
        return study_from_values(values)
    except ValueError as exc:  # pragma: no cover - the schema checks come first
        raise ValueError(f"{path}: {exc}") from None
