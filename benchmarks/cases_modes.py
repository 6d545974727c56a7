"""Modal analysis cases (issue: core model)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from _harness import Result, best_time, case

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference import lumped_fundamental_mp

from beamavc import LumpedBeam


def _fundamental_reference(N: int) -> float:
    return math.sqrt(float(lumped_fundamental_mp(N, dps=25, iterations=16)))


@case("modes_n100000", quick=True)
def modes_n100000(quick: bool) -> Result:
    """Lowest 10 modes at N = 100,000 (sparse shift-invert with the exact flexibility)."""
    N = 100_000

    def ours():
        return LumpedBeam(n_elements=N).modes(10).omega

    t, w = best_time(ours, repeat=2 if quick else 5, min_time=0.0)
    ref = _fundamental_reference(N) if not quick else None
    err = abs(w[0] - ref) / ref if ref else None
    return Result(t, err, extra={"n_modes": 10, "fundamental_hz": w[0] / (2 * math.pi)})


@case("modes_n2000", quick=True)
def modes_n2000(quick: bool) -> Result:
    """Lowest 10 modes at N = 2000: ours vs dense scipy.linalg.eigh(K, M)."""
    import scipy.linalg as sla

    N = 2000
    ref = _fundamental_reference(N)

    def ours():
        return LumpedBeam(n_elements=N).modes(10).omega

    model = LumpedBeam(n_elements=N)
    K, M = model.stiffness_matrix.toarray(), model.mass_matrix.toarray()

    def peer():
        return np.sqrt(sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 9]))

    t_ours, w_ours = best_time(ours, repeat=5)
    t_peer, w_peer = best_time(peer, repeat=1 if quick else 3, min_time=0.0)
    # and all modes, dense, for the record (ours: SVD route)
    t_all, w_all = best_time(lambda: LumpedBeam(n_elements=N).modes(method="dense").omega,
                             repeat=1, min_time=0.0)
    return Result(t_ours, abs(w_ours[0] - ref) / ref, "scipy.linalg.eigh (dense, K, M)",
                  t_peer, abs(w_peer[0] - ref) / ref,
                  extra={"ours_all_modes_dense_s": t_all,
                         "ours_all_modes_dense_error": abs(w_all[0] - ref) / ref})
