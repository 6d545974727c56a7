"""Stability margin of the loop gain (critical T_D) by two independent methods.

(a) **Frequency response** (Nyquist): the closed loop ``1 + g L0(s) = 0``
    has a pole on the imaginary axis at s = j omega exactly when L0(j omega)
    is real and negative, at the gain ``g = -1 / L0(j omega)``. L0 is
    evaluated from the modal sum of the plant (O(modes) per frequency, no
    polynomial); the phase-crossing frequencies are bracketed on a grid that
    is dense around every resonance and refined adaptively wherever the
    phase turns by more than 22.5 degrees between two points, and solved
    with Brent's method.
(b) **Eigenvalues**: the largest real part of the eigenvalues of the
    closed-loop state matrix (``A - g B C`` for velocity feedback; the
    spectral radius for a sampled loop) is driven to zero by Brent's method
    in g.

When the loop at g = 0 is asymptotically stable (passive damping), the
critical gain is the smallest crossing gain of (a): the poles depend
continuously on g and can only leave the left half-plane through the
imaginary axis. Otherwise (an undamped beam: the open-loop poles *are* on
the axis) stability on each interval between crossing gains is decided by
the eigenvalues at an interior gain.

Generic tools that expand the loop into transfer-function polynomials
(``ss2tf``, python-control's ``margin``/``stability_margins``) lose every
digit from about 40 states on for this beam; nothing here does that.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from ..._blas import small_problem
from ...lti import stability
from .._kernel import SECULAR_POLES_ABOVE, resonance_grid
from ..loop import analyse_poles, as_loop
from ._best_band import (  # noqa: F401  (XATOL, BAND_CHECK, AUTO_BAND: their home)
    AUTO_BAND,
    BAND_CHECK,
    XATOL,
    _auto_band,
    _BandObjective,
    _search,
    _Uncertified,
)
from .modal_damping import quantity_argument
from .results import BestDamping, CriticalGain

__all__ = [
    "BestDamping",
    "CriticalGain",
    "best_damping_gain",
    "critical_gain",
    "eigenvalue_critical_gain",
    "frequency_crossings",
    "loop_response_grid",
    "parse_damping_modes",
    "truncation_bound",
]

#: above this many degrees of freedom :func:`critical_gain` works on a reduced modal plant
REDUCE_ABOVE = 500
#: modes the automatic reduction keeps
REDUCED_MODES = 60


# ---------------------------------------------------------------- method (a)
def _grid(kernel) -> np.ndarray:
    return resonance_grid(*kernel.resonances(), kernel.is_discrete)


def _refine(kernel, x, L, fl, max_passes=40, max_points=200_000):
    for _ in range(max_passes):
        with np.errstate(all="ignore"):
            dphi = np.abs(np.angle(L[1:] / L[:-1]))
        ok = np.abs(L) > 1e3 * fl                      # significant digits left
        bad = (~np.isfinite(dphi) | (dphi > np.pi / 8)) & (ok[1:] | ok[:-1])
        bad &= (x[1:] - x[:-1]) > 1e-13 * np.abs(x[1:])
        if not bad.any() or x.size > max_points:
            break
        i = np.flatnonzero(bad)
        if kernel.is_discrete or x[i].min() <= 0:
            mid = 0.5 * (x[i] + x[i + 1])
        else:
            mid = np.sqrt(x[i] * x[i + 1])
        Lm, fm = kernel.loop_response(mid, with_floor=True)
        x = np.insert(x, i + 1, mid)
        L = np.insert(L, i + 1, Lm)
        fl = np.insert(fl, i + 1, fm)
    return x, L, fl


def loop_response_grid(kernel):
    """L0 on the grid of method (a): dense around every resonance, refined adaptively.

    Returns
    -------
    x, L0, floor : ndarray
        Frequencies (omega [rad/s], or theta for a sampled loop), the loop
        response there and its rounding-error floor (see
        ``kernel.loop_response(with_floor=True)``). Shared by the critical
        gain and :mod:`beamavc.control.analysis.allmargins`.
    """
    cache = kernel.__dict__
    if "_response_grid" not in cache:     # one grid per kernel (shared by with_gain)
        # ... and per secular problem: the loops of the same data share it (their L0
        # is the same function, :mod:`beamavc.control._secular_shared`)
        sec = _secular_of(kernel)
        out = None if sec is None else sec.__dict__.get("_response_grid")
        if out is None:
            x = _grid(kernel)
            with np.errstate(all="ignore"):
                L, fl = kernel.loop_response(x, with_floor=True)
                out = _refine(kernel, x, L, fl)
            for a in out:
                a.flags.writeable = False
            if sec is not None:
                sec.__dict__["_response_grid"] = out
        cache["_response_grid"] = out
    return cache["_response_grid"]


def _secular_of(kernel):
    """The secular problem of a continuous modal loop kernel, else None."""
    from .._kernel import Kernel
    from ..secular import secular_problem

    if not isinstance(kernel, Kernel) or kernel.is_discrete or not kernel.modal:
        return None
    return secular_problem(kernel)[0]


def frequency_crossings(kernel) -> list[tuple[float, float]]:
    """Method (a): all (gain, x) with L0(x) real negative, x = omega [rad/s] or theta.

    Sorted by gain. x = 0 and (sampled) theta = pi are included when L0 is
    real negative there. Frequencies where L0 is below its rounding-error
    floor (far above the resonances of heavily damped modes) are skipped:
    a crossing there would need a gain beyond 1e13 / max|L0|.
    """
    if "_crossings" in kernel.__dict__:
        return list(kernel.__dict__["_crossings"])
    x, L, fl = loop_response_grid(kernel)
    out = []

    def f(t):
        v = kernel.loop_response(np.array([t]))[0]
        return v.imag / abs(v) if v != 0 else 0.0

    with np.errstate(all="ignore"):
        sg = np.sign(L.imag)
        good = np.isfinite(L) & (np.abs(L) > 1e3 * fl)
        idx = np.flatnonzero(good[:-1] & good[1:] & (sg[:-1] * sg[1:] < 0)
                             & ((L.real[:-1] < 0) | (L.real[1:] < 0)))
    for i in idx:
        try:
            r = brentq(f, x[i], x[i + 1], xtol=1e-15 * abs(x[i + 1]), rtol=1e-15,
                       maxiter=200)
        except ValueError:  # pragma: no cover - no sign change after all
            continue
        v = kernel.loop_response(np.array([r]))[0]
        if np.isfinite(v) and v.real < 0 and abs(v.imag) <= 1e-6 * abs(v):
            out.append((float(-1.0 / v.real), float(r)))
    ends = [0.0] + ([np.pi] if kernel.is_discrete else [])
    with np.errstate(all="ignore"):
        for e in ends:
            v, fe = kernel.loop_response(np.array([e]), with_floor=True)
            v = v[0]
            if np.isfinite(v) and v.real < 0 and abs(v.imag) <= 1e-9 * abs(v) \
                    and abs(v) > 1e3 * fe[0]:
                out.append((float(-1.0 / v.real), float(e)))
    out.sort()
    kernel.__dict__["_crossings"] = tuple(out)
    return out


def _x_to_hz(kernel, x: float) -> float:
    return float(x / (2 * np.pi * kernel.Ts)) if kernel.is_discrete else float(x / (2 * np.pi))


# ---------------------------------------------------------------- method (b)
def _bracket_root(kernel, lo, hi, xtol_rel=1e-13):
    """Brent on the growth measure between lo (stable) and hi (unstable)."""
    return brentq(kernel.growth, lo, hi, xtol=xtol_rel * hi, rtol=1e-15, maxiter=200)


def eigenvalue_critical_gain(loop_or_model, g_max: float | None = None, tol: float = 1e-12,
                             **loop_options) -> float | None:
    """Method (b) alone: bisection on the closed-loop eigenvalues.

    Scans gains geometrically from a small value to ``g_max`` (default
    1e6 / max|L0|) for the first unstable one, then bisects to relative
    tolerance ``tol``. Assumes the loop is stable for small gains. This is
    the slow, assumption-light reference of the benchmarks.

    Returns
    -------
    float or None
        The critical gain, None when every scanned gain is stable.
    """
    import warnings

    warnings.warn("eigenvalue_critical_gain is deprecated; use critical_gain(loop) (its "
                  "eigenvalue_gain is method (b))", DeprecationWarning, stacklevel=2)
    loop = as_loop(loop_or_model, **loop_options)
    K = loop.kernel
    scale = K.gain_scale()
    from ..._validation import check_positive

    g_max = 1e6 * scale if g_max is None else check_positive("g_max", g_max)
    if not g_max > 1e-4 * scale:
        raise ValueError(f"g_max must be > {1e-4 * scale:.3g} (where the scan starts), got "
                         f"{g_max!r}")
    tol = check_positive("tol", tol)
    if not 1e-15 <= tol < 1:
        raise ValueError(f"tol must be a relative tolerance in 1e-15..1, got {tol!r}")
    gains = np.geomspace(1e-4 * scale, g_max, 61)
    prev = 0.0
    for g in gains:
        if K.growth(g) >= 0:
            lo, hi = prev, g
            while hi - lo > tol * hi:
                mid = 0.5 * (lo + hi)
                if K.growth(mid) < 0:
                    lo = mid
                else:
                    hi = mid
            return 0.5 * (lo + hi)
        prev = g
    return None


def _nearest_mode(loop, lam) -> int:
    """1-based structural mode nearest to the closed-loop pole lam."""
    P = loop.displacement_plant
    w = np.asarray(P.modes.omega)
    if loop.is_sampled:
        Ts = loop.sample_time
        z = np.exp(1j * w * Ts)
        zl = lam / abs(lam) if lam != 0 else 1.0
        zl = zl.real + 1j * abs(zl.imag)
        z = z.real + 1j * np.abs(z.imag)
        return int(np.argmin(np.abs(z - zl)) + 1)
    # (log distance; a rigid-body mode, omega = 0, counts as the lowest frequency there is)
    ratio = np.maximum(w, 1e-300) / max(abs(lam), 1e-300)
    return int(np.argmin(np.abs(np.log(ratio))) + 1)


def _unstable_modes(loop, g, K=None, sec=None) -> tuple[int, ...]:
    from .modal_damping import unstable_modes

    K = loop.kernel if K is None else K
    return unstable_modes(loop, _deciding_poles(sec, K, g))


def _most_unstable(K, g, sec=None):
    lam = _deciding_poles(sec, K, g)
    i = np.argmax(np.abs(lam)) if K.is_discrete else np.argmax(lam.real)
    return lam[i]


# ---------------------------------------------------------------- public

def _reduced_loop(model, n_modes=None, **options):
    """The loop of an analysis: a model above :data:`REDUCE_ABOVE` DOFs (not a given
    FeedbackLoop) keeps its lowest :data:`REDUCED_MODES` modes unless ``n_modes`` says."""
    from ..loop import FeedbackLoop

    if n_modes is None and not isinstance(model, FeedbackLoop) \
            and getattr(model, "n_dof", 0) > REDUCE_ABOVE:
        n_modes = min(REDUCED_MODES, model.n_dof // 2 - 1)
    return as_loop(model, n_modes=n_modes, **options)

@small_problem
def critical_gain(model, actuator: int = 1, sensor: int | None = None,
                  quantity: str | None = None, kp: float = 0.0,
                  sample_time: float | None = None, delay_samples: int = 0, *,
                  controller=None, discretisation: str = "tustin",
                  n_modes: int | None = None, g_max: float | None = None,
                  sensor_type: str | None = None) -> CriticalGain:
    """Critical loop gain (stability margin of T_D), by two independent methods.

    The one critical gain of every loop: SISO or MIMO
    :class:`~beamavc.control.FeedbackLoop`, a model with loop options, or a
    ``(plant, controller)`` pair of StateSpace systems (a bare plant: unit
    output feedback ``u = w - g y``).

    Parameters
    ----------
    model : LumpedBeam, FeedbackLoop, (plant, controller) or StateSpace
        The beam (a FeedbackLoop brings its own controller and options; its
        controller's gain is ignored). A MIMO loop is scanned along a common
        multiplier g of its whole controller (``K -> g K``): ``gain`` is that
        multiplier.
    actuator, sensor : int
        Nodes q and r (1-based; default 1 and N); lists make a MIMO loop.
    quantity : {'displacement', 'velocity', 'acceleration'}
        Sensor quantity (Table 3); default 'velocity'.
    kp : float
        Fixed proportional gain k_P of the PD controller [N/m] (Fig. 8); the
        scanned gain is then T_D.
    sample_time : float, optional
        Ts [s] of a sampled (ZOH) loop.
    delay_samples : int
        Computation delay d [samples].
    controller : optional
        Any controller of :mod:`beamavc.control.controllers`; its gain is
        scanned (``kp`` is then ignored).
    g_max : float, optional
        MIMO and pairs: the largest multiplier scanned (default 1e6 times the
        natural gain scale of the loop).
    sensor_type : str, optional
        Deprecated spelling of ``quantity``.

    Returns
    -------
    CriticalGain

    n_modes : int, optional
        Modes of the modal plant. Default: all, except above
        :data:`REDUCE_ABOVE` DOFs, where the lowest :data:`REDUCED_MODES`
        are kept and the result reports the :func:`truncation_bound` of that
        reduction (``n_modes`` and ``truncation_bound`` fields).

    Notes
    -----
    Section 4 of the paper: "the margin value of the derivative time
    constant is slightly greater than 7" (N = 5, actuator 1, sensor 5,
    velocity feedback). See the module docstring for the methods.

    With proportional (Rayleigh, modal, or a diagonal-in-the-modes matrix)
    damping both methods work in modal coordinates, and method (b) runs on
    the secular equation of the loop (:mod:`beamavc.control.secular`):
    Newton on the crossing pole, then every closed-loop pole certified just
    below and above the gain, O(modes) per pole instead of a dense
    eigenvalue problem (``path`` 'secular'). A reduced plant (``n_modes``) is
    an exact truncation of the modal sum (``path`` 'reduced secular'); what
    the omitted modes can change is bounded by ``truncation_bound``. A
    damping matrix that is not diagonal in the modes runs on the physical
    plant (states [y, y']) and its dense state matrix, as do sampled loops
    and loops of fewer than :data:`SECULAR_POLES_ABOVE` states, where the
    dense eigenvalues are faster (``path`` 'full eigenvalues', the reason in
    ``path_note``).
    """
    from ..loop import mimo_loop_of
    from ..mimo_algebra import critical_gain_mimo  # MIMO loops: K -> g K

    sensor_type = quantity_argument(quantity, sensor_type)
    from ..pair import as_pair

    pair = as_pair(model)
    if pair is not None:
        return pair_critical(pair, g_max)
    mimo = mimo_loop_of(model, actuator, sensor, controller, kp=kp, sensor_type=sensor_type,
                        sample_time=sample_time, delay_samples=delay_samples,
                        discretisation=discretisation, n_modes=n_modes)
    if mimo is not None:
        return critical_gain_mimo(mimo, g_max)
    loop = _reduced_loop(model, kp=kp, controller=controller, actuator=actuator,
                         sensor=sensor, quantity=sensor_type, sample_time=sample_time,
                         delay_samples=delay_samples, discretisation=discretisation,
                         n_modes=n_modes)
    K, sec, path, note = _analysis_kernel(loop)
    if sec is not None and sec.n < SECULAR_POLES_ABOVE:   # dense eigenvalues are faster
        path, note = "full eigenvalues", (f"{sec.n} states: dense eigenvalues (the secular "
                                          f"path from {SECULAR_POLES_ABOVE} states)")
        sec = None
    parts = loop.gain_split
    base = K.open_loop_poles() if (K.rank_one and K.fixed is None) else \
        _secular_poles(sec, K, 0.0)
    base_stable = K.is_stable(base, margin=1e-9)   # clearly damped
    cr = frequency_crossings(K)
    positive = [(g, x) for g, x in cr if g > 0]
    meta = {"crossings": tuple((g, _x_to_hz(K, x)) for g, x in positive),
            "open_loop_stable": base_stable, "gain_name": parts.gain_name,
            "open_loop": stability.open_loop_status(base, loop.sample_time,
                                                    _integrators(loop)),
            "gain_unit": parts.gain_unit, "sample_time": loop.sample_time,
            "delay_samples": loop.delay_samples, "n_modes": loop.n_modes}
    used = {"dense": sec is None}

    def confirm(ga, xa):
        """Method (b) about a candidate: the secular path, else the dense eigenvalues."""
        if sec is not None:
            gb, verdict = _secular_near(sec, K, ga, xa)
            if verdict != "uncertified":
                return gb
            used["dense"] = True
        return _eig_near(K, ga, xa)

    def result(gain, crossover_hz, unstable_mode, method_agreement, frequency_gain,
               eigenvalue_gain, status, **more):
        """The one place a CriticalGain is built (by keyword)."""
        if "truncation_bound" not in more and gain and crossover_hz is not None \
                and K is loop.kernel:
            more["truncation_bound"] = truncation_bound(loop, 2 * np.pi * crossover_hz)
        if used["dense"] and sec is not None:
            more.update(path="full eigenvalues",
                        path_note="the secular certificate failed: dense eigenvalues")
        else:
            more.update(path=path, path_note=note)
        n_dof = getattr(loop.model, "n_dof", None)
        if loop.n_modes is not None and n_dof is not None and loop.n_modes < n_dof:
            more["agreement_plant"] = f"reduced plant ({loop.n_modes} of {n_dof} modes)"
        return CriticalGain(gain=gain, crossover_hz=crossover_hz,
                            unstable_mode=unstable_mode, method_agreement=method_agreement,
                            frequency_gain=frequency_gain, eigenvalue_gain=eigenvalue_gain,
                            status=status, **meta, **more)

    if base_stable:
        # the first candidate the eigenvalues confirm (a tangency is not a crossing)
        for ga, xa in positive[:20]:
            gb = confirm(ga, xa)
            if gb is not None:
                mode = _nearest_mode(loop, _most_unstable(K, gb * (1 + 1e-7), sec))
                return result(gb, _x_to_hz(K, xa), mode, float(abs(ga - gb) / gb), ga,
                                    gb, "stable below the critical gain",
                                    unstable_modes=_unstable_modes(loop, gb * (1 + 1e-7), K, sec))
        gb = _eig_scan(K)
        if gb is None:
            return result(None, None, None, 0.0, None, None, "stable for every gain")
        # method (a) missed this crossing: report the eigenvalue answer, flag the disagreement
        lam = _most_unstable(K, gb * (1 + 1e-7), sec)
        hz = abs(np.angle(lam)) / (2 * np.pi * K.Ts) if K.is_discrete else abs(lam.imag) / (
            2 * np.pi)
        return result(float(gb), float(hz), _nearest_mode(loop, lam), float("inf"), None,
                            gb, "stable below the critical gain")
    # open loop not asymptotically stable: decide each interval by eigenvalues
    edges = [0.0] + [g for g, _ in positive]
    intervals = []
    scale = K.gain_scale()
    for i, lo in enumerate(edges[:60]):
        hi = edges[i + 1] if i + 1 < len(edges) else np.inf
        if np.isinf(hi):
            probe = max(lo * 2.0, scale) if lo > 0 else scale
        elif lo == 0.0:
            probe = min(hi * 0.5, scale)
        else:
            probe = np.sqrt(lo * hi)
        intervals.append((lo, hi, _stable_but_integrators(K, sec, probe), probe))
    stable_iv = tuple((lo, hi) for lo, hi, st, _ in intervals if st)
    first = intervals[0]
    if first[2]:   # stable for small gains
        if np.isinf(first[1]):
            return result(None, None, None, 0.0, None, None, "stable for every gain",
                                stable_intervals=stable_iv)
        ga, xa = positive[0]
        gb = confirm(ga, xa)
        g_star = gb if gb is not None else ga
        mode = _nearest_mode(loop, _most_unstable(K, g_star * (1 + 1e-7), sec))
        agree = abs(ga - gb) / gb if gb is not None else float("inf")
        return result(float(g_star), _x_to_hz(K, xa), mode, float(agree), ga, gb,
                            "stable below the critical gain", stable_intervals=stable_iv)
    lam = _most_unstable(K, first[3], sec)
    hz = abs(np.angle(lam)) / (2 * np.pi * K.Ts) if K.is_discrete else abs(lam.imag) / (
        2 * np.pi)
    return result(0.0, float(hz), _nearest_mode(loop, lam), None, None, None,
                        "unstable for every gain", stable_intervals=stable_iv,
                        unstable_modes=_unstable_modes(loop, first[3], K, sec))


def pair_critical(pair, g_max: float | None = None):
    """:func:`~beamavc.control.critical_gain` of a ``(plant, controller)`` pair.

    ``u = w - g K y`` around a SISO continuous plant: the phase crossovers of
    K P (method (a)), each confirmed by the eigenvalues of the assembled
    closed loop (method (b)); the first one where stability is lost is the
    critical multiplier. ``unstable_mode`` is None (a pair has no structural
    modes); ``path`` 'full eigenvalues'.
    """
    from ...lti import stability
    from ..pair import confirm_bound, kernel_stable, loop_kernel

    K, _ = loop_kernel(pair)
    top = np.inf if g_max is None else float(g_max)
    cross = sorted((gc, xc) for gc, xc in frequency_crossings(K) if 0 < gc <= top)
    base = K.poles(0.0)
    ints = stability.integrator_count(K.ctrl.A, None) if K.ctrl.n_states else 0
    meta = {"crossings": tuple((gc, xc / (2 * np.pi)) for gc, xc in cross),
            "open_loop_stable": bool(stability.is_stable(base, None, 1e-9)),
            "open_loop": stability.open_loop_status(base, None, ints),
            "gain_name": "gain", "gain_unit": "-", "path": "full eigenvalues",
            "path_note": "a (plant, controller) pair: the eigenvalues of its assembled "
                         "closed loop"}
    first = cross[0][0] * 1e-6 if cross else 1e-6
    if not kernel_stable(K, first):
        lam = K.poles(first)
        lam = lam[int(np.argmax(lam.real))]
        return CriticalGain(gain=0.0, crossover_hz=float(abs(lam.imag) / (2 * np.pi)),
                            unstable_mode=None, method_agreement=None, frequency_gain=None,
                            eigenvalue_gain=None, status="unstable for every gain", **meta)
    for gc, xc in cross:
        if not kernel_stable(K, gc * (1 + 1e-6)):
            g, _ = confirm_bound(K, gc, True)
            return CriticalGain(gain=float(g), crossover_hz=float(xc / (2 * np.pi)),
                                unstable_mode=None, method_agreement=float(abs(gc - g) / g),
                                frequency_gain=float(gc), eigenvalue_gain=float(g),
                                status="stable below the critical gain", **meta)
    return CriticalGain(gain=None, crossover_hz=None, unstable_mode=None, method_agreement=0.0,
                        frequency_gain=None, eigenvalue_gain=None,
                        status="stable for every gain", **meta)



def _stable_but_integrators(K, sec, g: float, n_int: int | None = None) -> bool:
    """Closed-loop stability at ``g``, the controller's integrators that stay at s = 0 aside.

    A plant with a transmission zero at s = 0 (G(0) = 0: e.g. a patch beyond the actuator
    on a cantilever, where the static curvature vanishes) cancels an IFF integrator: the
    closed loop keeps a pole at s = 0 for every gain, and the computed one sits at
    +-1e-11..1e-5 with the sign of the rounding (it decided the critical gain by the BLAS
    kernel: 0 on one CPU, 12714.6 V s/C on another). Those poles are set aside as
    marginal by :meth:`Kernel.deciding_poles` (the one place; ``n_int`` is the kernel's
    own :attr:`Kernel.integrators`, the argument is kept for callers).
    """
    return K.is_stable(_deciding_poles(sec, K, g))


def _deciding_poles(sec, K, g: float) -> np.ndarray:
    """The closed-loop poles at g that decide stability: :func:`_secular_poles`, or, for a
    continuous loop with controller integrators, :meth:`Kernel.deciding_poles` (a
    cancelled integrator's pole at s = 0 set aside)."""
    if getattr(K, "integrators", 0) and not K.is_discrete:
        return K.deciding_poles(g)
    return _secular_poles(sec, K, g)


def _integrators(loop) -> int:
    """The controller's pure integrators (:attr:`Kernel.integrators`; IFF g/s: one)."""
    return loop.kernel.integrators


def truncation_bound(loop, omega: float) -> float | None:
    """Bound on ``|L0 - L0_m| / |L0_m|`` at ``omega`` from the modes a reduced loop omits.

    With m modes kept, the omitted part of the receptance H_rq is
    ``sum_{n>m} phi_rn phi_qn / (omega_n^2 - omega^2 + 2 j zeta_n omega_n omega)``.
    For omega < omega_m <= omega_n each denominator is at least
    ``omega_n^2 (1 - omega^2 / omega_m^2)`` in modulus, and by Cauchy-Schwarz
    ``sum_{n>m} |phi_rn phi_qn| / omega_n^2 <= sqrt(R_rr R_qq)`` with the exact
    residual flexibilities ``R_jj = (K^-1)_jj - sum_{n<=m} phi_jn^2 / omega_n^2``
    (K^-1 from ``model.static_deflection``; b and c are the loop's plant input and
    output vectors, :attr:`FeedbackLoop.plant_matrices`, so a patch's moment couple and
    its charge read work as a node's force and displacement do). So

        |H - H_m| <= eps_H = sqrt(R_rr R_qq) / (1 - omega^2 / omega_m^2),

    any signal s^k H is off by at most omega^k eps_H, and L0 = K_v P /
    (1 + K_f P) by ``eps_H sum_j |dL0/dP_j| omega^k_j`` to first order. A
    rigorous bound on the plant error, a first-order one on the loop.

    Returns
    -------
    float or None
        The relative bound (inf when omega >= omega_m); None when the loop
        keeps every mode, is sampled, or has no modal plant.
    """
    K = loop.kernel
    model = loop.model
    m = loop.n_modes
    if m is None or m >= model.n_dof or K.is_discrete or not K.modal:
        return None
    modes = loop.displacement_plant.modes
    wm = float(modes.omega[-1])
    w = float(omega)
    if w >= wm:
        return float("inf")
    pm = loop.plant_matrices                 # node or transducer (patch, strut) loop alike
    model = pm.model                         # equipped with its transducers
    b = np.asarray(pm.input_matrix, dtype=float)[:, 0]
    c = np.asarray(pm.output_matrix, dtype=float)[0]
    w2 = modes.omega ** 2
    R = []
    for v, Vv in ((b, modes.project(b)), (c, modes.project(c))):   # the held rows serve
        flex = float(v @ model.static_deflection(v))
        R.append(max(flex - float(np.sum(Vv ** 2 / w2)), 0.0))
    eps_h = np.sqrt(R[0] * R[1]) / (1.0 - (w / wm) ** 2)
    x = np.array([w])
    P = K.plant_response(x)[0]                                  # (ny,)
    pts = K.point(x)
    Kv = K.variable.evaluate(pts)[0, 0, :]
    orders = np.array([("displacement", "velocity", "acceleration").index(sg)
                       for sg in K.signals])
    if K.fixed is not None:
        Kf = K.fixed.evaluate(pts)[0, 0, :]
        den = 1.0 + np.sum(Kf * P)
        dL = Kv / den - np.sum(Kv * P) * Kf / den ** 2
    else:
        dL = Kv
    L0 = K.loop_response(x)[0]
    if L0 == 0:
        return float("inf")
    return float(eps_h * np.sum(np.abs(dL) * w ** orders) / abs(L0))


def _analysis_kernel(loop):
    """(kernel, secular problem or None, path, note) of an analysis of ``loop``.

    Proportional damping: the loop's modal kernel and its secular problem
    (path 'secular', or 'reduced secular' on a truncated plant). A damping
    matrix that is not diagonal in the modes: the modal plant would only
    hold its diagonal, so the kernel of the physical plant (states [y, y'],
    the full state matrix) is used instead: 'full eigenvalues'. Sampled
    loops: 'full eigenvalues' on the modal kernel.
    """
    from .._kernel import Kernel
    from ..secular import damping_is_proportional, secular_problem

    K = loop.kernel
    model = loop.model
    if K.modal and not damping_is_proportional(model, loop.displacement_plant.modes
                                               if loop.n_modes is None else None):
        from ...lti.plant import plant

        P = plant(model, loop.actuator, loop.sensor, "displacement", form="physical",
                  level=True)
        parts = loop.gain_split
        K = Kernel(P, parts.signals, loop.quantity, parts.fixed, parts.variable,
                   loop.sample_time, loop.delay_samples, loop.discretisation)
        return K, None, "full eigenvalues", ("non-proportional damping: the physical "
                                             "plant (states [y, y']) and its eigenvalues")
    sec, why = secular_problem(K)
    if sec is None:
        return K, None, "full eigenvalues", why
    full = loop.n_modes is None or loop.n_modes >= model.n_dof
    return K, sec, "secular" if full else "reduced secular", ""


def _secular_poles(sec, K, g: float) -> np.ndarray:
    """All closed-loop poles at g: certified secular roots, else the dense eigenvalues."""
    if sec is not None:
        out = sec.poles(g)
        if out is not None:
            return sec.roots(*out)
    return K.poles(g)


def _secular_near(sec, K, g0: float, x0: float):
    """Method (b) on the secular equation about a candidate (g0, x0).

    Brent in g on the real part of the closed-loop pole near j x0 (Newton on
    the secular equation from the last root, O(modes) per gain), then the
    certificate: every pole (:meth:`SecularProblem.poles`) is stable just
    below the root and one is not just above it.

    Returns
    -------
    (float or None, str)
        The gain and 'confirmed'; None and 'rejected' (the certified poles
        say this candidate is not where the loop goes unstable: a
        tangency); None and 'uncertified' (use the dense eigenvalues).
    """
    from ...lti import stability

    s0 = complex(1j * x0)
    oidx = sec.nearest_origin(np.array([s0]))
    state = {"delta": np.array([s0 - sec.origin[oidx[0]]])}

    def re(g):
        d, ok = sec.newton(state["delta"], oidx, g)
        if not ok[0]:
            d, ok = sec.newton(np.array([s0 - sec.origin[oidx[0]]]), oidx, g)
            if not ok[0]:
                raise _Uncertified
        state["delta"] = d
        return float(sec.roots(d, oidx)[0].real)

    try:
        gb = None
        for delta in (1e-6, 1e-4, 1e-2):
            lo, hi = g0 * (1 - delta), g0 * (1 + delta)
            if re(lo) < 0 <= re(hi):
                gb = float(brentq(re, lo, hi, xtol=1e-14 * hi, rtol=1e-15, maxiter=200))
                break
    except _Uncertified:
        return None, "uncertified"
    if gb is None:
        return None, "uncertified"
    below = sec.poles(gb * (1 - 1e-7))
    if below is None:
        return None, "uncertified"
    # from the roots just below (Newton, the anchors of that solve held: f is affine
    # in g), the same certificate; continuation in g when that does not certify
    above = sec.poles(gb * (1 + 1e-7))
    if above is None:
        return None, "uncertified"
    h_lo = stability.boundary_distance(sec.roots(*below), None)
    h_hi = stability.boundary_distance(sec.roots(*above), None)
    if h_lo < 0 <= h_hi:
        return gb, "confirmed"
    return None, "rejected"


def _eig_near(K, g0: float, x0: float | None = None) -> float | None:
    """Method (b) about a candidate g0: the eigenvalues of the closed-loop matrix.

    Fast path (continuous modal plant, static controller): Brent in g on the
    real part of the closed-loop eigenvalue nearest j omega_0 (shift-invert
    iteration, O(n) per gain), then the *full* spectrum is checked: max Re < 0
    just below the root and > 0 just above. Otherwise (or if that check
    fails): Brent on the max real part of the full spectrum.
    """
    if K.rank_one and x0 is not None and x0 > 0:
        sigma = 1j * x0

        def re(g):
            return K.eigenvalue_near(g, sigma).real

        for delta in (1e-6, 1e-4, 1e-2):
            lo, hi = g0 * (1 - delta), g0 * (1 + delta)
            if re(lo) < 0 <= re(hi):
                try:
                    gb = brentq(re, lo, hi, xtol=1e-14 * hi, rtol=1e-15, maxiter=200)
                except ValueError:  # the shift-invert iteration gave NaN: the full spectrum
                    break
                if K.growth(gb * (1 - 1e-7)) < 0 <= K.growth(gb * (1 + 1e-7)):
                    return float(gb)
                break
    for delta in (1e-6, 1e-4, 1e-2, 0.2):
        lo, hi = g0 * (1 - delta), g0 * (1 + delta)
        hlo, hhi = K.growth(lo), K.growth(hi)
        if hlo < 0 <= hhi:
            return float(_bracket_root(K, lo, hi))
    return None


def _eig_scan(K) -> float | None:
    """Method (b) without a candidate: geometric scan, then Brent."""
    scale = K.gain_scale()
    prev = 0.0
    for g in np.geomspace(1e-2 * scale, 1e6 * scale, 9):
        if K.growth(g) >= 0:
            lo = prev if prev > 0 else g * 1e-3
            if K.growth(lo) >= 0:
                return float(lo)
            return float(_bracket_root(K, lo, g))
        prev = g
    return None


# ---------------------------------------------------------------- best damping
def parse_damping_modes(value, n_modes: int | None = None,
                        name: str = "damping_modes") -> tuple[int, ...] | None:
    """The modes (1-based) whose smallest damping a best-gain search maximises.

    Parameters
    ----------
    value : None, int, str or sequence of int
        None: every mode. An int K (or the string "K"): the lowest K modes,
        1..K (the meaning of ``modes=K`` and of ``--damping-modes K``). A
        sequence or a string "1,3" / "2-4": exactly those modes.
    n_modes : int, optional
        Modes the plant has (checks the numbers).
    name : str
        Name in error messages (e.g. '--damping-modes').

    Notes
    -----
    One meaning in the API: ``n_modes`` is how many modes the *plant* keeps
    (truncation); ``damping_modes`` (alias ``modes``) which modes the
    *objective* counts.
    """
    if value is None:
        return None
    if isinstance(value, str):
        text = value.strip()
        if text.isdigit():
            value = int(text)
        else:
            items = []
            for part in filter(None, (p.strip() for p in text.split(","))):
                lo, sep, hi = part.partition("-")
                try:
                    a = int(lo)
                    b = int(hi) if sep else a
                except ValueError:
                    raise ValueError(f"{name} must be K (the lowest K modes), a list like "
                                     f"'1,3' or a range like '2-4', got {value!r}") from None
                items.extend(range(a, b + 1))
            value = items
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        from ..._validation import check_int

        k = check_int(name, value, 1, n_modes)
        return tuple(range(1, k + 1))
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (list, tuple, range,
                                                                      np.ndarray, set)):
        raise ValueError(f"{name} must be K (the lowest K modes), a list of modes or a "
                         f"range like '2-4', got {value!r}"[:200])
    from ..._validation import check_int

    modes = tuple(sorted(set(check_int(name, v) for v in value)))
    if not modes:
        raise ValueError(f"{name} must name at least one mode, got {value!r}")
    top = n_modes if n_modes is not None else None
    for v in modes:
        if v < 1 or (top is not None and v > top):
            raise ValueError(f"{name} must be modes in 1..{top if top else 'N'}, got {v}")
    return modes


@small_problem
def best_damping_gain(model, actuator: int = 1, sensor: int | None = None,
                      quantity: str | None = None, kp: float = 0.0,
                      sample_time: float | None = None, delay_samples: int = 0, *,
                      controller=None, modes=None, discretisation="tustin",
                      n_modes=None, critical=None, damping_modes=None,
                      sensor_type: str | None = None) -> BestDamping:
    """The gain that maximises the smallest damping ratio of chosen modes.

    Any loop (SISO or MIMO :class:`~beamavc.control.FeedbackLoop`, or a model
    with the loop options of :func:`critical_gain`); for a MIMO loop the gain
    is a common multiplier of the whole controller (``K -> g K``).

    Parameters
    ----------
    damping_modes : int or sequence of int, optional
        The objective: the smallest closed-loop damping ratio of these modes
        (1-based) is maximised; an int K means the lowest K modes; default
        every mode (:func:`parse_damping_modes`).
    modes : int or sequence of int, optional
        The same as ``damping_modes`` (its earlier name; give one of them).
    n_modes : int, optional
        Modes kept in the *plant* (truncation), not the objective.
    critical : CriticalGain, optional
        Reuse a computed critical gain (else it is computed).

    Returns
    -------
    BestDamping
        ``degenerate`` is True when the optimum is the smallest gain of the
        search: the objective only falls as the gain grows from zero (e.g.
        a chosen mode loses damping at once), so "the best gain" is no gain.
        ``at_stability_limit`` is True when it lies at the critical gain (the
        chosen modes gain damping up to where another mode goes unstable).

    Notes
    -----
    The poles at each gain are the certified roots of the secular equation
    (:mod:`beamavc.control.secular`) for loops of at least
    :data:`SECULAR_POLES_ABOVE` states with proportional damping, else the
    dense eigenvalues (a damping matrix that is not diagonal in the modes: of
    the physical plant).

    The search runs over (0, g_crit) (or 1e-3..1e4 times the natural gain
    scale 1/max|L0| when the loop is stable for every gain), on a geometric
    grid followed by a bounded scalar search of the best bracket.
    """
    if modes is not None and damping_modes is not None:
        raise ValueError("give damping_modes or modes (the same objective), not both")
    from ..loop import mimo_loop_of  # MIMO loops: K -> g K
    from ..pair import as_pair

    if as_pair(model) is not None or isinstance(model, tuple) or hasattr(model, "n_inputs"):
        raise TypeError("best_damping_gain needs a FeedbackLoop or a structural model (it "
                        "maximises the damping of the structural modes, which a bare plant or "
                        "a (plant, controller) pair does not name); use critical_gain or "
                        "all_margins on a pair")
    sensor_type = quantity_argument(quantity, sensor_type)
    mimo = mimo_loop_of(model, actuator, sensor, controller, kp=kp, sensor_type=sensor_type,
                        sample_time=sample_time, delay_samples=delay_samples,
                        discretisation=discretisation, n_modes=n_modes)
    if mimo is not None:                  # the low-rank / dense algebra of u = w - g K y
        loop, K, sec, band_sec = mimo, mimo.algebra(), None, None
        names_in, names_out = mimo.channel_names
        channels = {"actuator_channels": names_in, "sensor_channels": names_out}
    else:
        loop = _reduced_loop(model, kp=kp, controller=controller, actuator=actuator,
                             sensor=sensor, quantity=sensor_type, sample_time=sample_time,
                             delay_samples=delay_samples, discretisation=discretisation,
                             n_modes=n_modes)
        K, sec, _, _ = _analysis_kernel(loop)
        band_sec = sec                  # the objective's branches: secular at every size
        if sec is not None and sec.n < SECULAR_POLES_ABOVE:
            sec = None                  # small loops: all poles by dense eigenvalues
        channels = {}

    def poles(g):
        return _secular_poles(sec, K, g)

    count = int(loop.displacement_plant.modes.count)
    chosen = parse_damping_modes(damping_modes if damping_modes is not None else modes, count,
                                 "damping_modes" if damping_modes is not None else "modes")
    if critical is not None:
        from ..._validation import check_instance

        check_instance("critical", critical, CriticalGain, "a CriticalGain (critical_gain(...))")
    crit = critical if critical is not None else critical_gain(loop)
    scale = K.gain_scale()
    hi = crit.gain if crit.gain is not None else 1e4 * scale

    def rows(an):
        return an.modes if chosen is None else [r for r in an.modes if r.mode in chosen]

    def result(g, an, degenerate=False, limit=False):
        """The one place a BestDamping is built (by keyword)."""
        worst = min(rows(an), key=lambda r: r.closed_damping)
        return BestDamping(gain=float(g), min_damping=worst.closed_damping, mode=worst.mode,
                           analysis=an, damping_modes=chosen, degenerate=degenerate,
                           at_stability_limit=limit, **channels)

    if hi == 0.0:
        return result(0.0, analyse_poles(loop, poles(0.0)), True)
    lo = min(1e-4 * scale, hi * 1e-4)
    if band_sec is not None:
        band_modes = chosen if chosen is not None else _auto_band(loop, count)
        while True:
            band = _BandObjective(band_sec, band_modes, count)
            out = _search(band, lo, hi, crit)
            if out is None:
                break
            g, degenerate, limit, value = out
            an = analyse_poles(loop, poles(g))         # every pole, once, at the result
            if abs(-value - min(r.closed_damping for r in rows(an))) <= BAND_CHECK:
                return result(g, an, degenerate, limit)
            if band_modes is None or chosen is not None:
                break
            # the smallest damping of every mode is not the band's at its best gain: the
            # band with the modes below it (and twice its lowest modes), else every mode
            below = {r.mode for r in an.modes if r.closed_damping < -value - BAND_CHECK}
            wider = set(band_modes) | below | set(range(1, min(2 * len(band_modes),
                                                              count) + 1))
            band_modes = None if len(wider) >= count else tuple(sorted(wider))

    def objective(logg):
        an = analyse_poles(loop, poles(float(np.exp(logg))))
        return -min(r.closed_damping for r in rows(an))

    g, degenerate, limit, _ = _search(objective, lo, hi, crit)
    return result(g, analyse_poles(loop, poles(g)), degenerate, limit)
