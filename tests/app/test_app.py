"""The explorer's numbers, inputs and downloads, without a browser.

``beamavc.app._study`` needs no Bokeh: its results are checked against
independent references computed here (eigenvalues of the closed loop
A - T_D B C of the velocity plant, the exact static tip deflection, a
matrix-exponential free decay). The page itself (a Bokeh document driven
from Python) and the CLI need the 'app' extra and are skipped without it.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg as sla

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

from beamavc import LumpedBeam
from beamavc.app._export import EXPORTS, export
from beamavc.app._study import PAGE_DEFAULTS, compute, page_values, structure_key, study_from_page
from beamavc.lti.plant import plant


def _velocity_loop(n=5, gain=5.0, actuator=1, sensor=None):
    sys_ = plant(LumpedBeam(n_elements=n), actuator, n if sensor is None else sensor,
                 "velocity")
    return sys_, sys_.A - gain * sys_.B @ sys_.C


def _mode_damping(poles):
    up = poles[poles.imag > 0]
    up = up[np.argsort(np.abs(up))]
    return np.abs(up) / (2 * math.pi), -up.real / np.abs(up)


@pytest.fixture(scope="module")
def paper():
    return compute(study_from_page({}))


# ------------------------------------------------------------------ numbers
def test_closed_loop_damping_matches_eigenvalues(paper):
    _, A = _velocity_loop(5, PAGE_DEFAULTS["gain"])
    f, z = _mode_damping(np.linalg.eigvals(A))
    np.testing.assert_allclose(paper.closed_damping, z, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(paper.closed_frequencies_hz, f, rtol=1e-10)
    assert paper.stable


def test_critical_gain_is_the_stability_boundary(paper):
    g = paper.critical_gain
    # the paper says "slightly greater than 7" (section 4); the model gives ~8.11
    assert 7.0 < g < 9.0
    for factor, stable in ((1 - 1e-6, True), (1 + 1e-6, False)):
        _, A = _velocity_loop(5, g * factor)
        assert bool(np.linalg.eigvals(A).real.max() < 0) is stable
    assert paper.critical.unstable_mode == 2
    assert paper.critical.crossover_hz == pytest.approx(103.0, rel=0.01)   # Paper, Table 2


def test_verdict_turns_unstable_past_the_critical_gain(paper):
    r = compute(study_from_page({"gain": 1.01 * paper.critical_gain}))
    assert not r.stable and r.growth_rate > 0
    assert r.closed_damping[1] < 0 < r.closed_damping[0]
    assert r.verdict().startswith("UNSTABLE")


def test_modal_table_against_the_model_and_continuum(paper):
    # Paper, Table 2 (N = 5): 16.1, 103, 291, 564, 839 Hz; N -> inf: 16.9, 106, 296, 580, 951
    np.testing.assert_allclose(paper.frequencies_hz, LumpedBeam().modes().frequencies_hz,
                               rtol=1e-12)
    # (the paper's 291 Hz is the model's 291.9 Hz cut to three digits)
    np.testing.assert_allclose(paper.frequencies_hz, [16.1, 103, 291, 564, 839], rtol=4e-3)
    np.testing.assert_allclose(paper.continuum_hz[:4], [16.9, 105.7, 296.0, 580.0], rtol=3e-3)
    # eq. 27 participation (amplitude share): Paper 97.2 / 2.4 / 0.3 %
    np.testing.assert_allclose(paper.participation_percent[:3], [97.2, 2.4, 0.3], atol=0.06)
    assert paper.participation_percent.sum() == pytest.approx(100.0)


def test_bode_is_the_velocity_loop(paper):
    f = paper.bode_frequency_hz
    w = 2 * np.pi * f
    sys_, _ = _velocity_loop()
    G = sys_.frequency_response(w[::50])[:, 0, 0]
    np.testing.assert_allclose(paper.bode_magnitude_db[::50], 20 * np.log10(5.0 * np.abs(G)),
                               atol=1e-9)
    # the grid resolves the first resonance: its peak is within 0.1 dB of the true maximum
    model = LumpedBeam()
    m = model.modes()
    z = model.damping_ratios(m)
    wr = m.omega[0] * math.sqrt(1 - z[0] ** 2)
    peak = 20 * np.log10(5.0 * np.abs(sys_.frequency_response([wr])[0, 0, 0]))
    near = (f > 0.8 * m.frequencies_hz[0]) & (f < 1.2 * m.frequencies_hz[0])
    assert paper.bode_magnitude_db[near].max() == pytest.approx(peak, abs=0.1)


def test_release_test_starts_at_the_static_deflection_and_decays(paper):
    beam = LumpedBeam().beam
    # eq. 26 with the exact eta: y_N(0) = -F L^3 / (3 E I)
    assert paper.tip_open[0] == pytest.approx(beam.tip_deflection(-10.0), rel=1e-12)
    assert paper.tip_closed[0] == pytest.approx(paper.tip_open[0], rel=1e-12)
    # open loop vs matrix exponential of the modal plant
    sys_, A = _velocity_loop(gain=0.0)
    model = LumpedBeam()
    y0 = model.static_deflection(model.point_load(5, -10.0))
    q0 = sys_.modes.shapes.T @ (model.mass_matrix @ y0)
    x0 = np.concatenate([q0, np.zeros(5)])
    c = np.concatenate([sys_.modes.shapes[model.tip_dof], np.zeros(5)])
    t = paper.release_open.time_s
    for k in (100, 777, t.size - 1):
        ref = c @ sla.expm(A * t[k]) @ x0
        assert paper.tip_open[k] == pytest.approx(ref, rel=1e-9, abs=1e-12 * abs(y0[-1]))
    # velocity feedback at T_D = 5 removes energy faster: smaller late amplitude
    late = t > 0.4
    assert np.abs(paper.tip_closed[late]).max() < np.abs(paper.tip_open[late]).max()


def test_root_locus_starts_open_loop_and_marks_the_crossing(paper):
    assert paper.locus_gains[0] == 0.0
    sys_, _ = _velocity_loop()
    ol = np.sort_complex(np.linalg.eigvals(sys_.A))
    np.testing.assert_allclose(np.sort_complex(paper.locus_poles[0]), ol, rtol=1e-9)
    assert paper.locus_gains[-1] > paper.critical_gain


def test_mode_shapes_are_normalised_and_clamped(paper):
    assert paper.shapes.shape == (6, 4)
    np.testing.assert_array_equal(paper.shapes[0], 0.0)                 # the clamp
    np.testing.assert_allclose(np.abs(paper.shapes).max(axis=0), 1.0)
    assert np.all(paper.shapes[-1] > 0)                                  # tip positive
    np.testing.assert_allclose(np.abs(paper.shapes_continuum).max(axis=0), 1.0)


def test_sampled_loop_has_its_own_critical_gain():
    r = compute(study_from_page({"sample_time": 1e-3}))
    assert r.loop.is_sampled and r.critical_gain != pytest.approx(8.1107, rel=1e-3)
    assert r.bode_frequency_hz[-1] < 500.0                               # below Nyquist
    ts = r.study.sampling.sample_time
    assert round(r.study.simulation.sample_rate * ts) == r.study.simulation.sample_rate * ts


def test_gain_change_reuses_the_gain_independent_results(paper):
    s = study_from_page({"gain": 6.0})
    assert structure_key(s) == structure_key(paper.study)
    r = compute(s)
    assert r.locus_poles is paper.locus_poles and r.release_open is paper.release_open
    assert structure_key(study_from_page({"kp": 1.0})) != structure_key(paper.study)


def _damped_velocity_loop(n, gain, alpha, beta):
    from beamavc.models.damping import RayleighDamping

    model = LumpedBeam(n_elements=n, damping=RayleighDamping(alpha=alpha, beta=beta))
    sys_ = plant(model, 1, n, "velocity")
    return np.linalg.eigvals(sys_.A), np.linalg.eigvals(sys_.A - gain * sys_.B @ sys_.C)


def test_model_cache_follows_n_and_damping_and_serves_no_stale_result():
    """The model (and its modes) is shared across gain steps only: a change of N or of the
    damping gets its own model, and every number matches a fresh reference."""
    r1 = compute(study_from_page({"gain": 4.0}))
    r2 = compute(study_from_page({"gain": 4.5}))
    assert r2.study.model is r1.study.model                   # a gain step: modes reused
    for values in ({"n_elements": 8, "sensor": 8, "gain": 4.5},
                   {"alpha": 2.0, "beta": 1e-5, "gain": 4.5},
                   {"gain": 4.5}):                            # and back to the first model
        r = compute(study_from_page(values))
        n = values.get("n_elements", 5)
        alpha = values.get("alpha", PAGE_DEFAULTS["alpha"])
        beta = values.get("beta", PAGE_DEFAULTS["beta"])
        assert r.study.model.n_elements == n
        assert r.study.model.damping.alpha == alpha and r.study.model.damping.beta == beta
        # frequencies: generalized eigenvalues of (K, M) of a model built here
        ref = LumpedBeam(n_elements=n)
        w2 = sla.eigh(ref.stiffness_matrix.toarray(), ref.mass_matrix.toarray(), eigvals_only=True)
        np.testing.assert_allclose(r.frequencies_hz, np.sqrt(w2) / (2 * math.pi), rtol=1e-9)
        # open- and closed-loop damping: eigenvalues of A and A - T_D B C with that damping
        ol, cl = _damped_velocity_loop(n, 4.5, alpha, beta)
        np.testing.assert_allclose(r.open_damping, _mode_damping(ol)[1], rtol=1e-7, atol=1e-12)
        np.testing.assert_allclose(r.closed_damping, _mode_damping(cl)[1], rtol=1e-7,
                                   atol=1e-12)
        f, _ = _mode_damping(cl)
        np.testing.assert_allclose(r.closed_frequencies_hz, f, rtol=1e-9)
    assert compute(study_from_page({"alpha": 2.0, "beta": 1e-5})).study.model is not \
        r1.study.model


# ------------------------------------------------------------------- inputs
@pytest.mark.parametrize("values, message", [
    ({"gain": -1}, "controller.gain must be a finite number >= 0 N s/m, got -1"),
    ({"sensor": 7}, "loop.sensor must be an integer in 1..5 (model.n_elements = 5), got 7"),
    ({"quantity": "vel"}, "loop.quantity must be one of"),
    ({"alpha": None}, "damping.alpha must be a finite number >= 0 1/s, got None"),
    ({"sample_time": -1e-3}, "sampling.sample_time must be a finite number > 0 s"),
    ({"n_elements": 0}, "model.n_elements must be an integer >= 1, got 0"),
    ({"duration": float("nan")}, "simulation.duration must be a finite number > 0 s"),
    ({"typo": 1}, "unknown page input 'typo'"),
])
def test_bad_inputs_get_the_study_file_messages(values, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace(".", r"\.").replace("+", r"\+")):
        study_from_page(values)


def test_sensor_type_page_input_is_a_deprecated_alias():
    # the old page-input name still works, with one DeprecationWarning
    with pytest.warns(DeprecationWarning, match="'sensor_type' is deprecated"):
        with pytest.raises(ValueError, match="loop.quantity must be one of"):
            study_from_page({"sensor_type": "vel"})
    with pytest.warns(DeprecationWarning) as rec:
        study = study_from_page({"sensor_type": "displacement"})
    assert len(rec) == 1 and study.loop.quantity == "displacement"


def test_page_values_round_trip_and_limits(paper):
    values = page_values(paper.study)
    assert values == {**PAGE_DEFAULTS, "sample_time": 0.0}
    from beamavc.study import study_from_dict

    # issue 13: the FE model and other beams open in the explorer; issue 27: segments and
    # modal damping too (in the page's study-table text, not refused)
    fe = page_values(study_from_dict({"model": {"kind": "fe"}, "beam": {"length": 0.3}}))
    assert fe["model_kind"] == "fe" and fe["length"] == 0.3 and fe["extra"] == ""
    seg = page_values(study_from_dict({"beam": {"segment": [{"length": 0.2, "thickness": 0.006},
                                                            {"length": 0.3}]},
                                       "model": {"kind": "fe"}}))
    assert "[[beam.segment]]" in seg["extra"]
    modal = page_values(study_from_dict({"damping": {"ratios": 0.01}}))
    assert tomllib.loads(modal["extra"])["damping"] == {"kind": "modal", "ratios": [0.01]}
    with pytest.raises(ValueError, match="model.n_elements must be an integer in 1..200"):
        page_values(study_from_dict({"model": {"kind": "fe", "n_elements": 201}}))


# ---------------------------------------------------------------- downloads
def test_toml_download_loads_back_to_the_same_study(paper, tmp_path):
    from beamavc.study import load_study

    name, mime, text = export("toml", paper)
    assert name.endswith(".toml") and mime == "application/toml"
    data = tomllib.loads(text)
    assert data["controller"]["gain"] == 5.0 and data["loop"]["sensor"] == 5
    f = tmp_path / name
    f.write_text(text)
    assert page_values(load_study(f)) == page_values(paper.study)


def test_csv_downloads(paper):
    import csv
    import io

    for what in EXPORTS[1:]:
        _name, mime, text = export(what, paper)
        rows = list(csv.reader(io.StringIO(text)))
        assert mime == "text/csv" and len(rows) > 2
        assert all(len(r) == len(rows[0]) for r in rows)
    rel = list(csv.reader(io.StringIO(export("release", paper)[2])))
    assert rel[0][:2] == ["time_s", "y1_m"] and "force_N" in rel[0]
    assert float(rel[1][rel[0].index("y5_m")]) == pytest.approx(paper.tip_closed[0])
    with pytest.raises(ValueError, match="download must be one of"):
        export("pdf", paper)


# ------------------------------------------------------- page without browser
@pytest.mark.needs("bokeh")
def test_document_updates_and_shows_errors():
    from bokeh.document import Document

    from beamavc.app._page import _App

    app = _App(Document())
    assert app.updates == 1 and "STABLE" in app.verdict.text
    app.w_gain_text.value = 9.0                      # typed past the critical gain
    assert app.w_gain.value == 9.0 and "UNSTABLE" in app.verdict.text
    app.w_n.value = 8                                # the tip sensor follows the tip
    assert app.study.sensor == 8 and app.w_sens.value == 8
    before = app.updates
    app.w_beta.value = -1.0
    assert "damping.beta must be a finite number &gt;= 0 s" in app.error.text
    assert app.updates == before                     # last good plots kept
    app.w_beta.value = 4.11e-5
    assert "error-msg" not in app.error.text and app.updates == before + 1
    app.download("toml")
    assert app.holder.tags[1] == "beamavc-study.toml"
    assert tomllib.loads(app.holder.tags[3])["model"]["n_elements"] == 8


@pytest.mark.needs("bokeh")
def test_gain_step_sends_only_the_library_numbers_in_one_packet():
    """A gain step is one change (status.tags): the columns it carries are the result's,
    the closed-loop ones match the eigenvalues of A - T_D B C; a change of N redraws all."""
    from bokeh.document import Document

    from beamavc.app._page import _App

    app = _App(Document())
    mag0 = np.asarray(app.src_mag.data["mag"])
    app.w_gain.value = 6.0                                      # a slider step
    count, _ms, step = app.status.tags
    assert count == app.updates == 2 and step is not None
    values, layout, verdict = step
    cols = {(name, col): values[a:b] for name, col, a, b in layout}
    r = app.result
    assert r.gain == 6.0 and "STABLE" in verdict and app.verdict.text == verdict
    # the typed-gain box shows the slider's value (set quietly: the browser mirrors it)
    assert app.w_gain_text.value == 6.0
    assert any("box" in cb.args for cb in app.w_gain.js_property_callbacks["change:value"])
    np.testing.assert_array_equal(cols["mag", "mag"], r.bode_magnitude_db)
    np.testing.assert_allclose(cols["mag", "mag"], mag0 + 20 * np.log10(6.0 / 5.0), atol=1e-9)
    _, A = _velocity_loop(5, 6.0)
    f, z = _mode_damping(np.linalg.eigvals(A))
    np.testing.assert_allclose(cols["table", "z_closed"], z, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(cols["table", "f_closed"], f, rtol=1e-10)
    up = np.linalg.eigvals(A)
    up = up[up.imag >= 0]
    np.testing.assert_allclose(np.sort(cols["poles", "re"]), np.sort(up.real), rtol=1e-9)
    closed = cols["decay", "closed"]
    np.testing.assert_allclose(closed[:10], r.tip_closed[:10] * 1e3, rtol=1e-12)
    assert ("phase", "phase") not in cols          # k_P = 0: the phase does not move
    assert ("poles_s", "re") not in cols           # the hidden tab catches up when shown
    app.w_n.value = 6                              # the structure: every source replaced
    assert app.status.tags[2] is None and len(app.src_table.data["mode"]) == 6
    np.testing.assert_array_equal(app.src_mag.data["mag"], app.result.bode_magnitude_db)


@pytest.mark.needs("bokeh")
def test_locus_lines_hold_every_upper_pole_of_each_branch():
    from beamavc.app._figures import _locus_columns, _pole_columns

    r = compute(study_from_page({}))
    P, g = r.locus_poles, r.locus_gains
    cols = _locus_columns(P, g[:, None])
    n_gain, n_branch = P.shape
    assert cols["re"].size == n_branch * (n_gain + 1)       # one gap after each branch
    for j in (0, 3, n_branch - 1):
        seg = slice(j * (n_gain + 1), (j + 1) * (n_gain + 1))
        up = P[:, j].imag >= 0
        ref = _pole_columns(P[up, j], g[up])
        for k in ("zeta", "f", "re", "im", "gain"):
            got = cols[k][seg]
            assert np.isnan(got[-1]) and np.isnan(got[:-1][~up]).all()
            np.testing.assert_array_equal(got[:-1][up], ref[k])


# ---------------------------------------------------------------- isolation
def test_core_never_imports_the_app_or_bokeh():
    code = ("import sys, beamavc, beamavc.models.lumped, beamavc.control, beamavc.simulation, "
            "beamavc.lti.frf, beamavc.study, beamavc.cli; beamavc.cli.build_parser(); "
            "assert 'bokeh' not in sys.modules and 'beamavc.app' not in sys.modules, "
            "sorted(m for m in sys.modules if 'bokeh' in m or 'app' in m)")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_cli_says_how_to_install_the_extra_when_bokeh_is_missing():
    code = ("import sys; sys.modules['bokeh'] = None; from beamavc.cli import main; "
            "sys.exit(main(['app', '--no-browser']))")
    p = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True,
                       env={**os.environ, "PYTHONWARNINGS": "ignore"}, timeout=60)
    assert p.returncode == 2
    assert p.stderr.strip().startswith("beamavc app: error: the app needs the 'app' extra")
    assert 'pip install "beamavc[app]"' in p.stderr


@pytest.mark.needs("bokeh")
@pytest.mark.parametrize("args, message", [
    (["--port", "70000"], "port must be an integer in 0..65535, got 70000"),
])
def test_cli_rejects_bad_server_options(args, message, capsys):
    from beamavc.cli import main

    assert main(["app", "--no-browser", *args]) == 2
    assert message in capsys.readouterr().err


# ---------------------------------------------------------------- your own beam (issue 13)
STRIP = {"length": 0.3, "width": 0.02, "thickness": 0.002, "youngs_modulus": 70e9,
         "density": 2700.0, "alpha": 2.232, "beta": 4.92e-6, "gain": 0.05}


def test_page_builds_the_fe_model_of_another_beam_with_positions_in_metres():
    gains = []
    for n in (8, 16):
        study = study_from_page({**STRIP, "model_kind": "fe", "n_elements": n,
                                 "actuator_x": 0.075, "sensor_x": 0.3})
        r = compute(study)
        xs = study.model.node_positions
        assert xs[study.actuator_node - 1] == pytest.approx(0.075)    # a node at L/4
        assert xs[study.sensor - 1] == pytest.approx(0.3)
        gains.append(r.critical_gain)
        # the exact reference (clamped-free strip: eq. 14) beside the model
        from beamavc.models.beam import Beam
        from beamavc.models.continuum import natural_frequencies_hz

        ref = natural_frequencies_hz(Beam(0.3, 0.02, 0.002, 70e9, 2700.0), 3)
        np.testing.assert_allclose(r.continuum_hz[:3], ref, rtol=1e-12)
    # the actuator stays at 75 mm: the critical gain does not jump with N
    assert gains[0] == pytest.approx(gains[1], rel=2e-3)


def test_page_boundary_and_tip_mass():
    study = study_from_page({**STRIP, "model_kind": "fe", "n_elements": 10,
                             "boundary": "pinned-pinned", "tip_mass": 0.0,
                             "actuator_x": 0.1, "sensor_x": 0.2})
    r = compute(study)
    assert r.shapes.shape[0] == 11 and np.all(r.shapes[[0, -1]] == 0.0)   # pinned ends
    from beamavc.models.exact import natural_frequencies_hz

    np.testing.assert_allclose(r.continuum_hz[:2],
                               natural_frequencies_hz(study.structure, 2), rtol=1e-12)
    with pytest.raises(ValueError, match="model 'lumped' holds for a uniform clamped-free"):
        study_from_page({**STRIP, "tip_mass": 0.01})
    heavy = compute(study_from_page({**STRIP, "model_kind": "fe", "tip_mass": 0.01}))
    assert heavy.frequencies_hz[0] < compute(study_from_page(
        {**STRIP, "model_kind": "fe"})).frequencies_hz[0]


@pytest.mark.needs("bokeh")
def test_plots_grey_out_while_an_input_is_invalid():
    from bokeh.document import Document

    from beamavc.app._page import _App

    app = _App(Document())
    assert app.f_mag.background_fill_color == "#ffffff"
    app.w_geom["length"].value = -0.3
    assert "beam.length must be a finite number &gt; 0 m" in app.error.text
    assert app.f_mag.background_fill_color == "#e4e4e4" and not app.table.visible
    assert app.verdict.styles["opacity"] == "0.4"
    app.w_geom["length"].value = 0.5
    assert app.f_mag.background_fill_color == "#ffffff" and app.table.visible
    app.w_kind.value = "fe"
    app.w_act_x.value = 0.125
    assert app.study.model_kind == "fe" and "q = " in app.verdict.text
    assert app.study.model.node_positions[app.study.actuator_node - 1] == pytest.approx(0.125)


@pytest.mark.needs("bokeh")
def test_app_opens_a_study_file_of_another_beam(tmp_path):
    """``beamavc app --config STUDY.toml``: the page starts from page_values(study)."""
    from bokeh.document import Document

    from beamavc.app._page import _App
    from beamavc.study import load_study

    f = tmp_path / "strip.toml"
    f.write_text("[beam]\nlength = 0.3\nwidth = 0.02\nthickness = 0.002\n"
                 "youngs_modulus = 70e9\ndensity = 2700.0\n"
                 "[model]\nkind = 'fe'\nn_elements = 12\ntip_mass = 0.005\n"
                 "[damping]\nrayleigh_ratios = [0.01, 14.3, 0.01, 500.0]\n"
                 "[loop]\nactuator_x = 0.075\nsensor_x = 0.3\n[controller]\ngain = 0.05\n")
    study = load_study(f)
    app = _App(Document(), initial=page_values(study))
    assert "error-msg" not in app.error.text and "STABLE" in app.verdict.text
    assert app.study.structure == study.structure            # the tip mass came along
    assert app.study.build_model() == study.build_model()
    assert app.result.critical_gain == pytest.approx(compute(study).critical_gain, rel=1e-12)


def test_gain_steps_at_n50_solve_one_eigenproblem_with_the_library_numbers(monkeypatch):
    """A gain step at N = 50 takes the poles of the analysis from the release test's
    eigen-decomposition (the simulator's rank-one path): no dense eigenvalue problem of
    the loop is solved, and every number equals the dense eigenvalues of A - T_D B C and
    the library's own ``FeedbackLoop.analysis()``, stable or not."""
    import beamavc.control._kernel as kernel

    n = 50
    base = compute(study_from_page({"n_elements": n, "sensor": n}))
    crit = base.critical_gain
    results = {}
    with monkeypatch.context() as m:     # the loop's dense eigenvalues may not be used
        def refuse(*args, **kw):
            raise AssertionError("a gain step solved the dense eigenvalue problem")

        m.setattr(kernel.sla, "eigvals", refuse)
        for g in (0.0, 0.3 * crit, 0.97 * crit, 1.05 * crit, 3.0 * crit):
            results[g] = compute(study_from_page({"n_elements": n, "sensor": n, "gain": g}))
    for g, r in results.items():
        assert r.release.metadata["eigen_path"].startswith(("rank-one", "open loop"))
        _, A = _velocity_loop(n, g)
        lam = np.linalg.eigvals(A)
        f, z = _mode_damping(lam)          # the oscillating modes (the high ones of
        osc = r.closed_damping < 1         # Rayleigh damping at N = 50 are overdamped)
        assert osc.sum() == z.size > 5
        order = np.argsort(r.closed_frequencies_hz[osc])   # high gains reorder the modes
        np.testing.assert_allclose(r.closed_damping[osc][order], z, rtol=1e-7, atol=1e-10)
        np.testing.assert_allclose(r.closed_frequencies_hz[osc][order], f, rtol=1e-10)
        np.testing.assert_allclose(np.sort_complex(r.poles), np.sort_complex(lam), rtol=1e-9,
                                   atol=1e-9 * np.abs(lam).max())
        assert r.stable == (lam.real.max() < 0) == (g < crit)
        assert r.growth_rate == pytest.approx(lam.real.max(), rel=1e-7, abs=1e-9)
        ref = r.loop.analysis()                     # the library's dense path
        np.testing.assert_allclose(r.closed_damping, [m_.closed_damping for m_ in ref.modes],
                                   rtol=1e-7, atol=1e-10)
        assert r.stable == ref.stable and r.verdict().startswith(
            "STABLE" if ref.stable else "UNSTABLE")


def test_uncertain_box_gives_a_sampled_bode_band():
    """[uncertain] in the page's extra tables: the Bode magnitude's band is the min / max
    of |g L0| over the box's vertices and samples, loops rebuilt through the public API
    (checked here at the vertices: each inside the band, the band's ends reached)."""
    from beamavc.control.analysis.robust import loop_at
    from beamavc.study import Study

    values = page_values(Study())
    values["extra"] = "[uncertain]\nyoungs_modulus = 5\nalpha = 50\n"
    study = study_from_page(values)
    assert study.uncertain.ranges() == {"youngs_modulus": 5.0, "alpha": 50.0}
    r = compute(study)
    f, lo, hi = r.bode_frequency_hz, r.band_low_db, r.band_high_db
    assert lo.shape == hi.shape == f.shape and np.all(lo <= r.bode_magnitude_db + 1e-9)
    assert np.all(r.bode_magnitude_db <= hi + 1e-9)
    E, a = study.model.physical_parameter("youngs_modulus"), study.model.damping.alpha
    vert = []
    for e in (0.95 * E, 1.05 * E):
        for al in (0.5 * a, 1.5 * a):
            L = loop_at(r.loop, {"youngs_modulus": e, "alpha": al}).loop_response(f)
            vert.append(20 * np.log10(np.abs(r.bode_gain * L / r.loop.gain)))
    vert = np.array(vert)
    assert np.all(vert >= lo - 1e-9) and np.all(vert <= hi + 1e-9)
    assert np.mean(hi - lo) > 0.1                    # a band, not a line
    assert compute(study_from_page({})).band_low_db.size == 0    # no box, no band


@pytest.mark.needs("bokeh")
def test_document_shades_the_uncertain_band():
    from bokeh.document import Document

    from beamavc.app._page import _App
    from beamavc.study import Study

    values = page_values(Study())
    values["extra"] = "[uncertain]\nyoungs_modulus = 5\n"
    app = _App(Document(), initial=values)
    band = app.src_band.data
    assert len(band["f"]) == len(band["low"]) == len(app.src_mag.data["f"]) > 0
    assert np.all(np.asarray(band["low"]) <= np.asarray(band["high"]))
    assert np.allclose(band["low"], app.result.band_low_db)
    app.w_extra.value = ""                            # no box: no band
    assert len(app.src_band.data["f"]) == 0
