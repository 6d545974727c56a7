"""The scalar-gain loop of a (plant, controller) pair, and the kernel stability checks.

:class:`PairKernel` gives a SISO plant and controller (continuous) the
interface of a FeedbackLoop's kernel (``loop_response``, ``resonances``,
``poles``, ``growth``), so the one critical gain and the one set of margins
run on any plant; :func:`kernel_stable` and :func:`confirm_bound` are the
eigenvalue checks of a frequency-domain gain bound shared by
:mod:`.margins` and :mod:`.allmargins`.
"""

from __future__ import annotations

import numpy as np

from ..lti.statespace import StateSpace
from ._kernel import Kernel

__all__ = ["PairKernel", "as_pair", "confirm_bound", "kernel_stable", "loop_kernel", "pair_systems"]


class PairKernel:
    """The scalar-gain loop of a SISO plant and a SISO controller (continuous).

    ``u = w - g K(s) y``, ``L0(s) = K(s) P(s)``: the same interface as the
    kernel of :class:`~beamavc.control.FeedbackLoop` (``loop_response``,
    ``resonances``, ``poles``, ``growth``) so that the margin machinery works
    on any plant (a :class:`~beamavc.control.modal_plant.ModalPlant`, a beam's
    :func:`~beamavc.lti.plant.plant`) and any controller with a
    ``realization()``.

    Parameters
    ----------
    plant : StateSpace
        Continuous SISO plant (actuator command -> sensor signal).
    controller : StateSpace
        Continuous SISO controller (sensor signal -> actuator command),
        applied with negative feedback.
    """

    Ts = None
    delay = 0
    is_discrete = False

    def __init__(self, plant: StateSpace, controller: StateSpace):
        for name, sys in (("plant", plant), ("controller", controller)):
            if not isinstance(sys, StateSpace):
                raise TypeError(f"{name} must be a beamavc StateSpace, got "
                                f"{type(sys).__name__}")
            if sys.is_discrete:
                raise ValueError(f"{name} must be continuous (dt = None), got dt = {sys.dt}")
        if plant.n_inputs != controller.n_outputs or plant.n_outputs != controller.n_inputs:
            raise ValueError(f"controller must have {plant.n_outputs} inputs and "
                             f"{plant.n_inputs} outputs for this plant, got "
                             f"{controller.n_inputs} x {controller.n_outputs}")
        if plant.n_inputs != 1 or plant.n_outputs != 1:
            raise ValueError("the margins of a loop need a SISO plant, got "
                             f"{plant.n_outputs} outputs x {plant.n_inputs} inputs "
                             "(use loop-at-a-time margins on one channel)")
        self.plant, self.ctrl = plant, controller
        lam, X = np.linalg.eig(plant.A) if plant.n_states else (np.zeros(0), np.zeros((0, 0)))
        self._lam = lam
        self._modal = bool(plant.n_states) and np.linalg.cond(X) < 1e8
        if self._modal:
            self._b = np.linalg.solve(X, plant.B)[:, 0]
            self._c = (plant.C @ X)[0]
        self._poles_cache: dict[float, np.ndarray] = {}

    # frequency domain
    def plant_response(self, x, with_scale=False):
        s = 1j * np.atleast_1d(np.asarray(x, dtype=float))
        d = float(self.plant.D[0, 0])
        if self.plant.n_states and not self._modal:     # defective A: one solve per point
            P = self.plant.evaluate(s)[:, 0, 0]
            sc = np.abs(P)
        elif self._lam.size:
            terms = (self._c * self._b)[None, :] / (s[:, None] - self._lam[None, :])
            P = terms.sum(axis=1) + d
            sc = np.abs(terms).sum(axis=1) + abs(d)
        else:
            P = np.full(s.shape, d, dtype=complex)
            sc = np.full(s.shape, abs(d))
        return (P, sc) if with_scale else P

    def loop_response(self, x, with_floor=False):
        x = np.atleast_1d(np.asarray(x, dtype=float))
        P, sc = self.plant_response(x, with_scale=True)
        K = self.ctrl.evaluate(1j * x)[:, 0, 0]
        L = K * P
        return (L, 1e-13 * np.abs(K) * sc) if with_floor else L

    def resonances(self):
        lam = np.concatenate([self._lam, np.linalg.eigvals(self.ctrl.A)
                              if self.ctrl.n_states else np.zeros(0)])
        w = np.abs(lam)
        ok = w > 0
        w = w[ok]
        return w, np.maximum(np.abs(lam[ok].real), 1e-9 * np.maximum(w, 1.0))

    # eigenvalues
    def poles(self, g: float) -> np.ndarray:
        g = float(g)
        if g not in self._poles_cache:
            if len(self._poles_cache) > 16:
                self._poles_cache.pop(next(iter(self._poles_cache)))
            self._poles_cache[g] = feedback_poles(self.plant, self.ctrl, g)
        return self._poles_cache[g]

    def growth(self, g: float) -> float:
        lam = self.poles(g)
        return float(np.max(lam.real)) if lam.size else -np.inf

    #: 1 / (typical |L0| between resonances), the one definition of the loop kernels
    gain_scale = Kernel.gain_scale


def feedback_poles(plant: StateSpace, ctrl: StateSpace, g: float = 1.0) -> np.ndarray:
    """Eigenvalues of the loop u = -g K y (continuous, any number of channels)."""
    from .closed_loop import check_finite_state_matrix, closed_loop_state_matrix

    K = StateSpace(ctrl.A, ctrl.B, g * ctrl.C, g * ctrl.D)
    return np.linalg.eigvals(check_finite_state_matrix(closed_loop_state_matrix(plant, K), g))


def pair_systems(pair) -> tuple:
    """(plant, controller) of a ``(plant, controller)`` pair as StateSpace systems
    (a model's ``state_space()``, a controller's ``realization()``)."""
    plant, ctrl = pair
    if hasattr(plant, "state_space"):
        plant = plant.state_space()
    if hasattr(ctrl, "realization"):
        ctrl = ctrl.realization()
    return plant, ctrl


def loop_kernel(loop):
    """(kernel, nominal gain) of a FeedbackLoop or a ``(plant, controller)`` pair."""
    if isinstance(loop, tuple) and len(loop) == 2:
        plant, ctrl = pair_systems(loop)
        return PairKernel(plant, ctrl), 1.0
    if getattr(loop, "on_plant", False):
        return loop.algebra(), float(loop.gain)
    if hasattr(loop, "kernel"):
        return loop.kernel, float(loop.gain)
    raise TypeError("loop must be a FeedbackLoop or a (plant, controller) pair, got "
                    f"{type(loop).__name__}")


def kernel_stable(K, g) -> bool:
    from ..models import guards

    if _shown_unstable(K, g):          # one certain unstable pole: not every pole needed
        return False
    lam = K.poles(g)
    return guards.is_stable(lam, K.Ts if K.is_discrete else None, margin=1e-12)


#: real part [-, of |s|] from which a pole continued by Newton shows instability (well
#: above its own accuracy, 1e-12 |s|, and the dense eigenvalues', ~1e-9 |s|)
UNSTABLE_WITNESS = 1e-8


def _shown_unstable(K, g) -> bool:
    """True when the loop is unstable at ``g`` by one of its poles alone.

    The secular problem of a large continuous modal loop remembers the certified
    poles of the last gains (:meth:`~beamavc.control.secular.SecularProblem.poles`);
    those unstable at a gain within 5 % of g are continued to g by Newton's method
    (O(modes) per pole). A converged root with Re s > :data:`UNSTABLE_WITNESS` |s| is
    a closed-loop pole in the right half-plane whatever the others are, so the full
    pole set (O(modes^2)) is not needed to say "unstable" (``margin``: the gain
    margin's check just above the critical gain). False: not shown (decide by every
    pole)."""
    if getattr(K, "is_discrete", True) or not getattr(K, "modal", False) or \
            "_secular_problem" not in getattr(K, "__dict__", {}):
        return False
    sec = K.__dict__["_secular_problem"][0]
    cache = getattr(sec, "__dict__", {}).get("_cache", {}) if sec is not None else {}
    g = float(g)
    near = sorted((k for k, v in cache.items() if v is not None and k > 0 and g > 0
                   and abs(np.log(g / k)) <= 0.05), key=lambda k: abs(np.log(g / k)))
    for g0 in near:
        delta, oidx = cache[g0]
        up = np.flatnonzero(sec.roots(delta, oidx).real > 0)
        if up.size:
            d, ok = sec.newton(delta[up], oidx[up], g)
            r = sec.roots(d, oidx[up])
            if np.any(ok & (r.real > UNSTABLE_WITNESS * np.abs(r))):
                return True
    return False


def confirm_bound(K, gc, inside_below: bool) -> tuple[float, float]:
    """Check a gain bound gc by eigenvalues; (confirmed bound, relative distance).

    ``inside_below``: the stable side is g < gc (an upper bound) or g > gc.
    The eigenvalues are bisected if the bound is not bracketed within 1e-6.
    """
    d = 1e-6
    lo, hi = gc * (1 - d), gc * (1 + d)
    s_lo, s_hi = kernel_stable(K, lo), kernel_stable(K, hi)
    if inside_below and s_lo and not s_hi or (not inside_below) and s_hi and not s_lo:
        return gc, 0.0
    # widen until bracketed, then bisect (the frequency estimate was off)
    for d in (1e-4, 1e-2, 0.1, 0.5):
        lo, hi = gc * (1 - d), gc * (1 + d)
        s_lo, s_hi = kernel_stable(K, lo), kernel_stable(K, hi)
        if s_lo != s_hi:
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                if kernel_stable(K, mid) == s_lo:
                    lo = mid
                else:
                    hi = mid
                if hi - lo <= 1e-12 * hi:
                    break
            g = 0.5 * (lo + hi)
            return g, abs(g - gc) / g
    return gc, float("inf")


def as_pair(model):
    """A ``(plant, controller)`` pair, or a bare StateSpace plant (with the unit static
    feedback ``u = w - g y``): the pair; None for a model or a FeedbackLoop."""
    if isinstance(model, tuple) and len(model) == 2:
        return None if _is_mimo_plant(model[0]) else model
    if getattr(model, "on_plant", False):           # a FeedbackLoop on a bare plant: its
        if model.is_mimo:                           # MIMO: the loop's own algebra
            return None
        return (model.plant, model.controller_system)   # controller, scanned by g (K -> g K)
    if isinstance(model, StateSpace):
        if _is_mimo_plant(model):                   # MIMO: a loop on the bare plant
            return None
        from .protocol import static_gain

        return (model, static_gain(np.eye(model.n_inputs, model.n_outputs)))
    return None


def _is_mimo_plant(plant) -> bool:
    return isinstance(plant, StateSpace) and (plant.n_inputs, plant.n_outputs) != (1, 1)


def _is_matrix_controller(c) -> bool:
    if isinstance(c, StateSpace):
        return (c.n_inputs, c.n_outputs) != (1, 1)
    if hasattr(c, "realization") or isinstance(c, (bool, str)):
        return False
    try:
        return np.asarray(c, dtype=float).size > 1
    except (TypeError, ValueError):
        return False


def _chosen_channels(loop, P):
    """(input numbers, output numbers) the loop's actuator/sensor choose on the bare plant
    ``P`` (1-based), or None for all of them (actuator 1, the default, and no sensor)."""
    a, s = loop.actuator, loop.sensor
    if s is None and not isinstance(a, (list, tuple, np.ndarray)) and a == 1:
        return None

    def numbers(name, value, count):
        if value is None:
            return tuple(range(1, count + 1))
        items = list(np.atleast_1d(np.asarray(value, dtype=object)).ravel())
        out = []
        for v in items:
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) \
                    or not 1 <= v <= count:
                raise ValueError(f"{name} = {value!r}: on a bare plant the {name}s are the "
                                 f"plant's {'inputs' if name == 'actuator' else 'outputs'} "
                                 f"1..{count} (channel numbers)")
            out.append(int(v))
        if len(set(out)) != len(out):
            raise ValueError(f"{name} = {value!r}: each channel once")
        return tuple(out)

    chosen = (numbers("actuator", a, P.n_inputs), numbers("sensor", s, P.n_outputs))
    full = (tuple(range(1, P.n_inputs + 1)), tuple(range(1, P.n_outputs + 1)))
    return None if chosen == full else chosen


def _setup_mimo_plant_loop(loop, everything) -> None:
    """The MIMO loop on all the channels of a bare plant (see :func:`setup_plant_loop`)."""
    from .._validation import check_finite
    from ._mimo_parts import _normalise

    P = loop.model
    if not isinstance(P, StateSpace):         # pragma: no cover - setup_plant_loop decides
        raise TypeError(f"model must be a StateSpace here, got {type(P).__name__}")
    for name, value, default in (("sample_time", loop.sample_time, None),
                                 ("delay_samples", loop.delay_samples, 0),
                                 ("n_modes", loop.n_modes, None)):
        if value != default:
            raise ValueError(f"{name} = {value!r}: a loop on a bare plant takes the plant's "
                             "own inputs and outputs as they are (no sampling or truncation)")
    object.__setattr__(loop, "_is_mimo", True)
    object.__setattr__(loop, "actuator", everything[0])
    object.__setattr__(loop, "sensor", everything[1])
    object.__setattr__(loop, "multiplier", check_finite("gain", loop.multiplier))
    K = _normalise(loop, loop.controller)
    if K.is_discrete:
        raise ValueError(f"controller of a loop on a bare plant must be continuous, got dt = "
                         f"{K.dt!r}")
    loop.__dict__["_controller_system"] = K


def setup_plant_loop(loop) -> None:
    """Validate a FeedbackLoop on a bare plant (in place): a continuous StateSpace, a
    controller (a number: the static gain, a StateSpace or any controller with
    ``realization()``; MIMO: also a gain matrix or one gain per channel), no timing or
    mode options (the plant is as given).

    The loop closes all the plant's channels (actuator 1, the default, and no sensor),
    or those ``actuator`` and ``sensor`` choose: the plant's input and output numbers
    (1-based; a sensor left out is every output). More than one channel (or a
    controller that is not 1 x 1) makes a MIMO loop: ``actuators`` are its inputs,
    ``sensors`` its outputs, and the analyses run on the MIMO algebra."""
    from .._validation import check_finite
    from .protocol import static_gain

    P = loop.model
    if not isinstance(P, StateSpace):         # pragma: no cover - FeedbackLoop decides
        raise TypeError(f"model must be a StateSpace here, got {type(P).__name__}")
    if P.is_discrete:
        raise ValueError(f"model: a loop on a bare plant needs a continuous plant, got dt = "
                         f"{P.dt!r}")
    chosen = _chosen_channels(loop, P)
    if chosen is not None:                    # some of the plant's channels
        P = P.select(*chosen)
        loop.__dict__["_selected_plant"] = P
        everything = chosen
    else:
        everything = (tuple(range(1, P.n_inputs + 1)), tuple(range(1, P.n_outputs + 1)))
    m, p = P.n_inputs, P.n_outputs
    if (m, p) != (1, 1) or _is_matrix_controller(loop.controller):
        _setup_mimo_plant_loop(loop, everything)
        return
    if chosen is not None:
        object.__setattr__(loop, "actuator", chosen[0][0])
        object.__setattr__(loop, "sensor", chosen[1][0])
    for name, value, default in (("actuator", loop.actuator, everything[0][0]),
                                 ("sensor", loop.sensor, None if chosen is None
                                  else everything[1][0]),
                                 ("sample_time", loop.sample_time, None),
                                 ("delay_samples", loop.delay_samples, 0),
                                 ("n_modes", loop.n_modes, None)):
        if value != default:
            raise ValueError(f"{name} = {value!r}: a loop on a bare plant takes the plant's "
                             "own input and output as they are (no channels, sampling or "
                             "truncation)")
    c = loop.controller
    if isinstance(c, (int, float, np.floating, np.integer)) and not isinstance(c, bool):
        K = static_gain([[check_finite("controller", c)]])
    elif isinstance(c, StateSpace):
        K = c
    elif hasattr(c, "realization"):
        K = c.realization()
    else:
        raise TypeError(f"controller must be a number, a StateSpace or a controller with "
                        f"realization(), got {type(c).__name__}")
    if K.n_inputs != 1 or K.n_outputs != 1 or K.is_discrete:
        raise ValueError("controller of a loop on a bare plant must be continuous SISO, got "
                         f"{K.n_outputs} x {K.n_inputs}, dt = {K.dt!r}")
    object.__setattr__(loop, "multiplier", check_finite("gain", loop.multiplier))
    loop.__dict__["_controller_system"] = K
