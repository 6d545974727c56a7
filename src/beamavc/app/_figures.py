"""The explorer's figures: their sources and glyphs, and how a result is drawn on them.

A mixin of the page object (:class:`beamavc.app._page._App`): the figures are built once
per browser session (:meth:`_Figures.build_figures`) and every ``_show_*`` method pushes one
part of a computed result (Bode, poles and root locus, the release test, mode shapes,
the table) into their column data sources.
"""

from __future__ import annotations

import math

import numpy as np
from bokeh.core.properties import value
from bokeh.models import (
    BasicTickFormatter,
    ColumnDataSource,
    DataTable,
    FixedTicker,
    HoverTool,
    Legend,
    LegendItem,
    NumberFormatter,
    Span,
    TableColumn,
    TabPanel,
    Tabs,
)
from bokeh.plotting import figure

from ._study import (
    N_SHAPES,
)

#: colours (Okabe-Ito, colour-blind safe)
_C = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9"]
_GREY = "#8a8a8a"


def _fig(title, **kw):
    kw.setdefault("width", 520)
    kw.setdefault("height", 290)
    p = figure(title=title, tools="pan,wheel_zoom,box_zoom,reset,save",
               active_scroll=None, toolbar_location="right", **kw)
    p.title.text_font_size = "13px"
    p.toolbar.logo = None
    p.min_border_left = 60
    return p


def _phase_ticks(lo: float, hi: float) -> list[float]:
    """Multiples of 180 deg (or of a multiple of it), at most about 6 over [lo, hi]."""
    step = 180.0
    while (hi - lo) / step > 6:
        step *= 2
    return [k * step for k in range(math.floor(lo / step), math.ceil(hi / step) + 1)]


def _locus_columns(poles, gain) -> dict:
    """Columns of the root locus as one line per tracked branch (a column of ``poles``),
    branches separated by a gap (NaN); the lower half-plane (the mirror image) is a gap.

    One line glyph draws the whole locus: far cheaper to repaint than a marker per pole.
    """
    p = np.asarray(poles, dtype=complex).T                  # (branch, gain)
    g = np.broadcast_to(np.asarray(gain, dtype=float), np.shape(poles)).T
    nan = complex(math.nan, math.nan)
    upper = p.imag >= 0
    p = np.hstack([np.where(upper, p, nan), np.full((p.shape[0], 1), nan)]).ravel()
    g = np.hstack([np.where(upper, g, math.nan), np.full((g.shape[0], 1), math.nan)]).ravel()
    wn = np.abs(p)
    ok = wn > 0                                            # False for the gaps (NaN)
    zeta = np.where(ok, -p.real / np.where(ok, wn, 1.0), np.where(np.isnan(wn), np.nan, 1.0))
    f = np.where(np.isnan(wn), np.nan, np.maximum(np.nan_to_num(wn) / (2 * math.pi), 1e-3))
    return {"zeta": zeta, "f": f, "re": p.real, "im": p.imag / (2 * math.pi), "gain": g}


def _pole_columns(p, gain=None) -> dict:
    """Columns for the pole plots: upper half-plane only (the lower one mirrors it)."""
    p = np.asarray(p).ravel()
    keep = p.imag >= 0
    p = p[keep]
    wn = np.abs(p)
    zeta = np.where(wn > 0, -p.real / np.where(wn > 0, wn, 1), 1.0)
    d = {"zeta": zeta, "f": np.maximum(wn / (2 * math.pi), 1e-3), "re": p.real,
         "im": p.imag / (2 * math.pi)}
    if gain is not None:
        d["gain"] = np.asarray(gain).ravel()[keep]
    return d


def _legend_above(p, entries) -> None:
    items = [LegendItem(label=value(label), renderers=rs) for label, rs in entries]
    p.add_layout(Legend(items=items, orientation="horizontal", label_text_font_size="11px",
                        margin=2, padding=4, spacing=8), "above")



class _Figures:
    """The figures of the page (mixin of :class:`beamavc.app._page._App`)."""

    # ------------------------------------------------------------------ figures
    def build_figures(self) -> None:
        self.src_mag = ColumnDataSource({"f": [], "mag": []})
        self.src_band = ColumnDataSource({"f": [], "low": [], "high": []})
        self.src_phase = ColumnDataSource({"f": [], "phase": []})
        self.src_locus = ColumnDataSource({"zeta": [], "f": [], "re": [], "im": [], "gain": []})
        self.src_poles = ColumnDataSource({"zeta": [], "f": [], "re": [], "im": []})
        self.src_poles_s = ColumnDataSource({"zeta": [], "f": [], "re": [], "im": []})
        self.src_open = ColumnDataSource({"zeta": [], "f": [], "re": [], "im": []})
        self.src_decay = ColumnDataSource({"t": [], "closed": [], "open": []})
        self.src_nodes = ColumnDataSource({"x": []})
        self.src_fine = ColumnDataSource({"x": []})
        self.src_marks = ColumnDataSource({"x": [], "y": [], "kind": [], "colour": [], "label": []})
        self.src_table = ColumnDataSource({"mode": []})

        # Bode plot of the loop L(jw) = s^k R(s) G(jw)
        self.f_mag = _fig("", x_axis_type="log",
                          height=200, name="bode_mag")
        mag_line = self.f_mag.line("f", "mag", source=self.src_mag, color=_C[0],
                                   line_width=1.6)
        # the band over the study's [uncertain] box (extra tables), shaded under the line
        self.f_mag.varea("f", "low", "high", source=self.src_band, color=_C[0], alpha=0.2,
                         level="underlay")
        self.f_mag.add_layout(Span(location=0, dimension="width", line_color=_GREY,
                                   line_dash="dashed"))
        self.f_mag.yaxis.axis_label = "magnitude [dB]"
        self.f_mag.xaxis.major_label_text_color = None
        self.f_phase = _fig("", x_axis_type="log", x_range=self.f_mag.x_range, height=170,
                            name="bode_phase")
        self.f_phase.line("f", "phase", source=self.src_phase, color=_C[1], line_width=1.6)
        self.f_phase.yaxis.axis_label = "phase [deg]"
        self.f_phase.xaxis.axis_label = "frequency [Hz]"
        self.f_phase.yaxis.ticker = FixedTicker(ticks=_phase_ticks(-720.0, 0.0))
        self.f_phase.add_layout(Span(location=-180, dimension="width", line_color=_GREY,
                                     line_dash="dashed"))
        self.f_mag.add_tools(HoverTool(tooltips=[("f [Hz]", "@f{0.000}"),
                                                 ("|L| [dB]", "@mag{0.0}")], mode="vline",
                                       renderers=[mag_line]))
        self.f_phase.add_tools(HoverTool(tooltips=[("f [Hz]", "@f{0.000}"),
                                                   ("phase [deg]", "@phase{0.0}")], mode="vline"))

        # root locus as damping ratio vs frequency (readable across decades) and s-plane
        self.f_zeta = _fig("Closed-loop poles: damping ratio vs frequency (locus over T_D)",
                           y_axis_type="log", width=520, height=330, name="locus_zeta")
        self.f_splane = _fig("Root locus in the s-plane", width=520, height=330,
                             name="locus_s")
        tips = [("f [Hz]", "@f{0.00}"), ("ζ", "@zeta{0.0000}"), ("T_D", "@gain{0.00}")]
        for p, x, y, now in ((self.f_zeta, "zeta", "f", self.src_poles),
                             (self.f_splane, "re", "im", self.src_poles_s)):
            r = p.line(x, y, source=self.src_locus, line_width=2, color=_C[5], alpha=0.7)
            p.add_tools(HoverTool(renderers=[r], tooltips=tips))
            o = p.scatter(x, y, source=self.src_open, marker="x", size=9, color="black")
            # on the overlay layer: a gain step repaints that layer alone, not the locus,
            # axes and labels under it (its extent lies on the locus: the ranges stay)
            c = p.scatter(x, y, source=now, size=9, color=_C[1], line_color="white",
                          level="overlay")
            p.add_layout(Span(location=0, dimension="height", line_color="#c00000",
                              line_dash="dashed", line_width=1.2))
            _legend_above(p, [("locus, T_D from 0 up", [r]), ("open loop (T_D = 0)", [o]),
                              ("current T_D", [c])])
        self.f_zeta.yaxis.formatter = BasicTickFormatter(use_scientific=False)
        self.f_zeta.yaxis.ticker = FixedTicker(
            ticks=[m * 10.0 ** e for e in range(-1, 7) for m in (1, 2, 5)])
        self.f_zeta.xaxis.axis_label = "damping ratio ζ [-] (left of the red line: unstable)"
        self.f_zeta.yaxis.axis_label = "frequency |s|/2π [Hz]"
        self.f_splane.xaxis.axis_label = "Re s [1/s]"
        self.f_splane.yaxis.axis_label = "Im s / 2π [Hz]"
        self.tabs = Tabs(tabs=[TabPanel(child=self.f_zeta, title="ζ vs f"),
                               TabPanel(child=self.f_splane, title="s-plane")], width=530)
        self.tabs.on_change("active", self.on_tab_changed)

        # release test (eq. 26)
        self.f_decay = _fig("", width=520,
                            height=330, name="release")
        lo = self.f_decay.line("t", "open", source=self.src_decay, color=_GREY, line_width=1)
        lc = self.f_decay.line("t", "closed", source=self.src_decay, color=_C[0],
                               line_width=1.5)
        self.f_decay.add_layout(Legend(
            items=[LegendItem(label=value("AVC off (T_D = 0)"), renderers=[lo]),
                   LegendItem(label=value("AVC on (current T_D)"), renderers=[lc])],
            orientation="horizontal", location="top_right", label_text_font_size="11px",
            margin=4, padding=3, spacing=8, background_fill_alpha=0.85))
        self.f_decay.xaxis.axis_label = "time [s]"
        self.f_decay.yaxis.axis_label = "tip displacement y_N [mm]"

        # mode shapes (animated in the browser)
        self.f_shapes = _fig("Mode shapes (model nodes, exact continuum dashed)", width=520,
                             height=330, name="shapes", y_range=(-1.35, 1.35))
        self._shape_items = []
        for k in range(1, N_SHAPES + 1):
            c = _C[(k - 1) % len(_C)]
            self.f_shapes.line("x", f"y{k}", source=self.src_fine, color=c, line_dash="dashed",
                               line_width=1, alpha=0.7)
            ln = self.f_shapes.line("x", f"y{k}", source=self.src_nodes, color=c, line_width=2,
                                    name=f"shape{k}")
            sc = self.f_shapes.scatter("x", f"y{k}", source=self.src_nodes, color=c, size=6)
            self._shape_items.append(LegendItem(label=value(f"mode {k}"), renderers=[ln, sc]))
        self._shape_legend = Legend(items=self._shape_items, orientation="horizontal", ncols=3,
                                    label_text_font_size="11px", margin=2, padding=4,
                                    spacing=8)
        self.f_shapes.add_layout(self._shape_legend, "above")
        marks = self.f_shapes.scatter("x", "y", source=self.src_marks, size=12, marker="kind",
                                      color="colour")
        self._mark_items = [LegendItem(label=value("actuator"), renderers=[marks], index=0),
                            LegendItem(label=value("sensor"), renderers=[marks], index=1)]
        self._shape_items_all = self._shape_items + self._mark_items
        self.f_shapes.xaxis.axis_label = "distance from the clamp [m]"
        self.f_shapes.yaxis.axis_label = "normalised shape [-]"
        self._shape_legend.items = self._shape_items_all

        cols = [TableColumn(field="mode", title="mode", width=45),
                TableColumn(field="f", title="f model [Hz]", formatter=NumberFormatter(
                    format="0.00")),
                TableColumn(field="fc", title="f continuum [Hz]", formatter=NumberFormatter(
                    format="0.00")),
                TableColumn(field="dev", title="deviation [%]", formatter=NumberFormatter(
                    format="+0.00")),
                TableColumn(field="part", title="participation [%]",
                            formatter=NumberFormatter(format="0.000")),
                TableColumn(field="z_open", title="ζ open loop",
                            formatter=NumberFormatter(format="0.00000")),
                TableColumn(field="f_closed", title="f closed [Hz]",
                            formatter=NumberFormatter(format="0.00")),
                TableColumn(field="z_closed", title="ζ closed loop",
                            formatter=NumberFormatter(format="0.00000")),
                TableColumn(field="flag", title="note", width=150)]
        for c in cols[1:]:
            c.width = 140
        self.table = DataTable(source=self.src_table, columns=cols, width=1060, height=180,
                               autosize_mode="none",
                               index_position=None, name="modal_table",
                               css_classes=["bx-modal_table"])

    def show_titles(self, r) -> None:
        g = r.gain_label
        if r.is_mimo:
            title = "Loop gain: a MIMO loop has none (see the root locus and the table)"
        elif r.gain > 0:
            title = f"Loop gain |{g} L0(jω)| (0 dB and -180°: Nyquist point -1)"
        else:
            title = f"Loop gain shown for {g} = 1 ({g} = 0: loop open)"
        if self.f_mag.title.text != title:
            self.f_mag.title.text = title
        where = (f"node {r.output_node}, x = {r.output_x:.4g} m")
        title = f"Release test (eq. 26): force and displacement at {where}"
        label = f"displacement y_{r.output_node} [mm]"
        if self.f_decay.yaxis.axis_label != label:
            self.f_decay.yaxis.axis_label = label
        if r.release.diverged:
            title += f" — unstable, stopped at {r.release.stop_time_s:.3g} s"
        if self.f_decay.title.text != title:
            self.f_decay.title.text = title

    def show_bode(self, r) -> None:
        self.src_mag.data = {"f": r.bode_frequency_hz, "mag": r.bode_magnitude_db}
        band = len(r.band_low_db) > 0
        self.src_band.data = {"f": r.bode_frequency_hz if band else [],
                              "low": r.band_low_db, "high": r.band_high_db}
        self.src_phase.data = {"f": r.bode_frequency_hz, "phase": r.bode_phase_deg}
        self.show_phase_ticks(r)
        self.show_titles(r)

    def show_phase_ticks(self, r) -> None:
        p = r.bode_phase_deg[np.isfinite(r.bode_phase_deg)]
        if p.size:
            ticks = _phase_ticks(float(p.min()), float(p.max()))
            if list(self.f_phase.yaxis.ticker.ticks) != ticks:
                self.f_phase.yaxis.ticker.ticks = ticks

    def show_poles(self, r) -> None:
        cols = _pole_columns(r.poles)
        self.src_poles.data = cols
        self.src_poles_s.data = dict(cols)
        self.src_locus.data = _locus_columns(r.locus_poles, r.locus_gains[:, None])
        self.src_open.data = _pole_columns(r.locus_poles[0])

    @staticmethod
    def closed_column(r):
        """The closed-loop tip displacement [mm] on the open loop's time axis, clipped to a
        view around the initial deflection; an unstable run ends where the simulator
        stopped it (|y| > L), padded with gaps. Also returns the clip limit and y(0) [m]."""
        t_open, y_open = r.release_open.time_s, r.tip_open
        y0 = abs(y_open[0]) if y_open.size and y_open[0] != 0 else 1e-3
        lim = 50 * y0
        closed = np.full(t_open.size, np.nan)
        n = min(t_open.size, r.tip_closed.size)
        closed[:n] = np.clip(r.tip_closed[:n], -lim, lim) * 1e3
        return closed, lim, y0

    def show_release(self, r) -> None:
        closed, lim, y0 = self.closed_column(r)
        self.src_decay.data = {"t": r.release_open.time_s, "closed": closed,
                               "open": np.clip(r.tip_open, -lim, lim) * 1e3}
        self.f_decay.y_range.start = -1.3 * y0 * 1e3
        self.f_decay.y_range.end = 1.3 * y0 * 1e3
        self.show_titles(r)

    def show_shapes(self, study, r) -> None:
        ns = r.shapes.shape[1]
        nodes = {"x": r.x_nodes}
        fine = {"x": r.x_fine}
        for k in range(1, N_SHAPES + 1):
            if k <= ns:
                nodes[f"v{k}"] = r.shapes[:, k - 1].copy()
                nodes[f"y{k}"] = r.shapes[:, k - 1].copy()
                fine[f"v{k}"] = r.shapes_continuum[:, k - 1].copy()
                fine[f"y{k}"] = r.shapes_continuum[:, k - 1].copy()
            else:
                nodes[f"v{k}"] = nodes[f"y{k}"] = np.full(r.x_nodes.size, np.nan)
                fine[f"v{k}"] = fine[f"y{k}"] = np.full(r.x_fine.size, np.nan)
        self.src_nodes.data = nodes
        self.src_fine.data = fine
        # actuators ▲ below, sensors ■ above (a patch: both of its ends)
        marks = r.marks
        act = [m for m in marks if m[1] == "actuator"]
        sen = [m for m in marks if m[1] == "sensor"]
        rows = act + sen
        self.src_marks.data = {
            "x": [m[0] for m in rows], "y": [-1.2] * len(act) + [1.2] * len(sen),
            "kind": ["triangle"] * len(act) + ["square"] * len(sen),
            "colour": [_C[1]] * len(act) + [_C[0]] * len(sen),
            "label": [m[2] for m in rows]}
        for item, index, group, role in ((self._mark_items[0], 0, act, "actuator"),
                                         (self._mark_items[1], len(act), sen, "sensor")):
            names = [m[2] for m in group if m[2]]
            text = names[0] if len(names) == 1 else f"{role}s: {len(names)}"
            item.label = value(text.replace("actuator node ", "actuator q = ")
                               .replace("sensor node ", "sensor r = "))
            item.index = index
            item.visible = bool(group)
        for k, item in enumerate(self._shape_items, start=1):
            item.label = value(f"{k}: {r.frequencies_hz[k - 1]:.4g} Hz" if k <= ns else f"{k}: –")
            item.visible = k <= ns

    def show_table(self, r) -> None:
        fc = np.asarray(r.continuum_hz, dtype=float)
        safe = np.where(fc > 0, fc, 1.0)
        self.src_table.data = {
            "mode": np.arange(1, r.frequencies_hz.size + 1), "f": r.frequencies_hz,
            "fc": r.continuum_hz,
            "dev": np.where(fc > 0, 100 * (r.frequencies_hz - fc) / safe, 0.0),
            "part": r.participation_percent, "z_open": r.open_damping,
            "f_closed": r.closed_frequencies_hz, "z_closed": r.closed_damping,
            "flag": ["overdamped (zeta > 1)" if z > 1 else "" for z in r.open_damping]}
