"""Options shared by several commands, and their conversion to model objects."""

from __future__ import annotations

import argparse
import json
import math
import sys

from ..io.files import csv_text  # noqa: F401 (the commands write CSV with it)
from ._arguments import point_mass_arg, stiffness_factor_arg  # noqa: F401
from ._parser import Parser  # noqa: F401 - imported from here by the package

# THE table of options and study keys, and the mapping read from it
from ._table import OPTION_OF, SECTION_OPTIONS, STUDY_OPTIONS, add_option, config_dest
from ._transducers import (  # noqa: F401 - the commands import them from here
    ChannelAction,
    NodeListAction,
    PatchAction,
    add_transducer_options,
    channel_list,
    gain_list,
    is_mimo,
    loop_transducers,
    node_list_arg,
    node_or_name,
    patch_spans,
    siso_transducers,
    span_arg,
    strut_arg,
    strut_law,
    transducer_named,
)


def add_beam_options(group) -> None:
    """The five beam options (SI units, defaults: the paper's specimen) into ``group``."""
    for key in ("beam.length", "beam.width", "beam.thickness", "beam.youngs_modulus",
                "beam.density"):
        add_option(group, key)


def add_structure_options(parser: argparse.ArgumentParser) -> None:
    """Supports, tip and point masses (segments and springs: study files only)."""
    g = parser.add_argument_group(
        "structure (default: the paper's clamped-free cantilever; segments and springs "
        "through study files, [[beam.segment]] and [[beam.spring]] tables)")
    for key in ("model.boundary", "model.tip_mass", "beam.point_mass",
                "model.allow_rigid_body",
                "beam.segment", "beam.spring"):  # arrays of tables: hidden (study files)
        add_option(g, key)


def add_position_options(group) -> None:
    """``--actuator-x`` / ``--sensor-x`` [m] beside ``--actuator`` / ``--sensor``."""
    add_option(group, "loop.actuator_x")
    add_option(group, "loop.sensor_x")


def add_model_options(parser: argparse.ArgumentParser, fe: bool = True) -> None:
    """Beam, structure, discretisation and damping options (SI units); ``fe``: --model/--fe-mass."""
    g = parser.add_argument_group("model (SI units; defaults: the paper's specimen)")
    keys = ("model.kind", "model.fe_mass") if fe else ()
    for key in (*keys, "model.n_elements", "model.mass_model", "model.stiffness_factor"):
        add_option(g, key)
    add_beam_options(g)
    d = parser.add_argument_group("damping (default: the paper's Rayleigh damping)")
    for key in ("damping.alpha", "damping.beta", "damping.ratios"):
        add_option(d, key)
    d.add_argument("--undamped", action="store_true",
                   help="no passive damping (section 2.4)")
    add_option(d, "damping.rayleigh_ratios")
    add_structure_options(parser)


#: the study keys of the beam and model options (their destinations: STUDY_OPTIONS)
_MODEL_KEYS = ("beam.length", "beam.width", "beam.thickness", "beam.youngs_modulus",
               "beam.density", "model.n_elements")
_KIND_KEYS = {"lumped": ("model.mass_model", "model.stiffness_factor"), "fe": ("model.fe_mass",)}


def option_value(ns: dict, path: str, default=None):
    """The value the options in ``ns`` give the study key ``path`` (THE table
    :data:`STUDY_OPTIONS`: the first of its destinations the command has), else ``default``."""
    dest = next((d for d in STUDY_OPTIONS.get(path, ()) if d in ns), None)
    return default if dest is None else ns[dest]


def model_values(args) -> dict[str, object]:
    """The ``{"section.key": value}`` of the beam, model and damping options in ``args``
    (through :data:`STUDY_OPTIONS`; the damping as :func:`effective_study` reads it)."""
    ns = vars(args)
    values = {path: option_value(ns, path) for path in _MODEL_KEYS}
    values["model.kind"] = option_value(ns, "model.kind", "lumped")
    for path in _KIND_KEYS["fe" if values["model.kind"] == "fe" else "lumped"]:
        values[path] = option_value(ns, path)
    damping = _effective_damping(ns) or {}
    if "alpha" in damping and not given_key(args, "damping.alpha"):
        del damping["alpha"]           # the structure's default (alpha = 0 with rigid-body
    values.update({f"damping.{k}": v for k, v in damping.items()})   # modes)
    values.update(structure_values(args))
    if "beam.segment" in values and not given_key(args, "beam.length"):
        del values["beam.length"]        # the segments give the length (none to check)
    return values


def given_key(args, key: str) -> bool:
    """True if an option of study key ``key`` (its spellings in THE table) was typed, or
    the study file sets ``key``."""
    return _typed(*OPTION_OF[key].flags) or key in (vars(args).get("study_keys_given") or ())


#: the structure keys of the structure options (their destinations: STUDY_OPTIONS)
_STRUCTURE_KEYS = ("model.boundary", "model.tip_mass", "model.allow_rigid_body")
_TABLE_KEYS = ("beam.point_mass", "beam.segment", "beam.spring")


def structure_values(args) -> dict[str, object]:
    """The structure study keys set by the options in ``args`` (validated by the study;
    the options through :data:`STUDY_OPTIONS`)."""
    from ..study import KEYS, check_value
    from ..study import check_array_table as check_table

    ns = vars(args)
    out: dict[str, object] = {}
    for key in _STRUCTURE_KEYS:
        v = option_value(ns, key)
        if v is None:
            continue
        try:
            out[key] = check_value(KEYS[key], v)
        except ValueError as exc:
            option = OPTION_OF[key].option
            raise rephrase(exc, {key: option}) from None
    for key in _TABLE_KEYS:
        v = option_value(ns, key)
        if v:
            try:
                out[key] = check_table(key, list(v))
            except ValueError as exc:
                raise rephrase(exc, {"beam.point_mass": "--point-mass"}
                               if key == "beam.point_mass" else {}) from None
    for key in ("loop.actuator_x", "loop.sensor_x"):
        if option_value(ns, key) is not None:
            out[key] = option_value(ns, key)
    return out


def beam_from_args(args):
    from ..models.beam import Beam

    return Beam(length=args.length, width=args.width, thickness=args.thickness,
                youngs_modulus=args.youngs_modulus, density=args.density)


def model_from_args(args):
    """The structural model described by the model options (built by the study layer).

    Transducer positions (``--actuator-x``, ``--sensor-x``) are resolved to the
    model's nodes here and stored back in ``args.actuator`` / ``args.sensor``:
    the FE model has a node at each, the lumped model uses the nearest and
    warns with the distance. When the beam is not the paper's specimen and no
    damping was given, one note on stderr (and in the JSON metadata) says
    which damping is used.
    """
    from ..study import model_from_values

    values = patch_model(args, model_values(args))
    # candidate positions of a placement study are mesh nodes of the FE model too
    extra = vars(args).get("positions") or ()
    try:
        model = model_from_values(values, positions=extra)
    except ValueError as exc:     # the study keys the user typed as options
        names = {key: OPTION_OF[key].option for key in (
            "loop.actuator_x", "loop.sensor_x", "model.tip_mass", "beam.point_mass",
            "damping.rayleigh_ratios") if _typed(*OPTION_OF[key].flags)}
        raise rephrase(exc, names) from None
    resolve_positions(args, model)
    damping_note(args, model)
    return model


def _typed(*options: str) -> bool:
    argv = _CURRENT.get("argv") or []
    return any(a == o or a.startswith(o + "=") or (len(o) == 2 and a.startswith(o) and
                                                   a[2:].isdigit())
               for a in argv for o in options)


def loop_patch_spans(args) -> list[tuple[float, float]]:
    """(start, end) [m] of the piezoelectric patches of the loop options."""
    from ..transducers import PiezoPatch

    ns = vars(args)
    spans = [tuple(ns[d]) for d in ("actuator_patch", "sensor_patch") if ns.get(d) is not None]
    by_name = {t.name: t for t in ns.get("transducers") or ()}
    for dest in ("actuator", "sensor"):
        v = ns.get(dest)
        for name in (v if isinstance(v, list) else [v]):
            t = by_name.get(name) if isinstance(name, str) else None
            if isinstance(t, PiezoPatch):
                spans.append((t.start, t.end))
    return spans


def patch_model(args, values: dict) -> dict:
    """The model values of a loop with patches (:func:`beamavc.study.patch_model_choice`):
    FE unless ``--model`` (or a lumped-only option, or the study key) chose it, with one
    note on stderr; node numbers of the default mesh are renumbered to the same points."""
    from ..study import patch_model_choice

    spans = loop_patch_spans(args)
    if not spans:
        return values
    # the model kind chosen: --model, or a lumped-only option (or their study keys)
    kind_given = any(given_key(args, k) for k in ("model.kind", "model.mass_model",
                                                  "model.stiffness_factor"))
    n_given = given_key(args, "model.n_elements")
    values, note, factor = patch_model_choice(values, spans, kind_given=kind_given,
                                              n_given=n_given)
    if values.get("model.kind") == "fe" and not kind_given:
        args.model = "fe"
        args.elements = values["model.n_elements"]
        values.setdefault("model.fe_mass", vars(args).get("fe_mass") or "consistent")
    ns = vars(args)
    used = {"actuator": ns.get("actuator_patch") is None and ns.get("actuator_strut") is None,
            "sensor": ns.get("sensor_patch") is None}
    renumbered = False
    for dest in ("actuator", "sensor") if factor > 1 else ():
        v = ns.get(dest)
        nodes = v if isinstance(v, list) else [v]
        if any(isinstance(q, int) and not isinstance(q, bool) for q in nodes):
            renumbered = renumbered or used[dest]
            new = [factor * q if isinstance(q, int) and not isinstance(q, bool) else q
                   for q in nodes]
            args.__dict__[dest] = new if isinstance(v, list) else new[0]
    if note and renumbered:
        note += (f"; node q of the N = {values['model.n_elements'] // factor} mesh is node "
                 f"{factor} q of this one (the same point)")
    if note:
        _note(args, note, defer=True)
    return values


def _note(args, note: str, defer: bool = False) -> None:
    """One note on stderr and in the JSON metadata (once per run); ``defer``: printed when
    the command has run (a run that ends in an error shows the error line alone)."""
    command = getattr(args, "command", None) or "beamavc"
    if _CURRENT.get("notes") is None:
        _CURRENT["notes"] = []
    if note not in _CURRENT["notes"]:
        _CURRENT["notes"].append(note)
        if defer:
            _CURRENT.setdefault("deferred", []).append(note)
        else:
            print(f"beamavc {command}: note: {note}", file=sys.stderr)


def resolve_positions(args, model) -> None:
    """Set ``args.actuator``/``args.sensor`` from ``--actuator-x``/``--sensor-x`` [m]."""
    from ..models.positions import node_for

    ns = vars(args)
    for dest, option in (("actuator", "--actuator-x"), ("sensor", "--sensor-x")):
        x = ns.get(f"{dest}_x")
        if x is None or dest not in ns:
            continue
        node = node_for(model, x, option)
        args.__dict__[dest] = [node] if isinstance(ns[dest], list) else node
    for dest in ("actuator", "sensor"):        # a node whose deflection a support fixes
        v = ns.get(dest)
        for node in (v if isinstance(v, list) else [v]):
            if isinstance(node, int) and 1 <= node <= model.n_nodes:
                try:
                    model.dof(node)
                except ValueError:
                    x = model.dof_map.node_positions_m[node - 1]
                    raise ValueError(
                        f"--{dest} must be a node whose deflection is free, got node {node} "
                        f"(x = {x:g} m, fixed by the support); choose another node or give "
                        f"--{dest}-x in metres") from None


def _damping_given(args) -> bool:
    flags = [f for k in _DAMPING_KEYS for f in OPTION_OF[k].flags]
    if _typed(*flags, "--undamped"):
        return True
    return bool(vars(args).get("damping_from_config"))


def damping_note(args, model) -> str | None:
    """A note on stderr (and in the metadata) when the paper's damping meets another beam."""
    from ..models.beam import Beam
    from ..models.build import structure_of
    from ..models.damping import PAPER_DAMPING, RayleighDamping
    from ..models.structure import Structure

    st = structure_of(model)
    d = model.damping
    if st.n_rigid_body_modes and isinstance(d, RayleighDamping) and d.alpha == 0 \
            and not given_key(args, "damping.alpha") and not _damping_given(args):
        note = (f"damping: {d.describe()}, the stiffness-proportional part of the paper's: "
                f"this structure has {st.n_rigid_body_modes} rigid-body mode(s), which its "
                "mass-proportional part alpha M (a dashpot to the ground) would damp; give "
                "--alpha to have it, or damping that fits the beam (--rayleigh-ratios, "
                "--damping-ratio)")
        _note(args, note, defer=True)
        return note
    if _damping_given(args) or d != PAPER_DAMPING:
        return None
    if st == Structure.from_beam(Beam()):
        return None
    note = (f"damping: {PAPER_DAMPING.describe()}, the paper's for its steel specimen, is "
            "used for this beam; give damping that fits it: --rayleigh-ratios Z1 F1 Z2 F2, "
            "--damping-ratio ZETA or --alpha/--beta (study keys damping.rayleigh_ratios, "
            "damping.ratios, damping.alpha/beta)")
    _note(args, note, defer=True)
    return note


def overdamped_marks(zeta) -> list[str]:
    """'' per mode, or ' (overdamped)' where the damping ratio is above 1."""
    return [" (overdamped)" if z > 1 else "" for z in zeta]


def output_option(group, *flags: str, key: str | None = None, **kwargs) -> argparse.Action:
    """Add an option naming an output FILE; ``main()`` checks it before ``run``.

    Use this (or :func:`add_output_options`) for every option whose value is a
    file the command writes: ``main()`` then refuses an existing file without
    ``--force`` (and a missing folder) before any computation, whatever the
    command. Write the file with ``beamavc.io.files`` (atomic).
    """
    suffixes = kwargs.pop("suffixes", None)
    kwargs.setdefault("metavar", "FILE")
    kwargs.setdefault("default", None)
    action = add_option(group, key, **kwargs) if key is not None else \
        group.add_argument(*flags, **kwargs)
    action.beamavc_output = True
    action.beamavc_suffixes = tuple(suffixes) if suffixes else None
    return action


#: file formats of every --plot option (matplotlib backends beamavc writes)
PLOT_SUFFIXES = (".png", ".svg", ".pdf")


def add_output_options(parser: argparse.ArgumentParser, csv: bool = True,
                       plot: bool = False) -> None:
    g = parser.add_argument_group("output")
    add_option(g, "output.json")
    if csv:
        output_option(g, key="output.csv")
    if plot:
        output_option(g, key="output.plot", suffixes=PLOT_SUFFIXES)
    add_option(g, "output.force")
    g.add_argument("--no-metadata", dest="metadata", action="store_false",
                   help="leave out the 'metadata' object (version, study, creation time) "
                        "of the JSON output")


def add_band_options(parser: argparse.ArgumentParser) -> None:
    """``--modes`` / ``--fmax``: the band of modes that tables and plots show."""
    g = parser.add_argument_group(
        "frequency band (tables and plots; the modes above it are summarised in one line)")
    add_option(g, "frequency.modes")
    add_option(g, "frequency.fmax", default=None,
               help="show the modes up to HZ [Hz] (with --modes: the smaller band)")


def band_from_args(args, frequencies_hz, model=None):
    """The :class:`~beamavc.models.bands.ModeBand` of ``--modes`` / ``--fmax`` (or the default)."""
    from ..models.bands import mode_band, valid_mode_count

    modes, fmax = getattr(args, "modes", None), getattr(args, "fmax", None)
    valid = valid_mode_count(model) if model is not None and modes is None \
        and fmax is None and len(frequencies_hz) > 10 else None
    return mode_band(frequencies_hz, modes=modes, fmax_hz=fmax, valid_modes=valid,
                     option_names=("--modes", "--fmax"))


def output_actions(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    """The options of ``parser`` that name output files (see :func:`output_option`)."""
    return [a for a in parser._actions if getattr(a, "beamavc_output", False)]


def check_outputs(args, *names: str) -> None:
    """Fail early (before any computation) if an output file may not be written.

    Every named output is checked (format by suffix, an existing file without
    ``--force``, a non-regular target, the folder) and no two may be the same
    file, so a usage error never comes after a first file was written.
    """
    import os

    from ..io.files import check_writable

    parser = _CURRENT.get("parser")
    actions = {a.dest: a for a in (parser._actions if parser is not None else ())}
    fallback = {"plot": PLOT_SUFFIXES} if parser is None else {}
    seen: dict[str, str] = {}
    for name in names:
        path = getattr(args, name, None)
        if path is None:
            continue
        option = f"--{name.replace('_', '-')}"
        if not isinstance(path, str) or not path.strip():
            raise ValueError(f"{option} must name a file, got {path!r}")
        suffixes = getattr(actions.get(name), "beamavc_suffixes", None) or fallback.get(name)
        if suffixes and os.path.splitext(path)[1].lower() not in suffixes:
            raise ValueError(f"{option} file must end in {', '.join(suffixes[:-1])} or "
                             f"{suffixes[-1]}, got {path!r}")
        key = os.path.realpath(path)
        if key in seen:
            raise ValueError(f"{option} and {seen[key]} name the same file {path!r}")
        seen[key] = option
        try:
            check_writable(path, force=getattr(args, "force", False), name=option)
        except ValueError as exc:
            raise rephrase(exc, {"force=True": "--force"}) from None


# ------------------------------------------------------------------ study and metadata
#: set by ``main()``: the parsed arguments of the running command (for metadata)
_CURRENT: dict = {}


#: the options that name one end of the loop, each an alternative to the others
_ROLE_DESTS = {"actuator": ("actuator", "actuator_x", "actuator_patch", "actuator_strut"),
               "sensor": ("sensor", "sensor_x", "sensor_patch")}


def apply_role_precedence(args, parser: argparse.ArgumentParser, argv: list[str]) -> None:
    """An actuator (sensor) typed on the command line replaces the study file's, whatever
    its form: ``--actuator 3`` drops the file's ``loop.actuator_patch`` / ``actuator_x``
    (they would otherwise win over a node), as every option wins over the file."""
    typed = given_dests(parser, argv)
    ns = vars(args)
    for dests in _ROLE_DESTS.values():
        if not any(d in typed for d in dests):
            continue
        for d in dests[1:]:                 # the alternatives to a node, from the file
            if d not in typed and ns.get(d) is not None:
                ns[d] = None


def given_dests(parser: argparse.ArgumentParser, argv: list[str]) -> set[str]:
    """Destinations of the options typed in ``argv`` (not defaults, not a study file)."""
    given = set()
    tokens = [a for a in argv if a.startswith("-")]
    for a in parser._actions:
        for opt in a.option_strings:
            long = opt.startswith("--")
            if any(t == opt or (long and t.startswith(opt + "="))
                   or (not long and len(opt) == 2 and t.startswith(opt) and len(t) > 2
                       and not t.startswith("--")) for t in tokens):
                given.add(a.dest)
    return given


#: CLI wording of the study-level terms in validation messages
_STUDY_WORDS = {
    "damping.kind = 'none'": "--undamped",
    "damping.kind = 'modal'": "--damping-ratio",
    "damping.kind = 'rayleigh'": "Rayleigh damping",
    "model.kind = 'lumped'": "--model lumped",
    "model.kind = 'fe'": "--model fe",
}


def check_study_options(args, parser: argparse.ArgumentParser, argv: list[str],
                        file_values: dict | None = None) -> None:
    """Validate the options typed (with the study file's values) as ONE study.

    The values the command line sets explicitly are mapped to study keys
    (:data:`STUDY_OPTIONS`) and merged over the study file's; the result goes
    through :func:`beamavc.study.validate_values`, the check a study file
    passes, so a combination refused in a file (``damping.kind = 'none'`` with
    ``alpha``, an FE model with ``mass_model``, a negative gain, more damping
    ratios than modes) is refused on the command line too, in option names.
    """
    from ..study import KEYS, validate_values

    given = given_dests(parser, argv)
    ns = vars(args)
    mapping = dict(ns.get("config_keys") or {})
    values = dict(file_values or {})
    if given & _DAMPING_DESTS:  # the command line's damping replaces the file's as a whole
        values = {k: v for k, v in values.items() if not k.startswith("damping.")}
    flags: dict[str, str] = {}
    overridden = set()
    for key in KEYS.values():
        dest = config_dest(parser, key, mapping)
        if dest is None:
            continue
        if key.section in _OWN_CHECKS:
            if dest in given:
                overridden.add(key.path)
            continue
        action = next(a for a in parser._actions if a.dest == dest)
        if action.option_strings:
            flags[key.path] = action.option_strings[0]
        if dest in given and ns.get(dest) is not None:
            item = _checked_option(key, ns[dest], ns, flags)
            if item is not _NOT_ONE:
                values[key.path] = item
    _typed_kinds(values, given, ns)
    _rephrased(validate_values, flags, _nested_for_check(values, overridden))


#: the damping keys of options (given: the file's damping is replaced as a whole)
_DAMPING_KEYS = ("damping.alpha", "damping.beta", "damping.ratios", "damping.rayleigh_ratios")
_DAMPING_DESTS = frozenset({*(OPTION_OF[k].destination for k in _DAMPING_KEYS), "undamped"})
#: :func:`_checked_option` of an option that gives several values (or none to merge)
_NOT_ONE = object()


def _checked_option(key, value, ns, flags: dict[str, str]):
    """Each value an option gives, checked by the key's rule; the one value, or
    :data:`_NOT_ONE` (several values, or an error the model reports in its own words)."""
    from ..study import check_value

    if key.kind in _LIST_KINDS:          # the value is one list (--damping-ratio Z1 Z2)
        items = [list(value) if isinstance(value, tuple) else value]
    else:
        # MIMO gain lists (--gain 3,5) are checked gain by gain; ``margin --gain`` may be
        # negative (positive feedback: margins along the negative gain ray)
        items = value if isinstance(value, (list, tuple)) else [value]
        items = [v for it in items for v in (it if isinstance(it, list) else [it])]
    if key.path == "controller.gain" and ns.get("signed_gain"):
        items = [abs(v) if isinstance(v, (int, float)) else v for v in items]
    for item in items:   # e.g. simulate --gain 0 5 10: each value, the key's rules
        try:
            check_value(key, item)
        except ValueError:
            if key.section in _LIBRARY_WORDING and key.kind not in _LIST_KINDS:
                return _NOT_ONE  # refused by the model's constructor, in its own words
            _rephrased(check_value, flags, key, item)
    return items[0] if len(items) == 1 else _NOT_ONE


def _typed_kinds(values: dict, given: set, ns: dict) -> None:
    """The damping and model kinds the options imply (``--undamped``, ``--model fe``)."""
    if "undamped" in given and ns.get("undamped"):
        values["damping.kind"] = "none"
    elif "damping_ratio" in given and ns.get("damping_ratio") is not None:
        values.setdefault("damping.kind", "modal")
    if values.get("model.stiffness_factor", "") is None:
        values["model.stiffness_factor"] = "auto"
    if "model" in ns and "model.kind" not in values and ns.get("model") not in (None, "lumped"):
        values["model.kind"] = ns["model"]


def _nested_for_check(values: dict, overridden: set) -> dict:
    """``{"section.key": v}`` -> TOML-like tables for :func:`beamavc.study.validate_values`."""
    nested: dict[str, dict] = {}
    for path, value in values.items():
        if "." not in path:          # a top-level array of tables ([[transducer]])
            nested[path] = value
            continue
        section, name = path.split(".", 1)
        # the file's values of every table (a rule may join tables: a law and its
        # quantity); of the sections a command checks itself, not what an option overrides
        if section in _OWN_CHECKS and path in overridden:
            continue
        nested.setdefault(section, {})[name] = value
    # the law's rules join the loop's transducers and quantity: checked with the whole
    # loop where it is built (beamavc.cli._study.loop_study); the file was checked whole
    control = nested.get("controller", {})
    for name in _LAW_NAMES:
        control.pop(name, None)
    return nested


#: the control-law keys of [controller] (checked with the loop, see check_study_options)
_LAW_NAMES = ("law", "frequency", "filter_damping", "feedthrough", "target_mode", "lqg_modes",
              "lqg_state_weight", "lqg_control_weight", "lqg_process_noise",
              "lqg_measurement_noise")


#: study-key kinds whose value is itself a list (not one value per repeated option)
_LIST_KINDS = ("ratios", "numbers4", "nodes", "numbers")
#: sections each command checks itself with the same rules and its own wording
#: (nodes against 1..N, a delay that needs a sample time, the sensor quantity, fmin < fmax)
_OWN_CHECKS = ("loop", "sampling", "frequency", "output", "uncertain")
#: sections whose single-value errors come from the model constructors (API words)
_LIBRARY_WORDING = ("beam", "model", "damping")


def _rephrased(fn, flags: dict[str, str], *a):
    try:
        return fn(*a)
    except ValueError as exc:
        names = dict(_STUDY_WORDS)
        names.update(flags)
        msg = str(exc)
        for term, option in sorted(names.items(), key=lambda kv: -len(kv[0])):
            msg = msg.replace(term, option)
        raise ValueError(msg) from None


class _DeprecatedAlias(argparse.Action):
    """An old option name: stores like the new one, one deprecation line on stderr."""

    def __init__(self, option_strings, dest, new: str = "", **kwargs):
        self.new = new
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"{parser.prog}: warning: {option_string} is deprecated; use {self.new}",
              file=sys.stderr)
        setattr(namespace, self.dest, values)
        namespace.quantity_option = option_string


def add_quantity_option(group, help: str, choices: bool = False) -> None:
    """``--quantity`` (the sensor quantity) and its deprecated alias ``--sensor-type``."""
    from ..defaults import QUANTITY

    kw = {"choices": ("displacement", "velocity", "acceleration"), "metavar": None} \
        if choices else {}
    add_option(group, "loop.quantity", help=f"{help}; default {QUANTITY}", **kw)
    group.add_argument("--sensor-type", dest="quantity", action=_DeprecatedAlias,
                       new="--quantity", default=argparse.SUPPRESS,
                       help="deprecated alias of --quantity")


def check_gain_option(option: str, value) -> float:
    """A gain option (``--gain``/``--td``) checked by the study rule for ``controller.gain``.

    One rule for study files, the app and every command: T_D is a finite number
    >= 0 [N s/m] (a negative T_D, positive feedback, is for the Python API, which
    accepts it with a :class:`~beamavc.control.controllers.PositiveFeedbackWarning`).
    """
    from ..study import KEYS, check_value

    try:
        return check_value(KEYS["controller.gain"], value)
    except ValueError as exc:
        msg = str(exc).replace("controller.gain", option)
        if isinstance(value, (int, float)) and value < 0:
            msg += " (a negative T_D is positive feedback; the Python API allows it)"
        raise ValueError(msg) from None


def quantity_option(args) -> str:
    """The option name the user typed for the sensor quantity (for error messages)."""
    return getattr(args, "quantity_option", "--quantity")


def rephrase(exc: ValueError, names: dict[str, str]) -> ValueError:
    """A library error re-phrased with option names: ``{"out_dir": "--out"}``.

    Library errors name API parameters; the CLI shows the options it offers.
    """
    import re

    msg = str(exc)
    for param, option in names.items():
        msg = re.sub(rf"(?<![\w.-]){re.escape(param)}(?![\w-])", option, msg)
    return type(exc)(msg)


def effective_study(args, parser: argparse.ArgumentParser | None = None) -> dict:
    """The study the parsed ``args`` describe, as nested plain data (TOML tables).

    Only the keys of :data:`beamavc.study.SCHEMA` that this command has
    options for are included.
    """
    from ..study import SCHEMA, parse_uncertain

    ns = vars(args)
    keys = dict(ns.get("config_keys") or {})
    parser = _CURRENT.get("parser") if parser is None else parser
    out: dict[str, dict] = {}
    for key in SCHEMA:
        if key.section in ("damping", "output"):
            continue
        if parser is not None:
            dest = config_dest(parser, key, keys)
            dests = () if dest is None else (dest,)
        else:
            dests = (keys[key.path],) if key.path in keys else STUDY_OPTIONS.get(key.path, ())
        dest = next((d for d in dests if d in ns and ns[d] is not None), None)
        if dest is not None and key.section in SECTION_OPTIONS:    # the option's mapping
            out[key.section] = {k: _plain(v) for k, v in parse_uncertain(ns[dest]).items()}
        elif dest is not None:
            v = _plain(ns[dest])
            if isinstance(v, list) and len(v) == 1 and key.kind != "ratios":
                v = v[0]  # e.g. --gain 7 of a command that takes several gains
            out.setdefault(key.section, {})[key.name] = v
    _effective_structure(args, ns, out)
    control = out.get("controller", {})
    if control.get("law") == "lqg" and "gain" in control and \
            not given_key(args, "controller.gain"):
        control["gain"] = 1.0     # the LQG design itself (a study without controller.gain)
    damping = _effective_damping(ns)
    if damping is not None:
        out["damping"] = damping
    order = {s: i for i, s in enumerate(dict.fromkeys(k.section for k in SCHEMA))}
    return dict(sorted(out.items(), key=lambda kv: order[kv[0]]))


def _effective_structure(args, ns: dict, out: dict) -> None:
    """The model and loop tables of :func:`effective_study`: arrays of tables, the keys
    of the model kind, positions for nodes; keys at the paper's defaults left unset."""
    if "stiffness_factor" in ns and ns["stiffness_factor"] is None:
        out.setdefault("model", {})["stiffness_factor"] = "auto"
    for dest, name in (("point_mass", "point_mass"), ("segment_table", "segment"),
                       ("spring_table", "spring")):
        if ns.get(dest):
            out.setdefault("beam", {})[name] = [dict(r) for r in ns[dest]]
    if "segment" in out.get("beam", {}) and not given_key(args, "beam.length"):
        out["beam"].pop("length", None)       # the segments give the length
    model = out.get("model", {})
    drop = ("fe_mass",) if model.get("kind", "lumped") == "lumped" else \
        ("mass_model", "stiffness_factor")
    for name in drop:  # keys of the other kind of model do not apply
        model.pop(name, None)
    loop = out.get("loop", {})
    for node in ("actuator", "sensor"):   # a position [m] replaces the node
        if loop.get(f"{node}_x") is not None:
            loop.pop(node, None)
    # structure keys at their defaults (the paper's cantilever, lumped) are left unset
    for name, default in (("kind", "lumped"), ("boundary", "clamped-free"), ("tip_mass", 0.0),
                          ("allow_rigid_body", False)):
        if model.get(name, default) == default:
            model.pop(name, None)


def _effective_damping(ns: dict) -> dict | None:
    """The ``[damping]`` table of the damping options (None: the command has none)."""
    if ns.get("undamped"):
        return {"kind": "none"}
    if ns.get("damping_ratio") is not None:
        return {"kind": "modal", "ratios": [float(r) for r in ns["damping_ratio"]]}
    if ns.get("rayleigh_ratios") is not None:
        return {"kind": "rayleigh", "rayleigh_ratios": [float(v) for v in ns["rayleigh_ratios"]]}
    if "alpha" in ns and "beta" in ns:
        return {"kind": "rayleigh", "alpha": ns["alpha"], "beta": ns["beta"]}
    return None


def _plain(v):
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (bool, int, float, str)):
        return v
    return str(v)


def creation_time() -> str:
    """UTC creation time, ISO 8601; ``SOURCE_DATE_EPOCH`` (seconds) fixes it."""
    import datetime as dt
    import os

    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is not None:
        try:
            when = dt.datetime.fromtimestamp(int(epoch), dt.timezone.utc)
        except (ValueError, OverflowError, OSError):
            raise ValueError(f"SOURCE_DATE_EPOCH must be an integer number of seconds, "
                             f"got {epoch!r}") from None
    else:
        when = dt.datetime.now(dt.timezone.utc).replace(microsecond=0)
    return when.isoformat().replace("+00:00", "Z")


def metadata(args=None) -> dict:
    """Metadata of a result: beamavc version, command, effective study, creation time."""
    from .. import __version__

    args = _CURRENT.get("args") if args is None else args
    meta = {"beamavc_version": __version__}
    if args is not None:
        meta["command"] = getattr(args, "command", None)
        meta["study"] = effective_study(args)
        if getattr(args, "config", None):
            meta["config_file"] = str(args.config)
    if _CURRENT.get("notes"):
        meta["notes"] = list(_CURRENT["notes"])
    meta["created"] = creation_time()
    return meta


def with_metadata(data: dict, args=None) -> dict:
    """``data`` with a ``"metadata"`` entry (unless ``--no-metadata`` or already there)."""
    args = _CURRENT.get("args") if args is None else args
    if not isinstance(data, dict) or "metadata" in data \
            or (args is not None and not getattr(args, "metadata", True)):
        return data
    return {**data, "metadata": metadata(args)}


def print_json(data: object) -> None:
    """Print ``data`` as strict JSON; a dict gets the run's ``metadata`` (see docs)."""
    if _CURRENT.get("args") is not None:
        data = with_metadata(data)  # type: ignore[arg-type]
    # one write (json.dump writes every token: ~30k writes of a 1000-mode table)
    sys.stdout.write(json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n")


def _jsonable(x):
    """Convert numpy scalars/arrays and non-finite floats for strict JSON."""
    import numpy as np

    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.generic):
        return _jsonable(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def format_table(header: list[str], rows: list[list[str]]) -> str:
    """A plain, right-aligned text table."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(header)]
    line = "  ".join(h.rjust(w) for h, w in zip(header, widths))
    out = [line, "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(out)


def write_csv(path, header: list[str], blocks) -> None:
    """Stream a CSV to ``path`` atomically: ``blocks`` yields lists of rows.

    Same format as :func:`csv_text`, never the whole text in memory (a long
    simulation record is written as it is formatted).
    """
    import csv

    from ..io.files import atomic_open

    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        for rows in blocks:
            w.writerows([repr(float(v)) if isinstance(v, float) else v for v in r]
                        for r in rows)
