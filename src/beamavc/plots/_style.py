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


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Save ``fig`` atomically; format from the suffix (.png, .svg, .pdf)."""
    from .._io import atomic_path

    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg", "pdf"):
        raise ValueError(f"plot file must end in .png, .svg or .pdf, got {str(path)!r}")
    metadata = {"png": {"Software": "beamavc"}, "svg": {"Date": None},
                "pdf": {"CreationDate": None}}[fmt]
    with paper_style(), atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, metadata=metadata)
    return path
