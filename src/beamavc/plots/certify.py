"""Uncertainty bands over a parameter box: the closed-loop pole cloud, the loop transfer's
magnitude and Nyquist bands (sampled and enclosed), root-locus clouds."""

from __future__ import annotations

import numpy as np

from ._style import finish_axes, new_axes

__all__ = ["plot_band_figure", "plot_loop_band", "plot_nyquist_band", "plot_pole_cloud",
           "plot_root_locus_cloud"]


def plot_pole_cloud(cloud, ax=None, title: str | None = None, max_hz: float | None = None):
    """Poles over the box (grey dots) and the nominal poles (circles), upper half-plane,
    both axes in Hz (Re(s)/2 pi, Im(s)/2 pi).

    Parameters
    ----------
    cloud : PoleCloud
        From :func:`beamavc.control.analysis.certify.pole_cloud` (sampled, not enclosed).
    ax : matplotlib Axes, optional
    title : str, optional
    max_hz : float, optional
        Upper limit of the frequency axis [Hz].

    Returns
    -------
    matplotlib Axes
    """
    ax = new_axes(ax)
    p = np.asarray(cloud.poles).ravel()
    p = p[p.imag >= 0]
    ax.plot(p.real / (2 * np.pi), p.imag / (2 * np.pi), ".", color="0.55", ms=2,
            label="poles over the box (sampled)")
    return _s_plane(ax, cloud.nominal, max_hz, title, color="C0", ms=6)


def plot_loop_band(band, ax=None, title: str | None = None):
    """|L(jw)| over the box: the enclosure (light, every point of the box inside), the
    samples' range (darker) and the nominal loop (line); MIMO: sigma_max(L).

    Parameters
    ----------
    band : LoopBand
        From :func:`beamavc.control.analysis.uncertainty_bands.loop_band`.
    ax : matplotlib Axes, optional
    title : str, optional

    Returns
    -------
    matplotlib Axes
    """
    ax = new_axes(ax)
    f = np.asarray(band.frequency_hz)
    nom = np.abs(band.nominal) if not band.is_mimo else \
        np.linalg.norm(band.nominal, 2, axis=(-2, -1))
    top = 10 * max(float(np.max(band.sampled_high)), float(np.max(nom)))
    high = np.minimum(np.where(np.isfinite(band.enclosed_high), band.enclosed_high, top), top)
    low = np.maximum(band.enclosed_low, 1e-3 * float(np.min(band.sampled_low[
        band.sampled_low > 0], initial=1.0)))
    ax.fill_between(f, low, high, color="C1", alpha=0.25, lw=0,
                    label="enclosure (every point of the box)")
    ax.fill_between(f, band.sampled_low, band.sampled_high, color="C0", alpha=0.45, lw=0,
                    label=f"samples ({band.samples.shape[0]} points)")
    ax.plot(f, nom, color="C0", lw=1.0, label="nominal")
    ax.set_xscale("log")
    ax.set_yscale("log")
    return finish_axes(ax, "frequency [Hz]", "σ_max(L)" if band.is_mimo else "|L(jω)|",
                       title)


def plot_nyquist_band(band, ax=None, title: str | None = None, limit: float = 3.0):
    """The Nyquist plot of L over the box (SISO): the samples' curves (grey), the
    enclosing disks (light), the nominal curve and the critical point -1.

    ``limit``: the axes show [-limit, limit] around the origin.
    """
    from matplotlib.patches import Circle

    ax = new_axes(ax)
    if band.is_mimo:
        raise ValueError("a Nyquist band is drawn for SISO loops (one loop transfer)")
    for disks in band.disks:
        for c, r in disks:
            if np.isfinite(r.real):
                ax.add_patch(Circle((c.real, c.imag), r.real, color="C1", alpha=0.08, lw=0))
    for s in band.samples:
        ax.plot(s.real, s.imag, color="0.6", lw=0.4)
    ax.plot(band.nominal.real, band.nominal.imag, color="C0", lw=1.0, label="nominal")
    ax.plot([-1], [0], "r+", ms=10, label="-1")
    ax.set_xlim(-limit, limit)
    ax.set_ylim(-limit, limit)
    ax.set_aspect("equal")
    return finish_axes(ax, "Re L", "Im L", title)


def plot_root_locus_cloud(cloud, ax=None, title: str | None = None,
                          max_hz: float | None = None):
    """Root loci over the box (sampled points: grey dots, coloured by gain) and the
    nominal root locus (line), upper half-plane, axes in Hz."""
    ax = new_axes(ax)
    g = np.broadcast_to(np.asarray(cloud.gains)[None, :, None], cloud.poles.shape)
    p = np.asarray(cloud.poles)
    keep = p.imag >= 0
    ax.scatter(p.real[keep] / (2 * np.pi), p.imag[keep] / (2 * np.pi), c=g[keep], s=2,
               cmap="viridis", label="over the box (sampled)")
    return _s_plane(ax, cloud.nominal, max_hz, title, color="C3", ms=3)


def _s_plane(ax, nominal, max_hz, title, color: str, ms: float):
    """The nominal poles (upper half-plane, in Hz), the imaginary axis, labels."""
    q = np.asarray(nominal)
    q = q[q.imag >= 0]
    ax.plot(q.real / (2 * np.pi), q.imag / (2 * np.pi), "o", mfc="none", ms=ms,
            color=color, label="nominal")
    ax.axvline(0.0, color="k", lw=0.8)
    if max_hz is not None:
        ax.set_ylim(0, max_hz)
    return finish_axes(ax, "Re(s) / 2π [Hz]", "Im(s) / 2π [Hz]", title)


def plot_band_figure(band, cloud=None):
    """One figure: the magnitude band, the Nyquist band (SISO) and the root-locus cloud
    (when given); returns the figure."""
    n = 1 + (not band.is_mimo) + (cloud is not None)
    axes = np.atleast_1d(new_axes(None, nrows=n, figsize=(6.0, 3.2 * n)))
    plot_loop_band(band, axes[0], title="loop transfer over the parameter box")
    i = 1
    if not band.is_mimo:
        plot_nyquist_band(band, axes[i])
        i += 1
    if cloud is not None:
        f_top = float(np.max(band.frequency_hz))
        plot_root_locus_cloud(cloud, axes[i], max_hz=f_top)
    return axes[0].figure
