"""The best-gain objective on a band of modes (:func:`~beamavc.control.best_damping_gain`).

The branches of the band's modes are followed on the secular equation
(:meth:`~beamavc.control.secular.SecularProblem.follow`): O(band x modes) per
gain instead of every closed-loop pole; :func:`~beamavc.control.best_damping_gain` checks every
pole once at the optimum (:data:`BAND_CHECK`). :func:`_auto_band` is the band
of the every-mode objective, :func:`_search` the search both objectives share.
"""

from __future__ import annotations

import numpy as np


class _Uncertified(Exception):
    """Newton on the secular equation did not converge (internal)."""


#: the automatic band of the every-mode objective: its lowest modes and its modes of the
#: smallest open-loop damping ratio, this many of each (see :func:`_auto_band`)
AUTO_BAND = 20


def _auto_band(loop, count: int):
    """The modes the best gain of *every* mode follows first (1-based), None for all.

    The smallest closed-loop damping of a structural loop is set by few modes: the
    lowest (where the feedback acts) and the least damped open-loop (Rayleigh
    damping: the few near sqrt(alpha / beta); a lumped beam's highest modes), of
    them the underdamped ones. :func:`~beamavc.control.best_damping_gain` follows
    their branches only (O(band x modes) per gain, not O(modes^2)) and checks every
    pole once at the optimum: when the smallest damping of every mode is the band's
    there, the band's best gain is the best gain of every mode (the objective on
    every mode is at most the band's at each gain and equal to it there); otherwise
    the band is widened and the search repeated.
    """
    if count <= 2 * AUTO_BAND:
        return None
    zeta = np.asarray(loop.displacement_plant.damping_ratios, dtype=float)[:count]
    least = np.argsort(zeta, kind="stable")[:AUTO_BAND]
    band = (set(range(AUTO_BAND)) | {int(k) for k in least}) & set(
        np.flatnonzero(zeta < 1.0).tolist())
    # (an overdamped mode's real poles have damping 1; two that meet on the real axis
    # leave it as a pair the branch continuation cannot follow: checked at the optimum)
    return tuple(sorted(k + 1 for k in band)) or None


#: largest difference [-] between the band objective's smallest damping at the best gain
#: and that of the full pole set there (else :func:`~beamavc.control.best_damping_gain`
#: widens the band or runs on all poles)
BAND_CHECK = 1e-8


class _BandObjective:
    """The best-gain objective on the branches of its modes only (secular equation).

    ``objective(log g)`` = minus the smallest damping ratio of the chosen
    modes' closed-loop poles, each followed along the gain from its open-loop
    pole (:meth:`SecularProblem.follow`): the branch of mode k *is* mode k, no
    matching step, O(chosen modes x modes) per Newton step. Each gain
    continues from the nearest gain already solved.
    """

    def __init__(self, sec, chosen, count):
        self.sec = sec
        self.modes = np.arange(count) if chosen is None else np.asarray(chosen, int) - 1
        self.solved = {}                       # g -> delta
        self.oidx = None
        self.failed = False

    def __call__(self, logg: float) -> float:
        g = float(np.exp(logg))
        delta = self.delta(g)
        if delta is None:
            self.failed = True
            raise _Uncertified
        s = self.sec.roots(delta, self.oidx)
        with np.errstate(all="ignore"):
            zeta = np.where(np.abs(s) > 0, -s.real / np.abs(s), 0.0)
        return -float(np.min(zeta))

    def delta(self, g: float):
        if self.oidx is None:
            start = self.sec.branch_start(self.modes)
            if start is None:
                return None
            self.solved[0.0], self.oidx = start
        if g in self.solved:
            return self.solved[g]
        known = np.array(sorted(self.solved))
        below = known[known <= g]
        g0 = float(below[-1]) if below.size else 0.0
        above = known[known > g]
        if above.size and g0 > 0 and np.log(above[0] / g) < np.log(g / g0):
            g0 = float(above[0])                  # nearer from above (continue down)
        d = self.sec.follow(self.solved[g0], self.oidx, g0, g)
        if d is not None:
            self.solved[g] = d
        return d


def _search(objective, lo: float, hi: float, crit):
    """Maximise the smallest damping over (lo, hi): grid in log g, then a bounded search.

    Returns (gain, degenerate, at_stability_limit, objective value) or None
    when the objective gives up (:class:`_BandObjective` not converging).
    """
    from scipy.optimize import minimize_scalar

    try:
        grid = np.linspace(np.log(lo), np.log(hi), 26)[:-1]
        vals = np.array([objective(t) for t in grid])
        i = int(np.argmin(vals))
        a = grid[max(i - 1, 0)]
        # above the last grid point the bracket runs up to (just below) the critical gain
        b = grid[i + 1] if i + 1 < grid.size else np.log(hi) + np.log1p(-1e-6)
        if b > a:
            res = minimize_scalar(objective, bounds=(a, b), method="bounded",
                                  options={"xatol": XATOL})
            t, v = (res.x, res.fun) if res.fun <= vals[i] else (grid[i], vals[i])
        else:
            t, v = grid[i], vals[i]
    except _Uncertified:
        return None
    g = float(np.exp(t))
    # the optimum at the bottom of the search: the objective falls from zero gain on
    degenerate = bool(i == 0 and t <= grid[0] + 0.5 * (grid[1] - grid[0]))
    limit = bool(crit.gain is not None and t > grid[-1] + 0.5 * (np.log(hi) - grid[-1]))
    return g, degenerate, limit, float(v)


#: tolerance of the bounded search of the best gain, in log g [-]
XATOL = 1e-5

