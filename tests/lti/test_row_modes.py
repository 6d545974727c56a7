"""Consumers of all modes with a Modes holding only the transducers' rows (issue 28 item 1).

A large model's all-mode solve may keep only the mode-shape rows of the degrees of
freedom a plant reads (``model.modes(count, dofs=...)``, :attr:`Modes.dofs`). Here that
solve is emulated from the complete dense one (the same numbers, rows sliced), so each
consumer must give exactly what it gives with the complete shapes: the projections
``V^T B`` only ever multiply the held rows (the others meet zeros), hence the 1e-12
relative bound (a reordering of the same sums at most). The modal plant keeps its state
matrix implicit (``StateSpace(A=None, ...)``): a trap fails every test that forms it
where no analysis needs it. Independent references for the implicit realisation: the
dense resolvent solve ``C (sI - A)^-1 B + D`` of the formed matrix.
"""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import row_modes_models, trap_implicit_state_matrix

from beamavc import FEBeam, LumpedBeam
from beamavc.models.modal import Modes, participation_factors

RTOL = 1e-12


@pytest.fixture
def row_modes(monkeypatch):
    """Models answer a rows request with those rows only; forming an implicit A fails."""
    log: list = []
    row_modes_models(monkeypatch, log)
    trap_implicit_state_matrix(monkeypatch)
    return log


def _rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    scale = np.maximum(np.abs(b), np.max(np.abs(b)) * 1e-300 if b.size else 1.0)
    return float(np.max(np.abs(a - b) / np.where(scale == 0, 1.0, scale))) if b.size else 0.0


CASES = [
    (lambda: LumpedBeam(n_elements=40), [1, 20], [40, 20]),
    (lambda: LumpedBeam(n_elements=400), [1], [400]),
    (lambda: FEBeam(n_elements=30), [1, 15], [30, 7]),
]


def _plant(make, act, sen, quantity):
    from beamavc.lti.plant import plant

    return plant(make(), act, sen, quantity)


@pytest.mark.parametrize("quantity", ["displacement", "velocity", "acceleration"])
@pytest.mark.parametrize("case", range(len(CASES)))
def test_plant_matrices_and_response_from_held_rows(case, quantity, request):
    make, act, sen = CASES[case]
    full = _plant(make, act, sen, quantity)
    w = 2 * np.pi * np.geomspace(1.0, 3000.0, 40)
    G_full = full.frequency_response(w)
    rows = request.getfixturevalue("row_modes")
    P = _plant(make, act, sen, quantity)
    assert rows and P.modes.dofs is not None and P.modes.dofs.size <= len(act) + len(sen)
    for k in "BCD":
        assert _rel(getattr(P, k), getattr(full, k)) <= RTOL, k
    assert P.n_states == full.n_states and P.modal_form
    assert _rel(P.frequency_response(w), G_full) <= RTOL


@pytest.mark.parametrize("case", range(len(CASES)))
def test_modal_frf_from_held_rows(case, request):
    from beamavc import frequency_response

    make, act, sen = CASES[case]
    w = 2 * np.pi * np.geomspace(1.0, 3000.0, 200)
    ref = frequency_response(make(), w, act[0], sen[0], "velocity").response
    rows = request.getfixturevalue("row_modes")
    h = frequency_response(make(), w, act[0], sen[0], "velocity").response
    assert rows and _rel(h, ref) <= RTOL


def test_transducer_plant_from_held_rows(request):
    """A patch on an FE beam: the equipped model's rows of the patch's rotations."""
    from beamavc.lti.plant import plant
    from beamavc.transducers import PiezoPatch

    a, s = PiezoPatch(0.0, 0.05), PiezoPatch(0.4, 0.45)
    full = plant(FEBeam(n_elements=20), a, s, "velocity")
    rows = request.getfixturevalue("row_modes")
    P = plant(FEBeam(n_elements=20), a, s, "velocity")
    assert rows and P.modes.dofs is not None
    for k in "BCD":
        assert _rel(getattr(P, k), getattr(full, k)) <= RTOL, k


def test_implicit_state_matrix_is_the_modal_one():
    """The implicit A against the formed one: responses by the dense resolvent solve,
    X A by the product, a replaced plant still implicit."""
    from beamavc.lti.plant import plant

    P = plant(LumpedBeam(n_elements=12), [1, 6], [12, 3], "acceleration")
    assert P.modal_form and "_A" in P.__dict__ and P.__dict__["_A"] is None
    X = np.random.default_rng(1).standard_normal((3, P.n_states))
    XA = P.times_state(X)
    Q = P.replace(output_names=("a", "b"))
    assert Q.modal_form and Q.__dict__["_A"] is None
    A = P.A                                     # formed now
    w, z = P.modes.omega, P.damping_ratios
    m = w.size
    assert np.array_equal(A[:m, m:], np.eye(m)) and not np.any(A[:m, :m])
    assert np.array_equal(np.diag(A[m:, :m]), -w ** 2)
    assert np.array_equal(np.diag(A[m:, m:]), -2 * z * w)
    assert np.allclose(XA, X @ A, rtol=1e-15, atol=1e-15 * np.abs(X).max() * np.abs(A).max())
    s = 1j * 2 * np.pi * np.array([3.0, 40.0, 700.0])
    G = P.evaluate(s)
    R = np.stack([P.C @ np.linalg.solve(si * np.eye(2 * m) - A, P.B) + P.D for si in s])
    # the solve's own error: cond(sI - A) eps, relative to the largest entry
    assert np.max(np.abs(G - R)) <= 1e-9 * np.max(np.abs(R))


def test_implicit_a_needs_modal_data():
    from beamavc.lti.statespace import StateSpace

    with pytest.raises(ValueError, match="A=None only for a continuous modal"):
        StateSpace(None, np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 1)))


def test_plant_file_content_from_held_rows(tmp_path, monkeypatch):
    """Every key of the file equal (A formed for the file), the shapes the held rows
    with their DOFs; read back as such."""
    from beamavc.io.plant_export import write_npz
    from beamavc.io.plants import read_plant
    from beamavc.lti.plant import plant

    n = 40
    full = plant(LumpedBeam(n_elements=n), [1, n // 2], [n, n // 2], "velocity")
    write_npz(full, tmp_path / "full.npz")
    row_modes_models(monkeypatch)
    P = plant(LumpedBeam(n_elements=n), [1, n // 2], [n, n // 2], "velocity")
    write_npz(P, tmp_path / "rows.npz")
    a, b = np.load(tmp_path / "rows.npz"), np.load(tmp_path / "full.npz")
    assert set(a.files) - set(b.files) == {"mode_shape_dofs"}
    for k in b.files:
        if k == "mode_shapes":
            d = a["mode_shape_dofs"].astype(int)
            assert list(d) == [0, n // 2 - 1, n - 1]
            assert np.array_equal(a[k], b[k][d])
        elif k == "state_ordering":
            assert str(a[k]).startswith(str(b[k])[:-1])
        else:
            assert np.array_equal(a[k], b[k]), k
    back = read_plant(tmp_path / "rows.npz").system
    assert list(back.modes.dofs) == [0, n // 2 - 1, n - 1]
    assert np.array_equal(back.modes.rows([n - 1]), P.modes.rows([n - 1]))


def test_complete_shapes_needed_say_so_in_one_line():
    md = LumpedBeam(n_elements=10).modes()
    part = Modes(md.omega, md.shapes[[0, 9]], md.tip_dof, [0, 9])
    model = LumpedBeam(n_elements=10)
    with pytest.raises(ValueError, match="needs the complete mode shapes") as e:
        participation_factors(part, model.mass_matrix, np.ones(10))
    assert "\n" not in str(e.value)
    from beamavc.models.damping import ModalDamping

    with pytest.raises(ValueError, match="modal damping matrix .* needs the complete"):
        ModalDamping((0.01,)).matrix(model.mass_matrix, model.stiffness_matrix, part)
    from beamavc.control.secular import damping_is_proportional
    from beamavc.models.matrix import MatrixDamping, MatrixModel

    mm = MatrixModel(model.mass_matrix, model.stiffness_matrix,
                     damping=MatrixDamping(np.asarray(model.damping_matrix.toarray()
                                                      if hasattr(model.damping_matrix,
                                                                 "toarray")
                                                      else model.damping_matrix)))
    mp = mm.modes()
    rows = Modes(mp.omega, mp.shapes[[0, 9]], mp.tip_dof, [0, 9])
    with pytest.raises(ValueError, match="proportionality .* needs the complete"):
        damping_is_proportional(mm, rows)
    with pytest.raises(ValueError, match="damping ratios of a damping matrix"):
        mm.damping_ratios(rows)


def test_modal_plant_from_model_reads_held_rows(row_modes):
    from beamavc.control.modal_plant import ModalPlant

    model = LumpedBeam(n_elements=60)
    P = ModalPlant.from_model(model, [1, 30], [60], "velocity")
    assert row_modes == [3]
    full = model.modes()                          # no rows request: complete
    assert full.dofs is None
    assert np.array_equal(np.asarray(P.input_matrix), full.shapes[[0, 29]].T)
    assert np.array_equal(np.asarray(P.output_matrix), full.shapes[[59]])


def test_forming_the_implicit_a_past_the_memory_limit_says_so(monkeypatch, tmp_path):
    """The .npz file streams A (no limit reached); reading A, or the plant as plain
    data (JSON), past the memory limit is a one-line ResourceError naming the way out."""
    from beamavc._memory import ResourceError
    from beamavc.io.plant_export import plant_dict, write_npz
    from beamavc.lti.plant import plant

    P = plant(LumpedBeam(n_elements=600), 1, 600, "velocity")     # 1200 states: 11.5 MB A
    monkeypatch.setenv("BEAMAVC_MEMORY_LIMIT", "10MB")
    write_npz(P, tmp_path / "p.npz")
    assert P.__dict__["_A"] is None
    with pytest.raises(ResourceError, match="dense state matrix A of a modal plant of "
                                            "1200 states .* use the modal paths") as e:
        _ = P.A
    assert "\n" not in str(e.value)
    with pytest.raises(ResourceError, match="plain-data .* write a .npz"):
        plant_dict(P)
    monkeypatch.delenv("BEAMAVC_MEMORY_LIMIT")
    with np.load(tmp_path / "p.npz") as f:
        assert np.array_equal(f["A"], P.A)
