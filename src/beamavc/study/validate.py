"""Validation of a study: the keys of each table (each key's own check, :mod:`.schema`),
the arrays of tables (``[[beam.segment]]``, ``[[transducer]]``, ``[[channel]]``) and the
rules that join keys (fmin < fmax, nodes within 1..N, a damping law and its sensor).

Every failure is one ``ValueError`` line naming the key path, the value and what is
valid.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

from .. import defaults as D
from .._validation import suggest
from .schema import (
    ALIASES,
    ARRAY_TABLES,
    KEYS,
    SCHEMA,
    SECTIONS,
    SPELLINGS,
    check_value,
    describe_value,
    shorten,
    unknown_key_error,
    value_of,
)
from .tables import PatchMaterial


def _other_spelling(path: str, table: Mapping) -> str:
    new = SPELLINGS[path]
    if new.split(".")[1] in table:
        raise ValueError(f"{path} and {new} both given (the same key); give one")
    return new


def _deprecated_key(path: str, table: Mapping) -> str:
    import warnings

    new = ALIASES[path]
    section, name = new.split(".")
    if name in table:
        raise ValueError(f"{path} and {new} both given; use {new} only")
    warnings.warn(f"study key {path} is deprecated; use {new}", DeprecationWarning,
                  stacklevel=4)
    return new


def validate_values(data: Mapping) -> dict[str, object]:
    """Check a parsed study mapping; return ``{"section.key": value}`` of the keys given.

    Values are normalised (ints, floats, lower-case choices, 'auto'); cross-key
    rules (fmin < fmax, nodes within 1..N, damping kind vs keys) are checked too.

    Raises
    ------
    ValueError
        One line naming the key path, the value and the valid range.
    """
    if not isinstance(data, Mapping):
        # ValueError, not TypeError: one contract for every bad study (CLI exit code 2)
        raise ValueError(f"a study must be a table of tables, got {describe_value(data)}")
    values: dict[str, object] = {}
    for section, table in data.items():
        if section in ("transducer", "channel"):
            continue
        if section not in SECTIONS:
            raise unknown_key_error(f"table [{section}]", str(section), SECTIONS)
        if not isinstance(table, Mapping):
            raise ValueError(f"{shorten(str(section))} must be a table ([{section}] with keys), "
                             f"got {describe_value(table)}")
        for name, value in table.items():
            path = f"{section}.{name}"
            if path in ARRAY_TABLES:
                values[path] = check_array_table(path, value)
                continue
            if path in ALIASES:
                path = _deprecated_key(path, table)
            elif path in SPELLINGS:
                path = _other_spelling(path, table)
            key = KEYS.get(path)
            if key is None:
                names = [k.path for k in SCHEMA if k.section == section]
                raise unknown_key_error(f"key {path}", str(name), names, prefix=f"{section}.")
            values[path] = check_value(key, value)
    if "transducer" in data:
        values["transducer"] = _transducer_tables(data["transducer"], values)
    if "channel" in data:
        values["channel"] = _channel_tables(data["channel"], values)
    check_consistency(values)
    return values


#: keys of a ``[[channel]]`` table (one actuator-sensor pair of a MIMO loop)
CHANNEL_KEYS = ("actuator", "actuator_x", "sensor", "sensor_x", "gain")


def channel_ends(ch: Mapping[str, object]) -> tuple:
    """(actuator, sensor) of a ``[[channel]]`` table: a node, a position x [m] or a
    transducer name; the sensor defaults to the actuator (collocated)."""
    def pick(role):
        v = ch[role] if ch[role] is not None else ch[f"{role}_x"]
        if v is None:                                  # sensor: collocated
            v = ch["actuator"] if ch["actuator"] is not None else ch["actuator_x"]
        return v

    return pick("actuator"), pick("sensor")


def _channel_tables(tables: object, values: Mapping[str, object]) -> tuple:
    """``[[channel]]`` tables -> dicts with the keys of :data:`CHANNEL_KEYS` (None if absent).

    Each channel closes sensor i -> actuator i of a MIMO loop (decentralised
    velocity feedback): ``actuator`` a node or a ``[[transducer]]`` name (or
    ``actuator_x`` [m], the node there), ``sensor`` likewise (default: the
    actuator, collocated), ``gain`` its gain (in every channel or in none:
    then ``controller.gain`` is every channel's gain; per-channel gains replace
    it).
    """
    if isinstance(tables, (list, tuple)) and all(isinstance(t, Mapping) for t in tables) \
            and tables and all(set(t) == set(CHANNEL_KEYS) for t in tables):
        return tuple(dict(t) for t in tables)          # already normalised
    if not isinstance(tables, (list, tuple)) or not tables \
            or not all(isinstance(t, Mapping) for t in tables):
        raise ValueError("channel must be an array of tables ([[channel]] with actuator, "
                         f"sensor and gain), got {describe_value(tables)}")
    out = [_channel_table(i, table) for i, table in enumerate(tables)]
    given = [c["gain"] is not None for c in out]
    if any(given) and not all(given):
        raise ValueError(f"channel[{given.index(False)}].gain is missing: give a gain in every "
                         "[[channel]] or in none (then controller.gain is every channel's)")
    for key in ("loop.actuators", "loop.sensors", "loop.actuator_x", "loop.sensor_x",
                "loop.actuator_patch", "loop.sensor_patch", "controller.gains"):
        if key in values:
            raise ValueError(f"{key} and [[channel]] both given; a [[channel]] list is the "
                             "loop (give its actuators and sensors there)")
    return tuple(out)


def _channel_table(i: int, table: Mapping) -> dict:
    """One ``[[channel]]`` table -> a dict with the keys of :data:`CHANNEL_KEYS`."""
    where = f"channel[{i}]"
    unknown = sorted(set(table) - set(CHANNEL_KEYS))
    if unknown:
        raise ValueError(f"{where}.{unknown[0]} is not a key of a [[channel]] table; "
                         f"valid: {', '.join(CHANNEL_KEYS)}")
    ch = dict.fromkeys(CHANNEL_KEYS)
    for role in ("actuator", "sensor"):
        if role in table and f"{role}_x" in table:
            raise ValueError(f"{where}.{role} and {where}.{role}_x both given; give one")
        if role in table:
            try:
                ch[role] = check_value(KEYS["loop.actuator"], table[role])
            except ValueError:
                raise ValueError(f"{where}.{role} must be a node number >= 1 or the name "
                                 f"of a [[transducer]], got {describe_value(table[role])}"
                                 ) from None
        if f"{role}_x" in table:
            ch[f"{role}_x"] = check_value(KEYS[f"loop.{role}_x"], table[f"{role}_x"])
    if ch["actuator"] is None and ch["actuator_x"] is None:
        raise ValueError(f"{where} needs an actuator (a node or a [[transducer]] name) "
                         "or actuator_x [m]")
    if "gain" in table:
        ch["gain"] = check_value(KEYS["controller.gain"], table["gain"])
    return ch


def patch_material(values: Mapping[str, object]) -> PatchMaterial:
    """The ``[patch]`` table of validated ``values`` (defaults for absent keys)."""
    return PatchMaterial(**{k.name: value_of(values, k.path) for k in SCHEMA
                            if k.section == "patch"})


def _transducer_tables(tables: object, values: Mapping[str, object]) -> tuple:
    """Build the ``[[transducer]]`` tables into transducer objects (errors name the table)."""
    from ..transducers import is_transducer, transducer_from_dict

    if isinstance(tables, (list, tuple)) and tables and all(is_transducer(t) for t in tables):
        return tuple(tables)        # already built: the values of a validated study
    if not isinstance(tables, (list, tuple)) or not all(isinstance(t, Mapping) for t in tables):
        raise ValueError("transducer must be an array of tables ([[transducer]] with kind, "
                         f"name and parameters), got {describe_value(tables)}")
    patch = patch_material(values).parameters()
    out, names = [], set()
    for i, table in enumerate(tables):
        where = f"transducer[{i}]"
        name = table.get("name")
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"{where}.name must be a non-empty string (the actuator or sensor "
                             f"refers to it), got {describe_value(name)}")
        if name in names:
            raise ValueError(f"{where}.name must be unique, got {name!r} twice")
        names.add(name)
        kind = table.get("kind")
        try:
            out.append(transducer_from_dict(dict(table), patch if kind == "patch" else None))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}.{exc}") from None
    return tuple(out)


#: most damping ratios a study may list beyond its number of modes
MAX_RATIOS = 1000


def check_array_table(path: str, items: object) -> list[dict[str, float]]:
    """Validate ``[[beam.segment]]``-like arrays of tables: one dict of floats per item."""
    spec = ARRAY_TABLES[path]
    if isinstance(items, Mapping):
        items = [items]
    if not isinstance(items, (list, tuple)) or not all(isinstance(i, Mapping) for i in items):
        raise ValueError(f"{path} must be an array of tables ([[{path}]] with keys "
                         f"{', '.join(spec)}), got {describe_value(items)}")
    out = []
    for i, item in enumerate(items):
        row = {}
        for name, value in item.items():
            if name not in spec:
                hint = suggest(str(name), list(spec))
                raise ValueError(f"unknown key {path}[{i}].{name}{hint}; valid: "
                                 f"{', '.join(spec)}")
            row[name] = _array_value(path, i, name, value)
        for name, (_, required, default, _) in spec.items():
            if required and name not in row:
                raise ValueError(f"{path}[{i}].{name} is required ({spec[name][0]})")
            if default is not None:
                row.setdefault(name, default)
        out.append(row)
    return out


def _array_value(path: str, i: int, name: str, value: object) -> float:
    """One number of an array of tables (``beam.spring`` stiffnesses may be inf: rigid)."""
    unit, _, _, low = ARRAY_TABLES[path][name]
    ok = not isinstance(value, bool) and isinstance(value, numbers.Real)
    x = float(value) if ok else math.nan
    stiffness = path == "beam.spring" and name != "position"
    if stiffness and ok and x == math.inf:
        return x                                   # a rigid support
    nonnegative = name in ("mass", "rotary_inertia", "translational", "rotational")
    if ok and math.isfinite(x) and (low is None or x > low) and not (nonnegative and x < 0):
        return x
    what = ("a finite number > 0" if low is not None else
            "a finite number >= 0" if name != "position" else "a finite number")
    if stiffness:
        what = "a number >= 0 or inf (rigid)"
    raise ValueError(f"{path}[{i}].{name} must be {what} {unit}, got {describe_value(value)}")


def check_consistency(values: dict[str, object]) -> None:
    """The rules that join keys (damping kind and its keys, a node and its position,
    the model kind and its keys, nodes within 1..N, the loop and its law, transducers,
    channels, fmin < fmax, a delay that needs a sample time); one line each."""
    _check_damping_keys(values)
    imported = _check_import_keys(values)
    for node in ("actuator", "sensor"):
        if f"loop.{node}" in values and f"loop.{node}_x" in values:
            raise ValueError(f"loop.{node} and loop.{node}_x both given; give the node or "
                             "the position [m]")
    _check_model_keys(values)
    # an imported model's node count is known once its files are read (its own check)
    n = float("inf") if imported else value_of(values, "model.n_elements")
    for node in ("loop.actuator", "loop.sensor"):
        v = values.get(node)
        if isinstance(v, int) and v > n:
            raise ValueError(f"{node} must be an integer in 1..{n} (model.n_elements = {n}), "
                             f"got {v}")
    _cross_check_control(values, n)
    _check_transducers(values)
    _check_channels(values, n)
    fmin, fmax = value_of(values, "frequency.fmin"), value_of(values, "frequency.fmax")
    if fmax <= fmin:
        raise ValueError(f"frequency.fmax must be a finite number > frequency.fmin = {fmin:g} "
                         f"Hz, got {fmax:g}")
    if values.get("sampling.delay_samples") and "sampling.sample_time" not in values:
        raise ValueError("sampling.delay_samples needs sampling.sample_time (a digital loop), "
                         f"got delay_samples = {values['sampling.delay_samples']} "
                         "and no sample_time")


#: formats of import.matrices (a Matrix Market directory has no suffix)
IMPORT_SUFFIXES = (".op2", ".op4", ".pch")


def _check_import_keys(values: dict[str, object]) -> bool:
    """[import]: its keys together, and no beam, model or beam-patch key beside it.

    Returns True when the study imports its model (``import.matrices``)."""
    # length_unit at its default ('m') is no request (the CLI's metadata gives it always)
    given = [k for k in values if k.startswith("import.")
             and not (k == "import.length_unit" and values[k] == "m")]
    if "import.matrices" not in values:
        if given:
            raise ValueError(f"{given[0]} needs import.matrices (the imported model's "
                             "matrices: a Matrix Market directory or an .op2 / .op4 file)")
        return False
    beam = [k for k in values if k.split(".")[0] in ("beam", "model")]
    if beam:
        raise ValueError(f"{beam[0]} does not apply to an imported model (import.matrices): "
                         "its geometry, material and mesh come from its files")
    for k in ("loop.actuator_x", "loop.sensor_x", "loop.actuator_patch", "loop.sensor_patch"):
        if k in values:
            raise ValueError(f"{k} places a transducer along a beam, which an imported model "
                             "(import.matrices) is not; name a [[transducer]] placed by "
                             "node_id, point = [x, y, z] and direction")
    for i, t in enumerate(values.get("transducer", ())):
        if t.KIND == "patch" or getattr(t, "position", None) is not None:
            what = "a beam patch" if t.KIND == "patch" else "position (along a beam)"
            raise ValueError(f"transducer[{i}] is {what}, which an imported model "
                             "(import.matrices) has not; place it by node_id, point = "
                             "[x, y, z] and direction")
    path = str(values["import.matrices"])
    nastran = path.lower().endswith(IMPORT_SUFFIXES)
    if nastran and "import.bulk" not in values:
        raise ValueError(f"import.matrices = {path!r} (Nastran) needs import.bulk, the bulk "
                         "data whose GRID cards give its nodes (it may be the same file)")
    if not nastran:
        extra = [k for k in ("import.bulk", "import.spc", "import.mass", "import.stiffness")
                 if k in values]
        if extra:
            raise ValueError(f"{extra[0]} applies to a Nastran .op2 / .op4 / .pch file, got "
                             f"import.matrices = {path!r} (a Matrix Market directory)")
    return True


def _check_damping_keys(values: dict[str, object]) -> None:
    kind = values.get("damping.kind")
    has_ratios = "damping.ratios" in values
    has_rayleigh = [p for p in ("damping.alpha", "damping.beta") if p in values]
    if kind is None:
        kind = "modal" if has_ratios else "rayleigh"
    if kind == "modal" and not has_ratios:
        raise ValueError("damping.ratios is required when damping.kind = 'modal' "
                         "(a number >= 0 or a list of numbers >= 0)")
    if kind != "modal" and has_ratios:
        raise ValueError(f"damping.ratios applies only to damping.kind = 'modal', "
                         f"got damping.kind = {kind!r}")
    if kind != "rayleigh" and has_rayleigh:
        raise ValueError(f"{has_rayleigh[0]} applies only to damping.kind = 'rayleigh', "
                         f"got damping.kind = {kind!r}")
    if "damping.rayleigh_ratios" in values:
        if kind != "rayleigh":
            raise ValueError(f"damping.rayleigh_ratios applies only to damping.kind = "
                             f"'rayleigh', got damping.kind = {kind!r}")
        if has_rayleigh:
            raise ValueError(f"damping.rayleigh_ratios and {has_rayleigh[0]} both given; "
                             "give the two target ratios or alpha and beta")


def _check_model_keys(values: dict[str, object]) -> None:
    """Keys of the other kind of model, and more damping ratios than any use."""
    model_kind = value_of(values, "model.kind")
    ratios = values.get("damping.ratios")
    if isinstance(ratios, (list, tuple)):
        n_el = value_of(values, "model.n_elements")
        n_modes = n_el * (2 if model_kind == "fe" else 1)
        # ratios beyond the model's modes are unused (ModalDamping: lowest first); a
        # list far longer than any use is a mistake (and a size hazard): refused
        limit = max(n_modes, MAX_RATIOS)
        if len(ratios) > limit:
            raise ValueError(f"damping.ratios holds {len(ratios)} values; at most {limit} "
                             f"(the model has {n_modes} modes, model.n_elements = {n_el})")
    own = {"lumped": ("model.mass_model", "model.stiffness_factor"), "fe": ("model.fe_mass",)}
    for other, paths in own.items():
        for path in paths:
            if model_kind != other and path in values:
                raise ValueError(f"{path} applies only to model.kind = {other!r}, "
                                 f"got model.kind = {model_kind!r}")


def _check_channels(values: dict[str, object], n: int) -> None:
    """[[channel]]: nodes within 1..N, names of transducers of the right role."""
    channels = values.get("channel", ())
    if not channels:
        return
    by_name = {t.name: t for t in values.get("transducer", ())}
    law = values.get("controller.law", "velocity")
    if law not in ("velocity", "iff", "lqg"):
        raise ValueError(f"controller.law = {law!r} is a SISO law; a [[channel]] loop takes "
                         "velocity feedback or 'iff' (gains per channel), or 'lqg' (one "
                         "design on all the channels)")
    if law == "lqg" and any(ch.get("gain") is not None for ch in channels):
        raise ValueError("channel gains do not apply to controller.law = 'lqg' (one design "
                         "on all the channels; controller.gain multiplies it)")
    for i, ch in enumerate(channels):
        for role in ("actuator", "sensor"):
            v = ch[role]
            if isinstance(v, int) and v > n:
                raise ValueError(f"channel[{i}].{role} must be a node in 1..{n} "
                                 f"(model.n_elements = {n}), got {v}")
            if isinstance(v, str):
                if v not in by_name:
                    names = ", ".join(map(repr, by_name)) or "none"
                    raise ValueError(f"channel[{i}].{role} must be a node or the name of a "
                                     f"[[transducer]] ({names}), got {v!r}")
                t = by_name[v]
                if not getattr(t, f"is_{role}"):
                    raise ValueError(f"channel[{i}].{role} {v!r} is a {t.KIND!r} transducer, "
                                     f"which is not a {role}")
        if law == "iff":
            _check_iff_channel(i, ch, by_name)


def _check_iff_channel(i: int, ch: Mapping[str, object], by_name: Mapping) -> None:
    """controller.law = 'iff' with [[channel]] tables: every channel's sensor is
    force-type (an active strut's force, or a charge-driven patch read by its own
    voltage: its own actuator), closed by g_i / s."""
    from ..transducers import reads_own_feedthrough

    act, sen = channel_ends(ch)
    if isinstance(sen, str) and reads_own_feedthrough(by_name.get(act), by_name.get(sen)):
        return
    raise ValueError(f"controller.law = 'iff' needs a force-type sensor in every [[channel]]: "
                     f"channel[{i}].sensor must name a [[transducer]] of kind 'strut' (its "
                     "force sensor) or the channel's own charge-driven 'patch' (drive = "
                     f"'charge', output = 'voltage'), got channel[{i}].sensor = "
                     f"{describe_value(sen)}")


def _check_transducers(values: dict[str, object]) -> None:
    """Names refer to transducers of the right role; patches lie on the beam; quantity."""
    tables = values.get("transducer", ())
    by_name = {t.name: t for t in tables}
    L = float("inf") if "import.matrices" in values else value_of(values, "beam.length")
    for i, t in enumerate(tables):
        for attr in ("end", "position"):
            x = getattr(t, attr, None)
            if x is not None and x > L * (1 + 1e-12):
                raise ValueError(f"transducer[{i}].{attr} must be <= beam.length = {L:g} m "
                                 f"(on the beam), got {x:g}")
    for role in ("actuator", "sensor"):
        span = values.get(f"loop.{role}_patch")
        if span is not None:
            if f"loop.{role}" in values:
                raise ValueError(f"loop.{role}_patch and loop.{role} both given; give one")
            if span[1] > L * (1 + 1e-12):
                raise ValueError(f"loop.{role}_patch end must be <= beam.length = {L:g} m, "
                                 f"got {span[1]:g}")
        v = values.get(f"loop.{role}")
        if isinstance(v, str):
            t = by_name.get(v)
            if t is None:
                raise ValueError(f"loop.{role} must be a node number or the name of a "
                                 f"[[transducer]], got {v!r}{suggest(v, list(by_name))}")
            if not getattr(t, f"is_{role}"):
                raise ValueError(f"loop.{role} {v!r} is a {t.KIND!r} transducer, which "
                                 f"cannot be an {role}" if role == "actuator" else
                                 f"loop.{role} {v!r} is a {t.KIND!r} transducer, which "
                                 f"cannot be a {role}")
            own = getattr(t, "quantity", None)
            if role == "sensor" and own is not None:
                q = values.get("loop.quantity")
                if q is not None and q != own:
                    raise ValueError(f"loop.quantity = {q!r} cannot read loop.sensor {v!r} "
                                     f"(it measures {own}; the loop reads {q})")
                values["loop.quantity"] = own


#: the sensor quantity each damping law reads
LAW_QUANTITY = {"dvf": "velocity", "iff": "force", "ppf": "displacement",
                 "resonant": "displacement", "irc": "displacement"}


def _cross_check_control(values: dict[str, object], n: int) -> None:
    """MIMO loops and the damping laws: consistent keys, one line naming the key."""
    for path in ("loop.actuators", "loop.sensors"):
        for i, v in enumerate(values.get(path) or ()):
            if v > n:
                raise ValueError(f"{path}[{i}] must be a node in 1..{n} "
                                 f"(model.n_elements = {n}), got {v}")
    mimo = "loop.actuators" in values or "loop.sensors" in values
    acts = values.get("loop.actuators") or [values.get("loop.actuator", 1)]
    sens = values.get("loop.sensors") or acts
    gains = values.get("controller.gains")
    if gains is not None:
        if not mimo:
            raise ValueError("controller.gains (decentralised gains) needs a MIMO loop: "
                             "give loop.actuators and loop.sensors")
        if len(acts) != len(sens) or len(gains) != len(acts):
            raise ValueError(f"controller.gains must have one gain per actuator/sensor pair "
                             f"({len(acts)} actuators, {len(sens)} sensors), got "
                             f"{len(gains)} gains")
    elif mimo and len(acts) != len(sens):
        raise ValueError(f"loop.sensors: a MIMO loop with {len(acts)} actuators and "
                         f"{len(sens)} sensors needs a gain matrix (use the Python API: "
                         "FeedbackLoop with a gain matrix); a study file takes decentralised "
                         "controller.gains")
    _check_law(values, mimo)


#: the keys of the damping laws' parameters
_LAW_PARAMETERS = ("controller.frequency", "controller.filter_damping",
                   "controller.feedthrough", "controller.target_mode")
#: the design keys of controller.law = 'lqg'
LQG_PARAMETERS = ("controller.lqg_modes", "controller.lqg_state_weight",
                  "controller.lqg_control_weight", "controller.lqg_process_noise",
                  "controller.lqg_measurement_noise")


def _check_lqg(values: dict[str, object], law: str) -> bool:
    """The LQG keys belong to controller.law = 'lqg' (True: the law is 'lqg', checked)."""
    if law != "lqg":
        for path in LQG_PARAMETERS:
            if path in values:
                raise ValueError(f"{path} applies to controller.law = 'lqg', got "
                                 f"controller.law = {law!r}")
        return False
    for path in (*_LAW_PARAMETERS, "controller.kp"):
        if values.get(path):
            raise ValueError(f"{path} does not apply to controller.law = 'lqg' (its design "
                             "keys are controller.lqg_*; controller.gain multiplies it)")
    return True


def _check_law(values: dict[str, object], mimo: bool) -> None:
    """controller.law and its parameters, its sensor quantity and the loop's kind."""
    law = values.get("controller.law", "velocity")
    if _check_lqg(values, law):      # any sensor quantity, SISO or MIMO: designed on it
        return
    if law == "velocity":
        for path in _LAW_PARAMETERS:
            if path in values:
                raise ValueError(f"{path} applies to the damping laws (controller.law = "
                                 "'dvf', 'ppf', 'resonant', 'irc'), got controller.law = "
                                 "'velocity'")
        return
    if mimo:
        raise ValueError(f"controller.law = {law!r} is a SISO law here; a MIMO loop takes "
                         "velocity feedback (controller.gain or controller.gains)")
    need = LAW_QUANTITY[law]
    if law == "iff":
        if not values.get("channel"):        # [[channel]] loops: _check_channels
            _check_iff_sensor(values)
        if values.get("controller.kp"):
            raise ValueError("controller.kp applies to controller.law = 'velocity' (PD), got "
                             "'iff'")
        for path in _LAW_PARAMETERS:
            if path in values:
                raise ValueError(f"{path} does not apply to controller.law = 'iff' (g/s on "
                                 "the force; controller.gain is g)")
        return
    quantity = values.get("loop.quantity", D.QUANTITY)
    if quantity != need:
        raise ValueError(f"controller.law = {law!r} reads the {need}; set loop.quantity = "
                         f"{need!r} (got {quantity!r})")
    if values.get("controller.kp"):
        raise ValueError(f"controller.kp applies to controller.law = 'velocity' (PD), got "
                         f"{law!r}")
    if "controller.target_mode" in values:
        return
    missing = {"ppf": ("controller.frequency", "controller.filter_damping"),
               "resonant": ("controller.frequency", "controller.filter_damping"),
               "irc": ("controller.feedthrough",), "dvf": ()}[law]
    for path in missing:
        if path not in values:
            raise ValueError(f"{path} is required for controller.law = {law!r} (or give "
                             "controller.target_mode to tune it)")


def iff_sensor(actuator, sensor) -> bool:
    """True when ``sensor`` is read by integral force feedback: an active strut's force
    sensor, or a charge-driven patch's own voltage (the CLI's rule, ``strut_law``)."""
    from ..transducers import ActiveStrut, PiezoPatch

    if isinstance(sensor, ActiveStrut):
        return True
    return isinstance(sensor, PiezoPatch) and sensor.drive == "charge" and \
        sensor.output == "voltage"


def _check_iff_sensor(values: Mapping[str, object]) -> None:
    """controller.law = 'iff' needs loop.sensor naming an active strut or a charge-driven
    patch (its own voltage)."""
    by_name = {t.name: t for t in values.get("transducer", ()) or ()}
    v = values.get("loop.sensor")
    if isinstance(v, str) and iff_sensor(values.get("loop.actuator"), by_name.get(v)):
        return
    got = f"loop.sensor = {describe_value(v)}"
    if values.get("loop.sensor_patch") is not None:
        got = (f"loop.sensor_patch = {values['loop.sensor_patch']}, a voltage-driven patch "
               "read by its charge (a motion-type signal)")
    elif v is None:
        got = "the default sensor (the tip's motion)"
    raise ValueError(f"controller.law = 'iff' needs a force-type sensor: loop.sensor must "
                     "name a [[transducer]] of kind 'strut' (its force sensor) or a "
                     f"charge-driven 'patch' (drive = 'charge', its own voltage), got {got}")
