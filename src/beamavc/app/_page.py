"""The Bokeh document of the explorer: the page object and its callbacks.

A thin view on :mod:`beamavc.app._study`: every widget change builds a
:class:`beamavc.study.Study` (the study-file validation, as on the CLI; a bad value
shows its one-line message on the page and leaves the plots as they were), computes
the results and pushes them to the browser in one combined patch. The widgets and the
layout are :mod:`beamavc.app._widgets`, the figures and how a result is drawn
:mod:`beamavc.app._figures` (mixins of :class:`_App`). The mode-shape animation runs
in the browser only (it changes the arrays in place and emits ``change``, which
BokehJS does not send back to the server).
"""

from __future__ import annotations

import math
import time

import numpy as np

from . import _export
from ._figures import _Figures, _pole_columns
from ._study import (
    LAW_INPUTS,
    PAGE_DEFAULTS,
    compute,
    loop_label,
    structure_key,
    study_from_page,
)
from ._widgets import _Widgets

__all__ = ["build_document"]

_VERDICT_STYLE = ("font-size:15px; padding:8px 12px; border-radius:6px; margin:0; "
                  "font-weight:600; width:100%;")

_HINT = ("Type a T_D past the critical value, or step the slider with the arrow keys · "
         "hover the plots for values · a saved study reopens with beamavc app --config FILE")



class _App(_Widgets, _Figures):
    """Holds the widgets, sources and the last good result of one browser session."""

    def __init__(self, doc, initial: dict | None = None) -> None:
        self.doc = doc
        self.initial = {**PAGE_DEFAULTS, **(initial or {})}
        self.updates = 0
        self._syncing = False
        self.study = None
        self.gain = self.initial["gain"]
        self.result = None
        self.build_widgets()
        self.build_figures()
        self.build_layout()
        self.update()


    # ---------------------------------------------------------------- callbacks
    def on_gain_typed(self, attr, old, new) -> None:
        """The typed T_D: move the slider (extending its range) unless the value is bad."""
        if self._syncing:
            return
        self.gain = new
        if isinstance(new, (int, float)) and math.isfinite(new) and new >= 0:
            self._syncing = True
            try:
                if new > self.w_gain.end:
                    self.w_gain.end = float(f"{1.5 * new:.3g}")
                self.w_gain.value = float(new)
            finally:
                self._syncing = False
        self.update()

    def on_gain_moved(self, attr, old, new) -> None:
        if self._syncing:
            return
        self.gain = new
        _set_quietly(self.w_gain_text, "value", new)   # the browser mirrors it (_MIRROR_JS)
        self.update()

    def on_n_changed(self, attr, old, new) -> None:
        """A sensor (or actuator) at the old tip follows the tip to the new N.

        Other nodes are left as they are: out of range, they show the
        validation message until fixed.
        """
        if isinstance(old, int) and isinstance(new, int) and new >= 1:
            self._syncing = True
            try:
                # (an actuator at the tip follows too, unless N was 1 and it is simply
                # the only node)
                for w in (self.w_sens, self.w_act) if old > 1 else (self.w_sens,):
                    if w.value == old:
                        w.value = new
            finally:
                self._syncing = False
        self.update()

    def on_changed(self, attr, old, new) -> None:
        if self._syncing:
            return
        self.update()

    def read_inputs(self) -> dict:
        """The widget values in the units of :func:`study_from_page` (T_s in s)."""
        return {
            "gain": self.gain, "kp": self.w_kp.value, "n_elements": self.w_n.value,
            "mass_model": self.w_mass.value, "actuator": self.w_act.value,
            "sensor": self.w_sens.value, "quantity": self.w_type.value,
            "alpha": self.w_alpha.value, "beta": self.w_beta.value,
            "sample_time": self.w_ts.value,
            "tip_force": self.w_force.value, "duration": self.w_dur.value,
            "model_kind": self.w_kind.value,
            "boundary": f"{self.w_left.value}-{self.w_right.value}",
            "actuator_x": self.w_act_x.value, "sensor_x": self.w_sens_x.value,
            **{k: w.value for k, w in self.w_geom.items()},
            "law": self.w_law.value, "frequency_hz": self.w_fhz.value,
            "filter_damping": self.w_fzeta.value, "feedthrough": self.w_feed.value,
            "actuator_patch": self._span("actuator"), "sensor_patch": self._span("sensor"),
            "patch_drive": self.w_drive.value, "extra": self.w_extra.value}

    def _span(self, role: str):
        """[start, end] [m] of a patch, None when both fields are empty."""
        a, b = (self.w_patch[f"{role}_patch_{e}"].value for e in ("start", "end"))
        return None if a is None and b is None else [a, b]

    def update(self) -> None:
        """Recompute from the widgets and redraw; a bad input only shows its message."""
        t0 = time.perf_counter()
        used = {k for k, _ in LAW_INPUTS.get(self.w_law.value, ())}
        for key, w in (("kp", self.w_kp), ("frequency_hz", self.w_fhz),
                       ("filter_damping", self.w_fzeta), ("feedthrough", self.w_feed)):
            if w.disabled != (key not in used):       # the other laws' inputs: greyed out
                w.disabled = key not in used
        try:
            study = study_from_page(self.read_inputs())
            result = compute(study, self.w_output.value)
        except ValueError as exc:
            self._message("error-msg", "#a00000", "#fdecea", f"Input error: {exc}")
            self._grey(True)
            return
        self.doc.hold("combine")
        try:
            self._grey(False)
            if result.notes:
                self._message("note-msg", "#6b4e00", "#fff4d6",
                              "Note: " + " · ".join(result.notes))
            else:
                self._message("hint-msg", "#4a5560", "#f3f5f7", _HINT)
            step = self._show(study, result)
            self.updates += 1
            ms = (time.perf_counter() - t0) * 1e3
            html = self._verdict_html(study, result, ms)
            if step is None:
                self.verdict.text = html
            else:           # the browser writes it into the verdict bar with the step's data
                step.append(html)
                _set_quietly(self.verdict, "text", html)
            self.status.tags = [self.updates, ms, step]      # last: the browser's stamp
        finally:
            self.doc.unhold()

    def _grey(self, stale: bool) -> None:
        """Grey out the plots and the verdict while an input is invalid (they show the last
        valid inputs), restore them when the inputs are valid again."""
        colour = "#e4e4e4" if stale else "#ffffff"
        for f in (self.f_mag, self.f_phase, self.f_zeta, self.f_splane, self.f_decay,
                  self.f_shapes):
            if f.background_fill_color != colour:
                f.background_fill_color = colour
        opacity = "0.4" if stale else "1"
        style = dict(self.verdict.styles or {})
        if style.get("opacity") != opacity:
            style["opacity"] = opacity
            self.verdict.styles = style
        self.table.visible = not stale

    def _message(self, ident: str, colour: str, background: str, text: str) -> None:
        html = (f"<div id='{ident}' style='color:{colour}; background:{background}; "
                f"padding:5px 10px; border-radius:6px; white-space:nowrap; overflow:hidden; "
                f"text-overflow:ellipsis; width:1040px' title='{_escape(text)}'>"
                f"{_escape(text)}</div>")
        if self.error.text != html:
            self.error.text = html

    # --------------------------------------------------------------------- view
    def _show(self, study, r) -> dict | None:
        """Redraw for result ``r``; return a gain step's data for the browser, or None.

        A change of the structure (anything but T_D) replaces every source; a gain step
        returns only the columns that T_D changes (:meth:`_step`), which the browser writes
        into its sources in place when it receives ``status.tags``.
        """
        prev, first = self.study, self.result is None
        self.result_prev_output = None if first else self.result.output_node
        self.study, self.result = study, r
        if not first and structure_key(prev) == structure_key(study) \
                and self.result_prev_output == r.output_node:
            return self._step(prev, study, r)
        self.show_bode(r)
        self.show_poles(r)
        self.show_release(r)
        self.show_table(r)
        self.table.view.tags = [self.updates]
        self.show_widgets(study, r)
        self.show_shapes(study, r)
        return None

    def _step(self, prev, study, r) -> dict:
        """The columns a gain step changes: |L|, the current poles, the closed-loop release
        test and the closed-loop columns of the modal table (and the phase if it moves).

        The browser keeps the rest (frequency grid, locus, open loop, mode shapes). The
        Python-side sources are not updated by a step: the next change of the structure
        replaces them whole.
        """
        g0, g1 = prev.controller.gain, study.controller.gain
        columns = [("mag", "mag", r.bode_magnitude_db),
                   ("decay", "closed", self.closed_column(r)[0]),
                   ("table", "f_closed", r.closed_frequencies_hz),
                   ("table", "z_closed", r.closed_damping)]
        if len(r.band_low_db):                     # the [uncertain] band scales with T_D
            columns += [("band", "low", r.band_low_db), ("band", "high", r.band_high_db)]
        # the phase of (k_P + j w T_D) H does not depend on T_D when k_P = 0
        if study.controller.kp != 0 or (g0 == 0) != (g1 == 0):
            columns.append(("phase", "phase", r.bode_phase_deg))
            self.show_phase_ticks(r)
        poles = _pole_columns(r.poles)
        # the hidden tab catches up when shown
        for name in ("poles", "poles_s") if self.tabs.active == 1 else ("poles",):
            columns += [(name, k, v) for k, v in poles.items()]
        self.show_titles(r)
        return _pack(columns)


    def _verdict_html(self, study, r, ms: float) -> str:
        ok = r.stable
        colour, bg = ("#0b6b2b", "#e3f4e8") if ok else ("#9c0006", "#fde2e1")
        c = r.critical
        g, u = r.gain_label, r.gain_unit
        if c.gain is None:
            crit_txt = f"<span id='critical'>stable for every {g}</span>"
        elif c.gain == 0:
            crit_txt = f"<span id='critical'>unstable for every {g} &gt; 0</span>"
        else:
            # the critical gain in full precision (repr) in the element's title
            crit_txt = (f"critical {g} = <span id='critical' title='{c.gain!r}'>"
                        f"{c.gain:.6g}</span>{u}"
                        f" (mode {c.unstable_mode}, {c.crossover_hz:.4g} Hz)")
        ts = study.sampling.sample_time
        ts = "continuous" if ts is None else f"T_s = {ts:g} s"
        law = study.controller.law
        loop = (f"{ts}, {_escape(loop_label(study, r.marks))}, {study.loop.quantity} sensor"
                + ("" if law == "velocity" else f", law {law}"))
        grow = "" if ok else f" — growth rate {r.growth_rate:.3g} 1/s"
        return (
            f"<div style='{_VERDICT_STYLE} color:{colour}; background:{bg}'>"
            f"<span id='state'>{'STABLE' if ok else 'UNSTABLE'}</span> at {g} = "
            f"<span id='gain'>{study.controller.gain:.6g}</span>{u}{grow} &nbsp;·&nbsp; "
            f"{crit_txt}"
            f"<span style='font-weight:400; color:#444'> &nbsp;·&nbsp; {loop}</span>"
            f"<span style='font-weight:400; color:#888; font-size:11px; margin-left:14px'>"
            f"(update {self.updates}: {ms:.0f} ms)</span></div>")


    def on_tab_changed(self, attr, old, new) -> None:
        if new == 1 and self.result is not None:
            self.src_poles_s.data = _pole_columns(self.result.poles)


    # ---------------------------------------------------------------- downloads
    def download(self, what: str) -> None:
        r = self.result
        if r is None:
            return
        name, mime, text = _export.export(what, r)
        nonce = int(self.holder.tags[0]) + 1
        self.holder.tags = [nonce, name, mime, text]


def _set_quietly(widget, attr: str, value) -> None:
    """Set a property on the Python side only: the browser has been sent the same value
    another way (a gain step's packet) and sets it there without a change event, so both
    sides agree and no message or re-render is spent on it."""
    widget._property_values[attr] = value


def _pack(columns) -> list:
    """``[values, layout]``: the columns ``(source, column, array)`` in one float64 array
    (one binary buffer on the websocket instead of one per column) and the rows
    ``[source, column, start, stop]`` that say where each one is."""
    layout, start = [], 0
    for name, col, v in columns:
        layout.append([name, col, start, start + len(v)])
        start += len(v)
    values = np.concatenate([np.asarray(v, dtype=float) for _, _, v in columns])
    return [values, layout]


def _escape(text: str) -> str:
    return (text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace("'", "&#39;"))


def build_document(doc, initial: dict | None = None) -> None:
    """Populate a Bokeh document with the explorer (one call per browser session).

    ``initial`` holds page values (see :data:`PAGE_DEFAULTS`) to start from.
    """
    _App(doc, initial)
