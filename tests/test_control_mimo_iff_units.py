"""IFF in MIMO loops: gain units, study files with law = 'iff', the integrator's
marginal pole in the critical-gain report (issue 15, s3pol)."""

from __future__ import annotations

import numpy as np
import pytest

from beamavc import LumpedBeam
from beamavc.beam import Beam
from beamavc.control import FeedbackLoop
from beamavc.control.damping_laws import IntegralForceFeedback
from beamavc.control.mimo import MimoLoop, decentralised_controller
from beamavc.transducers import ActiveStrut, PiezoPatch


def _m(n=10):
    return LumpedBeam(Beam(), n)


# ---------------------------------------------------------------- gain units
def test_iff_channels_have_the_siso_loops_integral_gain_unit():
    m = _m()
    s = ActiveStrut(node=4, stiffness=250.0, name="strut")
    p = PiezoPatch(0.0, 0.05, drive="charge", output="voltage", name="pzt")
    acts = sens = [s, p, 10]
    loop = MimoLoop(m, decentralised_controller([0.05, 1e-7, 3.0], acts, sens), acts, sens)
    u = loop.gain_units()
    siso = [FeedbackLoop(m, IntegralForceFeedback(1.0), t, t).gain_split.gain_unit
            for t in (s, p)]
    assert siso == ["m/(N s)", "C/(V s)"]
    assert [u[0, 0], u[1, 1]] == siso
    assert u[2, 2] == "N/(m/s)"                    # the static node channel is unchanged
    assert u[0, 1] == "m/V" and u[2, 0] == "N/N"    # entries the controller does not close
    # the same channels with static gains: the static ratio, as before
    static = MimoLoop(m, [1e-3, 1e-7, 3.0], acts, sens).gain_units()
    assert [static[0, 0], static[1, 1]] == ["m/N", "C/V"]
    # a one-channel IFF MimoLoop says what the SISO loop says
    one = MimoLoop(m, IntegralForceFeedback(0.05), [s], [s])
    assert one.gain_units()[0, 0] == "m/(N s)"
