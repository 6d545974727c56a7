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
    from beamavc.lti.statespace import StateSpace

    return StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[-gain]], dt=dt)


def eigen_critical_multiplier(loop, g_max=1e6, rel_tol=1e-10, per_decade=40):
    """Reference critical multiplier of a loop's controller by eigenvalues alone.

    The assembled closed-loop state matrix (``loop.assembled(k).A``, dense numpy
    eigenvalues) is scanned geometrically from 1e-6 to ``g_max`` (``per_decade``
    points a decade: an unstable window narrower than a factor 10**(1/per_decade)
    = 1.06 can be missed) for the first unstable multiplier, then bisected to
    ``rel_tol``; 0.0 when unstable at a vanishing multiplier, None when stable over
    the whole scan. (``MimoLoop.critical_gain()`` was this scan with 61 points over
    the whole range, a factor 1.85 a step: it missed a sampled loop's unstable window
    (103.09, ~150) and reported 371.7, found by the property test against the one
    critical_gain.)
    """
    import numpy as np

    from beamavc.lti import stability

    def stable(k):
        return stability.is_stable(np.linalg.eigvals(np.asarray(loop.assembled(k).A)),
                                   loop.sample_time)

    if not stable(1e-9):
        return 0.0
    prev = 1e-9
    n = int(np.ceil(np.log10(g_max / 1e-6) * per_decade)) + 1
    for k in np.geomspace(1e-6, g_max, n):
        if not stable(k):
            lo, hi = prev, k
            while hi - lo > rel_tol * hi:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if stable(mid) else (lo, mid)
            return float(0.5 * (lo + hi))
        prev = k
    return None


def row_modes_method(orig, log=None):
    """A ``modes`` method answering a rows request (``dofs=``) with those rows only,
    sliced from the complete solve ``orig`` (emulates a large model's all-mode solve
    that keeps its transducers' rows; the numbers are the complete ones)."""
    from beamavc.models.modal import Modes

    def modes(self, count=None, method="auto", *, dofs=None):
        full = orig(self, count, method)
        if dofs is None:
            return full
        d = np.asarray(dofs, dtype=np.intp)
        if log is not None:
            log.append(d.size)
        return Modes(full.omega, full.shapes[d], full.tip_dof, d)
    return modes


def row_modes_models(monkeypatch, log=None) -> None:
    """Lumped, FE and transducer-equipped models answer rows requests with rows only."""
    from beamavc import FEBeam
    from beamavc.transducers.equipped import EquippedModel

    for cls in (LumpedBeam, FEBeam, EquippedModel):
        monkeypatch.setattr(cls, "modes", row_modes_method(cls.modes, log))


def trap_implicit_state_matrix(monkeypatch) -> None:
    """Forming a modal plant's implicit state matrix raises AssertionError."""
    import beamavc.lti.statespace as ss

    get = ss._StateMatrix.__get__

    def trap(self, obj, owner=None):
        if obj is not None and obj.__dict__.get("_A") is None:
            raise AssertionError("the implicit modal state matrix was formed")
        return get(self, obj, owner)

    monkeypatch.setattr(ss._StateMatrix, "__get__", trap)
