"""Loop analyses with a Modes holding only the transducers' rows (issue 28 item 1).

The model's all-mode solve is emulated to keep only the requested rows
(``model.modes(count, dofs=...)``, see tests/lti/test_row_modes.py) and the modal
plant's state matrix stays implicit (a trap fails a test that forms it): the critical
gain, the margins at a gain, the loop response, the closed-loop poles (secular path
above 600 states, dense eigenvalues below: those form A, as they must) and the
truncation bound of a reduced loop must equal their values on the complete shapes.
The projections only multiply the held rows, so the results agree to a reordering of
the same sums: 1e-12 relative (poles: relative to their modulus).
"""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import row_modes_models, trap_implicit_state_matrix

from beamavc import FEBeam, FeedbackLoop, LumpedBeam, VelocityFeedback
from beamavc.control import all_margins, critical_gain

RTOL = 1e-12


@pytest.fixture
def row_modes(monkeypatch):
    row_modes_models(monkeypatch)
    return monkeypatch


MODELS = [lambda: LumpedBeam(n_elements=40), lambda: LumpedBeam(n_elements=400),
          lambda: FEBeam(n_elements=40)]


def _analyses(make, trap_monkeypatch=None):
    model = make()
    n = model.n_nodes
    loop = FeedbackLoop(model, VelocityFeedback(1.0), actuator=1, sensor=n)
    if trap_monkeypatch is not None and loop.displacement_plant.n_states >= 600:
        trap_implicit_state_matrix(trap_monkeypatch)      # secular path: no state matrix
    c = critical_gain(loop)
    at = FeedbackLoop(model, VelocityFeedback(0.4 * c.gain), actuator=1, sensor=n)
    m = all_margins(at)
    f = np.geomspace(1.0, 3000.0, 50)
    L = at.loop_response(f)
    out = {"critical_gain": c.gain, "crossover_hz": c.crossover_hz,
           "gain_margin": m.gain_margin, "phase_margin_deg": m.phase_margin_deg,
           "loop_response": L}
    if trap_monkeypatch is None or at.kernel.n_states >= 600:
        out["poles"] = np.sort_complex(at.poles())
    return out, loop


@pytest.mark.parametrize("make", range(len(MODELS)))
def test_loop_analyses_from_held_rows(make, request):
    ref, _ = _analyses(MODELS[make])
    mp = request.getfixturevalue("row_modes")
    got, loop = _analyses(MODELS[make], mp)
    assert loop.displacement_plant.modes.dofs is not None
    for k, v in got.items():
        a, b = np.asarray(v), np.asarray(ref[k])
        err = np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300))
        assert err <= RTOL, (k, err)


def test_truncation_bound_from_held_rows(row_modes):
    """A reduced loop's truncation bound projects the actuator and sensor vectors on
    the held rows (the same numbers as with the complete shapes)."""
    from beamavc.control.analysis.margins import truncation_bound

    def bound():
        loop = FeedbackLoop(LumpedBeam(n_elements=80), VelocityFeedback(1.0), actuator=1,
                            sensor=80, n_modes=20)
        return truncation_bound(loop, 2 * np.pi * 50.0), loop

    row_modes.undo()
    ref, _ = bound()
    row_modes_models(row_modes)
    got, loop = bound()
    assert loop.displacement_plant.modes.dofs is not None
    assert ref is not None and abs(got - ref) <= RTOL * ref
