"""The explorer's widgets and the page layout (a mixin of the page object).

:meth:`_Widgets.build_widgets` builds the inputs from the page defaults
(:data:`beamavc.app._study.PAGE_DEFAULTS`), :meth:`_Widgets.build_layout` arranges them
with the figures into the document's roots, :meth:`_Widgets.show_widgets` shows the
inputs a study needs.
"""

from __future__ import annotations

from bokeh.events import DocumentReady
from bokeh.layouts import column, gridplot, row
from bokeh.models import (
    Button,
    ColumnDataSource,
    CustomJS,
    Div,
    InlineStyleSheet,
    NumericInput,
    Select,
    Slider,
    Spinner,
    TextAreaInput,
    Toggle,
)

from ._study import (
    LAWS,
    MASS_MODELS,
    MAX_ELEMENTS,
    MODEL_KINDS,
    N_SHAPES,
    SENSOR_TYPES,
)


def _static(name: str) -> str:
    """The text of ``app/static/NAME`` (the page's browser-side code, package data)."""
    from importlib import resources

    return resources.files(__package__).joinpath("static", name).read_text(encoding="utf-8")


_CSS = """
:host { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; }
"""

# the browser keeps the mode shapes moving; amplitude is visual only
_ANIMATE_JS = _static("animate.js")

# the end of every update: the server sets status.tags = [count, server_ms, step] last;
# ``step`` is the gain step's new data (see _App._step) or null after a full redraw. A gain
# step arrives as this one message: its columns are written into the sources in place
# (one websocket message instead of one per source, no echo of the data ranges). The stamp
# (the latency probe of the tests) is set once the plots and the page have been painted.
_STAMP_JS = _static("stamp.js")

# a slider move shows its value in the typed-gain box at once, without a change event
# (the server has set the same value quietly): no patch of the box from the server, no
# message back, no re-render of the widget column
_MIRROR_JS = _static("mirror.js")

_DOWNLOAD_JS = _static("download.js")


# the page: the roots of the document side by side as the single layout had them
_TEMPLATE = """{% block contents %}
<div style="display:flex; flex-direction:column; align-items:flex-start">
{{ embed(roots.head) }}
<div style="display:flex; flex-direction:row; align-items:flex-start">
{{ embed(roots.controls) }}
<div style="display:flex; flex-direction:column; align-items:flex-start">
{{ embed(roots.verdict) }}
{{ embed(roots.error) }}
{{ embed(roots.plots) }}
</div></div></div>
{% endblock %}"""


class _Defaults:
    """Attribute access to :data:`PAGE_DEFAULTS` for the widget constructors."""

    def __init__(self, values: dict) -> None:
        self.__dict__.update(values)



class _Widgets:
    """The inputs and the layout of the page (mixin of :class:`beamavc.app._page._App`)."""

    # ------------------------------------------------------------------ widgets
    def build_widgets(self) -> None:
        i = _Defaults(self.initial)
        self.w_gain = Slider(title="Derivative gain T_D [N s/m]", start=0, end=20, step=0.01,
                             value=i.gain, name="gain", css_classes=["bx-gain"], width=250)
        self.w_gain_text = NumericInput(title="T_D [N s/m] (type a value)", value=i.gain,
                                        mode="float", name="gain_text", css_classes=["bx-gain_text"], width=250)
        self.w_kp = NumericInput(title="Proportional gain k_P [N/m]", value=i.kp, mode="float",
                                 name="kp", css_classes=["bx-kp"], width=250)
        # no low/high on the spinners: an out-of-range value reaches the validation and
        # gets its message, instead of being silently clamped by the browser
        self.w_n = Spinner(title="Elements N", step=1,
                           description=f"number of elements, 1..{MAX_ELEMENTS}",
                           value=i.n_elements, name="n_elements", css_classes=["bx-n_elements"], width=120)
        self.w_mass = Select(title="Mass model", options=list(MASS_MODELS), value=i.mass_model,
                             name="mass_model", css_classes=["bx-mass_model"], width=120)
        self.w_act = Spinner(title="Actuator node q", step=1,
                             value=i.actuator, name="actuator", css_classes=["bx-actuator"], width=120)
        self.w_sens = Spinner(title="Sensor node r", step=1,
                              value=i.sensor, name="sensor", css_classes=["bx-sensor"], width=120)
        self.w_type = Select(title="Sensor quantity", options=list(SENSOR_TYPES),
                             value=i.quantity, name="quantity", css_classes=["bx-quantity", "bx-sensor_type"], width=250)
        self.w_alpha = NumericInput(title="alpha [1/s]", value=i.alpha, mode="float",
                                    description="Rayleigh mass coefficient alpha [1/s]",
                                    name="alpha", css_classes=["bx-alpha"], width=120)
        self.w_beta = NumericInput(title="beta [s]", value=i.beta, mode="float",
                                   description="Rayleigh stiffness coefficient beta [s]",
                                   name="beta", css_classes=["bx-beta"], width=120)
        # seconds, as on the CLI and in study files (sampling.sample_time)
        self.w_ts = NumericInput(title="Sample time T_s [s] (0 = continuous)",
                                 value=i.sample_time,
                                 mode="float", name="sample_time", css_classes=["bx-sample_time"], width=250)
        # the structure (issue 13): geometry, material, model kind, supports, tip mass and
        # transducer positions in metres (empty: the node numbers above are used)
        self.w_kind = Select(title="Model", options=list(MODEL_KINDS), value=i.model_kind,
                             name="model_kind", css_classes=["bx-model_kind"], width=120)
        left, right = i.boundary.split("-")
        ends = ["clamped", "pinned", "free", "sliding"]
        self.w_left = Select(title="End at x = 0", options=ends, value=left,
                             name="left", css_classes=["bx-left"], width=120)
        self.w_right = Select(title="End at x = L", options=ends, value=right,
                              name="right", css_classes=["bx-right"], width=120)
        self.w_geom = {}
        for key, title in (("length", "Length L [m]"), ("width", "Width b [m]"),
                           ("thickness", "Thickness h [m]"),
                           ("youngs_modulus", "Young's E [Pa]"),
                           ("density", "rho [kg/m^3]"), ("tip_mass", "Tip mass [kg]")):
            self.w_geom[key] = NumericInput(title=title, value=getattr(i, key), mode="float",
                                            name=key, css_classes=[f"bx-{key}"], width=120)
        self.w_act_x = NumericInput(title="Actuator x [m]", value=i.actuator_x,
                                    description="actuator position from the left end [m] "
                                                "(instead of the node; empty: the node)",
                                    mode="float", name="actuator_x",
                                    css_classes=["bx-actuator_x"], width=120)
        self.w_sens_x = NumericInput(title="Sensor x [m]", value=i.sensor_x,
                                     description="sensor position from the left end [m] "
                                                 "(instead of the node; empty: the node)",
                                     mode="float", name="sensor_x",
                                     css_classes=["bx-sensor_x"], width=120)
        # issue 27: every law, patches in metres, the release test's output node and the
        # study tables the widgets do not hold (TOML, as in a study file)
        self.w_law = Select(title="Control law", options=list(LAWS), value=i.law, name="law",
                            css_classes=["bx-law"], width=120)
        self.w_fhz = NumericInput(title="Filter f [Hz]", value=i.frequency_hz,
                                  description="filter frequency of the ppf / resonant law [Hz]",
                                  mode="float", name="frequency_hz",
                                  css_classes=["bx-frequency_hz"], width=120)
        self.w_fzeta = NumericInput(title="Filter zeta [-]", value=i.filter_damping,
                                    description="filter damping ratio of ppf / resonant [-]",
                                    mode="float", name="filter_damping",
                                    css_classes=["bx-filter_damping"], width=120)
        self.w_feed = NumericInput(title="IRC feed d", value=i.feedthrough,
                                   description="added feed-through d < -G(0) of the irc law",
                                   mode="float", name="feedthrough",
                                   css_classes=["bx-feedthrough"], width=120)
        self.w_patch = {}
        for role in ("actuator", "sensor"):
            span = getattr(i, f"{role}_patch") or (None, None)
            for k, end in enumerate(("start", "end")):
                key = f"{role}_patch_{end}"
                self.w_patch[key] = NumericInput(
                    title=f"{role.capitalize()} patch {end} [m]", value=span[k],
                    description=f"{end} of a piezoelectric {role} patch from the left end "
                                "[m] (both empty: no patch)",
                    mode="float", name=key, css_classes=[f"bx-{key}"], width=120)
        self.w_drive = Select(title="Sensor patch read by", options=[
            ("voltage", "its charge (voltage-driven)"),
            ("charge", "its voltage (charge-driven: IFF)")],
            value=i.patch_drive, name="patch_drive", css_classes=["bx-patch_drive"],
            width=250)
        self.w_output = NumericInput(title="Release node", value=i.output, mode="int",
                                     description="node of the release force and of the "
                                                 "displacement shown; empty: the largest "
                                                 "deflection of mode 1 (the tip of a "
                                                 "cantilever)", name="output",
                                     css_classes=["bx-output"], width=250)
        self.w_extra = TextAreaInput(
            title="More study tables (TOML: [[beam.segment]], [[beam.spring]], "
                  "[[beam.point_mass]], [[transducer]], [[channel]], [patch], ...)",
            value=i.extra, rows=8, name="extra", css_classes=["bx-extra"], width=250,
            placeholder="[[channel]]\nactuator = 3\nsensor = 3\n\n[[channel]]\n"
                        "actuator = 5\nsensor = 5")
        self.w_force = NumericInput(title="Release F [N]", value=i.tip_force, mode="float",
                                    description="static force at the release node (the tip "
                                                "of a cantilever), released at t = 0 [N]",
                                    name="force", css_classes=["bx-force"], width=120)
        self.w_dur = NumericInput(title="Duration [s]", value=i.duration, mode="float",
                                  name="duration", css_classes=["bx-duration"], width=120)
        self.w_anim = Toggle(label="Animate mode shapes", active=True, name="animate",
                             css_classes=["bx-animate"],
                             width=250)
        self.b_toml = Button(label="Study (TOML)", name="download_toml", css_classes=["bx-download_toml"], width=120)
        self.b_bode = Button(label="Bode (CSV)", name="download_bode", css_classes=["bx-download_bode"], width=120)
        self.b_decay = Button(label="Release (CSV)", name="download_release", css_classes=["bx-download_release"], width=120)
        self.b_modes = Button(label="Modes (CSV)", name="download_modes", css_classes=["bx-download_modes"], width=120)
        self.holder = Div(text="", visible=False, name="download_holder",
                          css_classes=["bx-download_holder"], tags=[0, "", "", ""])
        self.holder.js_on_change("tags", CustomJS(code=_DOWNLOAD_JS))

        self.verdict = Div(text="", name="verdict", css_classes=["bx-verdict"], width=1060,
                           height=40)
        self.error = Div(text="", name="error", css_classes=["bx-error"], width=1060,
                         height=30)
        # update counter and carrier of a gain step's data: a model without a view (a Div
        # would re-render and re-lay out on every change)
        self.status = ColumnDataSource(data={}, name="status", tags=[0, 0.0, None])

        busy = CustomJS(args={"status": self.status},     # (keeps status in the document)
                        code="window.__beamavc_busy = performance.now();")
        for w in (self.w_gain, self.w_gain_text, self.w_kp, self.w_n, self.w_mass, self.w_act,
                  self.w_sens, self.w_type, self.w_alpha, self.w_beta, self.w_ts, self.w_force,
                  self.w_dur):
            w.js_on_change("value", busy)
        self.w_gain.on_change("value", self.on_gain_moved)
        self.w_n.on_change("value", self.on_n_changed)
        for w in (self.w_kp, self.w_mass, self.w_act, self.w_sens,
                  self.w_type, self.w_alpha, self.w_beta, self.w_ts, self.w_force, self.w_dur,
                  self.w_kind, self.w_left, self.w_right, self.w_act_x, self.w_sens_x,
                  *self.w_geom.values()):
            w.on_change("value", self.on_changed)
        for w in (self.w_kind, self.w_left, self.w_right, self.w_act_x, self.w_sens_x,
                  *self.w_geom.values(), *self.study_widgets()):
            w.js_on_change("value", busy)
        for w in self.study_widgets():
            w.on_change("value", self.on_changed)
        # the slider's value is shown in the text box by the browser itself (no change
        # event, so nothing goes back to the server); the server sets it quietly too
        self.w_gain.js_on_change("value", CustomJS(args={"box": self.w_gain_text},
                                                   code=_MIRROR_JS))
        self.w_gain_text.on_change("value", self.on_gain_typed)
        self.b_toml.on_click(lambda: self.download("toml"))
        self.b_bode.on_click(lambda: self.download("bode"))
        self.b_decay.on_click(lambda: self.download("release"))
        self.b_modes.on_click(lambda: self.download("modes"))

    def study_widgets(self) -> list:
        """The widgets of the law, the patches, the output node and the extra tables."""
        return [self.w_law, self.w_fhz, self.w_fzeta, self.w_feed, *self.w_patch.values(),
                self.w_drive, self.w_output, self.w_extra]

    def build_layout(self) -> None:
        head = Div(text="<b style='font-size:18px'>beamavc explorer</b>"
                        "<span style='color:#555'> &nbsp; non-collocated active vibration "
                        "control of a beam (lumped-parameter or FE model)</span>",
                   width=1340)
        controls = column(
            Div(text="<b>Controller</b>"), self.w_gain, self.w_gain_text, self.w_kp,
            self.w_type, self.w_ts,
            Div(text="<b>Beam model</b>"), row(self.w_kind, self.w_n), row(self.w_mass),
            row(self.w_act, self.w_sens), row(self.w_act_x, self.w_sens_x),
            row(self.w_alpha, self.w_beta),
            Div(text="<b>Law and transducers</b>"), row(self.w_law, self.w_fhz),
            row(self.w_fzeta, self.w_feed),
            row(self.w_patch["actuator_patch_start"], self.w_patch["actuator_patch_end"]),
            row(self.w_patch["sensor_patch_start"], self.w_patch["sensor_patch_end"]),
            self.w_drive,
            Div(text="<b>Beam (SI units)</b>"),
            row(self.w_geom["length"], self.w_geom["width"]),
            row(self.w_geom["thickness"], self.w_geom["youngs_modulus"]),
            row(self.w_geom["density"], self.w_geom["tip_mass"]),
            row(self.w_left, self.w_right),
            Div(text="<b>Release test</b>"), row(self.w_force, self.w_dur), self.w_output,
            Div(text="<b>Structure, transducers, channels</b>"), self.w_extra,
            self.w_anim,
            Div(text="<b>Download</b>"), row(self.b_toml, self.b_bode),
            row(self.b_decay, self.b_modes), self.holder,
            width=270, stylesheets=[InlineStyleSheet(css=_CSS)])
        bode = column(self.f_mag, self.f_phase)
        plots = gridplot([[bode, self.tabs], [self.f_decay, self.f_shapes]],
                         toolbar_location=None, merge_tools=False)
        # separate roots, placed by the page template: a change of the verdict or of the
        # message re-lays out that root only, not the plots (a full layout pass of the page
        # cost about 20 ms of software rendering per changed Div)
        head.name, controls.name = "head", "controls"
        for root in (head, controls, self.verdict, self.error,
                     column(plots, self.table, name="plots")):
            self.doc.add_root(root)
        self.doc.template = _TEMPLATE
        self.status.js_on_change("tags", CustomJS(code=_STAMP_JS, args={
            "table": self.table, "verdict": self.verdict,
            "plots": [self.f_mag, self.f_phase, self.f_zeta, self.f_splane, self.f_decay],
            "sources": {
                "mag": self.src_mag, "band": self.src_band, "phase": self.src_phase,
                "poles": self.src_poles,
                "poles_s": self.src_poles_s, "decay": self.src_decay,
                "table": self.src_table}}))
        # the browser's automatic ranges (and zoom, pan) stay in the browser: not echoed
        # to the server after every redraw
        for f in (self.f_mag, self.f_phase, self.f_zeta, self.f_splane, self.f_decay,
                  self.f_shapes):
            f.x_range.syncable = False
            f.y_range.syncable = False
        self.doc.title = "beamavc explorer"
        self.doc.js_on_event(DocumentReady, CustomJS(
            args={"nodes": self.src_nodes, "fine": self.src_fine, "toggle": self.w_anim,
                      "n": N_SHAPES, "status": self.status}, code=_ANIMATE_JS))

    def show_widgets(self, study, r) -> None:
        self._syncing = True
        try:
            crit = r.critical_gain
            end = max(20.0, 2.0 * crit) if crit else 20.0
            end = float(f"{max(end, study.controller.gain):.3g}")
            if end != self.w_gain.end:
                self.w_gain.end = end
                self.w_gain.step = float(f"{end / 2000:.2g}")
            g, u = r.gain_label, r.gain_unit.strip()
            unit = f" [{u}]" if u else ""
            title = ("Derivative gain T_D [N s/m]" if g == "T_D"
                     else f"Gain g of law {study.controller.law!r}{unit}")
            if self.w_gain.title != title:
                self.w_gain.title = title
                self.w_gain_text.title = f"{g}{unit} (type a value)"
        finally:
            self._syncing = False
