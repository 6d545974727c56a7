"""One source of defaults: the API, the study schema/template, every CLI command (its
--help text and its parsed defaults) and the app read beamavc.defaults."""

from __future__ import annotations

import inspect
import math
import sys

import pytest

from beamavc import Beam, LumpedBeam, RayleighDamping
from beamavc import defaults as D
from beamavc.cli import _subparsers, build_parser, main
from beamavc.cli._options import config_dest
from beamavc.study import KEYS, SCHEMA, Study, template

#: the values the paper and the README rely on (section 2.1, 2.3, 4; Fig. 5; README tour)
PAPER = {"LENGTH": 0.5, "WIDTH": 0.04, "THICKNESS": 0.005, "YOUNGS_MODULUS": 2.14e11,
         "DENSITY": 7850.0, "ALPHA": 0.159, "BETA": 4.11e-5, "N_ELEMENTS": 5,
         "QUANTITY": "velocity", "GAIN": 7.0, "FMIN_HZ": 1.0, "FMAX_HZ": 2000.0,
         "FREQUENCY_POINTS": 1000, "TIP_FORCE": 10.0, "ACTUATOR": 1, "SENSOR": None}

#: study key -> name in beamavc.defaults
SCHEMA_DEFAULTS = {
    "beam.length": "LENGTH", "beam.width": "WIDTH", "beam.thickness": "THICKNESS",
    "beam.youngs_modulus": "YOUNGS_MODULUS", "beam.density": "DENSITY",
    "model.kind": "MODEL_KIND", "model.n_elements": "N_ELEMENTS",
    "model.mass_model": "MASS_MODEL", "model.fe_mass": "FE_MASS", "damping.alpha": "ALPHA",
    "damping.beta": "BETA", "loop.actuator": "ACTUATOR", "loop.sensor": "SENSOR",
    "loop.quantity": "QUANTITY", "controller.gain": "GAIN", "controller.kp": "KP",
    "sampling.sample_time": "SAMPLE_TIME", "sampling.delay_samples": "DELAY_SAMPLES",
    "simulation.duration": "DURATION", "simulation.sample_rate": "SAMPLE_RATE",
    "simulation.tip_force": "TIP_FORCE", "simulation.seed": "SEED",
    "frequency.fmin": "FMIN_HZ", "frequency.fmax": "FMAX_HZ",
    "frequency.points": "FREQUENCY_POINTS",
}

#: (command, study key) whose option has its own, documented default
COMMAND_DEFAULTS = {
    ("margin", "controller.gain"): None,     # None: the best-damping gain
    ("rlocus", "controller.gain"): None,     # None: the locus over all gains
    ("simulate", "controller.gain"): [0.0],  # AVC off unless --gain is given
    ("robust", "controller.gain"): None,     # None: no robust-stability verdict
    ("export", "controller.gain"): None,     # None: the study's controller.gain
    ("verify", "controller.gain"): None,     # (as tests/test_input_path.py says)
    ("frf", "frequency.fmin"): None,         # None: the default, unless --frequencies
    ("frf", "frequency.fmax"): None,
    ("frf", "frequency.points"): None,
    # None: the default band of modes (issue 32); a study's fmax limits the band
    ("margin", "frequency.fmax"): None,
    ("rlocus", "frequency.fmax"): None,
    ("nyquist", "frequency.fmax"): None,
}


def test_defaults_are_the_papers_values():
    for name, value in PAPER.items():
        assert getattr(D, name) == value, name


def test_api_defaults():
    assert Beam() == Beam(D.LENGTH, D.WIDTH, D.THICKNESS, D.YOUNGS_MODULUS, D.DENSITY)
    assert RayleighDamping() == RayleighDamping(D.ALPHA, D.BETA)
    m = LumpedBeam()
    assert (m.n_elements, m.mass_model, m.stiffness_factor) == \
        (D.N_ELEMENTS, D.MASS_MODEL, D.STIFFNESS_FACTOR)
    from beamavc.control import FeedbackLoop

    loop = FeedbackLoop(m, 1.0)
    assert loop.quantity == D.QUANTITY
    from beamavc.lti.frf import frequency_grid, frequency_response

    assert inspect.signature(frequency_grid).parameters["points"].default == \
        D.FREQUENCY_POINTS
    assert inspect.signature(frequency_response).parameters["quantity"].default == \
        D.RESPONSE_QUANTITY


def test_schema_and_template_defaults():
    for path, name in SCHEMA_DEFAULTS.items():
        assert KEYS[path].default == getattr(D, name), path
    text = template()
    # issue 18: the template shows the defaults as comments and sets nothing
    for line in ("length = 0.5", "alpha = 0.159", "n_elements = 5", 'quantity = "velocity"',
                 "gain = 7.0", "fmin = 1.0", "fmax = 2000.0", "points = 1000"):
        assert f"# {line}" in text.splitlines(), line
    s = Study()
    assert (s.frequency.fmin, s.frequency.fmax, s.frequency.points) == \
        (D.FMIN_HZ, D.FMAX_HZ, D.FREQUENCY_POINTS)


def test_every_command_parses_the_schema_defaults():
    for name, p in _subparsers(build_parser()).items():
        actions = {}
        for a in p._actions:
            actions.setdefault(a.dest, a)
        for key in SCHEMA:
            dest = config_dest(p, key)
            if dest is None:
                continue
            expected = COMMAND_DEFAULTS.get((name, key.path), key.default)
            if key.path == "model.stiffness_factor":
                expected = None      # 'auto'
            assert actions[dest].default == expected, (name, key.path)


@pytest.mark.parametrize("command, texts", [
    ("frf", ["default 1", "default 2000", "default 1000", "default velocity"]),
    ("margin", ["default velocity", "0.159", "4.11e-05", "0.005", "2.14e+11"]),
    ("simulate", ["default velocity", "default 5"]),
    ("config", ["default 7", "default 2000", "default 1000", "default velocity"]),
])
def test_help_shows_the_defaults(capsys, command, texts):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    out = " ".join(capsys.readouterr().out.split())
    for t in texts:
        assert t in out, t


def test_frf_command_uses_the_default_grid(capsys):
    import json

    assert main(["frf", "--json", "--no-metadata"]) == 0
    data = json.loads(capsys.readouterr().out)
    f = data["frequency_hz"]
    assert len(f) == D.FREQUENCY_POINTS and data["quantity"] == D.QUANTITY
    assert math.isclose(f[0], D.FMIN_HZ) and math.isclose(f[-1], D.FMAX_HZ)


def test_app_defaults():
    from beamavc.app._study import PAGE_DEFAULTS, study_from_page

    s = study_from_page({})
    assert PAGE_DEFAULTS["quantity"] == D.QUANTITY and PAGE_DEFAULTS["gain"] == D.APP_GAIN
    assert s.build_model() == LumpedBeam()
    assert (s.loop.quantity, s.controller.gain) == (D.QUANTITY, D.APP_GAIN)


def test_help_is_fast_without_numpy():
    import subprocess

    code = ("import sys; from beamavc.cli import build_parser; build_parser(); "
            "print('numpy' in sys.modules, 'scipy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={"PYTHONPATH": str(__import__('pathlib').Path(
                             __file__).resolve().parents[1] / "src")}).stdout
    assert out.split() == ["False", "False"]
