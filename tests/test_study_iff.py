"""IFF from study files, the CLI and Python: one loop (issue 15, s2f15).

Also: python-control names with dots (to_control), the CLI's IFF labels and the
sensor column of ``simulate --actuator-patch`` with a node sensor.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from beamavc import LumpedBeam, simulate
from beamavc.beam import Beam
from beamavc.cli import main
from beamavc.control import FeedbackLoop, VelocityFeedback
from beamavc.control.damping_laws import IntegralForceFeedback
from beamavc.study import Study
from beamavc.transducers import ActiveStrut, PiezoPatch

STRUT = """
[model]
n_elements = 10

[[transducer]]
kind = "strut"
node = 4
stiffness = 250.0
name = "strut"

[loop]
actuator = "strut"
sensor = "strut"

[controller]
gain = 0.05
"""


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def _modes(rows):
    return np.array([[r["closed_hz"], r["closed_damping"]] for r in rows])


def _py_modes(loop):
    return np.array([[m.closed_hz, m.closed_damping] for m in loop.analysis().modes])


@pytest.mark.parametrize("law", ["", 'law = "iff"\n'])
def test_iff_on_a_strut_study_file_vs_cli_vs_python(tmp_path, capsys, law):
    f = tmp_path / "s.toml"
    f.write_text(STRUT + law)
    study = Study.from_toml(f)
    loop = study.build_loop()
    assert isinstance(loop.controller, IntegralForceFeedback)
    assert loop.controller.gain == 0.05
    strut = ActiveStrut(node=4, stiffness=250.0, name="strut")
    ref = FeedbackLoop(LumpedBeam(Beam(), 10), IntegralForceFeedback(0.05), strut, strut)
    np.testing.assert_allclose(np.sort_complex(loop.poles()), np.sort_complex(ref.poles()),
                               rtol=1e-12, atol=1e-9)
    by_file = _json(capsys, ["margin", "--config", str(f), "--gain", "0.05", "--json"])
    by_opts = _json(capsys, ["margin", "-N", "10", "--actuator-strut", "4:250", "--gain",
                             "0.05", "--json"])
    a, b, c = _modes(by_file["modes"]), _modes(by_opts["modes"]), _py_modes(ref)
    np.testing.assert_allclose(a, c, rtol=1e-12)
    np.testing.assert_allclose(b, c, rtol=1e-12)
    assert by_file["gain_unit"] == by_opts["gain_unit"] == "m/(N s)"
    # IFF adds damping to mode 1 (Preumont: its root locus goes into the left half plane)
    off = FeedbackLoop(LumpedBeam(Beam(), 10), IntegralForceFeedback(0.0), strut, strut)
    assert c[0, 1] > _py_modes(off)[0, 1]


def test_iff_on_a_charge_driven_patch_study_file_vs_python(tmp_path, capsys):
    text = """
[model]
n_elements = 10

[[transducer]]
kind = "patch"
start = 0.0
end = 0.05
drive = "charge"
output = "voltage"
name = "pzt"

[loop]
actuator = "pzt"
sensor = "pzt"

[controller]
law = "iff"
gain = 2e-7
"""
    f = tmp_path / "p.toml"
    f.write_text(text)
    study = Study.from_toml(f)
    loop = study.build_loop()
    p = study.transducer("pzt")
    assert p.drive == "charge" and p.output == "voltage"
    ref = FeedbackLoop(LumpedBeam(Beam(), 10), IntegralForceFeedback(2e-7), p, p)
    np.testing.assert_allclose(_py_modes(loop), _py_modes(ref), rtol=1e-12)
    by_file = _json(capsys, ["margin", "--config", str(f), "--gain", "2e-7", "--json"])
    np.testing.assert_allclose(_modes(by_file["modes"]), _py_modes(ref), rtol=1e-12)


@pytest.mark.parametrize("extra, match", [
    ('sensor = 10\n', "controller.law = 'iff' needs a force-type sensor: loop.sensor must "
                      "name a \\[\\[transducer\\]\\] of kind 'strut'.*got loop.sensor = 10"),
    ('kp = 3.0\n', "controller.kp applies to controller.law = 'velocity'"),
    ('frequency = 10.0\n', "controller.frequency does not apply to controller.law = 'iff'"),
])
def test_iff_study_bad_input(extra, match):
    text = STRUT.replace('sensor = "strut"\n', "") if extra.startswith("sensor") else STRUT
    text = text.replace("[loop]\n", "[loop]\n" + extra) if extra.startswith("sensor") else \
        text + extra
    with pytest.raises(ValueError, match=match):
        Study.from_text(text + 'law = "iff"\n')


def test_kp_with_a_strut_and_the_default_law_is_refused():
    with pytest.raises(ValueError, match="controller.kp applies to velocity/PD feedback; a "
                                         "strut's force sensor"):
        Study.from_text(STRUT + "kp = 2.0\n").build_loop()


def test_to_control_with_dots_in_the_channel_names():
    control = pytest.importorskip("control")
    from beamavc.statespace import plant
    from beamavc.transducers import PointForce, VelocitySensor

    m = LumpedBeam(Beam(), 8)
    P = plant(m, [PointForce(0.25)], [VelocitySensor(0.25), VelocitySensor(0.5)], "velocity")
    assert any("." in n for n in P.input_names)
    sys = P.to_control()
    assert "." in P.input_names[0]                     # ours are kept
    assert all("." not in n for n in sys.input_labels + sys.output_labels)
    w = np.array([30.0, 300.0])
    ref = np.array([control.evalfr(sys, 1j * x) for x in w])
    np.testing.assert_allclose(ref, P.frequency_response(w), rtol=1e-9)
    np.testing.assert_allclose(np.sort_complex(sys.poles()), np.sort_complex(P.poles()),
                               rtol=1e-9)
    # the closed loop of the exported plant works in python-control
    cl = control.feedback(sys[0, 0], 2.0)
    assert np.all(cl.poles().real < 0)


def test_iff_labels_in_the_cli(capsys):
    argv = ["-N", "10", "--actuator-strut", "4:250", "--gain", "0.02"]
    assert main(["margin"] + argv) == 0
    out = capsys.readouterr().out
    assert "g = 0.02 m/(N s)" in out and "g = 0.02 -" not in out
    assert main(["simulate"] + argv + ["--duration", "0.02", "--sample-rate", "2000"]) == 0
    out = capsys.readouterr().out
    assert "peak delta [m]" in out and "rms delta [m]" in out and "peak F [m]" not in out
    assert main(["simulate", "-N", "10", "--gain", "5", "--duration", "0.02"]) == 0
    assert "peak F [N]" in capsys.readouterr().out               # node loops unchanged


def test_simulate_patch_actuator_node_sensor_csv_column(capsys, tmp_path):
    f = tmp_path / "run.csv"
    argv = ["simulate", "--actuator-patch", "0:0.05", "--sensor", "10", "-N", "10",
            "--gain", "3e3", "--duration", "0.02", "--sample-rate", "5000", "--csv", str(f),
            "--json"]
    d = _json(capsys, argv)
    model = LumpedBeam(Beam(), 10)
    p = PiezoPatch(0.0, 0.05, name="actuator patch")
    loop = FeedbackLoop(model, VelocityFeedback(3e3), actuator=p, sensor=10)
    ref = simulate(model, 0.02, 5000.0, controller=loop)
    header = f.read_text().splitlines()[0].split(",")
    rows = np.loadtxt(f, delimiter=",", skiprows=1)
    assert header[-1] == "velocity at node 10 [m/s]"
    assert d["sensor_signal"]["csv_column"] == header[-1]
    np.testing.assert_allclose(rows[:, -1], ref.sensor_signal, rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(rows[:, -1], ref.tip_velocity, rtol=1e-12, atol=1e-15)
    assert d["runs"][0]["sensor_peak"] == pytest.approx(np.max(np.abs(ref.sensor_signal)),
                                                        rel=1e-12)
