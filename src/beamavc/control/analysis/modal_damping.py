"""Closed-loop poles matched to the structural modes: the modal damping table.

Shared by :class:`~beamavc.control.FeedbackLoop` and
the MIMO loops (any loop with a modal
``displacement_plant``, ``is_sampled`` and ``sample_time``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._display import ResultTable, displayed
from ...lti import stability

__all__ = ["LoopAnalysis", "ModeDamping", "analyse_poles", "match", "quantity_argument",
           "track"]


@dataclass(frozen=True)
class ModeDamping:
    """Open- vs closed-loop natural frequency and damping ratio of one mode.

    Frequencies are undamped natural frequencies |lambda| / 2 pi [Hz],
    damping ratios -Re(lambda) / |lambda| [-].
    """

    mode: int
    open_hz: float
    open_damping: float
    closed_hz: float
    closed_damping: float

    @property
    def added_damping(self) -> float:
        """closed_damping - open_damping [-]."""
        return self.closed_damping - self.open_damping


def _loopanalysis_summary(r) -> list:
    return [
        ("stable", r.stable),
        ("growth_rate", r.growth_rate),
        ("unstable_modes", r.unstable_modes),
        ("n_modes", len(r.modes)),
        ("extra_poles", len(r.extra_poles)),
    ]


@displayed(_loopanalysis_summary, table=lambda r: r.table())
@dataclass(frozen=True)
class LoopAnalysis:
    """Result of :meth:`FeedbackLoop.analysis`.

    Attributes
    ----------
    modes : tuple of ModeDamping
        One row per structural mode (1-based ``mode``).
    stable : bool
        True if every closed-loop pole (including controller and delay
        states) is strictly inside the stability region.
    growth_rate : float
        Largest real part of the closed-loop poles [1/s] (for a sampled loop
        ln|z|_max / Ts); > 0 means the loop is unstable.
    unstable_modes : tuple of int
        Modes whose closed-loop pole is unstable (1-based).
    extra_poles : ndarray
        Closed-loop poles not matched to a structural mode (controller,
        delay), as s [rad/s] (for sampled loops s = ln(z) / Ts).
    """

    modes: tuple[ModeDamping, ...]
    stable: bool
    growth_rate: float
    unstable_modes: tuple[int, ...]
    extra_poles: np.ndarray

    def to_dict(self) -> dict:
        """JSON-ready summary (extra poles as [real, imag] pairs)."""
        return {"stable": self.stable, "growth_rate": self.growth_rate,
                "unstable_modes": list(self.unstable_modes), "modes": self.table(),
                "extra_poles": [[float(p.real), float(p.imag)] for p in self.extra_poles]}

    def table(self) -> ResultTable:
        """One row per mode (a list of dicts that prints as a table; ``.to_pandas()``)."""
        return ResultTable([{"mode": r.mode, "open_hz": r.open_hz,
                             "open_damping": r.open_damping, "closed_hz": r.closed_hz,
                             "closed_damping": r.closed_damping,
                             "added_damping": r.added_damping} for r in self.modes],
                           title="modal damping, open vs closed loop")


def _to_s(loop, poles: np.ndarray) -> np.ndarray:
    if loop.is_sampled:
        return stability.z_to_s(poles, loop.sample_time)
    return poles.astype(complex)


def analyse_poles(loop, poles: np.ndarray) -> LoopAnalysis:
    """Match closed-loop poles to the structural modes (assignment on distance).

    ``loop`` needs ``displacement_plant`` (modal, with ``modes`` and
    ``damping_ratios``), ``is_sampled`` and ``sample_time``: a
    :class:`~beamavc.control.FeedbackLoop` or a
    a MIMO loop.
    """
    P = loop.displacement_plant
    w = np.asarray(P.modes.omega)
    z = np.asarray(P.damping_ratios)
    # the same poles of the same modes again (``margin``: the best gain's analysis, then
    # the operating gain's, the same gain): the last result (a copy of its array)
    key = (w.tobytes(), z.tobytes(), bool(loop.is_sampled), loop.sample_time,
           np.asarray(poles).dtype.str, np.asarray(poles).tobytes())
    global _LAST
    last = _LAST
    if last is not None and last[0] == key:
        return _copied(last[1])
    out = _analyse(loop, poles, w, z)
    _LAST = (key, out)
    return _copied(out)


#: (key, LoopAnalysis) of the last :func:`analyse_poles` call
_LAST = None


def _copied(an: LoopAnalysis) -> LoopAnalysis:
    """``an`` with its own copy of ``extra_poles`` (the memo keeps the original)."""
    from dataclasses import replace

    return replace(an, extra_poles=an.extra_poles.copy())


def _analyse(loop, poles, w, z) -> LoopAnalysis:
    """:func:`analyse_poles` (not memoised)."""
    ol = stability.modal_poles(w, z)
    s = _to_s(loop, poles)
    upper = np.flatnonzero(s.imag >= -1e-12 * np.abs(s))
    cand = s[upper]
    if loop.is_sampled:  # compare on the unit circle (aliasing)
        Ts = loop.sample_time
        zc, zo = poles.astype(complex)[upper], np.exp(ol * Ts)    # zc = exp(cand Ts)
        zc = zc.real + 1j * np.abs(zc.imag)
        zo = zo.real + 1j * np.abs(zo.imag)
        rows, cols = match(zo, zc)
    else:
        rows, cols = match(ol, cand, np.maximum(np.abs(ol), 1e-300))
    rows_out = []
    matched = set()
    growth = stability.growth_rate(poles, loop.sample_time)
    for i, j in zip(rows, cols):
        lam = cand[j]
        if loop.is_sampled and np.isfinite(lam):  # the branch of ln(z)/Ts nearest the mode
            ws = 2 * np.pi / loop.sample_time
            opts = [lam, np.conj(lam)]
            opts = [o + 1j * ws * np.round((ol[i].imag - o.imag) / ws) for o in opts]
            lam = min(opts, key=lambda o: abs(o - ol[i]))
        matched.add(upper[j])
        rows_out.append(ModeDamping(
            mode=int(i + 1), open_hz=float(w[i] / (2 * np.pi)), open_damping=float(z[i]),
            closed_hz=float(abs(lam) / (2 * np.pi)),
            closed_damping=1.0 if np.isinf(lam.real)          # delay pole z = 0
            else float(-lam.real / abs(lam)) if abs(lam) else 0.0))
    rows_out.sort(key=lambda r: r.mode)
    # the conjugate partners of matched poles are not "extra"
    extra = []
    used = np.zeros(s.size, bool)
    used[list(matched)] = True
    for idx in np.flatnonzero(~used):
        lam = s[idx]
        if lam.imag < -1e-12 * abs(lam):
            partner = np.flatnonzero(used & (np.abs(s - np.conj(lam)) <= 1e-9 * max(abs(lam), 1)))
            if partner.size:
                continue
        extra.append(lam)
    stable = stability.is_stable(poles, loop.sample_time, stability.LOOP_MARGIN)
    unstable = tuple(r.mode for r in rows_out if r.closed_damping < 0)
    return LoopAnalysis(modes=tuple(rows_out), stable=bool(stable), growth_rate=float(growth),
                        unstable_modes=unstable, extra_poles=np.array(extra, dtype=complex))


def unstable_modes(loop, poles: np.ndarray) -> tuple[int, ...]:
    """``analyse_poles(loop, poles).unstable_modes`` without the whole matching when
    it cannot change them (a continuous loop matched by nearest neighbours).

    :func:`match` keeps the nearest closed-loop pole of every mode that claims it
    alone and resolves only the others greedily among the poles not kept; when each
    unstable pole (upper half-plane, Re s > 0) is kept by the mode that claims it
    alone, those modes are the unstable ones whatever the greedy step does
    (O(n log n) instead of its O(rounds x n)). Otherwise the full analysis.
    """
    P = loop.displacement_plant
    w = np.asarray(P.modes.omega)
    z = np.asarray(P.damping_ratios)
    s = np.asarray(poles).astype(complex)
    ol = stability.modal_poles(w, z)
    cand = s[s.imag >= -1e-12 * np.abs(s)]
    quick = not loop.is_sampled and 0 < ol.size <= cand.size \
        and ol.size * cand.size > ASSIGN_ABOVE \
        and bool(np.all(np.isfinite(ol)) and np.all(np.isfinite(cand)))
    if quick:
        from scipy.spatial import cKDTree

        _, j = cKDTree(np.column_stack([cand.real, cand.imag])).query(
            np.column_stack([ol.real, ol.imag]), k=1)
        j = np.asarray(j, dtype=int)
        claims = np.bincount(j, minlength=cand.size)
        unstable = np.flatnonzero(cand.real > 0)
        if np.all(claims[unstable] == 1):          # each kept by its one claimant
            return tuple(int(i) + 1 for i in np.flatnonzero(np.isin(j, unstable)))
    return tuple(sorted(analyse_poles(loop, poles).unstable_modes))


def quantity_argument(quantity, sensor_type, default="velocity"):
    """The ``quantity`` of an analysis call; ``sensor_type`` is its deprecated alias."""
    if sensor_type is not None:
        import warnings

        warnings.warn("sensor_type is deprecated in the analysis functions; use quantity "
                      "(the same setting)", DeprecationWarning, stacklevel=3)
        if quantity is not None and quantity != sensor_type:
            raise ValueError(f"sensor_type = {sensor_type!r} and quantity = {quantity!r} "
                             "name the same setting; give quantity")
        return sensor_type
    return default if quantity is None else quantity


def match(a: np.ndarray, b: np.ndarray, scale=None) -> tuple[np.ndarray, np.ndarray]:
    """The minimum-cost assignment of the points ``a`` to the points ``b`` (complex).

    Cost of a pair: ``|a_i - b_j| / scale_i`` (``scale`` default 1). THE
    matcher of closed-loop poles to modes (:func:`analyse_poles`) and of
    poles from gain to gain (:func:`track`).

    Nearest-neighbour matching first (a KD-tree, O(n log n)): when every
    ``a_i``'s nearest ``b_j`` is a different point, that matching *is* a
    minimum-cost assignment (each pair costs its row's minimum, a lower
    bound of any assignment), so the result equals the assignment problem's.
    Otherwise (two points claim the same nearest one) the O(n^3) assignment
    (``scipy.optimize.linear_sum_assignment``) decides up to
    :data:`ASSIGN_ABOVE` cost entries; above, the conflicting points take
    their nearest free neighbours, cheapest pair first (O(n log n); in a
    large model the conflicts are the real poles of overdamped modes, whose
    damping ratio is 1 whichever of them a mode gets).

    Returns
    -------
    rows, cols : ndarray of int
        ``a[rows[k]]`` goes with ``b[cols[k]]``; rows ascending, one per point
        of ``a`` when ``b`` has at least as many points.
    """
    a = np.asarray(a, dtype=complex)
    b = np.asarray(b, dtype=complex)
    if a.size == 0 or b.size == 0:
        return np.zeros(0, int), np.zeros(0, int)
    if a.size <= b.size and np.all(np.isfinite(a)) and np.all(np.isfinite(b)):
        from scipy.spatial import cKDTree

        tree = cKDTree(np.column_stack([b.real, b.imag]))
        pa = np.column_stack([a.real, a.imag])
        _, j = tree.query(pa, k=1)
        j = np.asarray(j, dtype=int)
        if np.unique(j).size == j.size:
            return np.arange(a.size), j
        if a.size * b.size > ASSIGN_ABOVE:
            return np.arange(a.size), _greedy(tree, pa, j, b.size, scale)
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(a[:, None] - b[None, :])
    if scale is not None:
        cost = cost / np.asarray(scale, dtype=float)[:, None]
    return linear_sum_assignment(cost)


#: entries of the cost matrix above which :func:`match` resolves conflicting nearest
#: neighbours greedily instead of by the O(n^3) assignment
ASSIGN_ABOVE = 250_000


def _greedy(tree, pa, j, nb, scale):
    """Nearest neighbours with conflicts resolved greedily: the conflicting points and
    their :data:`GREEDY_NEIGHBOURS` nearest free neighbours, every such pair cheapest
    first, each taken when both its ends are still free; the points left (their
    neighbours taken by cheaper pairs) again with the points still free. Each pass
    takes at least its cheapest pair; O(n k log(n k)) per pass, a few passes (one
    winner per contested point and round took thousands of rounds in the cluster of
    overdamped poles at -1/beta: 5 s at 10^4 modes, now 0.9 s)."""
    from scipy.spatial import cKDTree

    u, c = np.unique(j, return_counts=True)
    left = np.flatnonzero(np.isin(j, u[c > 1]))
    taken = np.zeros(nb, bool)
    taken[np.delete(j, left)] = True
    out = j.copy()
    pb = tree.data
    w = np.ones(j.size) if scale is None else np.asarray(scale, dtype=float)
    while left.size:
        free = np.flatnonzero(~taken)
        kk = min(GREEDY_NEIGHBOURS, free.size)
        d, q = cKDTree(pb[free]).query(pa[left], k=kk)
        d, q = d.reshape(left.size, kk), q.reshape(left.size, kk)
        cost = (d / w[left][:, None]).ravel()
        order = np.argsort(cost, kind="stable")
        rows = order // kk
        cols = free[q.ravel()[order]]
        done, busy, won = bytearray(left.size), bytearray(taken.tobytes()), []
        for r, col in zip(rows.tolist(), cols.tolist()):
            if not done[r] and not busy[col]:
                done[r] = busy[col] = 1
                won.append((r, col))
        if won:
            r, col = np.array(won).T
            out[left[r]] = col
            taken[col] = True
        left = left[np.frombuffer(bytes(done), np.uint8) == 0]
    return out


#: free neighbours per conflicting point and pass of :func:`_greedy`
GREEDY_NEIGHBOURS = 32


def track(prev: np.ndarray, cur: np.ndarray) -> np.ndarray:
    """``cur`` reordered to follow ``prev`` (the minimum total-distance assignment,
    :func:`match`): THE pole / eigenvalue tracker of the root locus and the
    characteristic loci."""
    _, cols = match(prev, cur)
    return cur[cols]
