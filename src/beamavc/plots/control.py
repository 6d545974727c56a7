"""Root locus and pole maps of the AVC loop (section 3)."""

from __future__ import annotations

import numpy as np

from ._style import finish_axes, new_axes

__all__ = ["plot_critical_gain_vs_sample_time", "plot_margins", "plot_mimo_margins",
           "plot_root_locus"]


def plot_root_locus(locus, ax=None, current_gain: float | None = None,
                    max_hz: float | None = None,
                    damping_lines=(0.001, 0.01, 0.05, 0.2), title: str | None = None,
                    min_hz: float | None = None, scale: str = "log"):
    """Root locus in the s-plane, upper half, both axes in Hz: Re(s)/2π vs Im(s)/2π.

    Both axes use the same unit, so the constant damping-ratio lines
    Re(s) = -ζ/sqrt(1-ζ²) Im(s) are drawn where they belong. With
    ``scale='log'`` (default) the frequency axis is logarithmic and the real
    axis symmetric-logarithmic, so lightly damped low modes and the high modes
    are all visible; the ζ lines are then curves (still exact).

    Parameters
    ----------
    locus : RootLocus
        From :func:`beamavc.control.root_locus`.
    ax : matplotlib Axes, optional
    current_gain : float, optional
        Mark the poles at this gain (circles).
    max_hz, min_hz : float, optional
        Limits of the frequency axis [Hz] (default: every branch of the
        locus in the upper half-plane).
    damping_lines : sequence of float
        Damping ratios ζ of the dotted constant-damping lines.
    title : str, optional
    scale : {'log', 'linear'}
        Axis scales (see above).

    Returns
    -------
    Axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    from ._style import GREY_LINE, gain_label

    if scale not in ("log", "linear"):
        raise ValueError(f"scale must be 'log' or 'linear', got {scale!r}")
    ax = new_axes(ax)
    s = locus.s_poles
    g = locus.gains
    # a delay pole z = 0 of a sampled loop maps to Re(s) = -inf: plot finite points only
    fin = np.isfinite(s)
    s = np.where(fin, s, np.nan)
    # Im s at rounding level (a real pole pair computed as complex) is on the real axis
    with np.errstate(invalid="ignore"):
        hz = np.where(np.abs(s.imag) <= 1e-9 * np.abs(s), 0.0, s.imag) / (2 * np.pi)
    re_hz = s.real / (2 * np.pi)
    with np.errstate(invalid="ignore"):
        hmax = np.max(np.where(fin, hz, -np.inf), axis=0)
    sel = hmax > 0                                # branches in the upper half-plane
    pos_hz = hz[:, sel][np.isfinite(hz[:, sel]) & (hz[:, sel] > 0)]
    if max_hz is None:
        max_hz = (1.5 if scale == "log" else 1.15) * float(pos_hz.max()) \
            if pos_hz.size else 1.0
    with np.errstate(invalid="ignore"):
        lowest = np.min(np.where(hz > 0, hz, np.inf), axis=0)
    # a branch belongs to the view by where it starts (its open-loop pole), so the
    # high modes of a fine mesh, overdamped onto the real axis, stay out of it
    start = np.where(np.isfinite(hz[0]) & (hz[0] > 0), hz[0], lowest)
    sel = sel & (start <= max_hz)
    if min_hz is None:
        # the lowest open-loop mode (not a branch's approach to the real axis, where
        # Im s falls to rounding level and a log axis would span 30 decades)
        ref = start[sel][np.isfinite(start[sel])]
        min_hz = (0.7 * float(ref.min()) if ref.size else 1e-3 * max_hz) \
            if scale == "log" else 0.0
    norm = Normalize(vmin=0.0, vmax=float(g.max()) if g.max() > 0 else 1.0)
    sc = None
    for j in np.flatnonzero(sel):
        ax.plot(re_hz[:, j], hz[:, j], color=GREY_LINE, lw=0.8, zorder=1)
        pj = fin[:, j]
        sc = ax.scatter(re_hz[pj, j], hz[pj, j], c=g[pj], s=6, cmap="viridis", norm=norm,
                        zorder=2)
    ax.plot(re_hz[0, sel], hz[0, sel], "kx", ms=7, label="open loop (gain 0)", zorder=3)
    crit = locus.critical
    unit = f" {locus.gain_unit}" if locus.gain_unit != "-" else ""
    if crit.gain:
        i = int(np.argmin(np.abs(g - crit.gain)))
        ax.plot(re_hz[i, sel], hz[i, sel], "r+", ms=10, mew=1.5,
                label=f"critical {locus.gain_name} = {crit.gain:.4g}{unit}", zorder=4)
    if current_gain is not None:
        from .._validation import check_nonnegative

        cg = check_nonnegative("current_gain", current_gain)
        i = int(np.argmin(np.abs(g - cg)))
        ax.plot(re_hz[i, sel], hz[i, sel], "o", mfc="none", mec="C1", ms=8,
                label=f"{locus.gain_name} = {g[i]:.4g}{unit}", zorder=4)
    xr = re_hz[:, sel]
    xr = xr[np.isfinite(xr) & (hz[:, sel] >= min_hz) & (hz[:, sel] <= max_hz)]
    lo = float(np.min(xr)) if xr.size else -1.0
    hi = float(np.max(xr)) if xr.size else 1.0
    if scale == "log":
        # linear part of the real axis: half the slowest open-loop decay in the view
        open_re = np.abs(re_hz[0, sel])
        open_re = open_re[np.isfinite(open_re) & (open_re > 0)]
        lin = 0.5 * float(open_re.min()) if open_re.size else max(abs(lo), 1.0) * 1e-3
        ax.set_xscale("symlog", linthresh=lin, linscale=0.5)
        ax.set_yscale("log")
        x0 = -10 ** (np.log10(max(-lo, lin)) + 0.15)
        x1 = 10 ** (np.log10(max(hi, lin)) + 0.15) if hi > lin else 2 * lin
        decades = [10.0 ** k for k in range(int(np.floor(np.log10(3 * lin))) + 1,
                                            int(np.ceil(np.log10(max(-x0, x1)))) + 1)]
        ticks = [-d for d in decades[::-1] if -d >= x0] + [0.0] + [d for d in decades
                                                                 if d <= x1]
        ax.set_xticks(ticks)
        ax.xaxis.set_minor_locator(plt.NullLocator())
    else:
        span = max(hi - lo, 1e-9)
        x0, x1 = lo - 0.05 * span, max(hi, 0.0) + 0.05 * span
    ax.set_xlim(x0, x1)
    ax.set_ylim(min_hz, max_hz)
    yy = np.geomspace(max(min_hz, 1e-12), max_hz, 200) if scale == "log" else \
        np.linspace(min_hz, max_hz, 2)
    placed = []                                   # label anchors [px]: no two overlap
    for z in damping_lines:
        xz = -z / np.sqrt(1 - z * z) * yy
        ax.plot(xz, yy, ":", color="0.5", lw=0.7, zorder=0)
        inside = (xz > x0 * 0.8 if scale == "log" else xz > x0 + 0.08 * (x1 - x0)) & (xz < 0)
        if inside.any():                          # label inside the axes, at the line's top
            idx = np.flatnonzero(inside)[::-1]
            pts = ax.transData.transform(np.column_stack([xz[idx], yy[idx]]))
            k = idx[0]
            for j, (px, py) in zip(idx, pts):      # down the line until it is clear
                if all(abs(px - qx) > 45 or abs(py - qy) > 14 for qx, qy in placed):
                    k = j
                    placed.append((px, py))
                    break
            ax.annotate(f"ζ = {z:g}", (xz[k], yy[k]), fontsize=7, color="0.35",
                        ha="center", va="top", xytext=(0, -2), textcoords="offset points",
                        rotation=0, bbox={"facecolor": "white", "edgecolor": "none",
                                          "alpha": 0.8, "pad": 0.5}, zorder=5)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("Re(s) / 2π [Hz]")
    ax.set_ylabel("Im(s) / 2π [Hz]")
    if sc is not None:
        cb = plt.colorbar(sc, ax=ax)
        cb.set_label(gain_label(locus.gain_name, locus.gain_unit))
    if title is None:
        title = "Root locus" + (f" (sampled, Ts = {locus.sample_time:g} s)"
                                if locus.sample_time else "")
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=7,
              frameon=False)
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
    return finish_axes(ax, "sampling period Ts [s]", f"critical {continuous.gain_name}{unit}",
                       title or "Critical gain vs sampling period")


def plot_margins(frequency_hz, response, *, gain_margin=None, gain_margin_hz=None,
                 phase_margin_deg=None, phase_margin_hz=None, title: str | None = None,
                 axes=None):
    """Bode plot of the loop transfer L(jω) with the gain and phase margins marked.

    As MATLAB's ``margin``: |L| in dB over the phase in degrees; the gain
    margin a vertical bar from |L| up to 0 dB at the phase crossover, the
    phase margin one from the phase to the nearest -180 deg (+ k 360 deg)
    line at the gain crossover; the title gives both (or 'none' for a margin
    without a crossing).

    Parameters
    ----------
    frequency_hz : array_like
        Frequencies [Hz], ascending, > 0.
    response : array_like
        L(j 2π f) at them (complex), at the operating gain.
    gain_margin : float, optional
        Factor by which the gain may grow [-] (None or inf: no crossing).
    gain_margin_hz, phase_margin_hz : float, optional
        Frequencies of the phase and gain crossovers [Hz].
    phase_margin_deg : float, optional
        Phase margin [deg] (None: no gain crossover).
    title : str, optional
    axes : (Axes, Axes), optional
        Magnitude and phase axes.

    Returns
    -------
    (Axes, Axes)
        The magnitude and phase axes.
    """
    import math

    import matplotlib.ticker as mticker

    f = np.asarray(frequency_hz, dtype=float)
    L = np.asarray(response, dtype=complex)
    if f.ndim != 1 or f.shape != L.shape or f.size < 2:
        raise ValueError(f"frequency_hz and response must be 1-D of one length >= 2, got "
                         f"shapes {f.shape} and {L.shape}")
    ax_mag, ax_ph = new_axes(nrows=2, sharex=True) if axes is None else axes
    with np.errstate(divide="ignore"):
        db = 20 * np.log10(np.abs(L))
    ph = np.degrees(np.unwrap(np.angle(L)))
    if ph.size and ph[0] > 180.0:            # start in (-180, 180]
        ph -= 360.0 * math.ceil((ph[0] - 180.0) / 360.0)
    elif ph.size and ph[0] <= -180.0:
        ph += 360.0 * math.ceil((-180.0 - ph[0]) / 360.0)
    ax_mag.semilogx(f, db, color="C0", lw=1.2)
    ax_ph.semilogx(f, ph, color="C0", lw=1.2)
    ax_mag.axhline(0.0, color="0.4", lw=0.8, ls="--")
    lo, hi = float(np.nanmin(ph)), float(np.nanmax(ph))
    for k in range(math.floor((lo + 180) / 360), math.ceil((hi + 180) / 360) + 1):
        ax_ph.axhline(-180.0 + 360.0 * k, color="0.4", lw=0.8, ls="--")
    gm_txt = pm_txt = "none (no crossing)"
    if gain_margin is not None and gain_margin_hz is not None and math.isfinite(gain_margin) \
            and gain_margin > 0:
        gdb = 20 * math.log10(gain_margin)
        at = float(np.interp(math.log(gain_margin_hz), np.log(f), db))
        ax_mag.plot([gain_margin_hz, gain_margin_hz], [at, at + gdb], color="C3", lw=2)
        ax_mag.plot([gain_margin_hz], [at], "o", color="C3", ms=4)
        ax_mag.annotate(f"GM {gdb:+.3g} dB", (gain_margin_hz, at + gdb / 2),
                        xytext=(5, 0), textcoords="offset points", color="C3", fontsize=8,
                        va="center")
        gm_txt = f"{gdb:+.3g} dB (at {gain_margin_hz:.4g} Hz)"
    elif gain_margin is not None and math.isinf(gain_margin):
        gm_txt = "inf (no destabilising crossing)"
    if phase_margin_deg is not None and phase_margin_hz is not None and \
            math.isfinite(phase_margin_deg):
        at = float(np.interp(math.log(phase_margin_hz), np.log(f), ph))
        line = -180.0 + 360.0 * round((at + 180.0) / 360.0)
        ax_ph.plot([phase_margin_hz, phase_margin_hz], [line, at], color="C2", lw=2)
        ax_ph.plot([phase_margin_hz], [at], "o", color="C2", ms=4)
        ax_ph.annotate(f"PM {phase_margin_deg:+.4g} deg", (phase_margin_hz, (at + line) / 2),
                       xytext=(5, 0), textcoords="offset points", color="C2", fontsize=8,
                       va="center")
        ax_mag.axvline(phase_margin_hz, color="C2", lw=0.6, ls=":")
        pm_txt = f"{phase_margin_deg:+.4g} deg (at {phase_margin_hz:.4g} Hz)"
    ax_mag.set_ylabel("|L| [dB]")
    ax_ph.set_ylabel("phase of L [deg]")
    ax_ph.set_xlabel("frequency [Hz]")
    span = hi - lo
    step = 90.0 if span <= 720 else 180.0 * math.ceil(span / 1440)
    ax_ph.yaxis.set_major_locator(mticker.MultipleLocator(step))
    for a in (ax_mag, ax_ph):
        a.grid(True, which="both", alpha=0.3)
    ax_mag.set_xlim(float(f[0]), float(f[-1]))
    ax_mag.set_title(title or f"Gain margin {gm_txt}, phase margin {pm_txt}", fontsize=9)
    return ax_mag, ax_ph


def plot_mimo_margins(margins, ax=None, title: str | None = None):
    """Singular values of S and T of a MIMO loop, with its disk margin (MIMO ``margin``).

    A MIMO loop has no single Bode plot: what its margins stand on is
    sigma_max(S) and sigma_max(T) at the plant input (S = (I + L)^-1, T = L S,
    L = g0 K P), as :func:`~beamavc.control.all_margins` holds them. Drawn in
    dB over frequency, their peaks M_S and M_T marked; the title gives the
    multivariable (balanced) disk margin alpha with the gain and phase
    variations it allows on every channel at once, and the smallest
    loop-at-a-time gain and phase margins.

    Parameters
    ----------
    margins : Margins
        The result of ``all_margins(mimo_loop)`` (``multivariable`` True).
    ax : Axes, optional
    title : str, optional

    Returns
    -------
    Axes
    """
    import math

    if not getattr(margins, "multivariable", False):
        raise ValueError("margins must be the Margins of a MIMO loop (all_margins of a MIMO "
                         "FeedbackLoop); a SISO loop's are drawn by plot_margins")
    f = np.asarray(margins.frequency_hz, dtype=float)
    keep = f > 0
    f = f[keep]
    ax = new_axes(ax)
    with np.errstate(divide="ignore"):
        s_db = 20 * np.log10(np.asarray(margins.sensitivity, dtype=float)[keep])
        t_db = 20 * np.log10(np.asarray(margins.complementary, dtype=float)[keep])
    ax.semilogx(f, s_db, color="C0", lw=1.2, label="σmax(S), S = (I + L)⁻¹")
    ax.semilogx(f, t_db, color="C1", lw=1.2, label="σmax(T), T = L (I + L)⁻¹")
    ax.axhline(0.0, color="0.4", lw=0.8, ls="--")
    for peak, hz, color, name, dy in ((margins.sensitivity_peak, margins.sensitivity_peak_hz,
                                       "C0", "M_S", 4),
                                      (margins.complementary_peak,
                                       margins.complementary_peak_hz, "C1", "M_T", -12)):
        if hz and peak and math.isfinite(peak) and peak > 0:
            ax.plot([hz], [20 * math.log10(peak)], "o", color=color, ms=4)
            ax.annotate(f"{name} {20 * math.log10(peak):+.3g} dB", (hz, 20 * math.log10(peak)),
                        xytext=(6, dy), textcoords="offset points", color=color, fontsize=8)
    if margins.disk_margin_hz:
        ax.axvline(margins.disk_margin_hz, color="C3", lw=0.8, ls=":",
                   label=f"disk margin frequency {margins.disk_margin_hz:.4g} Hz")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("singular value [dB]")
    ax.grid(True, which="both", alpha=0.3)
    if f.size:
        ax.set_xlim(float(f[0]), float(f[-1]))
    ax.legend(loc="best", fontsize=7)
    if title is None:
        a = margins.disk_margin
        if margins.stable and a > 0:
            lo, hi = margins.disk_gain_margin
            gm = f"{20 * math.log10(lo):+.3g}/{20 * math.log10(hi):+.3g} dB" \
                if math.isfinite(hi) else f"{20 * math.log10(lo):+.3g} dB/inf"
            title = (f"disk margin {a:.3g}: gains {gm}, phase ±{margins.disk_phase_margin_deg:.3g}"
                     " deg on all channels at once")
        else:
            title = "unstable at this gain: no disk margin"
        gms = [c["gain_margin"] for c in margins.channels if c.get("gain_margin")]
        pms = [c["phase_margin_deg"] for c in margins.channels
               if c.get("phase_margin_deg") is not None and math.isfinite(c["phase_margin_deg"])]
        if gms or pms:
            parts = []
            if gms:
                g = min(gms)
                parts.append("GM " + (f"{20 * math.log10(g):+.3g} dB" if math.isfinite(g)
                                      else "inf"))
            if pms:
                parts.append(f"PM {min(pms, key=abs):+.4g} deg")
            title += "\nloop-at-a-time (smallest): " + ", ".join(parts)
    ax.set_title(title, fontsize=9)
    return ax
