"""Root locus of the loop gain: closed-loop poles vs T_D, adaptive and tracked.

With a continuous modal plant (proportional damping) the poles are followed
along the gain by continuation on the secular equation of the loop
(:mod:`beamavc.control.secular`: a predictor from the last two gains, Newton
on every root, the Aberth iteration where two roots would merge, each set
certified complete): O(modes) per pole and gain, and every column of the
result is one branch by construction (``path`` 'secular'). A small loop (up to
:data:`~beamavc.control.secular.STACKED_STATES` states) solves all gains at once
instead - one stacked dense eigenvalue call starts Newton on the secular
equation for every root of every gain together, each gain certified as in the
continuation - and its columns are matched from gain to gain (nearest pole, the
assignment where two claim the same; also 'secular'). Otherwise (sampled
loops, or when the certificate fails) they are the eigenvalues of the
closed-loop state matrix at each gain (``path`` 'full eigenvalues'; no
characteristic polynomial is formed either way). The gain grid is refined
wherever a pole moves by more than ``tol`` (relative) between two gains,
and every imaginary-axis crossing gain of the frequency method is included,
so no crossing is missed. On the dense path poles are tracked from gain to
gain by a minimum total-distance assignment (the nearest-pole matching, found
for all gains at once, where it is one-to-one: it is then such an assignment).
"""

from __future__ import annotations

import numpy as np

from ..._blas import small_problem
from ..loop import as_loop
from .modal_damping import match
from .results import RootLocus

__all__ = ["RootLocus", "root_locus"]


@small_problem
def root_locus(model, actuator: int = 1, sensor: int | None = None,
               quantity: str | None = None, kp: float = 0.0,
               sample_time: float | None = None, delay_samples: int = 0, *,
               controller=None, gains=None, include=(), max_gain: float | None = None,
               n_points: int = 60, max_points: int = 800, tol: float = 0.05,
               discretisation: str = "tustin", n_modes: int | None = None,
               sensor_type: str | None = None) -> RootLocus:
    """Closed-loop poles over a gain range (adaptive in gain, poles tracked).

    Any loop: for a MIMO :class:`~beamavc.control.FeedbackLoop` the gain is a
    common multiplier g of its whole controller (``K -> g K``) and the poles
    are the eigenvalues of the assembled closed loop at each g.

    Parameters
    ----------
    model : LumpedBeam or FeedbackLoop
    gains : array_like, optional
        Gains to include (>= 0); the grid is still refined between them.
    include : sequence of float
        Gains that are always part of the grid (e.g. the current gain).
    max_gain : float, optional
        Upper end of the default grid (default 3 x the critical gain, or
        1e3 / max|L0| when the loop is stable for every gain).
    n_points : int
        Points of the initial geometric grid.
    max_points : int
        Cap on the refined grid.
    tol : float
        Refine where a pole moves more than ``tol`` times its distance
        scale between neighbouring gains.
    """
    from ..._validation import check_array, check_int, check_positive
    from ..loop import mimo_loop_of  # MIMO loops: K -> g K
    from .margins import critical_gain
    from .modal_damping import quantity_argument

    sensor_type = quantity_argument(quantity, sensor_type)
    from ..pair import as_pair

    pair = as_pair(model)
    if pair is not None:                 # a (plant, controller) pair: u = w - g K y
        from ..pair import loop_kernel

        loop = None
        K = loop_kernel(pair)[0]
        mimo = None
    else:
        mimo = mimo_loop_of(model, actuator, sensor, controller, kp=kp, sensor_type=sensor_type,
                        sample_time=sample_time, delay_samples=delay_samples,
                        discretisation=discretisation, n_modes=n_modes)
    if pair is not None:
        pass
    elif mimo is not None:
        loop = mimo
    else:
        loop = as_loop(model, kp=kp, controller=controller, actuator=actuator,
                       sensor=sensor, quantity=sensor_type, sample_time=sample_time,
                       delay_samples=delay_samples, discretisation=discretisation,
                       n_modes=n_modes)
    n_points = check_int("n_points", n_points, 2)
    max_points = check_int("max_points", max_points, n_points)
    tol = check_positive("tol", tol)
    K = K if pair is not None else loop.algebra()
    crit = critical_gain(pair if pair is not None else loop)
    scale = K.gain_scale()
    if gains is None:
        if max_gain is None:
            gmax = 3.0 * crit.gain if crit.gain else 1e3 * scale
        else:
            gmax = _bounded_gain("max_gain", check_positive("max_gain", max_gain), scale,
                                 parts_unit(loop))
        g = np.geomspace(min(1e-3 * scale, gmax * 1e-4), gmax, n_points)
    else:
        g = np.atleast_1d(check_array("gains", gains, "finite numbers >= 0", finite=False))
        if g.size == 0 or not np.all(np.isfinite(g)) or np.any(g < 0):
            raise ValueError(f"gains must be finite numbers >= 0, got {gains!r}")
        gmax = _bounded_gain("gains", float(g.max()), scale, parts_unit(loop))
    extra = [c for c, _ in crit.crossings if c <= gmax]
    extra += [_bounded_gain("include", float(x), scale, "" if pair is not None else
                            parts_unit(loop))
              for x in np.atleast_1d(check_array("include", include, "gains >= 0",
                                                 finite=False)).ravel()
              if np.isfinite(x) and x >= 0]
    if crit.gain:
        extra.append(crit.gain)
    g = np.unique(np.concatenate([[0.0], g, extra]))
    if pair is not None:
        meta = {"critical": crit, "sample_time": None, "gain_name": "gain",
                "gain_unit": "-"}
        done = None
    elif loop.is_mimo:
        names_in, names_out = loop.channel_names
        meta = {"critical": crit, "sample_time": loop.sample_time, "gain_name": "gain",
                "gain_unit": "-", "actuator_channels": names_in,
                "sensor_channels": names_out}
        done = None
    else:
        parts = loop.gain_split
        meta = {"critical": crit, "sample_time": loop.sample_time,
                "gain_name": parts.gain_name, "gain_unit": parts.gain_unit}
        done = _secular_locus(K, g, max_points, tol, scale)
    if done is not None:
        gs, poles = done
        return RootLocus(gains=gs, poles=poles, path="secular", **meta)
    cache = {float(x): K.poles(float(x)) for x in g}
    ref = np.abs(cache[0.0])
    floor = max(np.median(ref) * 1e-3, 1e-9) if ref.size else 1.0
    while len(cache) < max_points:
        gs = np.array(sorted(cache))
        bad = _refine_mask(_tracked(gs, cache), gs, tol, floor)
        if bad.size == 0:
            break
        bad = bad[: max_points - len(cache)]
        for i in bad:
            a, b = gs[i], gs[i + 1]
            mid = np.sqrt(a * b) if a > 0 else b / 10.0 if b > 10 * scale * 1e-6 else b / 2
            cache[float(mid)] = K.poles(float(mid))
    gs = np.array(sorted(cache))
    return RootLocus(gains=gs, poles=_tracked(gs, cache), **meta)


#: largest gain of a locus relative to the loop's gain scale: beyond, the closed-loop
#: matrix overflows (max_gain = 1e308 ended in an IndexError)
MAX_GAIN_RATIO = 1e15


def parts_unit(loop) -> str:
    try:
        return loop.gain_split.gain_unit
    except AttributeError:  # pragma: no cover
        return ""


def _bounded_gain(name: str, g: float, scale: float, unit: str = "") -> float:
    """``g`` if at most :data:`MAX_GAIN_RATIO` times the gain scale; ValueError naming ``name``."""
    limit = MAX_GAIN_RATIO * scale
    if not g <= limit:
        u = f" {unit}" if unit else ""
        raise ValueError(f"{name} must be <= {limit:.3g}{u} ({MAX_GAIN_RATIO:g} times the "
                         f"loop's gain scale {scale:.3g}{u}), got {g:g}")
    return g


def _refine_mask(tracked, gs, tol, floor):
    step = np.abs(np.diff(tracked, axis=0)) / (np.abs(tracked[:-1]) + floor)
    return np.flatnonzero((step.max(axis=1) > tol) & (np.diff(gs) > 1e-9 * gs[1:]))


def _secular_locus(K, g, max_points, tol, scale):
    """The locus by continuation on the secular equation, or None when it does not apply.

    The same grid and refinement rule as the dense path; a gain inserted
    between two others continues from the lower one, so every column stays
    one branch (no assignment step).
    """
    from ..secular import STACKED_STATES, secular_problem

    sec, _ = secular_problem(K)
    if sec is None:
        return None
    if sec.n <= STACKED_STATES:
        return _stacked_locus(sec, g, max_points, tol, scale)
    path = sec.locus(g)
    if path is None:
        return None
    cache = {float(x): p for x, p in zip(g, path)}

    def roots(x):
        return sec.roots(*cache[x])

    ref = np.abs(roots(0.0))
    floor = max(np.median(ref) * 1e-3, 1e-9) if ref.size else 1.0
    while len(cache) < max_points:
        gs = np.array(sorted(cache))
        tracked = np.array([roots(float(x)) for x in gs])
        bad = _refine_mask(tracked, gs, tol, floor)
        if bad.size == 0:
            break
        for i in bad[: max_points - len(cache)]:
            a, b = gs[i], gs[i + 1]
            mid = np.sqrt(a * b) if a > 0 else b / 10.0 if b > 10 * scale * 1e-6 else b / 2
            step = sec.locus(np.array([a, mid]), start=cache[float(a)])
            if step is None:
                return None
            cache[float(mid)] = step[-1]
    gs = np.array(sorted(cache))
    tracked = np.array([roots(float(x)) for x in gs])
    first = tracked[0]
    order = np.lexsort((first.imag, first.real))
    return gs, tracked[:, order]


def _stacked_locus(sec, g, max_points, tol, scale):
    """The locus of a small secular problem: the certified roots of all gains at once
    (:meth:`~beamavc.control.secular.SecularProblem.stacked_poles`, one stacked dense
    eigenvalue call + Newton on the secular equation), columns tracked from gain to
    gain (:func:`_tracked`), the grid refined by the rule of the continuation path
    (each round of new gains in one call); None when a gain does not certify."""

    def solve(gains):
        delta, oidx, ok = sec.stacked_poles(gains)
        s = sec.roots(delta, oidx)
        for k in np.flatnonzero(~ok):            # the per-gain path (Aberth, continuation)
            p = sec.poles(float(gains[k]))
            if p is None:
                return None
            s[k] = sec.roots(*p)
        return s

    g = np.asarray(g, dtype=float)
    rows = solve(g)
    if rows is None:
        return None
    cache = {float(x): r for x, r in zip(g, rows)}
    ref = np.abs(cache[0.0])
    floor = max(np.median(ref) * 1e-3, 1e-9) if ref.size else 1.0
    while len(cache) < max_points:
        gs = np.array(sorted(cache))
        bad = _refine_mask(_tracked(gs, cache), gs, tol, floor)[: max_points - len(cache)]
        if bad.size == 0:
            break
        a, b = gs[bad], gs[bad + 1]
        mid = np.where(a > 0, np.sqrt(a * b),
                       np.where(b > 10 * scale * 1e-6, b / 10.0, b / 2))
        rows = solve(mid)
        if rows is None:
            return None
        cache.update({float(x): r for x, r in zip(mid, rows)})
    gs = np.array(sorted(cache))
    return gs, _tracked(gs, cache)


def _tracked(gs, cache) -> np.ndarray:
    """The poles of every gain, columns as branches: the first gain's sorted by (real,
    imag), each next gain's matched to the last by :func:`~.modal_damping.match` (a
    minimum total-distance assignment, as :func:`~.modal_damping.track`). Where every
    pole's nearest pole at the next gain is a different one, that nearest matching is
    such an assignment (each pair costs its row's minimum, a lower bound of any
    assignment): it is found for all gains at once."""
    raw = np.array([cache[float(x)] for x in gs])
    G, n = raw.shape
    first = raw[0]
    order = np.lexsort((first.imag, first.real))
    nxt = np.zeros((max(G - 1, 0), n), int)
    unique = np.zeros(max(G - 1, 0), bool)
    step = max(1, 2 ** 18 // max(n * n, 1))                  # (gains x n x n) in blocks
    for c0 in range(0, G - 1, step):
        c1 = min(c0 + step, G - 1)
        with np.errstate(invalid="ignore"):
            d = np.abs(raw[c0:c1, :, None] - raw[c0 + 1:c1 + 1, None, :])
        nxt[c0:c1] = np.argmin(d, axis=2)
        unique[c0:c1] = np.all(np.sort(nxt[c0:c1], axis=1) == np.arange(n), axis=1)
    finite = np.all(np.isfinite(raw), axis=1)
    out = np.empty_like(raw)
    out[0] = first[order]
    perm = order
    for k in range(G - 1):
        if unique[k] and finite[k] and finite[k + 1]:
            perm = nxt[k][perm]
        else:                                                 # conflicts: the assignment
            perm = match(out[k], raw[k + 1])[1]
        out[k + 1] = raw[k + 1][perm]
    return out
