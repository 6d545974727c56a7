"""Boundary checks shared by every public constructor and the CLI.

Each check raises :class:`ValueError` with one line that names the parameter,
the offending value and the valid range, e.g.::

    n_elements must be an integer >= 1, got 0

The numeric core trusts its input; validation happens once, here.
"""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Iterable, Sequence

__all__ = [
    "check_positive",
    "check_nonnegative",
    "check_finite",
    "check_int",
    "check_sample_period",
    "check_choice",
    "check_node",
    "check_nodes",
    "check_array",
    "check_bool",
    "check_instance",
    "check_system",
    "suggest",
]


def _describe(value: object) -> str:
    """``repr(value)``, truncated: an error message never echoes a huge value whole."""
    try:
        text = repr(value)
    except Exception:  # pragma: no cover - a broken __repr__
        text = f"<{type(value).__name__}>"
    if len(text) > 80:
        text = f"{text[:60]}... ({len(text)} characters)"
    return text


def _as_real(name: str, value: object, expected: str = "a real number") -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        try:
            import numpy as np

            if isinstance(value, np.ndarray) and value.shape == ():
                return _as_real(name, value.item(), expected)
        except ImportError:  # pragma: no cover - numpy is a core dependency
            pass
        raise ValueError(f"{name} must be {expected}, got {_describe(value)}")
    return float(value)


def check_finite(name: str, value: object) -> float:
    """Return ``value`` as float; raise if it is not a finite real number."""
    x = _as_real(name, value, "a finite number")
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite number, got {_describe(value)}")
    return x


def check_positive(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as float; raise unless finite and > 0."""
    expected = f"a finite number > 0{' ' + unit if unit else ''}"
    x = _as_real(name, value, expected)
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{name} must be {expected}, got {_describe(value)}")
    return x


#: longest sample time of a digital controller [s]: beyond it every derived quantity
#: (Ts omega, exp(A Ts), the Nyquist frequency) leaves floating point or physics
MAX_SAMPLE_TIME = 1e4


def check_sample_period(name: str, value: object) -> float:
    """Return a sample time [s]: finite, > 0, at most :data:`MAX_SAMPLE_TIME`, not subnormal."""
    x = check_positive(name, value, "s")
    if not (x <= MAX_SAMPLE_TIME) or x < 1e-300:
        raise ValueError(f"{name} must be a sample time in 1e-300..{MAX_SAMPLE_TIME:g} s, "
                         f"got {_describe(value)}")
    return x


def check_nonnegative(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as float; raise unless finite and >= 0."""
    expected = f"a finite number >= 0{' ' + unit if unit else ''}"
    x = _as_real(name, value, expected)
    if not (math.isfinite(x) and x >= 0):
        raise ValueError(f"{name} must be {expected}, got {_describe(value)}")
    return x


def check_int(name: str, value: object, minimum: int | None = None,
              maximum: int | None = None) -> int:
    """Return ``value`` as int; raise unless an integer within [minimum, maximum]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if not isinstance(value, bool) and isinstance(value, numbers.Real) \
                and math.isfinite(float(value)) and float(value).is_integer():
            value = int(value)
        else:
            raise ValueError(f"{name} must be an integer{_range(minimum, maximum)}, "
                             f"got {_describe(value)}")
    v = int(value)
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        raise ValueError(f"{name} must be an integer{_range(minimum, maximum)}, got {v}")
    return v


def _range(minimum: int | None, maximum: int | None) -> str:
    if minimum is not None and maximum is not None:
        return f" in {minimum}..{maximum}"
    if minimum is not None:
        return f" >= {minimum}"
    if maximum is not None:
        return f" <= {maximum}"
    return ""


def suggest(word: str, choices: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest choice, or ``""``."""
    if len(str(word)) > 100:  # no hint for a huge string (and no quadratic matching)
        return ""
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def check_choice(name: str, value: object, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices`` (case-insensitive)."""
    if isinstance(value, str) and value.lower() in choices:
        return value.lower()
    options = ", ".join(repr(c) for c in choices)
    hint = suggest(value, choices) if isinstance(value, str) else ""
    raise ValueError(f"{name} must be one of {options}, got {_describe(value)}{hint}")


def check_choices(name: str, values: Iterable[object], choices: Sequence[str]
                  ) -> tuple[str, ...]:
    """Return ``values`` as a tuple, each one of ``choices`` (case-insensitive).

    One set comparison when every value is already a valid choice (O(1) per
    value, for a kind per degree of freedom at N = 10^5); otherwise
    :func:`check_choice` per value, naming the first bad one as ``name[i]``.
    """
    items = tuple(values)
    try:
        if set(items) <= set(choices):
            return items
    except TypeError:   # an unhashable value: let check_choice name it
        pass
    return tuple(check_choice(f"{name}[{i}]", v, choices) for i, v in enumerate(items))


def check_node(name: str, value: object, n_nodes: int) -> int:
    """Return a 1-based node number checked against ``1..n_nodes``.

    Nodes are numbered as in the paper: 1 next to the clamp, ``n_nodes`` at
    the free end.
    """
    return check_int(name, value, 1, n_nodes)


def check_nodes(name: str, values: object, n_nodes: int) -> tuple[int, ...]:
    """Return a tuple of 1-based node numbers (a single int is accepted)."""
    if isinstance(values, numbers.Integral) and not isinstance(values, bool):
        values = (values,)
    try:
        items = tuple(values)  # type: ignore[arg-type]
    except TypeError:
        raise ValueError(f"{name} must be a node number or a sequence of node numbers "
                         f"in 1..{n_nodes}, got {_describe(values)}") from None
    if not items:
        raise ValueError(f"{name} must name at least one node in 1..{n_nodes}, got none")
    return tuple(check_node(name, v, n_nodes) for v in items)


def check_system(name: str, obj: object):
    """Return ``obj`` if it is a state-space system (``A, B, C, D``), else TypeError.

    Duck-typed (a :class:`beamavc.lti.statespace.StateSpace`, an imported plant's
    ``system``): a wrong object is one line naming the parameter instead of an
    ``AttributeError`` from deep inside.
    """
    if all(hasattr(obj, a) for a in ("A", "B", "C", "D")):
        return obj
    raise TypeError(f"{name} must be a state-space system (a StateSpace, e.g. "
                    f"beamavc.lti.plant.plant(...) or read_plant(...).system), got "
                    f"{type(obj).__name__}")


def check_instance(name: str, value: object, types, expected: str):
    """Return ``value`` if it is an instance of ``types``, else one TypeError line.

    ``expected`` says what is valid (``"a Beam"``, ``"a FeedbackLoop"``): a wrong
    object is refused at the boundary, naming the parameter, instead of an
    ``AttributeError`` from deep inside.
    """
    if isinstance(value, types) and not (isinstance(value, bool) and bool not in
                                          (types if isinstance(types, tuple) else (types,))):
        return value
    raise TypeError(f"{name} must be {expected}, got {type(value).__name__} "
                    f"{_describe(value)}")


def check_bool(name: str, value: object) -> bool:
    """Return ``value`` if it is True or False (numpy's too), else one ValueError line."""
    if isinstance(value, bool):
        return value
    if type(value).__name__ == "bool_":   # numpy.bool_ (without importing numpy)
        return bool(value)
    raise ValueError(f"{name} must be True or False, got {_describe(value)}")


def check_array(name: str, value: object, expected: str = "finite numbers",
                ndim: tuple[int, ...] | None = None, finite: bool = True,
                complex_: bool = False):
    """Return ``value`` as a float (or complex) ndarray; one ValueError line naming
    ``name`` for a string, None, an object, ragged rows, the wrong number of
    dimensions or (``finite``) NaN/inf entries.

    ``expected`` says what is valid, e.g. ``"frequencies [Hz], shape (F,)"``.
    """
    import numpy as np

    a = None
    if not complex_ and value is not None and not isinstance(value, (str, bytes)):
        try:
            cplx = np.iscomplexobj(value)
        except Exception:      # an object numpy cannot read: the message below
            cplx = False
        if cplx:                # numpy would drop the imaginary part with a warning
            imag = float(np.max(np.abs(np.imag(value)), initial=0.0))
            if imag != 0.0:
                raise ValueError(f"{name} must be {expected} (real), got complex values "
                                 f"(|imag| up to {imag:.3g})")
            value = np.real(value)
    if value is not None and not isinstance(value, (str, bytes)):
        try:
            a = np.asarray(value, dtype=complex if complex_ else float)
        except (TypeError, ValueError):
            a = None
    if a is None:
        raise ValueError(f"{name} must be {expected}, got {_describe(value)}")
    if ndim is not None and a.ndim not in ndim:
        raise ValueError(f"{name} must be {expected}, got an array of shape {a.shape}")
    if finite and not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be {expected}, got NaN or inf entries")
    return a


def parse_named_ranges(text: str, where: str) -> list[tuple[str, object]]:
    """``"youngs_modulus=5,tip_mass=0:0.02"`` -> ``[(name, percent), (name, [low, high])]``.

    The grammar of uncertain parameters (``beamavc robust --uncertainty``, the
    certifier's string form): ``NAME=NUMBER`` (+- percent) or ``NAME=LOW:HIGH``
    (absolute), comma separated. Names and values are checked by the caller.

    Raises
    ------
    ValueError
        An item without ``=``, with a non-number or a repeated name, one line starting
        with ``where``.
    """
    items: list[tuple[str, object]] = []
    for part in filter(None, (p.strip() for p in str(text).split(","))):
        name, sep, value = part.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ValueError(f"{where}: {_describe(part)} must be NAME=PERCENT or "
                             "NAME=LOW:HIGH, e.g. 'youngs_modulus=5,tip_mass=0:0.02'")
        if any(name == n for n, _ in items):
            raise ValueError(f"{where}: {name} is given twice")
        lo, colon, hi = value.partition(":")
        try:
            items.append((name, [float(lo), float(hi)] if colon else float(value)))
        except ValueError:
            raise ValueError(f"{where}: {name} must be a percent or LOW:HIGH (numbers), "
                             f"got {_describe(value)}") from None
    return items
