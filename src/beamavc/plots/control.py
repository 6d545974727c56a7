"""Root locus and pole maps of the AVC loop (section 3)."""

from __future__ import annotations

import numpy as np

from ._style import new_axes

__all__ = ["plot_critical_gain_vs_sample_time", "plot_root_locus"]


def plot_root_locus(locus, ax=None, current_gain: float | None = None,
                    max_hz: float | None = None,
                    damping_lines=(0.005, 0.01, 0.02, 0.05, 0.1), title: str | None = None):
    """Root locus in the s-plane: Re(s) [1/s] vs Im(s) / 2 pi [Hz], upper half.

    Parameters
    ----------
    locus : RootLocus
        From :func:`beamavc.control.root_locus`.
    ax : matplotlib Axes, optional
    current_gain : float, optional
        Mark the poles at this gain (circles).
    max_hz : float, optional
        Upper limit of the frequency axis [Hz] (default: just above the
        mode that goes unstable, or the fifth branch).
    damping_lines : sequence of float
        Constant damping-ratio rays zeta drawn as dotted lines.

    Returns
    -------
    Axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    ax = new_axes(ax)
    s = locus.s_poles
    g = locus.gains
    # a delay pole z = 0 of a sampled loop maps to Re(s) = -inf: plot finite points only
    fin = np.isfinite(s)
    s = np.where(fin, s, np.nan)
    hz = s.imag / (2 * np.pi)
    with np.errstate(invalid="ignore"):
        hmax = np.max(np.where(fin, hz, -np.inf), axis=0)
        hmin_abs = np.min(np.where(fin, np.abs(hz), np.inf), axis=0)
    keep = hmax > -1e-9                          # branches in the upper half-plane
    if max_hz is None:
        top = np.sort(np.abs(hz[0][fin[0] & (np.nan_to_num(hz[0]) > 0)]))
        ref = locus.critical.crossover_hz or 0.0
        base = top[min(1, top.size - 1)] if top.size else 1.0
        max_hz = 1.3 * max(base, ref)
    sel = keep & (hmin_abs <= max_hz) & (hmax > 0)
    pos = g > 0
    norm = LogNorm(vmin=g[pos].min(), vmax=g[pos].max()) if pos.sum() > 1 else None
    for j in np.flatnonzero(sel):
        ax.plot(s[:, j].real, hz[:, j], color="0.6", lw=0.8, zorder=1)
        pj = pos & fin[:, j]
        sc = ax.scatter(s[pj, j].real, hz[pj, j], c=g[pj], s=6, cmap="viridis", norm=norm,
                        zorder=2)
    ax.plot(s[0, sel].real, hz[0, sel], "kx", ms=7, label="open loop (gain 0)", zorder=3)
    crit = locus.critical
    unit = f" {locus.gain_unit}" if locus.gain_unit != "-" else ""
    if crit.gain:
        i = int(np.argmin(np.abs(g - crit.gain)))
        ax.plot(s[i, sel].real, hz[i, sel], "r+", ms=10, mew=1.5,
                label=f"critical {locus.gain_name} = {crit.gain:.4g}{unit}", zorder=4)
    if current_gain is not None:
        from .._validation import check_nonnegative

        cg = check_nonnegative("current_gain", current_gain)
        i = int(np.argmin(np.abs(g - cg)))
        ax.plot(s[i, sel].real, hz[i, sel], "o", mfc="none", mec="C1", ms=8,
                label=f"{locus.gain_name} = {g[i]:.4g}{unit}", zorder=4)
    xr = s[:, sel].real
    xr = xr[np.isfinite(xr)]
    lo = float(np.min(xr)) if xr.size else -1.0
    hi = float(np.max(xr)) if xr.size else 1.0
    span = max(hi - lo, 1e-9)
    ax.set_xlim(lo - 0.05 * span, max(hi, 0.0) + 0.05 * span)
    ax.set_ylim(0, max_hz)
    yy = np.array([0.0, max_hz])
    for z in damping_lines:
        ax.plot(-z / np.sqrt(1 - z * z) * 2 * np.pi * yy, yy, ":", color="0.5", lw=0.7)
        xz = -z / np.sqrt(1 - z * z) * 2 * np.pi * max_hz
        if lo - 0.05 * span < xz < 0:
            ax.annotate(f"ζ={z:g}", (xz, max_hz), fontsize=7, color="0.4", ha="center",
                        va="bottom", annotation_clip=False)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("Re(s) [1/s]")
    ax.set_ylabel("Im(s) / 2π [Hz]")
    if sel.any() and norm is not None:
        cb = plt.colorbar(sc, ax=ax)
        cb.set_label(f"{locus.gain_name}{' [' + locus.gain_unit + ']' if unit else ''}")
    if title is None:
        title = "Root locus" + (f" (sampled, Ts = {locus.sample_time:g} s)"
                                if locus.sample_time else "")
    ax.set_title(title)
    ax.legend(loc="best")
    return ax


def plot_critical_gain_vs_sample_time(continuous, sampled, ax=None, title: str | None = None):
    """Critical gain of a sampled loop vs the sampling period, with the analogue limit.

    Parameters
    ----------
    continuous : CriticalGain
        The continuous loop (dashed line).
    sampled : sequence of CriticalGain
        One per sampling period (``sample_time`` set), e.g. from
        :func:`beamavc.control.critical_gain_vs_sample_time`.

    Returns
    -------
    Axes
    """
    ax = new_axes(ax)
    pts = sorted((r.sample_time, r.gain) for r in sampled if r.gain)
    ts = np.array([p[0] for p in pts])
    g = np.array([p[1] for p in pts])
    d = sampled[0].delay_samples if len(sampled) else 0
    unit = f" [{continuous.gain_unit}]" if continuous.gain_unit != "-" else ""
    ax.semilogx(ts, g, "o-", label=f"sampled (ZOH{f', delay {d}' if d else ''})")
    if continuous.gain:
        ax.axhline(continuous.gain, color="k", ls="--", lw=1,
                   label=f"continuous: {continuous.gain:.4g}")
    ax.set_xlabel("sampling period Ts [s]")
    ax.set_ylabel(f"critical {continuous.gain_name}{unit}")
    ax.set_title(title or "Critical gain vs sampling period")
    ax.legend(loc="best")
    return ax
