"""Robust critical gain: the worst case over uncertain structural parameters.

Each uncertain parameter p varies in ``[p0 (1 - u), p0 (1 + u)]`` (u the
+- percent / 100). The critical gain g_c(p) of the loop is computed for a
parameter vector by the methods of :mod:`.margins` / :mod:`.allmargins`
(phase crossovers confirmed by the closed-loop eigenvalues), and the worst
case ``min_p g_c(p)`` over the box is found by a global search:

1. the nominal point and every corner of the box (2^k points; for k > 12 a
   Latin-hypercube sample of 4096 points instead),
2. differential evolution (``scipy.optimize.differential_evolution``) over
   the box, its initial population seeded with the best corners,
3. a bounded local refinement from the best point (DE's polish step).

g_c(p) is not smooth (the mode that goes unstable can change) nor convex
(resonances sweep through each other), which is why the search is global.
Every evaluation is independent: pass ``workers`` (a number of processes,
or any ``map``-like callable such as :func:`dask_map`) to spread them.

Plants: a :class:`~beamavc.control.modal_plant.ModalPlant` with a
controller (parameters ``omega``, ``zeta``, ``residue`` for all modes at
once, or ``omega2``, ``zeta1``, ``residue3`` for one mode), or a
:class:`~beamavc.control.FeedbackLoop` on a beam (parameters of the
:class:`~beamavc.Beam`: ``youngs_modulus``, ``density``, ``thickness``,
``width``, ``length``; of its Rayleigh damping: ``alpha``, ``beta``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

import numpy as np

from ..._display import auto_summary, displayed
from ..._validation import check_finite, check_int, check_nonnegative, parse_named_ranges
from ..modal_plant import ModalPlant

__all__ = [
    "BEAM_PARAMETERS",
    "RobustResult",
    "RobustVerdict",
    "Uncertainty",
    "dask_map",
    "loop_at",
    "parse_uncertainties",
    "robust_critical_gain",
    "robust_stability",
]

BEAM_PARAMETERS = ("youngs_modulus", "density", "thickness", "width", "length", "alpha",
                   "beta")
_MODAL = re.compile(r"^(omega|zeta|residue)(\d*)$")
#: what a non-positive value of each parameter would mean
_MEANING = {"omega": "a natural frequency (stiffness) <= 0",
            "residue": "a modal gain changing sign",
            "youngs_modulus": "a stiffness <= 0", "density": "a mass <= 0",
            "thickness": "a mass and stiffness <= 0", "width": "a mass and stiffness <= 0",
            "length": "a length <= 0"}


@dataclass(frozen=True)
class Uncertainty:
    """One uncertain parameter: ``name`` varies by +- ``percent`` % about its nominal value.

    Parameters
    ----------
    name : str
        See the module docstring.
    percent : float
        Half-width of the range [%] (>= 0).
    """

    name: str
    percent: float = 0.0
    bounds: tuple | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "percent", check_nonnegative(self.name, self.percent, "%"))
        if self.bounds is not None:
            b = self.bounds
            if not isinstance(b, (list, tuple)) or len(b) != 2:
                raise ValueError(f"{self.name} range must be (low, high), got {b!r}")
            lo, hi = (check_finite(self.name, x) for x in b)
            if lo > hi:
                raise ValueError(f"{self.name} range ({lo:g}, {hi:g}) must have low <= high")
            object.__setattr__(self, "bounds", (lo, hi))

    @property
    def fraction(self) -> float:
        return self.percent / 100.0

    def multipliers(self, nominal: float) -> tuple[float, float]:
        """The range as factors (low, high) of the ``nominal`` value."""
        if self.bounds is None:
            return 1.0 - self.fraction, 1.0 + self.fraction
        if nominal == 0:
            raise ValueError(f"{self.name}: an absolute range needs a nonzero nominal value")
        return tuple(sorted((self.bounds[0] / nominal, self.bounds[1] / nominal)))

    @property
    def value(self):
        """+- percent, or [low, high] (an absolute range): the study's ``[uncertain]`` value."""
        return self.percent if self.bounds is None else list(self.bounds)


def parse_uncertainties(spec) -> tuple[Uncertainty, ...]:
    """Uncertainties from ``"youngs_modulus=5,density=3"`` (``NAME=LOW:HIGH``: an absolute
    range), a mapping ``name -> percent | (low, high)`` or a sequence.

    Raises
    ------
    ValueError
        For a malformed item or a repeated name.
    """
    if isinstance(spec, Uncertainty):
        return (spec,)
    if isinstance(spec, str):      # NAME=PCT or NAME=LOW:HIGH, the one grammar
        spec = dict(parse_named_ranges(spec, "uncertainties"))
    if isinstance(spec, dict):          # name -> percent, or name -> (low, high) absolute
        items = [Uncertainty(str(k), bounds=tuple(v)) if isinstance(v, (list, tuple)) else
                 Uncertainty(str(k), float(check_finite(str(k), v))) for k, v in spec.items()]
    elif isinstance(spec, (list, tuple)):
        items = []
        for u in spec:
            if not isinstance(u, (Uncertainty, list, tuple)) or (
                    not isinstance(u, Uncertainty) and len(u) != 2):
                raise ValueError(f"uncertainties must be Uncertainty or (name, percent) "
                                 f"items, got {u!r}"[:200])
            items.append(u if isinstance(u, Uncertainty) else Uncertainty(*u))
    else:
        raise ValueError(f"uncertainties must be 'name=percent,...', a mapping name -> "
                         f"percent or a sequence of (name, percent), got "
                         f"{type(spec).__name__}")
    names = [u.name for u in items]
    if len(set(names)) != len(names):
        raise ValueError(f"uncertainties must not repeat a parameter, got {names}")
    if not items:
        raise ValueError("uncertainties must name at least one parameter, got none")
    return tuple(items)


def _check_range(u: Uncertainty, kind: str, low: float) -> None:
    if u.bounds is not None:
        if low <= 0 and kind in _MEANING:
            raise ValueError(f"{u.name}: range ({u.bounds[0]:g}, {u.bounds[1]:g}) reaches "
                             f"{_MEANING[kind]}; it must stay > 0")
        if low < 0:
            raise ValueError(f"{u.name}: range ({u.bounds[0]:g}, {u.bounds[1]:g}) makes it "
                             "negative; it must stay >= 0")
        return
    if u.fraction >= 1.0 and kind in _MEANING:
        raise ValueError(f"{u.name}: +-{u.percent:g} % reaches {_MEANING[kind]}; the range "
                         "must stay below 100 %")
    if u.fraction > 1.0:
        raise ValueError(f"{u.name}: +-{u.percent:g} % makes it negative; the range must "
                         "stay at or below 100 %")


# ---------------------------------------------------------------- families of loops
@dataclass(frozen=True, eq=False)
class _ModalFamily:
    """g_c of a ModalPlant + controller for a vector of parameter multipliers."""

    plant: ModalPlant
    controller: object
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        m = self.plant.n_modes
        for name in self.names:
            mm = _MODAL.match(name)
            if mm is None:
                raise ValueError(f"uncertain parameter {name!r} of a modal plant must be "
                                 "omega, zeta, residue (all modes) or omegaN, zetaN, "
                                 "residueN (mode N)")
            if mm.group(2):
                check_int(name, int(mm.group(2)), 1, m)

    def build(self, x) -> ModalPlant:
        p = self.plant
        w, z = np.array(p.omega), np.array(p.damping_ratios)
        b = np.array(p.input_matrix)
        for name, f in zip(self.names, x):
            kind, mode = _MODAL.match(name).groups()
            sl = slice(None) if not mode else slice(int(mode) - 1, int(mode))
            if kind == "omega":
                w[sl] *= f
            elif kind == "zeta":
                z[sl] *= f
            else:
                b[sl] *= f
        return p.replace(omega=w, damping_ratios=z, input_matrix=b)

    def nominal(self, name: str) -> float:
        kind, mode = _MODAL.match(name).groups()
        i = int(mode) - 1 if mode else 0
        if kind == "omega":
            return float(self.plant.omega[i])
        if kind == "zeta":
            return float(self.plant.damping_ratios[i])
        return float(self.plant.residues[i, 0, 0])

    def kind(self, name: str) -> str:
        return _MODAL.match(name).group(1)

    def __call__(self, x) -> float:
        from .margins import critical_gain

        g = critical_gain((self.build(x), self.controller)).gain
        return float("inf") if g is None else float(g)


@dataclass(frozen=True, eq=False)
class _BeamFamily:
    """g_c of a FeedbackLoop whose section/material/damping parameters are scaled.

    The section and material parameters are reached through the model's
    :class:`~beamavc.models.protocol.PhysicalParameters` hook (a beam, or every segment
    of a structure), the damping through ``model.damping``.
    """

    loop: object
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        from ...models.protocol import check_physical_parameters

        model = self.loop.model
        for name in self.names:
            if name not in BEAM_PARAMETERS:
                from ..._validation import suggest

                raise ValueError(f"uncertain parameter {name!r} of a beam must be one of "
                                 f"{', '.join(BEAM_PARAMETERS)}{suggest(name, BEAM_PARAMETERS)}")
            if name in ("alpha", "beta"):
                if not hasattr(model.damping, name):
                    raise ValueError(f"{name}: the model's damping is not Rayleigh damping")
            else:
                check_physical_parameters("uncertain parameter", model, name)
                model.physical_parameter(name)      # one value on the model, else its error

    def build(self, x):
        model = self.loop.model
        damping = model.damping
        dchanges = {}
        for name, f in zip(self.names, x):
            if name in ("alpha", "beta"):
                dchanges[name] = getattr(damping, name) * f
            else:
                model = model.with_physical_parameter(name, model.physical_parameter(name) * f)
        if dchanges:
            model = model.replace(damping=replace(damping, **dchanges))
        return replace(self.loop, model=model)

    def nominal(self, name: str) -> float:
        m = self.loop.model
        if name in ("alpha", "beta"):
            return float(getattr(m.damping, name))
        return m.physical_parameter(name)

    def kind(self, name: str) -> str:
        return name

    def __call__(self, x) -> float:
        from .margins import critical_gain

        g = critical_gain(self.build(x)).gain
        return float("inf") if g is None else float(g)


def loop_at(loop, values: dict):
    """``loop`` rebuilt through the public API at the parameter ``values`` [SI]: those
    of :data:`BEAM_PARAMETERS` (the model's physical parameters, its Rayleigh
    coefficients), ``gain`` (the controller's gain, a MIMO loop's multiplier) and
    the certifier's geometric parameters: ``sensor_position`` / ``actuator_position``
    [m] (a displacement or velocity sensor, as the loop reads, or a ``PointForce`` there)
    and ``tip_mass`` [kg] (the model as a :class:`~beamavc.models.matrix.MatrixModel`
    with ``M + m e e^T`` on the free end's translation and C = alpha M + beta K of
    that M, one degree of freedom per node)."""
    geometric = ("tip_mass", "sensor_position", "actuator_position")
    phys = {n: v for n, v in values.items() if n != "gain" and n not in geometric}
    out = loop
    if phys:
        fam = _BeamFamily(loop, tuple(phys))
        out = fam.build([v / fam.nominal(n) for n, v in phys.items()])
    moved = "sensor_position" in values or "actuator_position" in values
    if moved and values.get("tip_mass"):
        raise ValueError("tip_mass and a position: the public API places a transducer by "
                         "position on a beam model, not on the MatrixModel that carries the "
                         "tip mass; vary them one at a time")
    if moved:
        from ...transducers import DisplacementSensor, PointForce, VelocitySensor

        if out.is_mimo:
            raise ValueError("positions vary on a SISO loop only")
        changes = {}
        if "sensor_position" in values:
            kind = VelocitySensor if out.quantity == "velocity" else DisplacementSensor
            changes["sensor"] = kind(position=float(values["sensor_position"]))
        if "actuator_position" in values:
            changes["actuator"] = PointForce(position=float(values["actuator_position"]))
        out = replace(out, **changes)
    if values.get("tip_mass"):
        out = replace(out, model=_with_tip_mass(out.model, float(values["tip_mass"])))
    return out.with_gain(values["gain"]) if "gain" in values else out


def _with_tip_mass(model, mass: float):
    """The model with a point mass on its free end's translation (a MatrixModel)."""
    from ...models.damping import RayleighDamping
    from ...models.matrix import MatrixModel

    if model.n_dof != model.n_nodes or not isinstance(model.damping, RayleighDamping):
        raise ValueError("tip_mass: the loop is rebuilt with a tip mass on models of one "
                         "degree of freedom per node with Rayleigh damping only")
    from ..._arrays import as_dense

    M = np.array(as_dense(model.mass_matrix), dtype=float)
    M[model.tip_dof, model.tip_dof] += mass
    return MatrixModel(M, model.stiffness_matrix, model.damping, tip_dof=model.tip_dof,
                       node_positions_m=model.dof_map.node_positions_m,
                       name=f"{getattr(model, 'name', type(model).__name__)} + tip mass")


def _family(system, controller, names):
    if isinstance(system, ModalPlant):
        if controller is None:
            raise ValueError("controller is needed with a modal plant (the loop is "
                             "plant + controller)")
        return _ModalFamily(system, controller, names)
    from ..loop import FeedbackLoop

    if isinstance(system, FeedbackLoop):     # any loop on a model: SISO or MIMO
        if controller is not None:
            raise ValueError("controller must not be given with a FeedbackLoop (it has one)")
        if system.on_plant:
            raise ValueError("robust_critical_gain: a loop on a bare plant (a StateSpace) has "
                             "no beam parameters to vary; give its ModalPlant and the "
                             "controller, or a loop on a model")
        return _BeamFamily(system, names)
    raise TypeError(f"system must be a ModalPlant (with controller) or a FeedbackLoop on a "
                    f"model, whose structural parameters the robust gain varies, got "
                    f"{type(system).__name__}")


# ---------------------------------------------------------------- parallel maps
class _Map:
    """``workers`` as a ``map(f, xs)``: None or 1 in this process, a callable as it is
    (e.g. :func:`dask_map`), n > 1 on the session's pool of n processes
    (:func:`beamavc._pool.pool_of`: ended at once on an error or Ctrl-C)."""

    def __init__(self, workers):
        self.workers, self.stack = workers, None

    def __enter__(self):
        w = self.workers
        if w is not None and not callable(w):
            w = check_int("workers", w, 1, 1024)
        if w is None or w == 1:
            return lambda f, xs: list(map(f, xs))
        if callable(w):
            return w
        from contextlib import ExitStack

        from ..._pool import pool_map, pool_of

        self.stack = ExitStack()
        pool = self.stack.enter_context(pool_of(w))
        return lambda f, xs: pool_map(pool, f, xs)

    def __exit__(self, *exc):
        if self.stack is not None:
            return bool(self.stack.__exit__(*exc))
        return False


def dask_map(scheduler):
    """A ``map(f, xs)`` running on a Dask cluster (address or ``distributed.Client``).

    Use as ``workers=dask_map("tcp://host:8786")`` (or a ``LocalCluster``).
    """
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - depends on the environment
        raise ValueError("a Dask scheduler needs dask.distributed: pip install "
                         "'beamavc[dask]'") from None
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)

    def run(f, xs):
        return client.gather(client.map(f, list(xs), pure=False))

    return run


# ---------------------------------------------------------------- results
@displayed(auto_summary)
@dataclass(frozen=True)
class RobustResult:
    """Result of :func:`robust_critical_gain`.

    Attributes
    ----------
    nominal_gain : float
        Critical gain at the nominal parameters (inf: stable for every gain).
    worst_gain : float
        Smallest critical gain found over the parameter box.
    worst_parameters : dict
        Parameter values (SI) reaching it.
    worst_multipliers : dict
        The same as factors of the nominal values.
    corner_gain : float
        Smallest critical gain over the nominal point and the corners.
    evaluations : int
        Critical-gain evaluations spent.
    uncertainties : tuple of Uncertainty
    """

    nominal_gain: float
    worst_gain: float
    worst_parameters: dict
    worst_multipliers: dict
    corner_gain: float
    evaluations: int
    uncertainties: tuple = field(default=())

    def verdict(self, gain: float) -> RobustVerdict:
        """Robust stability of the loop at ``gain`` (a controller gain in the same units)."""
        g = check_finite("gain", gain)
        ok = bool(0 < g < self.worst_gain)
        ratio = self.worst_gain / g if g > 0 else float("inf")
        text = (f"robustly stable: gain {g:.6g} is below the worst-case critical gain "
                f"{self.worst_gain:.6g} (margin x{ratio:.3g})" if ok else
                f"NOT robustly stable: gain {g:.6g} >= worst-case critical gain "
                f"{self.worst_gain:.6g}, reached at {self._where()}")
        return RobustVerdict(ok, g, self.worst_gain, ratio, dict(self.worst_parameters), text)

    def _where(self) -> str:
        return ", ".join(f"{k} = {v:.6g}" for k, v in self.worst_parameters.items())

    def to_dict(self) -> dict:
        return {"nominal_critical_gain": self.nominal_gain,
                "worst_critical_gain": self.worst_gain,
                "worst_parameters": dict(self.worst_parameters),
                "worst_multipliers": dict(self.worst_multipliers),
                "corner_critical_gain": self.corner_gain, "evaluations": self.evaluations,
                "uncertainties": {u.name: u.value for u in self.uncertainties}}


@displayed(auto_summary)
@dataclass(frozen=True)
class RobustVerdict:
    """Robust stability of a given gain over the uncertainty box."""

    robust_stable: bool
    gain: float
    worst_gain: float
    margin: float
    worst_parameters: dict
    text: str

    def to_dict(self) -> dict:
        return {"robust_stable": self.robust_stable, "gain": self.gain,
                "worst_critical_gain": self.worst_gain, "robust_gain_margin": self.margin,
                "worst_parameters": dict(self.worst_parameters), "verdict": self.text}


def _corners(k: int, seed: int) -> np.ndarray:
    """Unit-box points in [-1, 1]^k: every corner (k <= 12) or a Latin hypercube."""
    if k <= 12:
        grid = np.array(np.meshgrid(*[[-1.0, 1.0]] * k, indexing="ij")).reshape(k, -1).T
        return grid
    from scipy.stats import qmc

    return 2 * qmc.LatinHypercube(d=k, seed=seed).random(4096) - 1


def robust_critical_gain(system, uncertainties, *, controller=None, maxiter: int = 30,
                         popsize: int = 8, seed: int = 0, workers=None,
                         tol: float = 1e-6) -> RobustResult:
    """Worst-case critical gain over +- percent ranges of structural parameters.

    Parameters
    ----------
    system : ModalPlant or FeedbackLoop
        The plant in modal form (then give ``controller``) or a loop on a beam.
    uncertainties : str, mapping or sequence of Uncertainty
        E.g. ``"omega=3,zeta=50"`` or ``{"youngs_modulus": 5, "density": 2}``.
    controller : Controller, optional
        With a ModalPlant: the controller whose gain multiplier is scanned.
    maxiter, popsize, seed : int
        Differential evolution settings (``maxiter = 0``: corners only).
    workers : int or callable, optional
        Processes, or a ``map(f, xs)`` callable (e.g. :func:`dask_map`). The
        processes are fresh interpreters (spawned, one BLAS thread each, kept
        for later calls of the session; :mod:`beamavc._pool`): in a script,
        call this under ``if __name__ == "__main__":``.
    tol : float
        DE relative tolerance.

    Returns
    -------
    RobustResult

    Raises
    ------
    ValueError
        A range that makes a mass, stiffness or natural frequency
        non-positive (one line naming the parameter), an unknown parameter.
    """
    from scipy.optimize import differential_evolution

    maxiter = check_int("maxiter", maxiter, 0, 100_000)
    popsize = check_int("popsize", popsize, 1, 10_000)
    seed = check_int("seed", seed, 0)
    tol = check_nonnegative("tol", tol)
    us = parse_uncertainties(uncertainties)
    names = tuple(u.name for u in us)
    fam = _family(system, controller, names)
    lo, hi = np.array([u.multipliers(fam.nominal(u.name)) for u in us]).T.reshape(2, -1)
    for u, a in zip(us, lo):
        _check_range(u, fam.kind(u.name), a)
    mid, frac = (lo + hi) / 2, (hi - lo) / 2
    k = len(us)
    nominal = np.ones(k)
    pts = mid + _corners(k, seed) * frac
    if np.all((lo <= 1) & (1 <= hi)):   # the nominal point, when the box holds it
        pts = np.vstack([nominal, pts])
    pts = np.unique(np.vstack([mid, pts]), axis=0)
    with _Map(workers) as pmap:
        vals = np.array(pmap(fam, list(pts)), dtype=float)
        g_nom = float(fam(nominal))
        n_eval = len(pts) + 1
        i = int(np.argmin(vals))
        best_x, best = pts[i], float(vals[i])
        corner_best = best
        free = frac > 0
        if maxiter > 0 and np.any(free):
            order = np.argsort(vals)
            npop = max(popsize * int(free.sum()), 5)
            init = np.clip(pts[order[:npop]], lo, hi)
            rng = np.random.default_rng(seed)
            if init.shape[0] < npop:
                extra = lo + (hi - lo) * rng.random((npop - init.shape[0], k))
                init = np.vstack([init, extra])
            bounds = [(a, b) if b > a else (a, a + 1e-15) for a, b in zip(lo, hi)]
            res = differential_evolution(
                _Finite(fam), bounds, init=init, maxiter=maxiter, tol=tol, seed=seed,
                polish=True, updating="deferred" if workers not in (None, 1) else "immediate",
                workers=pmap if workers not in (None, 1) else 1)
            n_eval += int(res.nfev)
            if res.fun < best:
                best, best_x = float(fam(res.x)), np.asarray(res.x)
                n_eval += 1
    params = {n: fam.nominal(n) * float(f) for n, f in zip(names, best_x)}
    mult = {n: float(f) for n, f in zip(names, best_x)}
    return RobustResult(g_nom, float(best), params, mult, float(corner_best), int(n_eval), us)


class _Finite:
    """The objective for DE: inf (stable for every gain) as a large finite number."""

    def __init__(self, fam):
        self.fam = fam

    def __call__(self, x):
        v = self.fam(x)
        return v if np.isfinite(v) else 1e300


def robust_stability(system, uncertainties, gain: float, **options) -> RobustVerdict:
    """Is the loop at ``gain`` stable for every parameter in the box?

    ``gain`` is the controller gain (FeedbackLoop) or the multiplier of the
    given controller (ModalPlant). See :func:`robust_critical_gain`.
    """
    return robust_critical_gain(system, uncertainties, **options).verdict(gain)
