"""Control analyses at scale and at N = 10 (issue 28 items 1-3).

Best damping gain: ours is ``best_damping_gain`` with the objective on the band
of modes (its branches followed on the secular equation, every pole checked
once at the result); the peer is the same search with the objective on *every*
closed-loop pole at each gain (the path before issue 28: all poles, matched to
the modes by assignment), on the same loop in the same run. ours_error /
peer_error: |ln(g_ours / g_peer)| (the bounded search stops within xatol =
1e-5 in ln g) and the difference of the smallest damping ratios is recorded as
``damping_difference``.

CLI cases time ``beamavc margin`` / ``beamavc rlocus`` in a subprocess (start-up
included) against the issue's target; there is no peer.

N = 10: critical gain, margins at a gain and a root locus against python-control's
``stability_margins`` and ``root_locus_map`` on the same loop (its state space
exported by ``plant(...).to_control()``); errors against our dense-eigenvalue /
frequency-method values (python-control's gain margin vs our critical gain). Ours and
the peer are called in turn (best of each): on a shared machine both see the same load.
"""

from __future__ import annotations

import subprocess
import sys
import time
import warnings
from pathlib import Path

from _harness import Result, best_times_interleaved, case

ROOT = Path(__file__).resolve().parent.parent


def _full_pole_best(loop, chosen):
    """The peer: the objective on every pole at each gain (band path switched off)."""
    from beamavc.control.analysis import margins as M

    class Off:
        def __init__(self, *a):
            pass

        def __call__(self, t):
            raise M._Uncertified

    orig = M._BandObjective
    M._BandObjective = Off
    try:
        return M.best_damping_gain(loop, damping_modes=chosen)
    finally:
        M._BandObjective = orig


def _best_case(loop, chosen) -> Result:
    import numpy as np

    from beamavc.control import _secular_shared, critical_gain
    from beamavc.control.analysis.margins import best_damping_gain

    crit = critical_gain(loop)
    t = time.perf_counter()
    b = best_damping_gain(loop, damping_modes=chosen, critical=crit)
    ours_s = time.perf_counter() - t
    _secular_shared.forget()       # the peer from scratch too (no roots of ours shared)
    loop = loop.with_gain(1.0)
    t = time.perf_counter()
    d = _full_pole_best(loop, chosen)
    peer_s = time.perf_counter() - t
    err = abs(float(np.log(b.gain / d.gain)))
    return Result(ours_s, err, "objective on every pole (assignment)", peer_s, err,
                  {"best_gain": b.gain, "peer_best_gain": d.gain,
                   "damping_difference": abs(b.min_damping - d.min_damping),
                   "states": 2 * int(loop.displacement_plant.modes.count)})


@case("best_damping_gain_n300", quick=False)
def best_damping_gain_n300(quick: bool = False) -> Result:
    from beamavc import LumpedBeam
    from beamavc.control import FeedbackLoop, VelocityFeedback

    loop = FeedbackLoop(LumpedBeam(n_elements=300), VelocityFeedback(1.0), 1, 300, "velocity")
    return _best_case(loop, 10)


@case("best_damping_gain_n1000", quick=False)
def best_damping_gain_n1000(quick: bool = False) -> Result:
    from beamavc import LumpedBeam
    from beamavc.control import FeedbackLoop, VelocityFeedback

    loop = FeedbackLoop(LumpedBeam(n_elements=1000), VelocityFeedback(1.0), 1, 1000,
                        "velocity")
    return _best_case(loop, 10)


@case("best_damping_gain_n10000", quick=False)
def best_damping_gain_n10000(quick: bool = False) -> Result:
    """N = 10^4, every mode kept, the objective on the lowest 10 modes (the CLI's default
    band); the critical gain first (timed apart, ``critical_gain_s``), as ``beamavc
    margin`` does. No peer at this size (the objective on all 2 x 10^4 poles at each of
    ~40 gains); ours_error: the smallest damping of the band at the best gain against
    that of every certified pole there (the check the result passed), absolute."""
    import numpy as np

    from beamavc import LumpedBeam
    from beamavc.control import FeedbackLoop, VelocityFeedback, critical_gain
    from beamavc.control.analysis.margins import best_damping_gain

    model = LumpedBeam(n_elements=10_000)
    loop = FeedbackLoop(model, VelocityFeedback(1.0), 1, 10_000, "velocity")
    t = time.perf_counter()
    _ = loop.displacement_plant
    modes_s = time.perf_counter() - t
    t = time.perf_counter()
    crit = critical_gain(loop)
    crit_s = time.perf_counter() - t
    t = time.perf_counter()
    b = best_damping_gain(loop, damping_modes=10, critical=crit)
    ours_s = time.perf_counter() - t
    band = [r.closed_damping for r in b.analysis.modes if r.mode <= 10]
    err = abs(float(np.min(band)) - b.min_damping)
    return Result(ours_s, err, None, None, None,
                  {"best_gain": b.gain, "min_damping": b.min_damping, "modes_s": modes_s,
                   "critical_gain_s": crit_s, "critical_gain": crit.gain, "states": 20_000})


@case("best_damping_gain_fe_patch", quick=False)
def best_damping_gain_fe_patch(quick: bool = False) -> Result:
    """FE N = 20 with a self-sensing patch 1-6 cm: the mesh is refined to 100 elements
    (400 states); the objective on the default band (10 modes)."""
    from beamavc import FEBeam
    from beamavc.control import FeedbackLoop, VelocityFeedback
    from beamavc.transducers import PiezoPatch

    p = PiezoPatch(0.01, 0.06)
    loop = FeedbackLoop(FEBeam(n_elements=20), VelocityFeedback(1.0), p, p, "velocity")
    return _best_case(loop, 10)


def _cli(args: list[str]) -> tuple[float, float]:
    """(wall, CPU) seconds of ``beamavc ARGS`` in a subprocess (CPU: user + system of
    the child, which a loaded host does not inflate the way it inflates the wall time)."""
    import os
    import resource

    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), OPENBLAS_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "beamavc", *args], check=True, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _cli_case(args: list[str], target_s: float) -> Result:
    wall, cpu = _cli(args)
    return Result(wall, None, None, None, None, {"target_s": target_s, "cpu_s": cpu})


@case("margin_cli_n1000", quick=False)
def margin_cli_n1000(quick: bool = False) -> Result:
    """``beamavc margin -N 1000`` end to end (target <= 2 s)."""
    return _cli_case(["margin", "-N", "1000"], 2.0)


@case("margin_cli_n10000", quick=False)
def margin_cli_n10000(quick: bool = False) -> Result:
    """``beamavc margin -N 10000`` end to end (target <= 15 s)."""
    return _cli_case(["margin", "-N", "10000"], 15.0)


@case("rlocus_cli_n1000", quick=False)
def rlocus_cli_n1000(quick: bool = False) -> Result:
    """``beamavc rlocus -N 1000`` end to end (target <= 10 s)."""
    return _cli_case(["rlocus", "-N", "1000"], 10.0)


def _n10():
    from beamavc import LumpedBeam
    from beamavc.control import FeedbackLoop, VelocityFeedback
    from beamavc.lti.plant import plant

    model = LumpedBeam(n_elements=10)
    loop = FeedbackLoop(model, VelocityFeedback(1.0), 1, 10, "velocity")
    return model, loop, plant(model, 1, 10, "velocity").to_control()


@case("critical_gain_n10_vs_control", quick=True)
def critical_gain_n10_vs_control(quick: bool = False) -> Result:
    """Critical gain at N = 10 (model built beforehand, each call on a fresh loop) vs
    python-control's stability_margins gain margin of the same plant."""
    import control

    from beamavc.control import FeedbackLoop, VelocityFeedback, critical_gain

    model, _, sys_c = _n10()
    model.modes()

    def ours():
        return critical_gain(FeedbackLoop(model, VelocityFeedback(1.0), 1, 10, "velocity"))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ours_s, res, peer_s, gm = best_times_interleaved(
            ours, lambda: control.stability_margins(sys_c)[0], repeat=40)
    err = abs(res.gain - res.eigenvalue_gain) / res.gain
    return Result(ours_s, err, "control.stability_margins", peer_s,
                  abs(float(gm) - res.gain) / res.gain, {"critical_gain": res.gain})


@case("margins_n10_vs_control", quick=True)
def margins_n10_vs_control(quick: bool = False) -> Result:
    """Gain and phase margins at T_D = 1 (N = 10) vs python-control's stability_margins."""
    import control

    from beamavc.control import FeedbackLoop, VelocityFeedback, all_margins

    model, _, sys_c = _n10()
    model.modes()

    def ours():
        return all_margins(FeedbackLoop(model, VelocityFeedback(1.0), 1, 10, "velocity"))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ours_s, m, peer_s, pm = best_times_interleaved(
            ours, lambda: control.stability_margins(sys_c), repeat=40)
    gm_err = abs(float(pm[0]) - m.gain_margin) / m.gain_margin
    return Result(ours_s, None, "control.stability_margins", peer_s, gm_err,
                  {"gain_margin": m.gain_margin, "phase_margin_deg": m.phase_margin_deg,
                   "control_gain_margin": float(pm[0]),
                   "control_phase_margin_deg": float(pm[1])})


@case("root_locus_n10_vs_control", quick=True)
def root_locus_n10_vs_control(quick: bool = False) -> Result:
    """Root locus on 200 gains at N = 10 vs python-control's root_locus_map on the same
    gains; errors: largest relative distance of the poles to numpy's dense eigenvalues of
    the closed-loop state matrix at 5 of the gains."""
    import control
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    from beamavc.control import FeedbackLoop, VelocityFeedback, critical_gain, root_locus

    model, loop, sys_c = _n10()
    model.modes()
    gains = np.geomspace(1e-3, 3.0, 200) * critical_gain(loop).gain

    def ours():
        return root_locus(FeedbackLoop(model, VelocityFeedback(1.0), 1, 10, "velocity"),
                          gains=gains, max_points=gains.size + 20)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ours_s, rl, peer_s, pd = best_times_interleaved(
            ours, lambda: control.root_locus_map(sys_c, gains), repeat=10)
    K = loop.kernel
    peer_poles = np.asarray(pd.loci)

    def err(at_gain, poles):
        dense = np.linalg.eigvals(K.state_matrix(at_gain))
        c = np.abs(poles[:, None] - dense[None, :])
        r, k = linear_sum_assignment(c)
        return float(np.max(c[r, k] / np.maximum(np.abs(dense[k]), 1.0)))

    pick = np.linspace(0, gains.size - 1, 5).astype(int)
    ours_e = max(err(float(gains[i]), rl.poles[np.argmin(np.abs(rl.gains - gains[i]))])
                 for i in pick)
    peer_e = max(err(float(gains[i]), peer_poles[i]) for i in pick)
    return Result(ours_s, ours_e, "control.root_locus_map", peer_s, peer_e,
                  {"n_gains": int(rl.gains.size), "path": rl.path})
