"""Certified robustness: proofs of stability over parameter boxes, guaranteed worst cases.

:func:`robust_critical_gain` (:mod:`.robust`) searches a box and proves
nothing. :func:`certify_stability` returns a three-way verdict that is
never wrong:

* ``certified_stable``: every point of the box has every closed-loop pole
  in the region (Re s < 0, or damping ratio > ``min_damping``);
* ``unstable``: a counterexample point with a pole outside the region,
  enclosed rigorously (ball arithmetic);
* ``undecided``: boxes left at the resolution or the budget asked for, with
  their volume.

What is enclosed
----------------
The closed loop's pencil ``s E(p) - A(p)`` (:mod:`._parametric`: the full
physical model, every degree of freedom, no modal truncation, so no mode is
left out of the proof; N small, e.g. the paper's N = 5 lumped beam with 10
states). The boundary of the region is the ray ``s = w d`` (d = j: the
imaginary axis; d = -zeta0 + j sqrt(1 - zeta0^2): the damping-ratio
sector; by symmetry of real matrices one ray suffices), in two charts:

* forward, w in [0, W]: ``T(w, p) = w d E(p) - A(p)``,
* reverse, u = 1/w in [0, 1/W]: ``E(p) - u conj(d) A(p)``; at u = 0 it is
  E(p) itself, so the same test proves E (the mass matrix) nonsingular
  over the box: no pole escapes to infinity.

Branch and bound over (parameter box x chart interval) proves ``T``
nonsingular on every cell by :meth:`._enclose.ChartTest.nonsingular` (a
ball-arithmetic enclosure of ``I - X T`` over the cell, whose spectral
radius bound below 1 excludes a singular member), after a floating-point
filter (most failing cells never reach intervals). Then no pole touches
the boundary anywhere in the box; the box is connected and E(p) never
singular, so the poles move continuously and stay on one side: one point
with all poles verified inside (:func:`._enclose.verified_poles`,
acb_mat.eig) proves the whole box.

:func:`certified_critical_gain` bisects the gain with this certifier (the
gain from 0 to g as one more box dimension): ``low`` is the largest g such
that the loop is certified stable for every parameter and every gain in
[0, g]; ``high`` a gain with a verified unstable counterexample point,
returned with it. :func:`certified_min_damping` does the same for the
smallest modal damping ratio over the box.

Needs python-flint (``pip install 'beamavc[certify]'``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ._enclose import ChartTest, verified_poles
from ._parametric import FREQ, PARAMETERS, loop_pencil

__all__ = ["PARAMETERS", "Certificate", "Counterexample", "DampingInterval", "GainInterval",
           "PoleCloud", "certified_critical_gain", "certified_min_damping",
           "certify_stability", "parameter_ranges", "pole_cloud"]

VERDICTS = ("certified_stable", "unstable", "undecided")


# ---------------------------------------------------------------- ranges
def nominal_values(loop) -> dict:
    """Nominal value of each :data:`PARAMETERS` entry on ``loop`` (its units)."""
    m = loop.model
    out = {"tip_mass": 0.0, "gain": float(loop.gain)}
    for name in ("youngs_modulus", "density"):
        try:
            out[name] = float(m.physical_parameter(name))
        except (AttributeError, ValueError):
            pass
    d = m.damping
    if hasattr(d, "alpha"):
        out.update(alpha=float(d.alpha), beta=float(d.beta))
    pos = m.dof_map.node_positions_m if hasattr(m, "dof_map") else None
    if pos is not None and isinstance(loop.sensor, int):
        out["sensor_position"] = float(pos[loop.sensor - 1])
    if pos is not None and isinstance(loop.actuator, int):
        out["actuator_position"] = float(pos[loop.actuator - 1])
    return out


def parameter_ranges(loop, spec) -> dict:
    """``{name: (low, high)}`` in the parameters' units from ``spec``.

    Parameters
    ----------
    loop : FeedbackLoop
    spec : str, mapping or sequence
        A mapping ``name -> (low, high)`` (absolute, units of
        :data:`PARAMETERS`) or ``name -> percent`` (+- % of the nominal
        value), e.g. a study's ``[uncertain]`` table
        (:meth:`beamavc.study.Uncertain.ranges`); a string
        ``"youngs_modulus=5,tip_mass=0:0.02"`` (``a:b`` an absolute range, a
        number a percent; :func:`beamavc._validation.parse_named_ranges`); or
        :class:`~beamavc.control.analysis.robust.Uncertainty` items.

    Raises
    ------
    ValueError
        An unknown name, ``low > high``, a percent of a zero nominal value.
    """
    from ..._validation import check_finite, parse_named_ranges, suggest

    if isinstance(spec, str):
        spec = dict(parse_named_ranges(spec, "uncertain parameters"))
    elif not isinstance(spec, Mapping):
        spec = {getattr(u, "name", None) or u[0]:
                (getattr(u, "value", None) if hasattr(u, "value") else u[1]) for u in spec}
    if not spec:
        raise ValueError("uncertain parameters: name at least one, got none")
    nominal = nominal_values(loop)
    out = {}
    for name, v in spec.items():
        if name not in PARAMETERS:
            raise ValueError(f"uncertain parameter {name!r} must be one of "
                             f"{', '.join(PARAMETERS)}{suggest(name, PARAMETERS)}")
        if isinstance(v, (tuple, list)):
            if len(v) != 2:
                raise ValueError(f"{name} range must be (low, high), got {v!r}")
            lo, hi = (check_finite(name, x) for x in v)
        else:
            pct = check_finite(name, v)
            if pct < 0:
                raise ValueError(f"{name}: +-{pct:g} % must be >= 0")
            x0 = nominal.get(name)
            if not x0:
                raise ValueError(f"{name}: a percent needs a nonzero nominal value (got "
                                 f"{x0!r}); give an absolute range LOW:HIGH")
            lo, hi = sorted((x0 * (1 - pct / 100), x0 * (1 + pct / 100)))
        if lo > hi:
            raise ValueError(f"{name} range ({lo:g}, {hi:g}) must have low <= high")
        positive = ("youngs_modulus", "density")
        if name in positive and lo <= 0:
            raise ValueError(f"{name} range ({lo:g}, {hi:g}) must stay > 0")
        if name in ("alpha", "beta", "tip_mass") and lo < 0:
            raise ValueError(f"{name} range ({lo:g}, {hi:g}) must stay >= 0")
        out[name] = (float(lo), float(hi))
    return out


def _variable_range(pencil, name, lo, hi) -> tuple[float, float]:
    """The variable's interval (outward rounded) for the user's range [lo, hi]."""
    if name in pencil.offsets:                   # positions: t in [0, 1] exactly
        return 0.0, 1.0
    x0, scale = pencil.variables[name]
    a, b = lo / scale, hi / scale
    if scale != 1.0:                             # one ulp outwards covers the rounding
        a, b = np.nextafter(a, -np.inf), np.nextafter(b, np.inf)
    return float(a), float(b)


# ---------------------------------------------------------------- results
@dataclass(frozen=True)
class Counterexample:
    """A parameter point with a closed-loop pole outside the region, verified.

    Attributes
    ----------
    parameters : dict
        Parameter values (their units), the uncertain ones and the gain.
    pole : complex
        Midpoint of the verified enclosure of the offending pole [rad/s].
    pole_real : tuple of float
        Rigorous bounds (low, high) of its real part [1/s].
    damping_ratio : tuple of float
        Rigorous bounds (low, high) of its damping ratio -Re s / |s| [-].
    """

    parameters: dict
    pole: complex
    pole_real: tuple
    damping_ratio: tuple

    def to_dict(self) -> dict:
        return {"parameters": dict(self.parameters),
                "pole": {"real": self.pole.real, "imag": self.pole.imag},
                "pole_real_bounds": list(self.pole_real),
                "damping_ratio_bounds": list(self.damping_ratio),
                "frequency_hz": abs(self.pole.imag) / (2 * math.pi)}


@dataclass(frozen=True)
class Certificate:
    """Result of :func:`certify_stability`.

    Attributes
    ----------
    verdict : {'certified_stable', 'unstable', 'undecided'}
    boxes_checked : int
        Cells (parameter box x frequency interval) tested.
    undecided_volume : float
        Fraction of the parameter box left undecided (an upper bound of the
        union of the undecided boxes; 0 unless 'undecided').
    counterexample : Counterexample or None
    undecided_boxes : tuple of dict
        The undecided parameter boxes, name -> (low, high).
    ranges : dict
        The box, name -> (low, high).
    region : str
        The region the poles are certified in.
    time_s : float
    """

    verdict: str
    boxes_checked: int
    undecided_volume: float
    counterexample: Counterexample | None
    undecided_boxes: tuple
    ranges: dict
    region: str
    time_s: float
    enclosed: str = ("the closed-loop pencil s E(p) - A(p) on the region's boundary ray "
                     "(and its reversal E(p) - A(p)/s towards infinity), all degrees of "
                     "freedom of the model")

    @property
    def stable(self) -> bool:
        return self.verdict == "certified_stable"

    def to_dict(self) -> dict:
        return {"verdict": self.verdict, "boxes_checked": self.boxes_checked,
                "undecided_volume": self.undecided_volume,
                "counterexample": None if self.counterexample is None
                else self.counterexample.to_dict(),
                "undecided_boxes": [{k: list(v) for k, v in b.items()}
                                    for b in self.undecided_boxes[:50]],
                "ranges": {k: list(v) for k, v in self.ranges.items()},
                "region": self.region, "enclosed": self.enclosed, "time_s": self.time_s}


@dataclass(frozen=True)
class GainInterval:
    """Result of :func:`certified_critical_gain`: min over the box of the critical gain
    lies in [low, high].

    Attributes
    ----------
    low : float
        The loop is certified stable for every parameter in the box and every
        gain in [0, low] (0: nothing certified).
    high : float
        A gain at which ``counterexample`` (a point of the box) is verified
        unstable (inf: none found).
    counterexample : Counterexample or None
        The point attaining ``high``.
    width_reached : bool
        ``high - low <= rel_width * high``.
    boxes_checked : int
    certificates : int
        Certifier runs.
    time_s : float
    """

    low: float
    high: float
    counterexample: Counterexample | None
    width_reached: bool
    boxes_checked: int
    certificates: int
    time_s: float
    ranges: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"low": self.low, "high": self.high, "width_reached": self.width_reached,
                "counterexample": None if self.counterexample is None
                else self.counterexample.to_dict(),
                "boxes_checked": self.boxes_checked, "certificates": self.certificates,
                "time_s": self.time_s}


@dataclass(frozen=True)
class DampingInterval:
    """Result of :func:`certified_min_damping`: the smallest modal damping ratio over the
    box lies in [low, high]; ``counterexample`` has a pole with ratio <= high."""

    low: float
    high: float
    counterexample: Counterexample | None
    width_reached: bool
    boxes_checked: int
    time_s: float

    def to_dict(self) -> dict:
        return {"low": self.low, "high": self.high, "width_reached": self.width_reached,
                "counterexample": None if self.counterexample is None
                else self.counterexample.to_dict(),
                "boxes_checked": self.boxes_checked, "time_s": self.time_s}


# ---------------------------------------------------------------- the region
@dataclass(frozen=True)
class _Region:
    """Poles with damping ratio > zeta0 (zeta0 = 0: the open left half-plane)."""

    zeta0: float = 0.0

    @property
    def direction(self) -> complex:
        z = self.zeta0
        return complex(-z, math.sqrt(1.0 - z * z))

    def text(self) -> str:
        return ("Re s < 0 (open left half-plane)" if self.zeta0 == 0 else
                f"damping ratio > {self.zeta0:g} (sector)")

    def float_outside(self, lam: np.ndarray) -> int | None:
        """Index of a float pole clearly outside the region, else None."""
        a = np.abs(lam)
        zeta = np.where(a > 0, -lam.real / np.where(a > 0, a, 1), 1.0)
        i = int(np.argmin(zeta))
        return i if zeta[i] < self.zeta0 - 1e-9 else None

    @staticmethod
    def _zeta(z):
        """Rigorous bounds of the damping ratio -Re z / |z| of a ball z."""
        nre = -z.real
        lo_abs, hi_abs = z.abs_lower(), z.abs_upper()
        if not lo_abs > 0:
            return -1.0, 1.0
        q_lo = [nre.lower() / hi_abs, nre.lower() / lo_abs]
        q_hi = [nre.upper() / hi_abs, nre.upper() / lo_abs]
        lo = min(float(x.lower()) for x in q_lo)
        hi = max(float(x.upper()) for x in q_hi)
        return max(lo, -1.0), min(hi, 1.0)

    def inside(self, z) -> bool:
        """The ball z lies inside the region (rigorous)."""
        if self.zeta0 == 0:
            return bool(z.real < 0)
        return self._zeta(z)[0] > self.zeta0 and bool(z.real < 0)

    def outside(self, z) -> bool:
        """The ball z lies outside the region (rigorous)."""
        if self.zeta0 == 0:
            return bool(z.real > 0)
        return self._zeta(z)[1] < self.zeta0


# ---------------------------------------------------------------- the certifier
class _Certifier:
    """Branch and bound of one pencil over one box (see the module docstring)."""

    def __init__(self, pencil, var_ranges: dict, region: _Region, resolution: float,
                 max_boxes: int, progress=None, balls: bool = False):
        self.pencil, self.region, self.balls = pencil, region, balls
        self.uncertain = [n for n, (a, b) in var_ranges.items() if b > a]
        self.given = list(var_ranges)
        used = sorted({v for t in (pencil.e_terms, pencil.a_terms) for m in t for v in m})
        self.names = used + [FREQ]
        self.lo0 = np.array([var_ranges[n][0] if n in var_ranges else pencil.variables[n][0]
                             for n in used] + [0.0])
        self.hi0 = np.array([var_ranges[n][1] if n in var_ranges else pencil.variables[n][0]
                             for n in used] + [0.0])
        self.pdims = [i for i, n in enumerate(used) if self.hi0[i] > self.lo0[i]]
        self.fdim = len(used)
        self.resolution, self.max_boxes, self.progress = resolution, max_boxes, progress
        self.tests = [ChartTest(pencil.chart(region.direction, rev), self.names)
                      for rev in (False, True)]
        self.checked = 0
        self._seen: dict = {}

    # ------------------------------------------------------------ points
    def point(self, x: np.ndarray) -> dict:
        return {n: float(v) for n, v in zip(self.names[:-1], x[:-1])}

    def user_point(self, pt: dict) -> dict:
        return {n: self.pencil.user_value(n, pt[n]) for n in self.names[:-1]
                if n in self.given or n == "gain"}

    def counterexample(self, x: np.ndarray) -> Counterexample | None:
        """A verified counterexample at the point x (full variable vector), else None."""
        key = tuple(x[:-1])
        if key in self._seen:
            return self._seen[key]
        self._seen[key] = None
        pt = self.point(x)
        try:
            lam = self.pencil.eigenvalues(pt)
        except (np.linalg.LinAlgError, ValueError):
            return None
        if not np.all(np.isfinite(lam)) or self.region.float_outside(lam) is None:
            return None
        balls = verified_poles(self.pencil, pt)
        if balls is None:
            return None
        for z in balls:
            if self.region.outside(z):
                re = (float(z.real.lower()), float(z.real.upper()))
                pole = complex(float(z.real.mid()), float(z.imag.mid()))
                cx = Counterexample(self.user_point(pt), pole, re, _Region._zeta(z))
                self._seen[key] = cx
                return cx
        return None

    def margin(self, x: np.ndarray) -> float:
        """Float distance of the poles at x into the region (< 0: a pole outside):
        the smallest damping ratio minus zeta0, scaled by the pole's modulus."""
        lam = self.pencil.eigenvalues(self.point(x))
        a = np.abs(lam)
        zeta = np.where(a > 0, -lam.real / np.where(a > 0, a, 1), 1.0)
        return float(np.min(zeta - self.region.zeta0))

    def local_search(self, starts, n_starts: int = 3):
        """Local minimisation of the float margin from the best starts (bounded
        Powell); a verified counterexample where it goes negative, else None."""
        if not self.pdims:
            return None
        from scipy.optimize import minimize

        lo, hi = self.lo0[self.pdims], self.hi0[self.pdims]
        span = hi - lo

        def full(y):
            x = 0.5 * (self.lo0 + self.hi0)
            x[self.pdims] = lo + np.clip(y, 0, 1) * span
            return x

        def f(y):
            try:
                return self.margin(full(y))
            except (np.linalg.LinAlgError, ValueError):
                return np.inf

        scored = sorted(starts, key=lambda x: self.margin(x))[:n_starts]
        for x in scored:
            y0 = (x[self.pdims] - lo) / span
            res = minimize(f, y0, method="Powell", bounds=[(0, 1)] * len(y0),
                           options={"maxfev": 60 * len(y0), "xtol": 1e-6})
            if res.fun < 0:
                cx = self.counterexample(full(res.x))
                if cx is not None:
                    return cx
        return None

    def reference_inside(self, x: np.ndarray) -> bool | None:
        """All poles at x verified inside (True), one verified outside (False), else None."""
        balls = verified_poles(self.pencil, self.point(x))
        if balls is None:
            return None
        if all(self.region.inside(z) for z in balls):
            return True
        return None

    # ------------------------------------------------------------ search
    def run(self) -> tuple[str, Counterexample | None, list]:
        lo0, hi0 = self.lo0.copy(), self.hi0.copy()
        centre = 0.5 * (lo0 + hi0)
        # a cheap float search first: centre, corners (k <= 8), a few random points
        pts = [centre]
        k = len(self.pdims)
        rng = np.random.default_rng(0)
        if k <= 8:
            for bits in range(2 ** k):
                x = centre.copy()
                for j, i in enumerate(self.pdims):
                    x[i] = hi0[i] if bits >> j & 1 else lo0[i]
                pts.append(x)
        for _ in range(16):
            x = centre.copy()
            x[self.pdims] = lo0[self.pdims] + rng.random(k) * (hi0 - lo0)[self.pdims]
            pts.append(x)
        for x in pts:
            cx = self.counterexample(x)
            if cx is not None:
                return "unstable", cx, []
        cx = self.local_search(pts)
        if cx is not None:
            return "unstable", cx, []
        if self.reference_inside(centre) is not True:
            return "undecided", None, [(lo0, hi0)]
        lam = self.pencil.eigenvalues(self.point(centre))
        W = 2.0 * float(np.max(np.abs(lam)))
        stack = []
        for rev, top in ((True, 1.0 / W), (False, W)):
            a, b = lo0.copy(), hi0.copy()
            a[self.fdim], b[self.fdim] = 0.0, top
            stack.append((a, b, int(rev)))
        minw = (hi0 - lo0) * self.resolution
        undecided = []
        last = time.perf_counter()
        while stack:
            a, b, chart = stack.pop()
            if self.checked >= self.max_boxes:
                undecided.append((a, b))
                continue
            self.checked += 1
            if self.progress is not None and time.perf_counter() - last > 0.5:
                last = time.perf_counter()
                self.progress(self.checked, self.checked + len(stack))
            test = self.tests[chart]
            ok, state, scores = test.estimate(a, b)
            if ok and (test.nonsingular(a, b, state) if self.balls else
                       test.nonsingular_float(a, b, state)):
                continue
            if ok:                                   # float said yes, balls said no
                scores = (b - a) / np.where(hi0 > lo0, hi0 - lo0, 1.0)
                scores[self.fdim] = 1.0
            width = b - a
            fmin = 1e-9 * b[self.fdim] if b[self.fdim] > 0 else 0.0
            can = np.zeros(len(width), dtype=bool)
            can[self.pdims] = width[self.pdims] > minw[self.pdims]
            can[self.fdim] = width[self.fdim] > max(fmin, 1e-12)
            if not can.any():
                cx = self.counterexample(0.5 * (a + b))
                if cx is not None:
                    return "unstable", cx, []
                undecided.append((a, b))
                continue
            s = np.where(can, scores, -np.inf)
            i = int(np.argmax(s))
            if not np.isfinite(s[i]) or s[i] <= 0:
                i = int(np.argmax(np.where(can, width / np.where(hi0 > lo0, hi0 - lo0,
                                                                 max(b[self.fdim], 1.0)),
                                           -np.inf)))
            m = 0.5 * (a[i] + b[i])
            b1, a2 = b.copy(), a.copy()
            b1[i], a2[i] = m, m
            if i != self.fdim:                       # a new parameter box: look for trouble
                for lo_, hi_ in ((a, b1), (a2, b)):
                    cx = self.counterexample(0.5 * (lo_ + hi_))
                    if cx is not None:
                        return "unstable", cx, []
            stack.append((a2, b, chart))
            stack.append((a, b1, chart))
        if undecided:
            for a, b in undecided:                   # a last look at their centres
                cx = self.counterexample(0.5 * (a + b))
                if cx is not None:
                    return "unstable", cx, []
            return "undecided", None, undecided
        return "certified_stable", None, []

    def volume(self, boxes) -> float:
        """Upper bound of the fraction of the parameter box covered by ``boxes``."""
        if not self.pdims:
            return 1.0 if boxes else 0.0
        w0 = (self.hi0 - self.lo0)[self.pdims]
        unit = sorted({tuple(np.round(np.concatenate([(a[self.pdims] - self.lo0[self.pdims])
                                                       / w0,
                                                       (b[self.pdims] - self.lo0[self.pdims])
                                                       / w0]), 15)) for a, b in boxes})
        k = len(self.pdims)
        arr = [np.array(u) for u in unit]
        keep = []
        for i, u in enumerate(arr):
            inside = any(j != i and np.all(v[:k] <= u[:k]) and np.all(u[k:] <= v[k:])
                         and not np.array_equal(u, v) for j, v in enumerate(arr))
            if not inside:
                keep.append(u)
        return float(min(1.0, sum(np.prod(u[k:] - u[:k]) for u in keep)))

    def boxes(self, boxes) -> tuple:
        out = []
        for a, b in boxes:
            out.append({n: (self.pencil.user_value(n, a[i]), self.pencil.user_value(n, b[i]))
                        for i, n in enumerate(self.names[:-1]) if i in self.pdims})
        return tuple(out)


def _prepare(loop, ranges):
    from ..loop import FeedbackLoop

    if not isinstance(loop, FeedbackLoop):
        raise TypeError(f"loop must be a FeedbackLoop (SISO), got {type(loop).__name__}")
    if loop.is_mimo or loop.on_plant:
        raise ValueError(f"loop: the certified enclosure covers a SISO loop on a model; got "
                         f"{'a MIMO loop' if loop.is_mimo else 'a loop on a bare plant'} "
                         "(robust_critical_gain takes it, uncertified)")
    rng = parameter_ranges(loop, ranges)
    try:
        pencil = loop_pencil(loop, rng)
    except ValueError as err:
        raise ValueError(f"certify: {err}") from None
    var = {n: _variable_range(pencil, n, lo, hi) for n, (lo, hi) in rng.items()}
    return rng, pencil, var


def certify_stability(loop, ranges, *, min_damping: float = 0.0, resolution: float = 1 / 512,
                      max_boxes: int = 200_000, progress=None) -> Certificate:
    """Prove the loop stable over a box of parameters, or find a verified counterexample.

    Parameters
    ----------
    loop : FeedbackLoop
        A continuous SISO loop with node actuator and sensor, Rayleigh
        damping (any damping when only the gain or the positions vary, and a
        fixed damping matrix with any parameter but alpha and beta), a
        controller on the
        displacement/velocity (VelocityFeedback, PDController, an LTIController
        with a gain).
    ranges : mapping or str
        The box; see :func:`parameter_ranges` (names in :data:`PARAMETERS`,
        including ``gain``).
    min_damping : float
        Certify every pole's damping ratio > this (0: Re s < 0) [-].
    resolution : float
        Smallest cell width as a fraction of each parameter's range.
    max_boxes : int
        Budget of cells; beyond it the rest is undecided.
    progress : callable, optional
        ``progress(done, total)`` (e.g. :class:`beamavc.progress.Progress`).

    Returns
    -------
    Certificate

    Raises
    ------
    ValueError
        A loop or parameter the certifier does not cover; python-flint absent.
    """
    from ..._validation import check_int, check_nonnegative, check_positive

    t0 = time.perf_counter()
    z0 = check_nonnegative("min_damping", min_damping)
    if z0 >= 1:
        raise ValueError(f"min_damping must be < 1, got {z0:g}")
    res = check_positive("resolution", resolution)
    check_int("max_boxes", max_boxes, 1)
    rng, pencil, var = _prepare(loop, ranges)
    c = _Certifier(pencil, var, _Region(z0), min(res, 1.0), max_boxes, progress)
    verdict, cx, und = c.run()
    vol = c.volume(und) if verdict == "undecided" else 0.0
    return Certificate(verdict, c.checked, vol, cx, c.boxes(und), rng, _Region(z0).text(),
                       time.perf_counter() - t0)


# ---------------------------------------------------------------- worst cases
def _first_crossing(pencil, pt: dict, region: _Region, g_start: float,
                    name: str = "gain") -> float:
    """Smallest gain at which the float poles at pt leave the region (bisection on a
    doubling bracket; inf if none below 1e12 g_start) - an estimate, verified after."""
    def bad(g):
        lam = pencil.eigenvalues({**pt, name: g})
        return region.float_outside(lam) is not None

    lo, hi = 0.0, max(g_start, 1e-12)
    while not bad(hi):
        lo, hi = hi, 2 * hi
        if hi > 1e12 * max(g_start, 1.0):
            return math.inf
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if bad(mid):
            hi = mid
        else:
            lo = mid
        if hi - lo <= 1e-10 * hi:
            break
    return hi


def _verified_above(c: _Certifier, pt: dict, g: float) -> tuple[float, Counterexample | None]:
    """The smallest of g (1 + 10^-k) verified unstable at pt, with its counterexample."""
    idx = c.names.index("gain")
    for step in (1e-9, 1e-7, 1e-5, 1e-3, 1e-2, 5e-2):
        gg = g * (1 + step)
        x = np.array([pt.get(n, c.lo0[i]) for i, n in enumerate(c.names[:-1])] + [0.0])
        x[idx] = gg
        cx = c.counterexample(x)
        if cx is not None:
            return gg, cx
    return math.inf, None


def certified_critical_gain(loop, ranges, *, rel_width: float = 0.02,
                            resolution: float = 1 / 512, max_boxes: int = 50_000,
                            progress=None) -> GainInterval:
    """The worst-case critical gain over the box as a guaranteed interval [low, high].

    Parameters
    ----------
    loop : FeedbackLoop
        As for :func:`certify_stability`; its gain is replaced.
    ranges : mapping or str
        The parameter box (without ``gain``).
    rel_width : float
        Requested relative width (high - low) / high.
    resolution, max_boxes, progress
        As for :func:`certify_stability` (per certifier run).

    Returns
    -------
    GainInterval
        ``low``: certified stable for every parameter and every gain in
        [0, low]; ``high``: a verified unstable counterexample at that gain.
    """
    return _bisect(loop, ranges, "gain", rel_width, resolution, max_boxes, progress)


def certified_min_damping(loop, ranges, *, abs_width: float = 1e-4,
                          resolution: float = 1 / 512, max_boxes: int = 50_000,
                          progress=None) -> DampingInterval:
    """The smallest modal damping ratio of the closed loop over the box, as an interval.

    ``low``: every pole at every point of the box has damping ratio > low
    (certified); ``high``: a point with a pole whose ratio is verified <= high.
    """
    from ..._validation import check_positive

    t0 = time.perf_counter()
    width = check_positive("abs_width", abs_width)
    rng, pencil, var = _prepare(loop, ranges)
    c0 = _Certifier(pencil, var, _Region(0.0), resolution, max_boxes)
    # upper end: the least damped pole over the centre and corners, verified
    best, best_pt = math.inf, None
    for x in _sample_points(c0):
        lam = pencil.eigenvalues(c0.point(x))
        a = np.abs(lam)
        z = float(np.min(-lam.real / np.where(a > 0, a, 1)))
        if z < best:
            best, best_pt = z, x
    hi, cx = math.inf, None
    balls = verified_poles(pencil, c0.point(best_pt))
    if balls is not None:
        zs = [_Region._zeta(z) for z in balls]
        j = int(np.argmin([u for _, u in zs]))
        hi = zs[j][1]
        z = balls[j]
        cx = Counterexample(c0.user_point(c0.point(best_pt)),
                            complex(float(z.real.mid()), float(z.imag.mid())),
                            (float(z.real.lower()), float(z.real.upper())), zs[j])
    lo, checked, runs = 0.0, 0, 0
    if not hi > 0:
        return DampingInterval(0.0, hi, cx, True, 0, time.perf_counter() - t0)
    search_hi = hi
    trial = hi - 0.5 * width
    while hi - lo > width and search_hi - lo > 0.25 * width and runs < 40:
        trial = min(max(trial, lo + 0.05 * (search_hi - lo)), search_hi)
        c = _Certifier(pencil, var, _Region(trial), resolution, max_boxes, progress)
        verdict, found, _ = c.run()
        checked += c.checked
        runs += 1
        if verdict == "certified_stable":
            lo = trial
            trial = 0.5 * (lo + search_hi) if search_hi < hi else hi - 0.5 * width
        elif verdict == "unstable":
            if found.damping_ratio[1] < hi:
                hi, cx = found.damping_ratio[1], found
            search_hi = min(search_hi, hi, trial)
            trial = max(lo + 0.5 * (hi - lo), hi - 0.5 * width)
        else:
            search_hi = trial
            trial = 0.5 * (lo + search_hi)
    return DampingInterval(lo, hi, cx, hi - lo <= width, checked, time.perf_counter() - t0)


def _sample_points(c: _Certifier):
    centre = 0.5 * (c.lo0 + c.hi0)
    pts = [centre]
    k = len(c.pdims)
    if k <= 8:
        for bits in range(2 ** k):
            x = centre.copy()
            for j, i in enumerate(c.pdims):
                x[i] = c.hi0[i] if bits >> j & 1 else c.lo0[i]
            pts.append(x)
    return pts


def _bisect(loop, ranges, name, rel_width, resolution, max_boxes, progress) -> GainInterval:
    from ..._validation import check_positive

    t0 = time.perf_counter()
    rw = check_positive("rel_width", rel_width)
    base = parameter_ranges(loop, ranges)
    if "gain" in base:
        raise ValueError("ranges must not contain 'gain' (the critical gain is the result)")
    g_nom = abs(float(loop.gain)) or 1.0
    # the box with a placeholder gain range, for the pencil and the corners
    rng, pencil, var = _prepare(loop, {**base, "gain": (0.0, g_nom)})
    region = _Region(0.0)
    probe = _Certifier(pencil, var, region, resolution, max_boxes)
    best, best_pt = math.inf, None
    for x in _sample_points(probe):
        pt = {n: v for n, v in probe.point(x).items() if n != "gain"}
        g = _first_crossing(pencil, pt, region, g_nom)
        if g < best:
            best, best_pt = g, pt
    if math.isfinite(best) and probe.pdims:
        best, best_pt = _minimise_crossing(probe, pencil, region, best, best_pt)
    hi, cx = (_verified_above(probe, best_pt, best) if math.isfinite(best)
              else (math.inf, None))
    lo, checked, runs = 0.0, 0, 0
    if not math.isfinite(hi):
        return GainInterval(0.0, math.inf, None, False, 0, 0, time.perf_counter() - t0, base)
    search_hi = hi                  # above it: a counterexample, or undecided
    trial = hi * (1 - 0.5 * rw)     # optimistic: the corners' worst case is the worst
    while hi - lo > rw * hi and search_hi - lo > 0.25 * rw * hi and runs < 40:
        trial = min(max(trial, lo + 0.05 * (search_hi - lo)), search_hi)
        c = _Certifier(pencil, {**var, "gain": (0.0, trial)}, region, resolution,
                       max_boxes, progress)
        verdict, found, _ = c.run()
        checked += c.checked
        runs += 1
        if verdict == "certified_stable":
            lo = trial
            trial = 0.5 * (lo + search_hi) if search_hi < hi else hi * (1 - 0.5 * rw)
        elif verdict == "unstable":
            pt = {n: v for n, v in zip(c.names[:-1], _var_vector(c, found)) if n != "gain"}
            g = _first_crossing(pencil, pt, region, found.parameters["gain"])
            gg, cx2 = _verified_above(probe, pt, g)
            if cx2 is None or gg > found.parameters["gain"]:
                gg, cx2 = found.parameters["gain"], found
            if gg < hi:
                hi, cx = gg, cx2
            search_hi = min(search_hi, hi)
            trial = max(lo + 0.5 * (hi - lo), hi * (1 - 0.5 * rw))
        else:
            search_hi = trial
            trial = 0.5 * (lo + search_hi)
    return GainInterval(lo, hi, cx, hi - lo <= rw * hi, checked, runs,
                        time.perf_counter() - t0, base)


def _minimise_crossing(c: _Certifier, pencil, region, best, best_pt):
    """Local minimisation (bounded Powell) of the float crossing gain from best_pt."""
    from scipy.optimize import minimize

    dims = [i for i in c.pdims if c.names[i] != "gain"]
    if not dims:
        return best, best_pt
    lo, hi = c.lo0[dims], c.hi0[dims]
    span = hi - lo
    names = [c.names[i] for i in dims]

    def pt_of(y):
        return {**best_pt, **{n: float(v) for n, v in zip(names, lo + np.clip(y, 0, 1)
                                                          * span)}}

    def f(y):
        return _first_crossing(pencil, pt_of(y), region, best)

    y0 = np.array([(best_pt[n] - a) / w for n, a, w in zip(names, lo, span)])
    res = minimize(f, y0, method="Powell", bounds=[(0, 1)] * len(dims),
                   options={"maxfev": 40 * len(dims), "xtol": 1e-6})
    if res.fun < best:
        return float(res.fun), pt_of(res.x)
    return best, best_pt


def _var_vector(c: _Certifier, cx: Counterexample) -> list:
    """Variable values of a counterexample (inverse of user_point)."""
    out = []
    for i, n in enumerate(c.names[:-1]):
        if n in cx.parameters:
            x0, scale = c.pencil.variables[n]
            out.append((cx.parameters[n] - c.pencil.offsets.get(n, 0.0)) / scale)
        else:
            out.append(c.lo0[i])
    return out


# ---------------------------------------------------------------- sampled bands
@dataclass(frozen=True)
class PoleCloud:
    """Closed-loop poles at sampled points of the box (a root-locus cloud).

    SAMPLED, not enclosed: the points are the centre, the corners (up to 8
    parameters) and ``n`` uniform random points; :func:`certify_stability`
    is the proof.

    Attributes
    ----------
    poles : ndarray, shape (n_points, n_states)
        Poles [rad/s] at each point (float eigenvalues of the pencil).
    points : tuple of dict
        The parameter values (their units) of each row.
    nominal : ndarray
        The poles at the loop's own parameters [rad/s].
    """

    poles: np.ndarray
    points: tuple
    nominal: np.ndarray


def pole_cloud(loop, ranges, *, n: int = 200, seed: int = 0) -> PoleCloud:
    """Closed-loop poles over the box, sampled (see :class:`PoleCloud`)."""
    from ..._validation import check_int

    n = check_int("n", n, 0)
    _, pencil, var = _prepare(loop, ranges)
    c = _Certifier(pencil, var, _Region(0.0), 1.0, 1)
    pts = _sample_points(c)
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = 0.5 * (c.lo0 + c.hi0)
        x[c.pdims] = c.lo0[c.pdims] + rng.random(len(c.pdims)) * (c.hi0 - c.lo0)[c.pdims]
        pts.append(x)
    poles = np.array([np.sort_complex(pencil.eigenvalues(c.point(x))) for x in pts])
    users = tuple(c.user_point(c.point(x)) for x in pts)
    return PoleCloud(poles, users, np.sort_complex(np.asarray(loop.poles())))
