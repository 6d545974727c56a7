"""All matplotlib code of beamavc (imported lazily; the core never imports it).

Each plot function takes ``ax=None`` (a new figure when None), draws, and
returns the axes it drew on. :func:`save_figure` writes PNG/SVG/PDF
atomically. Modules: ``frf`` (Bode plots, Fig. 5), ``control`` (root locus,
poles), ``simulation`` (decay curves, Fig. 7), ``studies`` (convergence,
placement maps).
"""

from ._style import new_axes, paper_style, save_figure

__all__ = ["new_axes", "paper_style", "save_figure"]
