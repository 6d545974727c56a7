"""Shared figure style and atomic saving."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

#: rcParams for figures that go into a paper: readable at a column's width.
PAPER_RC = {
    "figure.figsize": (6.4, 4.0),
    "figure.dpi": 100,
    "savefig.dpi": 200,
    "font.size": 10,
    "axes.labelsize": 10,
    "axes.titlesize": 10,
    "legend.fontsize": 8,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.3,
    "svg.hashsalt": "beamavc",  # reproducible SVG ids
    "svg.fonttype": "none",
}


def _mpl():
    import matplotlib

    if os.environ.get("MPLBACKEND") is None and not _interactive():
        matplotlib.use("Agg", force=False)
    return matplotlib


def _interactive() -> bool:
    try:
        from IPython import get_ipython

        return get_ipython() is not None
    except ImportError:
        return False


@contextlib.contextmanager
def paper_style():
    """Context manager applying :data:`PAPER_RC`."""
    mpl = _mpl()
    with mpl.rc_context(PAPER_RC):
        yield


def new_axes(ax=None, nrows: int = 1, sharex: bool = False, figsize=None):
    """Return ``ax`` if given, else new axes in a new figure (paper style)."""
    if ax is not None:
        return ax
    _mpl()
    import matplotlib.pyplot as plt

    with paper_style():
        fig, axes = plt.subplots(nrows, 1, sharex=sharex, figsize=figsize,
                                 layout="constrained")
    return axes


def finish_axes(ax, xlabel: str, ylabel: str, title: str | None = None):
    """Label ``ax``, draw its legend (best place) and its title if given; return ``ax``."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(loc="best")
    if title:
        ax.set_title(title)
    return ax


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Save ``fig`` atomically; format from the suffix (.png, .svg, .pdf)."""
    from ..io.files import atomic_path

    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg", "pdf"):
        raise ValueError(f"plot file must end in .png, .svg or .pdf, got {str(path)!r}")
    metadata = {"png": {"Software": "beamavc"}, "svg": {"Date": None},
                "pdf": {"CreationDate": None}}[fmt]
    with paper_style(), atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, metadata=metadata)
    return path


# ------------------------------------------------------------------ shared conventions
# Every beamavc figure follows these (one place, used by every plot module):
# * axes labelled "quantity [unit]" with SI units (frequencies in Hz on axes, rad/s in code);
# * both axes of a plane (s-plane) in the same unit;
# * a legend entry for every drawn line or band that is not self-explanatory, placed
#   outside the data (below the axes or in an empty corner);
# * colour bars start at 0 for quantities that do (gains), linear unless the data span
#   decades and are all positive;
# * a title that names what is plotted (the transfer function, the study).

#: colour of reference/background traces (root-locus branches, AVC-off reference)
GREY_LINE = "0.6"

#: axis labels with units for the usual study keys and outputs
LABELS = {
    "controller.gain": "gain $T_D$ [N s/m]",
    "gain": "gain $T_D$ [N s/m]",
    "controller.kp": "proportional gain $k_P$ [N/m]",
    "model.n_elements": "number of elements N",
    "n_elements": "number of elements N",
    "min_damping": "minimum closed-loop damping ratio [-]",
    "best_min_damping": "best minimum damping ratio [-]",
    "critical_gain": "critical gain $T_{D,crit}$ [N s/m]",
    "best_gain": "gain of best damping [N s/m]",
    "margin_ratio": "critical gain / operating gain [-]",
    "crossover_hz": "crossover frequency [Hz]",
    "settling_time_s": "settling time [s]",
    "growth_rate_per_s": "growth rate [1/s]",
    "loop.actuator": "actuator node",
    "loop.sensor": "sensor node",
    "actuator": "actuator node",
    "sensor": "sensor node",
    "damping.alpha": "Rayleigh α [1/s]",
    "damping.beta": "Rayleigh β [s]",
    "control.sample_time": "sample time $T_s$ [s]",
    "sample_time": "sample time $T_s$ [s]",
    "beam.length": "length L [m]",
    "beam.thickness": "thickness h [m]",
    "beam.width": "width b [m]",
}

_UNIT_SUFFIXES = (("_hz", "Hz"), ("_s", "s"), ("_m", "m"), ("_n", "N"), ("_per_s", "1/s"),
                  ("_percent", "%"), ("_db", "dB"), ("_deg", "deg"),
                  ("_n_s_per_m", "N s/m"), ("_n_per_m", "N/m"))


def axis_label(key: str) -> str:
    """A readable axis label with its unit for a study key or output column.

    Known keys (:data:`LABELS`) get their label; ``*_hz``, ``*_s``, ``*_m`` ...
    get the unit from the suffix; anything else is returned with ``[-]`` when it
    looks like a ratio (``*damping*``, ``*ratio*``) or as it is.
    """
    if key in LABELS:
        return LABELS[key]
    low = key.lower()
    for suffix, unit in sorted(_UNIT_SUFFIXES, key=lambda x: -len(x[0])):
        if low.endswith(suffix):
            return f"{key[: -len(suffix)].replace('_', ' ').replace('.', ' ')} [{unit}]"
    if "damping" in low or "ratio" in low:
        return f"{key.replace('_', ' ')} [-]"
    return key


def gain_label(name: str, unit: str) -> str:
    """Colour-bar or axis label of a loop gain, e.g. ``T_D [N s/m]``."""
    return f"{name} [{unit}]" if unit and unit != "-" else name
