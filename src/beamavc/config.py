"""Study files: one TOML file describes a whole study, validated into frozen objects.

A study file has up to nine tables; every key is optional (the default is
the paper's configuration)::

    [beam]        length, width, thickness, youngs_modulus, density   (SI)
    [model]       kind = "lumped" | "fe", n_elements, mass_model, stiffness_factor, fe_mass
    [damping]     kind = "rayleigh" | "modal" | "none", alpha, beta, ratios
    [loop]        actuator, sensor (1-based nodes), quantity
    [controller]  gain (T_D of eq. 23) [N s/m], kp [N/m]
    [sampling]    sample_time [s], delay_samples
    [simulation]  duration [s], sample_rate [Hz], tip_force [N], seed
    [frequency]   fmin, fmax [Hz], points
    [output]      csv, plot (paths), json, force, metadata (booleans)

:func:`load_study` reads a file, :func:`study_from_dict` a mapping. Both
check every key once against :data:`SCHEMA` and raise :class:`ValueError`
with one line naming the key path, the value and the valid range, e.g.
``beam.length must be a finite number > 0 m, got -1``; an unknown key gets
a "did you mean" suggestion. The beam, model and damping are the library's
own :class:`~beamavc.beam.Beam`, :class:`~beamavc.lumped.LumpedBeam` and
damping classes; the other tables become small frozen dataclasses.

:meth:`Study.to_toml` writes the study back (a loadable file), and
:func:`template` a commented starting file. Nothing here imports numpy at
module level beyond what the model classes need.
"""

from __future__ import annotations

import math
import numbers
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ._validation import suggest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "SCHEMA",
    "Controller",
    "FrequencyRange",
    "Key",
    "Loop",
    "Output",
    "Sampling",
    "Simulation",
    "Study",
    "load_study",
    "read_study_values",
    "study_from_dict",
    "study_from_values",
    "template",
    "to_toml",
    "validate_values",
]

_NUMBER = "number"        # finite real number in [low, high] (bounds optional / exclusive)
_INT = "int"
_CHOICE = "choice"
_AUTO_NUMBER = "auto|number"
_RATIOS = "ratios"
_PATH = "path"
_BOOL = "bool"


@dataclass(frozen=True)
class Key:
    """One key of the study schema.

    Attributes
    ----------
    section, name : str
        ``[section]`` table and key; ``path`` is ``"section.name"``.
    kind : str
        'number', 'int', 'choice', 'auto|number', 'ratios', 'path' or 'bool'.
    default : object
        Value when the key is absent (None: not set / chosen by the command).
    help : str
        One line for the template and the docs.
    unit : str
        SI unit shown in brackets ('' if dimensionless).
    low, high : float or None
        Valid range; ``low_open``/``high_open`` make a bound exclusive.
    choices : tuple of str
        Valid values of a 'choice'.
    dests : tuple of str
        argparse destinations a command may use for this key (first match wins).
    dest_group : str
        For an ambiguous destination name: it counts only if its option sits in an
        argument group whose title contains this text (e.g. 'freq' for ``points``).
    example : object
        Value shown (commented out) in the template when ``default`` is None.
    """

    section: str
    name: str
    kind: str
    default: object
    help: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()
    dests: tuple[str, ...] = ()
    example: object = None
    dest_group: str = ""

    @property
    def path(self) -> str:
        return f"{self.section}.{self.name}"

    def describe_range(self) -> str:
        """The valid values in words, e.g. 'a finite number > 0 [m]'."""
        u = f" {self.unit}" if self.unit else ""
        if self.kind == _NUMBER:
            return "a finite number" + _bounds(self) + u
        if self.kind == _INT:
            if self.low is not None and self.high is not None:
                return f"an integer in {int(self.low)}..{int(self.high)}"
            return "an integer" + _bounds(self)
        if self.kind == _CHOICE:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind == _AUTO_NUMBER:
            return "'auto' or a finite number" + _bounds(self) + u
        if self.kind == _RATIOS:
            return "a number >= 0 or a non-empty list of numbers >= 0"
        if self.kind == _PATH:
            return "a non-empty string (file path)"
        return "true or false"


def _bounds(key: Key) -> str:
    parts = []
    if key.low is not None:
        parts.append(f"{'>' if key.low_open else '>='} {key.low:g}")
    if key.high is not None:
        parts.append(f"{'<' if key.high_open else '<='} {key.high:g}")
    return (" " + " and ".join(parts)) if parts else ""


def _k(section, name, kind, default, help, **kw) -> Key:
    return Key(section, name, kind, default, help, **kw)


#: Every key a study file may hold, in file order.
SCHEMA: tuple[Key, ...] = (
    _k("beam", "length", _NUMBER, 0.5, "length L of the cantilever", unit="m", low=0,
       low_open=True, dests=("length",)),
    _k("beam", "width", _NUMBER, 0.04, "width b of the cross-section", unit="m", low=0,
       low_open=True, dests=("width",)),
    _k("beam", "thickness", _NUMBER, 0.005, "thickness h, in the plane of bending", unit="m",
       low=0, low_open=True, dests=("thickness",)),
    _k("beam", "youngs_modulus", _NUMBER, 2.14e11, "Young's modulus E", unit="Pa", low=0,
       low_open=True, dests=("youngs_modulus",)),
    _k("beam", "density", _NUMBER, 7850.0, "density rho", unit="kg/m^3", low=0,
       low_open=True, dests=("density",)),
    _k("model", "kind", _CHOICE, "lumped",
       "structural model: 'lumped' (the paper's, section 2) or 'fe' (Hermite finite elements)",
       choices=("lumped", "fe"), dests=("model",)),
    _k("model", "n_elements", _INT, 5, "number N of rigid elements (nodes 1..N, N = tip)",
       low=1, dests=("elements", "n_elements")),
    _k("model", "mass_model", _CHOICE, "uniform",
       "element mass: 'uniform' with rotary inertia (Fig. 1A) or 'concentrated' (Fig. 1B)",
       choices=("uniform", "concentrated"), dests=("mass_model",)),
    _k("model", "stiffness_factor", _AUTO_NUMBER, "auto",
       "eta of eq. 13; 'auto' = (N+1)(2N+1)/(2N^2), exact static tip deflection",
       low=0, low_open=True, dests=("stiffness_factor",)),
    _k("model", "fe_mass", _CHOICE, "consistent",
       "mass matrix of kind = 'fe': 'consistent' or HRZ-'lumped'",
       choices=("consistent", "lumped"), dests=("fe_mass",)),
    _k("damping", "kind", _CHOICE, "rayleigh",
       "passive damping: 'rayleigh' (eq. 16), 'modal' (ratios) or 'none' (section 2.4)",
       choices=("rayleigh", "modal", "none")),
    _k("damping", "alpha", _NUMBER, 0.159, "Rayleigh mass coefficient alpha", unit="1/s",
       low=0, dests=("alpha",)),
    _k("damping", "beta", _NUMBER, 4.11e-5, "Rayleigh stiffness coefficient beta", unit="s",
       low=0, dests=("beta",)),
    _k("damping", "ratios", _RATIOS, None,
       "modal damping ratios zeta_n, lowest mode first (kind = 'modal')",
       dests=("damping_ratio", "damping_ratios", "ratios"), example=[0.01]),
    _k("loop", "actuator", _INT, 1, "node of the control force F_q (1 = next to the clamp)",
       low=1, dests=("actuator",)),
    _k("loop", "sensor", _INT, None, "node of the sensor (default N, the free end)", low=1,
       dests=("sensor",), example=5),
    _k("loop", "quantity", _CHOICE, "velocity",
       "measured quantity s^k y_r: displacement (k=0), velocity (1), acceleration (2)",
       choices=("displacement", "velocity", "acceleration"),
       dests=("quantity", "sensor_type")),
    _k("controller", "gain", _NUMBER, 7.0,
       "velocity-feedback gain T_D of eq. 23 (F_1 = -T_D v_N)", unit="N s/m", low=0,
       dests=("gain", "td", "t_d", "derivative_time")),
    _k("controller", "kp", _NUMBER, 0.0, "proportional gain k_P (Fig. 8)", unit="N/m",
       dests=("kp", "proportional_gain")),
    _k("sampling", "sample_time", _NUMBER, None,
       "sampling period of a digital controller (absent: continuous)", unit="s", low=0,
       low_open=True, dests=("sample_time", "ts", "dt"), example=1e-4),
    _k("sampling", "delay_samples", _INT, 0, "computation delay in whole samples", low=0,
       dests=("delay_samples", "delay")),
    _k("simulation", "duration", _NUMBER, 1.0, "simulated time", unit="s", low=0,
       low_open=True, dests=("duration", "t_end")),
    _k("simulation", "sample_rate", _NUMBER, 10000.0, "output sample rate", unit="Hz", low=0,
       low_open=True, dests=("sample_rate", "fs")),
    _k("simulation", "tip_force", _NUMBER, 10.0,
       "static tip force of the initial deflection (eq. 26)", unit="N",
       dests=("tip_force",)),
    _k("simulation", "seed", _INT, 0, "seed of every random input (reproducible runs)", low=0,
       dests=("seed", "noise_seed")),
    _k("frequency", "fmin", _NUMBER, 1.0, "lowest frequency of responses", unit="Hz", low=0,
       low_open=True, dests=("fmin", "f_min")),
    _k("frequency", "fmax", _NUMBER, 1000.0, "highest frequency of responses", unit="Hz",
       low=0, low_open=True, dests=("fmax", "f_max")),
    _k("frequency", "points", _INT, 2000, "number of (log-spaced) frequencies", low=2,
       dests=("points", "n_points"), dest_group="freq"),
    _k("output", "csv", _PATH, None, "write the table as CSV to this file", dests=("csv",),
       example="results.csv"),
    _k("output", "plot", _PATH, None, "write a figure (.png, .svg, .pdf)", dests=("plot",),
       example="figure.png"),
    _k("output", "json", _BOOL, False, "print one JSON object on stdout", dests=("json",)),
    _k("output", "force", _BOOL, False, "overwrite existing output files", dests=("force",)),
    _k("output", "metadata", _BOOL, True,
       "JSON results carry 'metadata' (version, study, creation time)"),
)

SECTIONS: tuple[str, ...] = tuple(dict.fromkeys(k.section for k in SCHEMA))
_BY_PATH = {k.path: k for k in SCHEMA}
_SECTION_HELP = {
    "beam": "geometry and material of the cantilever (SI units; the paper's specimen)",
    "model": "lumped-parameter model (section 2)",
    "damping": "passive damping (section 2.3)",
    "loop": "actuator and sensor (section 3.1, Fig. 3)",
    "controller": "controller R(s) (Table 3, eq. 23)",
    "sampling": "digital control",
    "simulation": "time simulation (section 4)",
    "frequency": "frequency responses (Fig. 5)",
    "output": "outputs (command-line options override these)",
}
#: common wrong names -> the schema's name
_SYNONYMS = {
    "sensor_type": "quantity", "td": "gain", "t_d": "gain", "derivative_time": "gain",
    "elements": "n_elements", "n": "n_elements", "eta": "stiffness_factor",
    "e": "youngs_modulus", "young_modulus": "youngs_modulus", "rho": "density",
    "zeta": "ratios", "damping_ratio": "ratios", "dt": "sample_time", "ts": "sample_time",
    "delay": "delay_samples", "fs": "sample_rate", "f_min": "fmin", "f_max": "fmax",
    "n_points": "points", "h": "thickness", "b": "width", "l": "length",
}


# --------------------------------------------------------------------- result objects
@dataclass(frozen=True)
class Loop:
    """Actuator and sensor of the control loop (1-based nodes; sensor None = tip)."""

    actuator: int = 1
    sensor: int | None = None
    quantity: str = "velocity"


@dataclass(frozen=True)
class Controller:
    """Velocity-feedback gain T_D [N s/m] (eq. 23) and proportional gain k_P [N/m]."""

    gain: float = 7.0
    kp: float = 0.0


@dataclass(frozen=True)
class Sampling:
    """Sampling period [s] (None: continuous control) and delay in samples."""

    sample_time: float | None = None
    delay_samples: int = 0


@dataclass(frozen=True)
class Simulation:
    """Duration [s], output sample rate [Hz], tip force of eq. 26 [N], random seed."""

    duration: float = 1.0
    sample_rate: float = 10000.0
    tip_force: float = 10.0
    seed: int = 0


@dataclass(frozen=True)
class FrequencyRange:
    """Frequency grid of responses: fmin, fmax [Hz] and the number of points."""

    fmin: float = 1.0
    fmax: float = 1000.0
    points: int = 2000


@dataclass(frozen=True)
class Output:
    """Output files and switches of a study."""

    csv: str | None = None
    plot: str | None = None
    json: bool = False
    force: bool = False
    metadata: bool = True


def _default_model():
    from .lumped import LumpedBeam

    return LumpedBeam()


@dataclass(frozen=True)
class Study:
    """A whole study: the model (beam, discretisation, damping) and what to do with it.

    Attributes
    ----------
    model : LumpedBeam or FEBeam
        Beam, N, mass model, stiffness factor and damping (an
        :class:`~beamavc.fem.FEBeam` when ``model.kind = 'fe'``).
    loop, controller, sampling, simulation, frequency, output
        The other tables of the study file.
    """

    model: object = field(default_factory=_default_model)
    loop: Loop = field(default_factory=Loop)
    controller: Controller = field(default_factory=Controller)
    sampling: Sampling = field(default_factory=Sampling)
    simulation: Simulation = field(default_factory=Simulation)
    frequency: FrequencyRange = field(default_factory=FrequencyRange)
    output: Output = field(default_factory=Output)

    @property
    def beam(self):
        """The :class:`~beamavc.beam.Beam` of the model."""
        return self.model.beam

    @property
    def sensor(self) -> int:
        """The sensor node, the tip N unless set."""
        return self.model.n_nodes if self.loop.sensor is None else self.loop.sensor

    def to_dict(self) -> dict[str, dict[str, object]]:
        """The study as nested plain data (tables -> keys; unset keys omitted)."""
        from .damping import ModalDamping
        from .lumped import LumpedBeam

        m, d = self.model, self.model.damping
        if isinstance(m, LumpedBeam):
            model = {"kind": "lumped", "n_elements": m.n_elements, "mass_model": m.mass_model,
                     "stiffness_factor": ("auto" if m.stiffness_factor is None
                                          else m.stiffness_factor)}
        else:
            model = {"kind": "fe", "n_elements": m.n_elements, "fe_mass": m.mass_model}
        out: dict[str, dict[str, object]] = {"beam": m.beam.as_dict(), "model": model}
        if isinstance(d, ModalDamping):
            out["damping"] = {"kind": "modal", "ratios": list(d.values)}
        elif d.is_zero:
            out["damping"] = {"kind": "none"}
        else:
            out["damping"] = {"kind": "rayleigh", "alpha": d.alpha, "beta": d.beta}
        for name in ("loop", "controller", "sampling", "simulation", "frequency", "output"):
            obj = getattr(self, name)
            out[name] = {k: v for k, v in vars(obj).items() if v is not None}
        return out

    def to_toml(self) -> str:
        """The study as a TOML study file (loads back to an equal study)."""
        return to_toml(self.to_dict())


# --------------------------------------------------------------------- validation
def _describe(value: object) -> str:
    return repr(value)


def _fail(key: Key, value: object) -> ValueError:
    return ValueError(f"{key.path} must be {key.describe_range()}, got {_describe(value)}")


def _check_number(key: Key, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(key, value)
    x = float(value)
    ok = math.isfinite(x)
    if ok and key.low is not None:
        ok = x > key.low if key.low_open else x >= key.low
    if ok and key.high is not None:
        ok = x < key.high if key.high_open else x <= key.high
    if not ok:
        raise _fail(key, value)
    return x


def check_value(key: Key, value: object) -> object:
    """Validate and normalise one value of ``key``; raise a one-line ValueError."""
    if key.kind == _NUMBER:
        return _check_number(key, value)
    if key.kind == _INT:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            if isinstance(value, float) and math.isfinite(value) and value.is_integer():
                value = int(value)
            else:
                raise _fail(key, value)
        v = int(value)
        if (key.low is not None and v < key.low) or (key.high is not None and v > key.high):
            raise _fail(key, value)
        return v
    if key.kind == _CHOICE:
        if isinstance(value, str) and value.lower() in key.choices:
            return value.lower()
        hint = suggest(value, key.choices) if isinstance(value, str) else ""
        raise ValueError(f"{key.path} must be {key.describe_range()}, got "
                         f"{_describe(value)}{hint}")
    if key.kind == _AUTO_NUMBER:
        if value is None or (isinstance(value, str) and value.strip().lower() == "auto"):
            return "auto"
        if isinstance(value, str):
            raise _fail(key, value)
        return _check_number(key, value)
    if key.kind == _RATIOS:
        items = value if isinstance(value, (list, tuple)) else [value]
        if not items:
            raise _fail(key, value)
        out = []
        for i, v in enumerate(items):
            if isinstance(v, bool) or not isinstance(v, numbers.Real) \
                    or not (math.isfinite(float(v)) and float(v) >= 0):
                raise ValueError(f"{key.path}[{i}] must be a finite number >= 0, "
                                 f"got {_describe(v)}")
            out.append(float(v))
        return out
    if key.kind == _PATH:
        if isinstance(value, os.PathLike):
            value = os.fspath(value)
        if not isinstance(value, str) or not value.strip():
            raise _fail(key, value)
        return value
    if not isinstance(value, bool):
        raise _fail(key, value)
    return value


def _unknown(path: str, name: str, choices, prefix: str = "") -> ValueError:
    """'unknown ...' with the best hint: same key in another table, synonym, close name."""
    hint = ""
    if prefix:
        hits = [p for p in _BY_PATH if p.split(".")[1] == name]
        if hits:
            hint = f" (did you mean {hits[0]!r}?)"
    alias = _SYNONYMS.get(name.lower())
    if not hint and alias is not None and prefix + alias in choices:
        hint = f" (did you mean {prefix + alias!r}?)"
    if not hint:
        bare = suggest(name, [c[len(prefix):] for c in choices])
        if bare:
            hint = bare.replace(" (did you mean '", f" (did you mean '{prefix}")
    return ValueError(f"unknown {path}{hint}")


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
        raise ValueError(f"a study must be a table of tables, got {_describe(data)}")
    values: dict[str, object] = {}
    for section, table in data.items():
        if section not in SECTIONS:
            raise _unknown(f"table [{section}]", str(section), SECTIONS)
        if not isinstance(table, Mapping):
            raise ValueError(f"{section} must be a table ([{section}] with keys), "
                             f"got {_describe(table)}")
        for name, value in table.items():
            path = f"{section}.{name}"
            key = _BY_PATH.get(path)
            if key is None:
                names = [k.path for k in SCHEMA if k.section == section]
                raise _unknown(f"key {path}", str(name), names, prefix=f"{section}.")
            values[path] = check_value(key, value)
    _cross_check(values)
    return values


def _get(values, path):
    return values.get(path, _BY_PATH[path].default)


def _cross_check(values: dict[str, object]) -> None:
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
    model_kind = _get(values, "model.kind")
    own = {"lumped": ("model.mass_model", "model.stiffness_factor"), "fe": ("model.fe_mass",)}
    for other, paths in own.items():
        for path in paths:
            if model_kind != other and path in values:
                raise ValueError(f"{path} applies only to model.kind = {other!r}, "
                                 f"got model.kind = {model_kind!r}")
    n = _get(values, "model.n_elements")
    for node in ("loop.actuator", "loop.sensor"):
        v = values.get(node)
        if v is not None and v > n:
            raise ValueError(f"{node} must be an integer in 1..{n} (model.n_elements = {n}), "
                             f"got {v}")
    fmin, fmax = _get(values, "frequency.fmin"), _get(values, "frequency.fmax")
    if fmax <= fmin:
        raise ValueError(f"frequency.fmax must be a finite number > frequency.fmin = {fmin:g} "
                         f"Hz, got {fmax:g}")
    if values.get("sampling.delay_samples") and "sampling.sample_time" not in values:
        raise ValueError("sampling.delay_samples needs sampling.sample_time (a digital loop), "
                         f"got delay_samples = {values['sampling.delay_samples']} "
                         "and no sample_time")


def study_from_values(values: Mapping[str, object]) -> Study:
    """Build a :class:`Study` from validated ``{"section.key": value}`` (defaults elsewhere)."""
    from .beam import Beam
    from .damping import NO_DAMPING, ModalDamping, RayleighDamping
    from .lumped import LumpedBeam

    def g(path):
        return _get(values, path)

    beam = Beam(**{k.name: g(k.path) for k in SCHEMA if k.section == "beam"})
    kind = values.get("damping.kind") or ("modal" if "damping.ratios" in values else "rayleigh")
    if kind == "none":
        damping = NO_DAMPING
    elif kind == "modal":
        damping = ModalDamping(tuple(g("damping.ratios")))
    else:
        damping = RayleighDamping(g("damping.alpha"), g("damping.beta"))
    eta = g("model.stiffness_factor")
    if g("model.kind") == "fe":
        from .fem import FEBeam

        model = FEBeam(beam, n_elements=g("model.n_elements"), mass_model=g("model.fe_mass"),
                       damping=damping)
    else:
        model = LumpedBeam(beam, n_elements=g("model.n_elements"),
                           mass_model=g("model.mass_model"),
                           stiffness_factor=None if eta == "auto" else eta, damping=damping)

    def part(cls, section):
        return cls(**{k.name: g(k.path) for k in SCHEMA if k.section == section})

    return Study(model=model, loop=part(Loop, "loop"), controller=part(Controller, "controller"),
                 sampling=part(Sampling, "sampling"), simulation=part(Simulation, "simulation"),
                 frequency=part(FrequencyRange, "frequency"), output=part(Output, "output"))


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


def _read_toml(path: str | os.PathLike, what: str = "study file") -> dict:
    """The TOML table of the file ``path``; every failure is one-line ValueError.

    Shared by every reader of a TOML file (study files, sweep files): a missing
    file, a folder, an unreadable file, non-UTF-8 bytes and invalid TOML each
    give one line naming the file.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ValueError(f"{what} {str(p)!r} does not exist") from None
    except IsADirectoryError:
        raise ValueError(f"{what} {str(p)!r} is a folder, expected a TOML file") from None
    except OSError as exc:
        raise ValueError(f"{what} {str(p)!r} cannot be read: {exc.strerror}") from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ValueError(f"{p}: not a UTF-8 text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{p}: invalid TOML: {str(exc).splitlines()[0]}") from None


def read_study_values(path: str | os.PathLike) -> dict[str, object]:
    """Read and validate a study file; return the keys it sets (see :func:`validate_values`).

    Raises
    ------
    ValueError
        ``"FILE: <message>"`` for a missing or unreadable file, invalid TOML or
        an invalid key.
    """
    p = Path(path)
    data = _read_toml(p)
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


# --------------------------------------------------------------------- TOML writer
def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        x = float(v)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        r = repr(x)
        if "e" not in r and "n" not in r and abs(x) >= 1e6:   # 214000000000.0 -> 2.14e+11
            r = f"{x:.16e}"
            mant, exp = r.split("e")
            mant = repr(float(mant))
            r = f"{mant}e{int(exp)}"
            if float(r) != x:  # pragma: no cover - defensive
                r = repr(x)
        return r
    if isinstance(v, str):
        out = v.replace("\\", "\\\\").replace('"', '\\"')
        for a, b in (("\n", "\\n"), ("\t", "\\t"), ("\r", "\\r")):
            out = out.replace(a, b)
        return f'"{out}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def to_toml(data: Mapping[str, Mapping[str, object]]) -> str:
    """A minimal TOML writer for a table of tables of scalars and flat lists.

    None values are left out (TOML has no null).
    """
    parts = []
    for section, table in data.items():
        lines = [f"[{section}]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items() if v is not None]
        parts.append("\n".join(lines))
    return "\n\n".join(parts) + "\n"


def template() -> str:
    """A commented study file with every key at its default (loads without error)."""
    lines = ["# beamavc study file (TOML). Every key is optional; the values shown are the",
             "# defaults (the paper's configuration). Commented-out keys are unset.",
             "# Use it with any command: beamavc COMMAND --config study.toml [options];",
             "# options given on the command line override the file.", ""]
    for section in SECTIONS:
        lines.append(f"# {_SECTION_HELP[section]}")
        lines.append(f"[{section}]")
        for key in (k for k in SCHEMA if k.section == section):
            lines.append(f"# {key.help}: {key.describe_range()}")
            if key.default is None or key.path in ("damping.ratios", "model.fe_mass"):
                shown = key.example if key.example is not None else key.default
                lines.append(f"# {key.name} = {_toml_value(shown)}")
            else:
                lines.append(f"{key.name} = {_toml_value(key.default)}")
        lines.append("")
    return "\n".join(lines)
