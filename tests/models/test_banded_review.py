"""The banded all-mode solve where a review found it weak: shifts equal to an eigenvalue
to the last bit (FE inverse iteration), NaN reaching the seam checks, a doubled Lanczos
mode below the seam, and 'auto' falling back to the dense path when a check fails.

Reference: the dense path of the same model (``method='dense'``)."""

from __future__ import annotations

import numpy as np
import pytest

from beamavc import FEBeam
from beamavc.models import banded_eigen as be


@pytest.mark.parametrize("n_elements", [8, 40, 150])
def test_fe_banded_modes_are_finite_and_the_dense_ones(n_elements):
    # these sizes gave dsbgv shifts that made the banded LU exactly singular: NaN rows
    m = FEBeam(n_elements=n_elements)
    n = m.n_dof
    tip = m.tip_dof
    got = m.banded_modes(n, np.array([0, tip]))
    ref = FEBeam(n_elements=n_elements).modes(method="dense")
    assert np.all(np.isfinite(got.omega)) and np.all(np.isfinite(got.shapes))
    lam, lam_ref = got.omega ** 2, ref.omega ** 2
    eps = np.finfo(float).eps
    # the upper modes' eigenvalues are Rayleigh quotients of the unfactored K: eps lambda_max
    np.testing.assert_array_less(np.abs(lam - lam_ref), 1e4 * eps * lam_ref.max())
    V, W = got.rows([tip])[0], ref.rows([tip])[0]
    gap = np.minimum(np.diff(lam_ref, prepend=-np.inf)[:], np.diff(lam_ref, append=np.inf))
    tol = 1e3 * eps * lam_ref.max() / gap * np.abs(ref.shapes).max(axis=0)
    assert np.all(np.abs(V - W) <= tol + 1e-12 * np.abs(W).max())


def test_the_seam_checks_see_nan_and_a_doubled_mode():
    banded = np.arange(1.0, 41.0)
    with pytest.raises(RuntimeError, match="not finite"):
        be.splice(banded, np.r_[banded[:9], np.nan], 5)
    with pytest.raises(RuntimeError, match="more than half its gap"):
        be.check_refined(banded, np.array([np.nan]), 2)

    class Low:                      # Lanczos that found mode 2 twice and missed mode 3
        omega = np.sqrt(np.r_[1.0, 2.0, 2.0 + 1e-9, 4.0, 5.0, np.arange(6.0, 14.0)])
        shapes = np.eye(40)[:, [0, 1, 1, 3, 4] + list(range(5, 13))]

    with pytest.raises(RuntimeError):
        be.spliced_modes(40, 20, np.array([39]), banded, 1.0, lambda k: Low,
                         lambda lam: (lam, np.zeros((1, lam.size))), mass=lambda X: X)


def test_auto_falls_back_to_the_dense_path_when_a_check_fails(monkeypatch):
    from beamavc import LumpedBeam

    m = LumpedBeam(n_elements=600)

    def broken(count, dofs):
        raise RuntimeError("banded all-mode solve: forced")

    monkeypatch.setattr(type(m), "banded_modes", lambda self, c, d: broken(c, d))
    md = m.modes(dofs=[599])
    assert md.complete and md.count == 600
    with pytest.raises(RuntimeError, match="forced"):
        LumpedBeam(n_elements=600).modes(method="banded", dofs=[599])


def test_rows_of_complete_modes_refuse_an_index_out_of_range():
    from beamavc import LumpedBeam

    md = LumpedBeam(n_elements=6).modes()
    with pytest.raises(ValueError, match="0..5"):
        md.rows([-1])
