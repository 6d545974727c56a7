"""Memory estimates checked before large allocations (package-internal).

A study that would not fit in memory is refused up front, with the estimate,
the limit and what to change, instead of failing inside numpy after minutes
(``Unable to allocate 74.5 GiB``) or being killed by the kernel.

The limit is the smallest of

* ``BEAMAVC_MEMORY_LIMIT`` (bytes, or with a suffix: ``512M``, ``4G``, ``1.5GiB``),
* the cgroup limit (``memory.max`` of cgroup v2, ``memory.limit_in_bytes`` of v1)
  minus what the cgroup already uses,
* ``MemAvailable`` of ``/proc/meminfo`` (or physical memory where there is none),
* the address-space limit ``RLIMIT_AS`` (``ulimit -v``) minus the address space
  the process already maps,

and a single allocation may take :data:`USABLE_FRACTION` of it. The estimates
count the arrays a path holds at once (8-byte floats, 16-byte complex),
within a factor of about two: they decide "fits or not", not exact use.

:class:`ResourceError` is a :class:`ValueError`: the input asks for more than
the machine has and nothing has been computed, so the CLI treats it as an
input problem (exit code 2, one line), like any other refused value.
"""

from __future__ import annotations

import math
import os
import re

__all__ = [
    "ENV_LIMIT", "MAX_COUNT", "ResourceError", "available_bytes", "check_count",
    "check_dense_memory",
    "check_memory", "estimate_dense_eigen", "estimate_dense", "estimate_frf",
    "estimate_record", "estimate_sparse_model", "format_bytes", "memory_limit",
    "parse_size",
]

#: environment variable overriding the memory limit (bytes or 512M, 4G, ...)
ENV_LIMIT = "BEAMAVC_MEMORY_LIMIT"
#: share of the limit one computation may take
USABLE_FRACTION = 0.8
#: no count (elements, frequencies, samples, delay) beyond this: 2**40 (~1.1e12)
MAX_COUNT = 1 << 40
_FLOAT = 8
_COMPLEX = 16

_UNITS = {"": 1, "b": 1, "k": 1e3, "kb": 1e3, "m": 1e6, "mb": 1e6, "g": 1e9, "gb": 1e9,
          "t": 1e12, "tb": 1e12, "kib": 2 ** 10, "mib": 2 ** 20, "gib": 2 ** 30,
          "tib": 2 ** 40}


class ResourceError(ValueError):
    """A computation would need more memory than the limit; refused before it starts.

    Attributes ``what``, ``nbytes`` (the estimate) and ``limit`` (bytes usable).
    """

    def __init__(self, message: str, what: str = "", nbytes: float = 0.0,
                 limit: float = 0.0):
        super().__init__(message)
        self.what, self.nbytes, self.limit = what, nbytes, limit


def parse_size(text: str) -> int:
    """Bytes of ``'4G'``, ``'512MiB'``, ``'1e9'``; ValueError naming the variable."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]*)\s*", str(text))
    unit = m.group(2).lower() if m else ""
    if m is None or unit not in _UNITS:
        shown = str(text)[:40]
        raise ValueError(f"{ENV_LIMIT} must be a size in bytes, e.g. 4G or 512M, "
                         f"got {shown!r}")
    value = float(m.group(1)) * _UNITS[unit]
    if not math.isfinite(value) or value < 1:
        raise ValueError(f"{ENV_LIMIT} must be a size >= 1 byte, got {str(text)[:40]!r}")
    return int(min(value, 2 ** 62))


def _read_int(path: str) -> int | None:
    try:
        with open(path, encoding="ascii") as fh:
            text = fh.read(64).strip()
    except (OSError, UnicodeDecodeError):
        return None
    if not text.isdigit():  # 'max' (no limit) or garbage
        return None
    return int(text)


def _cgroup_available() -> int | None:
    limit = _read_int("/sys/fs/cgroup/memory.max")
    used = _read_int("/sys/fs/cgroup/memory.current")
    if limit is None:
        limit = _read_int("/sys/fs/cgroup/memory/memory.limit_in_bytes")
        used = _read_int("/sys/fs/cgroup/memory/memory.usage_in_bytes")
        if limit is not None and limit >= 2 ** 60:  # v1's "unlimited"
            limit = None
    if limit is None:
        return None
    return max(limit - (used or 0), 0)


def _meminfo_available() -> int | None:
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def _address_space_available() -> int | None:
    """``RLIMIT_AS`` (``ulimit -v``) minus the address space mapped now; None if unlimited."""
    try:
        import resource
    except ImportError:  # pragma: no cover - Windows
        return None
    try:
        soft, _hard = resource.getrlimit(resource.RLIMIT_AS)
    except (OSError, ValueError):  # pragma: no cover
        return None
    if soft == resource.RLIM_INFINITY or soft < 0:
        return None
    mapped = 0
    try:
        with open("/proc/self/statm", encoding="ascii") as fh:
            mapped = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError, AttributeError):
        pass
    return max(int(soft) - mapped, 0)


def available_bytes() -> tuple[int, str]:
    """Memory available to this process [bytes] and where the figure comes from."""
    override = os.environ.get(ENV_LIMIT)
    if override:
        return parse_size(override), ENV_LIMIT
    candidates = [(v, src) for v, src in ((_cgroup_available(), "cgroup limit"),
                                          (_meminfo_available(), "available memory"),
                                          (_address_space_available(),
                                           "address-space limit (ulimit -v)"))
                  if v is not None]
    if not candidates:  # pragma: no cover - no way to tell: do not refuse anything
        return 2 ** 62, "unknown"
    return min(candidates)


def memory_limit() -> tuple[float, str]:
    """Bytes one computation may take (:data:`USABLE_FRACTION` of the available) and source."""
    avail, source = available_bytes()
    return avail * (1.0 if source == ENV_LIMIT else USABLE_FRACTION), source


def format_bytes(n: float) -> str:
    """``'74.5 GiB'``."""
    n = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if abs(n) < 1024 or unit == "EiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover


#: estimates up to this many bytes are not checked against the machine's memory
#: (reading the cgroup and /proc limits costs ~0.5 ms, more than a small problem's whole
#: analysis: a critical gain at N = 10 is ~3 ms); a BEAMAVC_MEMORY_LIMIT still applies
UNCHECKED_BYTES = 16 * 2 ** 20


def check_memory(what: str, nbytes: float, alternative: str = "") -> float:
    """Raise :class:`ResourceError` if ``nbytes`` exceeds the memory limit; return it.

    Parameters
    ----------
    what : str
        The computation, e.g. ``"dense eigen-solve of 100000 degrees of freedom"``.
    nbytes : float
        Its estimate [bytes] (the ``estimate_*`` functions).
    alternative : str
        What to change, e.g. ``"ask for fewer modes (count)"``.
    """
    if 0 <= nbytes <= UNCHECKED_BYTES and ENV_LIMIT not in os.environ:
        return nbytes                  # small: not worth reading the cgroup and /proc
    limit, source = memory_limit()
    if not (nbytes <= limit):  # also catches nan / inf estimates
        hint = f"; {alternative}" if alternative else ""
        where = source if source == ENV_LIMIT else f"{source}; {ENV_LIMIT} changes it"
        raise ResourceError(f"{what} needs about {format_bytes(nbytes)} of memory, more than "
                            f"the {format_bytes(limit)} usable ({where}){hint}", what, nbytes,
                            limit)
    return nbytes


def check_count(name: str, value: int, per_item_bytes: float, what: str,
                alternative: str = "") -> int:
    """A count (elements, samples, frequencies) whose memory grows with it: bounded.

    Refuses ``value > MAX_COUNT`` outright and ``value * per_item_bytes`` above
    the memory limit (:func:`check_memory`), naming ``name``.
    """
    if value > MAX_COUNT:
        raise ResourceError(f"{name} = {value} is beyond any machine (at most {MAX_COUNT}); "
                            f"{what} would need about "
                            f"{format_bytes(float(value) * per_item_bytes)}", what,
                            float(value) * per_item_bytes, 0.0)
    check_memory(f"{what} ({name} = {value})", float(value) * per_item_bytes, alternative)
    return value


# ------------------------------------------------------------------ estimates [bytes]
def estimate_dense(rows: int, cols: int | None = None, copies: float = 1,
                   complex_: bool = False) -> float:
    """``copies`` dense ``rows x cols`` arrays."""
    cols = rows if cols is None else cols
    return float(rows) * float(cols) * copies * (_COMPLEX if complex_ else _FLOAT)


def check_dense_memory(n: int, what: str, arrays: int = 4, itemsize: int = 16,
                       hint: str = "") -> float:
    """Refuse ``arrays`` dense n x n arrays of ``itemsize`` bytes beyond the memory limit."""
    return check_memory(f"{what} ({n} x {n})", float(arrays) * n * n * itemsize, hint)


def estimate_dense_eigen(n: int) -> float:
    """A dense symmetric-definite eigen-solve of order ``n``: M, K, factor, vectors, work."""
    return estimate_dense(n, n, copies=6)


def estimate_sparse_model(n_dof: int, bandwidth: int = 3) -> float:
    """Banded sparse M, K, C of ``n_dof`` (CSR: value + index per entry), plus vectors."""
    return float(n_dof) * (3 * (2 * bandwidth + 1) * 12 + 10 * _FLOAT)


def estimate_frf(n_freq: int, n_out: int = 1, n_in: int = 1, n_modes: int = 1) -> float:
    """Complex responses ``n_freq x n_out x n_in`` and the modal sums (n_freq x n_modes)."""
    return float(n_freq) * _COMPLEX * (n_out * n_in + 2 * n_modes + 4)


def estimate_record(n_samples: int, n_channels: int) -> float:
    """A time record: ``n_samples x n_channels`` floats (plus the time axis)."""
    return float(n_samples) * (n_channels + 1) * _FLOAT
