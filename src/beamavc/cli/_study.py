"""The options of a loop command -> THE :class:`~beamavc.study.Study` -> its loop.

The loop commands (``margin``, ``rlocus``, ``nyquist``, ``robust``, ``simulate``)
build no loop of their own: their options become the study keys of
:data:`beamavc.cli._options.STUDY_OPTIONS` (with the study file's transducers
and patch material), checked by :func:`beamavc.study.validate_values` (the check
a study file passes, errors in option names) and built by
:meth:`Study.build_loop`, as study files and the app are.
"""

from __future__ import annotations

from ._table import OPTION_OF

#: the control-law keys of a loop command (study key -> argparse destination, from THE
#: table of options :data:`beamavc.cli._table.OPTIONS`)
LAW_KEYS = {k: OPTION_OF[k].destination for k in (
    "controller.law", "controller.frequency", "controller.filter_damping",
    "controller.feedthrough", "controller.target_mode", "controller.lqg_modes",
    "controller.lqg_state_weight", "controller.lqg_control_weight",
    "controller.lqg_process_noise", "controller.lqg_measurement_noise")}
#: the name a loop command gives its ``--actuator-strut``
STRUT_NAME = "strut"


def add_law_options(group) -> None:
    """``--law`` and the parameters of the damping laws (study keys controller.*)."""
    from ._table import add_option

    for key in LAW_KEYS:
        add_option(group, key)


def _model_values(model) -> dict[str, object]:
    """The model keys the loop's rules need: the node range (1..N) and the length the
    patches must lie on (through the model protocol and
    :func:`beamavc.models.build.structure_of`)."""
    from ..models.build import structure_of

    values: dict[str, object] = {"model.n_elements": model.n_nodes}
    try:
        values["beam.length"] = structure_of(model).length
    except ValueError:          # a model without geometry: no patch to place
        pass
    return values


def loop_values(args, model, gain: float) -> dict[str, object]:
    """The ``{"section.key": value}`` of the loop options in ``args`` (the model given).

    Node numbers, ``[[transducer]]`` names (of the study file), patch spans and
    the strut (a transducer named :data:`STRUT_NAME`) as the study keys hold them.
    """
    from .. import defaults as D
    from ._transducers import placed_transducers

    ns = vars(args)
    values = _model_values(model)
    transducers = list(ns.get("transducers", ()) or ())
    for role in ("actuator", "sensor"):
        span = ns.get(f"{role}_patch")
        if span is not None:
            values[f"loop.{role}_patch"] = list(span)
        elif ns.get(role) is not None:
            values[f"loop.{role}"] = ns[role]
    strut = ns.get("actuator_strut")
    if strut is not None:
        from ..transducers import ActiveStrut

        node, ka = strut
        transducers.append(ActiveStrut(node=node, stiffness=ka, name=STRUT_NAME))
        values["loop.actuator"] = STRUT_NAME
        if ns.get("sensor_patch") is None and ns.get("sensor") is None:
            values["loop.sensor"] = STRUT_NAME     # its collocated force sensor
    for t, role in zip(placed_transducers(args, model), ("actuator", "sensor")):
        if t is not None:                      # --actuator-at / --sensor-at
            transducers.append(t)
            values[f"loop.{role}"] = t.name
    if transducers:
        values["transducer"] = tuple(transducers)
    for name, value in (ns.get("patch_values") or {}).items():
        values[f"patch.{name}"] = value
    if ns.get("quantity", D.QUANTITY) != D.QUANTITY or _typed(args, "quantity"):
        values["loop.quantity"] = ns["quantity"]     # else the sensor's own, or the default
    values["controller.gain"] = abs(gain)
    if ns.get("kp"):
        values["controller.kp"] = ns["kp"]
    for key, dest in LAW_KEYS.items():
        if ns.get(dest) is not None:
            values[key] = ns[dest]
    if ns.get("sample_time") is not None:
        values["sampling.sample_time"] = ns["sample_time"]
    if ns.get("delay_samples"):
        values["sampling.delay_samples"] = ns["delay_samples"]
    return values


def _typed(args, dest: str) -> bool:
    """The option of ``dest`` was typed on the command line, or the study file sets it."""
    from ._options import _CURRENT, given_dests

    parser, argv = _CURRENT.get("parser"), _CURRENT.get("argv")
    typed = parser is not None and argv is not None and dest in given_dests(parser, argv)
    return typed or f"loop.{dest}" in (vars(args).get("study_keys_given") or ())


#: study keys -> the options of a loop command (for the errors of the study check)
_OPTIONS = {k: OPTION_OF[k].option for k in (
    "loop.actuator_patch", "loop.sensor_patch", "loop.actuator", "loop.sensor",
    "loop.quantity", *LAW_KEYS, "controller.kp", "controller.gain", "sampling.sample_time",
    "sampling.delay_samples")}


def loop_study(args, model, gain: float = 1.0):
    """THE study of a loop command's options on ``model`` (validated as a study file is).

    Raises
    ------
    ValueError
        One line in option names (``--law 'ppf' reads the displacement; set
        --quantity 'displacement' ...``).
    """
    from ..study import study_from_values, validate_values

    values = loop_values(args, model, gain)
    try:
        checked = validate_values(_nested(values))
        return study_from_values(checked, model=model)
    except ValueError as exc:
        raise _in_option_words(exc) from None


def _nested(values: dict[str, object]) -> dict[str, object]:
    out: dict[str, object] = {}
    for path, value in values.items():
        if "." not in path:
            out[path] = value
            continue
        section, name = path.split(".", 1)
        out.setdefault(section, {})[name] = value
    return out


def _in_option_words(exc: ValueError) -> ValueError:
    msg = str(exc)
    msg = msg.replace("loop.quantity = ", "--quantity ").replace("controller.law = ", "--law ")
    for key, option in sorted(_OPTIONS.items(), key=lambda kv: -len(kv[0])):
        msg = msg.replace(key, option)
    return ValueError(msg)


def loop_from_study(args, model, gain=1.0):
    """THE FeedbackLoop of a loop command: its options -> a Study -> ``build_loop``.

    Parameters
    ----------
    gain : float or list of float
        SISO: the controller gain (T_D, or g of the law). Several channels
        (:func:`~beamavc.cli._transducers.is_mimo`): one float g is K = g I
        (built at K = I, multiplier g), a list the decentralised gains
        K = diag(g_1..g_m) (multiplier 1); scanning the loop's multiplier
        scales the whole K.
    """
    from ._transducers import is_mimo

    if is_mimo(args):
        return _channels_loop(args, model, gain)
    if isinstance(gain, list):
        raise ValueError("--gain: a comma list (decentralised gains) needs a MIMO loop "
                         "(several --actuator/--sensor channels)")
    study = loop_study(args, model, gain)
    try:
        return study.build_loop(gain)
    except ValueError as exc:
        raise _in_option_words(exc) from None


def split_gain(value):
    """``--gain`` as (the gain the loop is built with, the operating multiplier):
    None -> (1, None), G -> (1, G), a list G1,G2,... -> (the list, 1)."""
    if isinstance(value, list):
        return value, 1.0
    return 1.0, value


def _channels_loop(args, model, gain):
    """The p x m loop of the channel options (``[[channel]]`` tables of :func:`mimo_study`)."""
    from .._validation import check_finite
    from ._transducers import loop_transducers

    ns = vars(args)
    if ns.get("kp", 0.0) != 0.0:
        raise ValueError("--kp applies to a SISO loop; a MIMO loop (several --actuator/"
                         "--sensor channels) takes velocity feedback gains (--gain G or "
                         "G1,G2,...), [[transducer]] names and patches")
    check_mimo_law(args)
    acts, sens = loop_transducers(args, model)
    acts = acts if isinstance(acts, list) else [acts]
    sens = acts if sens is None else (sens if isinstance(sens, list) else [sens])
    _check_channels(args, model, acts, sens)
    if isinstance(gain, list):
        if len(gain) != len(acts) or len(acts) != len(sens):
            raise ValueError(f"--gain: {len(gain)} decentralised gains need one per channel "
                             f"and as many actuators as sensors; the loop has {len(acts)} "
                             f"actuator(s) and {len(sens)} sensor(s)")
        K, g0 = [check_finite("--gain", g) for g in gain], 1.0
    else:
        if len(acts) != len(sens):
            raise ValueError(f"--sensor: {len(acts)} actuators and {len(sens)} sensors; the "
                             "command line closes channel i from sensor i to actuator i "
                             "(give as many sensors as actuators)")
        K, g0 = [1.0] * len(acts), check_finite("--gain", gain)
    try:               # IFF g_i/s on a strut's force (as the SISO commands), else g_i
        loop = mimo_study(args, model, acts, sens, K).build_loop()
    except ValueError as exc:                  # in the options' words
        msg = str(exc).replace("actuators[", "--actuator[").replace("sensors[", "--sensor[")
        raise ValueError(msg) from None
    return loop if g0 == 1.0 else loop.with_gain(g0)


def _check_channels(args, model, acts, sens) -> None:
    """Names -> transducers, node ranges, quantity and sampling, in option words."""
    from .._validation import check_choice, check_int, check_node, check_sample_period
    from ..lti.statespace import QUANTITIES
    from ._transducers import transducer_named

    ns = vars(args)
    by_name = {t.name: t for t in ns.get("transducers", ()) or ()}
    for option, items in (("--actuator", acts), ("--sensor", sens)):
        for i, v in enumerate(items):
            label = f"{option}[{i}]" if len(items) > 1 else option
            if isinstance(v, str):
                items[i] = transducer_named(label, v, by_name, model.n_nodes)
            elif isinstance(v, int):
                check_node(label, v, model.n_nodes)
    from ._options import quantity_option

    check_choice(quantity_option(args), args.quantity, QUANTITIES)
    if ns.get("sample_time") is not None:
        check_sample_period("--sample-time", args.sample_time)
    delay = check_int("--delay-samples", ns.get("delay_samples", 0), 0)
    if delay and ns.get("sample_time") is None:
        raise ValueError(f"--delay-samples {delay} needs --sample-time")


def channel_defaults(values, actions) -> dict:
    """Option defaults of a study file's MIMO loop: ``[[channel]]`` tables, or
    ``loop.actuators`` / ``loop.sensors`` with ``controller.gains``.

    The ``--actuator`` / ``--sensor`` lists (positions [m] as floats) and, with
    per-channel gains, the ``--gain`` list; options typed on the command line
    still win.
    """
    from ..study import channel_ends

    channels = values.get("channel")
    if channels:
        ends = [channel_ends(c) for c in channels]
        out = {"actuator": [a for a, _ in ends], "sensor": [s for _, s in ends]}
        gains = [c["gain"] for c in channels] if channels[0]["gain"] is not None else None
    else:
        acts = list(values.get("loop.actuators") or [values.get("loop.actuator", 1)])
        out = {"actuator": acts, "sensor": list(values.get("loop.sensors") or acts)}
        gains = values.get("controller.gains")
    if gains is not None and "gain" in actions:
        out["gain"] = [list(gains)] if actions["gain"].nargs == "+" else list(gains)
    return out


#: the law keys of a MIMO loop's LQG design (the other law keys are SISO filters)
LQG_KEYS = tuple(k for k in LAW_KEYS if k.startswith("controller.lqg_"))


def check_mimo_law(args) -> None:
    """A MIMO loop on the command line takes velocity feedback (IFF on force sensors) or
    one LQG design on all its channels (``--law lqg``, ``--lqg-*``): a damping law with
    its filter keys is refused in one line."""
    ns = vars(args)
    law = ns.get("law", "velocity")
    filters = [d for k, d in LAW_KEYS.items() if k != "controller.law" and k not in LQG_KEYS]
    lqg_given = [LAW_KEYS[k] for k in LQG_KEYS if ns.get(LAW_KEYS[k]) is not None]
    if law not in ("velocity", "iff", "lqg") or any(ns.get(d) is not None for d in filters):
        raise ValueError(f"--law {law} (and --frequency-hz, --filter-damping, --feedthrough, "
                         "--target-mode) applies to a SISO loop; a MIMO loop (several "
                         "channels) takes velocity feedback gains, IFF on force sensors or "
                         "--law lqg")
    if lqg_given and law != "lqg":
        raise ValueError(f"--{lqg_given[0].replace('_', '-')} applies to --law lqg")


def mimo_study(args, model, actuators, sensors, gains):
    """THE study of a MIMO loop command: ``[[channel]]`` tables (channel i closes sensor i
    -> actuator i with gain ``gains[i]``) on ``model``, validated as a study file is.

    ``actuators`` / ``sensors``: node numbers or transducer objects (patches of the
    options, ``[[transducer]]`` tables of the study file, the strut), already
    checked against the model; each transducer becomes a ``[[transducer]]`` the
    channels name (one object, one name: a self-sensing patch stays one patch).
    """
    from dataclasses import replace

    from ..study import CHANNEL_KEYS, study_from_values, validate_values

    ns = vars(args)
    names: dict[int, str] = {}
    transducers: list = []

    def ref(t):
        if isinstance(t, int):
            return t
        if id(t) not in names:
            taken = {x.name for x in transducers}
            name = t.name if t.name not in taken else f"{t.name} ({len(transducers) + 1})"
            transducers.append(t if name == t.name else replace(t, name=name))
            names[id(t)] = name
        return names[id(t)]

    lqg = ns.get("law") == "lqg"
    channels = [{**dict.fromkeys(CHANNEL_KEYS), "actuator": ref(a), "sensor": ref(s),
                 "gain": None if lqg else abs(float(g))}
                for a, s, g in zip(actuators, sensors, gains)]
    values = {**_model_values(model), "channel": tuple(channels),
              "loop.quantity": ns.get("quantity")}
    if ns.get("law") == "lqg":                  # one LQG design on all the channels
        values["controller.law"] = "lqg"
        values.update({k: ns[LAW_KEYS[k]] for k in LQG_KEYS if ns.get(LAW_KEYS[k]) is not None})
    if transducers:
        values["transducer"] = tuple(transducers)
    if ns.get("sample_time") is not None:
        values["sampling.sample_time"] = ns["sample_time"]
    if ns.get("delay_samples"):
        values["sampling.delay_samples"] = ns["delay_samples"]
    try:
        study = study_from_values(validate_values(_nested(values)), model=model)
    except ValueError as exc:
        raise _in_option_words(exc) from None
    if lqg:
        return study
    signed = tuple({**c, "gain": float(g)} for c, g in zip(study.channels, gains))
    return replace(study, channels=signed)       # a negative gain: positive feedback
