"""Margins of a loop at an operating gain (MATLAB ``allmargin`` and more).

For a loop ``L(s) = g0 L0(s)`` closed by negative feedback (``1 + L = 0``)
this module computes, from the frequency response:

* **gain margins** in both directions: the loop stays stable for gains in
  ``(g_low, g_high)`` around the operating gain g0; ``gain_margin =
  g_high / g0`` (> 1) and ``lower_gain_margin = g_low / g0`` (< 1, 0 when
  the loop is stable down to zero gain). Conditionally stable loops have a
  finite lower margin. Every phase crossover (L real negative) is listed.
* **phase margin** ``PM = 180 deg + arg L(j w_c)`` (wrapped to (-180, 180])
  and **delay margin** ``DM = PM [rad] / w_c`` (PM + 360 deg when PM < 0: the
  smallest added delay that puts that crossover on -1) at *every* gain
  crossover ``|L(j w_c)| = 1``;
* the **disk margin** (balanced, skew sigma = 0) of Seiler, Packard &
  Gahinet (2020): ``alpha = 1 / max_w |S(j w) - 1/2| = 2 / max_w |S - T|``
  (as S + T = 1); the loop tolerates every multiplicative perturbation
  ``f = (2 + alpha delta) / (2 - alpha delta)``, |delta| <= 1, i.e. gain
  factors in ``((2 - alpha) / (2 + alpha), (2 + alpha) / (2 - alpha))`` and
  phase changes up to ``2 atan(alpha / 2)``, *simultaneously*;
* the sensitivity ``S = 1 / (1 + L)`` and complementary sensitivity
  ``T = L / (1 + L)`` with their peaks (``1 / max|S|`` is the distance of
  the Nyquist curve to -1).

A controller with a fixed part (PD: ``kp + g T_D s``) is scanned along its
gain g (the gain margins are ratios of T_D), but its phase, delay and disk
margins, S and T are those of the loop broken at the plant input,
``L = z^-d (K_f + g0 K_v) P`` (what ``allmargin`` reads, and where a
computation delay acts), not of the T_D branch with the kp loop closed.

The frequency grid is the one of :mod:`beamavc.control.analysis.margins` (dense
around every resonance, refined wherever the phase turns quickly; no
transfer-function polynomial is formed). Every gain-margin bound found in
the frequency domain is *checked by the closed-loop eigenvalues* (the loop
just inside the bound is stable, just outside it is not); a disagreement is
reported in :attr:`Margins.eigenvalue_check`.

References
----------
P. Seiler, A. Packard, P. Gahinet, "An introduction to disk margins",
IEEE Control Systems Magazine 40(5), 78-95, 2020 (eq. 9-13: the balanced
disk margin alpha_max = 1 / ||S - (1 - sigma)/2||_inf with sigma = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..._arrays import readonly as _ro
from ..._blas import small_problem
from ..._display import displayed
from ..._validation import check_finite
from ...lti.statespace import StateSpace
from ..pair import PairKernel, loop_kernel, pair_systems
from ..pair import confirm_bound as _confirm
from ..pair import kernel_stable as _stable
from .margins import frequency_crossings, loop_response_grid
from .results import Crossing, Margins

__all__ = [
    "Crossing",
    "Margins",
    "NyquistData",
    "PairKernel",
    "all_margins",
    "channel_loop",
    "loop_kernel",
    "negated_kernel",
    "nyquist_data",
    "pair_critical_gain",
]


# ---------------------------------------------------------------- a loop from two systems
# ---------------------------------------------------------------- computation
def _hz(K, x) -> float:
    return float(x / (2 * np.pi * K.Ts)) if K.is_discrete else float(x / (2 * np.pi))


def _response_grid(K):
    """(x, L0) on the refined grid of the margins module, finite points only."""
    x, L, fl = loop_response_grid(K)
    ok = np.isfinite(L)
    return x[ok], L[ok], fl[ok]


def _refine_on(K, x, L, g0, fun, max_passes=30, max_turn=np.pi / 8):
    """Insert points where arg(fun(g0 L)) jumps by more than ``max_turn`` [rad]."""
    for _ in range(max_passes):
        with np.errstate(all="ignore"):
            v = fun(g0 * L)
            d = np.abs(np.angle(v[1:] / v[:-1]))
        bad = (~np.isfinite(d) | (d > max_turn)) & ((x[1:] - x[:-1]) > 1e-13 * np.abs(x[1:]))
        if not bad.any() or x.size > 300_000:
            break
        i = np.flatnonzero(bad)
        mid = 0.5 * (x[i] + x[i + 1]) if (K.is_discrete or x[i].min() <= 0) \
            else np.sqrt(x[i] * x[i + 1])
        with np.errstate(all="ignore"):
            Lm = K.loop_response(mid)
        x = np.insert(x, i + 1, mid)
        L = np.insert(L, i + 1, Lm)
        ok = np.isfinite(L)
        x, L = x[ok], L[ok]
    return x, L


def _gain_crossovers(K, x, L, g0):
    """Roots of log|g0 L0(x)| = 0, bracketed on the grid and solved by Brent."""
    with np.errstate(all="ignore"):
        m = np.log(np.abs(g0 * L))
    out = []

    def f(t):
        with np.errstate(all="ignore"):
            return float(np.log(abs(g0 * K.loop_response(np.array([t]))[0])))

    idx = np.flatnonzero(np.isfinite(m[:-1]) & np.isfinite(m[1:]) & (np.sign(m[:-1])
                                                                     * np.sign(m[1:]) < 0))
    for i in idx:
        try:
            r = brentq(f, x[i], x[i + 1], xtol=1e-14 * abs(x[i + 1]), rtol=1e-15, maxiter=200)
        except ValueError:  # pragma: no cover - sign change lost to rounding
            continue
        out.append(float(r))
    return out


def _peak(K, x, v, fun):
    """max |fun(L)| over the grid, refined by a bounded scalar search; (value, x)."""
    a = np.abs(v)
    i = int(np.argmax(a))
    lo, hi = x[max(i - 1, 0)], x[min(i + 1, x.size - 1)]
    best, xb = float(a[i]), float(x[i])
    if hi > lo:
        def neg(t):
            with np.errstate(all="ignore"):
                r = abs(fun(K.loop_response(np.array([t]))[0]))
            return -r if np.isfinite(r) else 0.0

        res = minimize_scalar(neg, bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12 * hi})
        if -res.fun > best:
            best, xb = float(-res.fun), float(res.x)
    return best, xb


@small_problem
def all_margins(loop, gain: float | None = None) -> Margins:
    """Gain, phase, delay and disk margins of a loop at an operating gain.

    Parameters
    ----------
    loop : FeedbackLoop, tuple (plant, controller) or StateSpace
        A :class:`~beamavc.control.FeedbackLoop` (continuous or sampled), or
        a plant (StateSpace or ModalPlant) with a controller (StateSpace or
        an object with ``realization()``), closed as ``u = w - g K y``; a bare
        StateSpace plant is closed by the unit feedback ``K = I``. A MIMO
        plant makes a MIMO loop, as :func:`~beamavc.control.analysis.margins.critical_gain`
        does.
    gain : float, optional
        Operating gain g0 (default: the loop's own gain; 1 for a pair, i.e.
        the controller as given). A negative g0 (positive feedback, or a
        conditionally stable loop on the negative ray) is analysed along its
        own ray: the loop at g0 < 0 is the loop with the scanned controller
        part negated at |g0| (:func:`negated_kernel`), so ``gain_margin`` =
        g_high / g0 and ``lower_gain_margin`` = g_low / g0 are ratios > 1
        and < 1 of gains of the same sign as g0 (g_high further from zero),
        each bound checked by the closed-loop eigenvalues of the loop itself;
        ``gain``, ``critical_gains`` and the crossings' ``gain`` keep the sign.
        A MIMO loop gives the common-gain, loop-at-a-time and multivariable disk
        margins (:func:`~beamavc.control.mimo_algebra.margins_mimo`).

    Returns
    -------
    Margins

    Notes
    -----
    Gain margins from the phase crossovers, each bound confirmed by the
    closed-loop eigenvalues; phase and delay margins at every gain crossover;
    the disk margin of Seiler, Packard & Gahinet (2020). See the module
    docstring. For a sampled loop the delay margin is in seconds of
    continuous delay (PM / omega_c); crossover frequencies are below Nyquist.
    """
    if isinstance(loop, (tuple, StateSpace)):          # a bare plant or a pair
        from ..loop import mimo_loop_of
        from ..pair import as_pair

        loop = mimo_loop_of(loop) or as_pair(loop) or loop
    if getattr(loop, "is_mimo", False):      # the m x m algebra, loop-at-a-time by channel
        from ..mimo_algebra import margins_mimo

        one = StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]])
        return margins_mimo(loop, gain, lambda at, i: all_margins((channel_loop(at, i), one)))
    K, g_nom = loop_kernel(loop)
    g0 = g_nom if gain is None else check_finite("gain", gain)
    if g0 == 0:
        raise ValueError("gain must be nonzero for margins at an operating gain (> 0: "
                         "negative feedback; < 0: the margins along the negative ray), got 0")
    if g0 < 0:
        return _signed(_kernel_margins(negated_kernel(loop), -g0), -1.0)
    return _kernel_margins(K, g0)


def negated_kernel(loop):
    """The kernel of the loop with its scanned controller part negated (L0 -> -L0).

    The loop at a negative gain g is the negated loop at |g|: margins and
    crossings along the negative gain ray are those of this kernel along the
    positive one (the fixed part of the controller, e.g. k_P, is unchanged).
    """
    if getattr(loop, "on_plant", False):
        loop = (loop.model, loop.controller_system)
    if isinstance(loop, tuple) and len(loop) == 2:
        plant, ctrl = pair_systems(loop)
        return PairKernel(plant, StateSpace(ctrl.A, ctrl.B, -np.asarray(ctrl.C),
                                            -np.asarray(ctrl.D), dt=ctrl.dt))
    from .._kernel import Kernel

    parts = loop.gain_split
    v = parts.variable
    return Kernel(loop.displacement_plant, parts.signals, loop.quantity, parts.fixed,
                  StateSpace(v.A, v.B, -np.asarray(v.C), -np.asarray(v.D), dt=v.dt),
                  loop.sample_time, loop.delay_samples, loop.discretisation)


def _signed(M: Margins, sign: float) -> Margins:
    """Margins computed on |g| of the negated loop, reported with the gain's sign:
    ``gain`` and the absolute crossing gains carry it, the ratios do not."""
    from dataclasses import replace

    cross = tuple(replace(c, gain=None if c.gain is None else sign * c.gain)
                  for c in M.crossings)
    return replace(M, gain=sign * M.gain, crossings=cross,
                   critical_gains=tuple(sign * g for g in M.critical_gains))


class _WholeLoop:
    """The return ratio at the plant input of a kernel with a fixed part, over g0.

    A loop ``u = -(K_f + g K_v) y`` (PD: kp + T_D s) is broken at the plant input
    by MATLAB ``allmargin``: ``L = z^-d (K_f + g0 K_v) P``. The kernel's L0 is
    the T_D branch with the kp loop closed, ``1 + g0 L0 = (1 + L) / (1 + z^-d K_f
    P)``: same closed-loop poles (gain margins along the T_D ray), but other
    phase, delay and disk margins. ``loop_response`` returns ``L / g0`` so that
    the margin helpers, which form ``g0 * loop_response``, see L.
    """

    def __init__(self, K, g0: float):
        self._K, self._g0 = K, g0

    def __getattr__(self, name):
        return getattr(self._K, name)

    def loop_response(self, x):
        from .._kernel import small_response

        K = self._K
        x = np.atleast_1d(np.asarray(x, dtype=float))
        P = K.plant_response(x)
        pts = K.point(x)
        Kc = small_response(K.fixed, pts)[:, 0, :] + \
            self._g0 * small_response(K.variable, pts)[:, 0, :]
        delay = pts ** (-K.delay) if K.delay else 1.0
        return delay * np.sum(Kc * P, axis=1) / self._g0


def _kernel_margins(K, g0: float) -> Margins:
    """:func:`all_margins` of a kernel at a gain g0 > 0."""
    stable = _stable(K, g0)
    x, L0, _ = _response_grid(K)
    W = K                   # the loop whose phase, delay and disk margins are read
    if getattr(K, "fixed", None) is not None:
        W = _WholeLoop(K, g0)       # broken at the plant input, not in the T_D branch
        L0 = W.loop_response(x)
    x, L0 = _refine_on(W, x, L0, g0, lambda v: 1.0 + v)
    # phase crossovers: the crossing gains of the margins module (L0 real negative)
    cross = [(gc, xc) for gc, xc in frequency_crossings(K) if gc > 0]
    crossings = [Crossing(_hz(K, xc), "phase_crossover", gc / g0, None, gc)
                 for gc, xc in cross]
    # stability interval around g0, bounds confirmed by eigenvalues
    gm = glm = gm_hz = glm_hz = None
    check = 0.0
    if stable:
        above = sorted((gc, xc) for gc, xc in cross if gc > g0)
        below = sorted(((gc, xc) for gc, xc in cross if gc < g0), reverse=True)
        gm, glm = np.inf, 0.0
        for gc, xc in above:            # the first bound where stability is really lost
            if not _stable(K, gc * (1 + 1e-6)):
                g, err = _confirm(K, gc, True)
                gm, gm_hz, check = g / g0, _hz(K, xc), max(check, err)
                break
        for gc, xc in below:
            if not _stable(K, gc * (1 - 1e-6)):
                g, err = _confirm(K, gc, False)
                glm, glm_hz, check = g / g0, _hz(K, xc), max(check, err)
                break
        gm, glm = float(gm), float(glm)
    # gain crossovers: phase and delay margins
    pm = dm = np.inf
    pm_hz = dm_hz = None
    for xc in _gain_crossovers(W, x, L0, g0):
        v = g0 * W.loop_response(np.array([xc]))[0]
        phase = float(np.degrees(np.angle(-v)))            # = 180 + arg L, in (-180, 180]
        w = xc / K.Ts if K.is_discrete else xc
        lag = np.radians(phase if phase > 0 else phase + 360.0)
        delay = float(lag / w) if w > 0 else np.inf
        crossings.append(Crossing(_hz(K, xc), "gain_crossover", phase, delay))
        if abs(phase) < abs(pm):
            pm, pm_hz = phase, _hz(K, xc)
        if delay < dm:
            dm, dm_hz = delay, _hz(K, xc)
    crossings.sort(key=lambda c: c.frequency_hz)
    # S, T and the disk margin
    with np.errstate(all="ignore"):
        Lg = g0 * L0
        S = 1.0 / (1.0 + Lg)
        T = Lg / (1.0 + Lg)
    ms, xs = _peak(W, x, S, lambda v: 1.0 / (1.0 + g0 * v))
    mt, xt = _peak(W, x, T, lambda v: g0 * v / (1.0 + g0 * v))
    md, xd = _peak(W, x, S - T, lambda v: (1.0 - g0 * v) / (1.0 + g0 * v))
    alpha = float(2.0 / md) if stable and md > 0 else 0.0
    disk_gm = ((2 - alpha) / (2 + alpha), (2 + alpha) / (2 - alpha) if alpha < 2 else np.inf)
    hz = x / (2 * np.pi * K.Ts) if K.is_discrete else x / (2 * np.pi)
    return Margins(
        gain=float(g0), stable=bool(stable), gain_margin=gm, lower_gain_margin=glm,
        gain_margin_hz=gm_hz, lower_gain_margin_hz=glm_hz, phase_margin_deg=float(pm),
        phase_margin_hz=pm_hz, delay_margin_s=float(dm), delay_margin_hz=dm_hz,
        crossings=tuple(crossings), disk_margin=alpha,
        disk_gain_margin=(float(disk_gm[0]), float(disk_gm[1])),
        disk_phase_margin_deg=float(np.degrees(2 * np.arctan(alpha / 2))),
        disk_margin_hz=_hz(K, xd) if stable else None, sensitivity_peak=ms,
        sensitivity_peak_hz=_hz(K, xs), complementary_peak=mt,
        complementary_peak_hz=_hz(K, xt), critical_gains=tuple(gc for gc, _ in cross),
        eigenvalue_check=float(check), frequency_hz=_ro(hz), sensitivity=_ro(S, complex),
        complementary=_ro(T, complex))


# ---------------------------------------------------------------- Nyquist
def _nyquist_summary(r) -> list:
    return [("gain", r.gain), ("points", len(r.frequency_hz)),
            ("encirclements", r.encirclements), ("open_loop_unstable", r.open_loop_unstable),
            ("closed_loop_unstable", r.closed_loop_unstable),
            ("eigenvalue_unstable", r.eigenvalue_unstable), ("critical_gain", r.critical_gain)]


def _nyquist_frame(r) -> list[dict]:
    """One row per frequency: L(j w) (MIMO: det(I + L) - 1) as real and imaginary parts."""
    return [{"frequency_hz": float(f), "real": float(v.real), "imag": float(v.imag)}
            for f, v in zip(r.frequency_hz, r.response)]


@displayed(_nyquist_summary, frame=_nyquist_frame)
@dataclass(frozen=True)
class NyquistData:
    """The Nyquist curve of ``L = g0 L0`` and what it says about stability.

    Attributes
    ----------
    gain : float
        Operating gain g0.
    frequency_hz : ndarray
        Positive frequencies of the curve [Hz] (the negative-frequency half
        is the complex conjugate).
    response : ndarray
        L(j omega) on them (complex).
    encirclements : int
        Clockwise encirclements N of -1 by the full curve (both halves, the
        indentation around loop poles at s = 0 (z = 1) included).
    open_loop_unstable : int
        P: loop poles in the open right half-plane (outside the unit circle).
    closed_loop_unstable : int
        Z = N + P (Nyquist), compared with the eigenvalue count in
        :attr:`eigenvalue_unstable`.
    eigenvalue_unstable : int
        Closed-loop poles with Re s > 0 (|z| > 1) from the eigenvalues.
    critical_points : tuple of (float, float, float)
        (g_c, crossing point of L on the negative real axis (= -g0 / g_c),
        frequency [Hz]) for every phase crossover.
    critical_gain : float or None
        The gain at which the loop first loses stability (upper margin x g0).
    characteristic_loci : ndarray or None
        MIMO loops: the eigenvalues of ``L = g0 L0`` on the frequencies, (F, m),
        tracked; ``response`` is then ``det(I + L) - 1``, so that ``1 +
        response`` is the return difference determinant whose encirclements of
        the origin count (the generalised Nyquist criterion).
    """

    gain: float
    frequency_hz: np.ndarray
    response: np.ndarray
    encirclements: int
    open_loop_unstable: int
    closed_loop_unstable: int
    eigenvalue_unstable: int
    critical_points: tuple[tuple[float, float, float], ...]
    critical_gain: float | None
    characteristic_loci: np.ndarray | None = None

    def plot(self, ax=None, **kwargs):
        """Hand off to :func:`beamavc.plots.nyquist.plot_nyquist`."""
        from ...plots.nyquist import plot_nyquist

        return plot_nyquist(self, ax=ax, **kwargs)


def _origin_pole_order(K, x, L) -> int:
    """Order of a loop pole at s = 0 (z = 1), from the low-frequency slope."""
    if x.size < 3 or x[0] <= 0:
        return 0
    with np.errstate(all="ignore"):
        slope = np.log(abs(L[1]) / abs(L[0])) / np.log(x[1] / x[0])
    if not np.isfinite(slope):    # a zero loop (gain 0) has no slope
        return 0
    k = int(round(-slope))
    return max(k, 0) if abs(slope + k) < 0.2 else 0


def nyquist_data(loop, gain: float | None = None) -> NyquistData:
    """Nyquist curve, encirclements of -1 and the critical gains of a loop.

    Parameters
    ----------
    loop : FeedbackLoop or tuple (plant, controller)
        As for :func:`all_margins`.
    gain : float, optional
        Operating gain g0 (default: the loop's own gain).

    Returns
    -------
    NyquistData

    Notes
    -----
    N is the winding number of ``1 + L`` (clockwise positive) along the
    Nyquist contour: twice the phase change of ``1 + L(j omega)`` for
    omega from 0+ to infinity (the curve is conjugate-symmetric) plus the
    clockwise half-turn of radius -> infinity per loop pole at s = 0 (the
    contour passes it on the right). Z = N + P (Nyquist's criterion) is
    returned beside the eigenvalue count so that a caller can see both.
    Undamped modes (poles on the axis other than s = 0) are not indented.
    """
    mimo = getattr(loop, "is_mimo", False)
    if mimo:                          # the generalised Nyquist criterion: det(I + g0 L0)
        g0 = loop.gain if gain is None else check_finite("gain", gain)
        K = _ReturnDifference(loop.algebra(), g0)
    else:
        K, g_nom = loop_kernel(loop)
        g0 = g_nom if gain is None else check_finite("gain", gain)
    x, L0, _ = _response_grid(K)
    x, L0 = _refine_on(K, x, L0, g0, lambda v: 1.0 + v)
    x, L0 = _refine_on(K, x, L0, g0, lambda v: v, max_turn=np.pi / 48)   # a smooth curve
    L = g0 * L0
    # close the curve at the upper end (|L| -> its limit) and at the lower end
    with np.errstate(all="ignore"):
        end = [np.pi] if K.is_discrete else []
        ends = K.loop_response(np.array([0.0] + end)) * g0
    phase = np.unwrap(np.angle(1.0 + L))
    dphi = phase[-1] - phase[0]
    k0 = _origin_pole_order(K, x, L)
    if k0 == 0 and np.isfinite(ends[0]):
        dphi += _wrap(np.angle(1 + ends[0]) - phase[0]) * -1.0       # from omega = 0
    if K.is_discrete and np.isfinite(ends[-1]):
        dphi += _wrap(np.angle(1 + ends[-1]) - phase[-1])           # up to theta = pi
    total = 2 * dphi - np.pi * k0
    N = int(round(-total / (2 * np.pi)))
    base = K.poles(0.0)
    if K.is_discrete:
        P = int(np.sum(np.abs(base) > 1 + 1e-10))
        Z_eig = int(np.sum(np.abs(K.poles(g0)) > 1 + 1e-10))
    else:
        scale = max(float(np.max(np.abs(base))), 1.0) if base.size else 1.0
        P = int(np.sum(base.real > 1e-10 * scale))
        lam = K.poles(g0)
        Z_eig = int(np.sum(lam.real > 1e-10 * scale))
    cps = []
    loci = None
    if mimo:                          # the crossings of the characteristic loci
        from ..mimo_algebra import critical_gain_mimo

        c = critical_gain_mimo(loop)
        cps = [(float(gc), float(-g0 / gc), float(f)) for gc, f in c.crossings]
        crit = c.gain
        loci = _ro(g0 * K.algebra.characteristic_loci(x), complex)
    else:
        for gc, xc in frequency_crossings(K):
            if gc > 0:
                cps.append((float(gc), float(-g0 / gc), _hz(K, xc)))
        crit = None
        for gc, _, _ in sorted(cps):
            if _stable(K, gc * (1 - 1e-6)) and not _stable(K, gc * (1 + 1e-6)):
                crit = gc
                break
    hz = x / (2 * np.pi * K.Ts) if K.is_discrete else x / (2 * np.pi)
    return NyquistData(float(g0), _ro(hz), _ro(L, complex), N, P, N + P, Z_eig, tuple(cps),
                       crit, loci)


class _ReturnDifference:
    """A MIMO loop at g0 seen through its return difference: ``1 + g0 loop_response(x)
    = det(I + g0 L0(x))`` (so the SISO winding count applies: generalised Nyquist)."""

    def __init__(self, algebra, g0: float):
        self.algebra, self.g0 = algebra, float(g0)
        self.is_discrete, self.Ts = algebra.is_discrete, algebra.Ts

    def loop_response(self, x, with_floor=False):
        L = self.algebra.L0(np.atleast_1d(np.asarray(x, dtype=float)))
        d = np.linalg.det(np.eye(L.shape[-1])[None] + self.g0 * L)
        v = (d - 1.0) / self.g0
        return (v, np.zeros(v.shape)) if with_floor else v

    def resonances(self):
        return self.algebra.resonances()

    def poles(self, g):
        return self.algebra.poles(g)


def _wrap(a):
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def pair_critical_gain(plant, controller) -> float:
    """Deprecated: ``critical_gain((plant, controller)).gain`` (inf for None).

    Smallest gain multiplier g > 0 at which ``u = -g K y`` loses stability.

    Parameters
    ----------
    plant : StateSpace or ModalPlant
        SISO, continuous; asymptotically stable at g -> 0+.
    controller : StateSpace or Controller

    Returns
    -------
    float
        The critical multiplier (phase crossovers of K P, each confirmed by
        the closed-loop eigenvalues); ``inf`` when stable for every gain, 0
        when unstable for every small gain.
    """
    import warnings

    warnings.warn("pair_critical_gain is deprecated; use critical_gain((plant, controller))",
                  DeprecationWarning, stacklevel=2)
    from .margins import critical_gain

    g = critical_gain((plant, controller)).gain
    return float("inf") if g is None else float(g)


def channel_loop(loop, channel: int) -> StateSpace:
    """The loop of a MIMO loop broken at one actuator input (loop-at-a-time).

    Parameters
    ----------
    loop : FeedbackLoop
        A MIMO loop.
        Continuous.
    channel : int
        Actuator (1-based position in ``loop.actuators``) where the loop is
        broken; the other channels stay closed.

    Returns
    -------
    StateSpace
        ``L_i``: from a command injected at actuator i to what the
        controller would command there, ``(K y)_i``; the full loop is
        ``u_i = -L_i u_i`` (negative unit feedback), so
        ``all_margins((channel_loop(loop, i), 1))`` gives the margins of that
        channel (a gain factor on actuator i alone, a phase or a delay in
        that channel).
    """
    from ..._validation import check_int
    from ..closed_loop import assemble_closed_loop

    if loop.is_sampled:
        raise ValueError("channel_loop needs a continuous loop (sample_time = None)")
    i = check_int("channel", channel, 1, loop.n_actuators) - 1
    K = loop.scaled_controller()
    Ck, Dk = np.array(K.C), np.array(K.D)
    ci, di = Ck[i].copy(), Dk[i].copy()
    Ck[i], Dk[i] = 0.0, 0.0
    rest = StateSpace(K.A, K.B, Ck, Dk)
    cl = assemble_closed_loop(loop.plant, rest)
    Cy, Dy = cl.rows("y")
    n = cl.n_plant
    Cr = di[None, :] @ np.asarray(Cy)
    Cr[:, n:n + K.n_states] += ci[None, :]
    Dr = di[None, :] @ np.asarray(Dy)
    w = np.arange(cl.B.shape[1])[cl.inputs["w"]][i]
    return StateSpace(cl.A, np.asarray(cl.B)[:, [w]], Cr, Dr[:, [w]])
