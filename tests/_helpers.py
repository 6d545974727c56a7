"""Helpers shared by the test modules (imported as ``from _helpers import ...``;
conftest.py puts this directory on ``sys.path``)."""

from __future__ import annotations

import json

import numpy as np

from beamavc import Beam, LumpedBeam


def beam_model(n=5, **kw):
    """The paper's beam as a lumped model with `n` elements (keyword options passed on)."""
    return LumpedBeam(Beam(), n_elements=n, **kw)


def sorted_poles(p, decimals=None):
    """Poles as a complex array sorted by real part, then imaginary part.

    With `decimals`, the sort keys are rounded first (so that numerically equal
    real parts compare equal); the returned poles themselves are not rounded.
    """
    p = np.asarray(p, dtype=complex)
    if decimals is None:
        return p[np.lexsort((p.imag, p.real))]
    return p[np.lexsort((np.round(p.imag, decimals), np.round(p.real, decimals)))]


def cli_json(capsys, argv):
    """Run ``beamavc <argv>`` (exit code 0 asserted) and parse its JSON output."""
    from beamavc.cli import main

    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def static_feedback(gain, dt=None):
    """Static feedback F = -gain * signal as a 1 x 1 StateSpace (the sign included)."""
    from beamavc.statespace import StateSpace

    return StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[-gain]], dt=dt)
