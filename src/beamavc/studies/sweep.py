"""Parameter sweeps: any study quantity over a grid or random samples, in parallel.

A sweep file is a study file (:mod:`beamavc.config`: ``[beam]``, ``[model]``,
``[damping]``, ``[loop]``, ``[controller]``, ``[sampling]`` give the nominal
configuration) plus a ``[sweep]`` table::

    [sweep]
    study = "stability"      # what each point computes: see STUDIES
    model = "lumped"         # or "fe" (then fe_mass = "consistent" | "lumped")
    modes = 5                # modes reported by study "modes"
    samples = 200            # random samples per grid point (Monte Carlo)
    seed = 1

    [sweep.grid]             # full-factorial grid over study-file keys
    "controller.gain" = { start = 0.0, stop = 10.0, num = 101 }
    "sampling.sample_time" = { start = 1e-4, stop = 1e-3, num = 10, scale = "log" }
    "loop.actuator" = [1, 2, 3]

    [sweep.random]           # drawn once per sample (common to every grid point)
    "beam.youngs_modulus" = { spread = 0.1 }         # uniform, nominal x (1 +- 0.1)
    "beam.density" = { low = 7000.0, high = 8000.0 } # uniform
    "damping.alpha" = { mean = 0.159, std = 0.02 }   # normal

Points are numbered ``point = grid_index * samples + sample`` (deterministic,
so a rerun regenerates the same points). Results are tidy: one row per point
with its swept parameters, the study's outputs and a ``status`` ('ok' or the
one-line error of that point). :func:`run_sweep` appends rows to the CSV
file as chunks finish, and a rerun on the same file skips finished points
(resume). Execution: a local process pool (``concurrent.futures``; default: every
core; ``workers=0``: serially in this process) or a Dask cluster
(``scheduler="tcp://host:8786"`` or a ``distributed.Client``).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["STUDIES", "Sweep", "SweepResult", "evaluate_point", "load_sweep", "run_sweep",
           "sweep_from_dict", "write_parquet"]

#: study -> one-line description (outputs per point)
STUDIES = {
    "modes": "natural frequencies f1..fK [Hz] and damping ratios zeta1..zetaK",
    "stability": "closed loop at controller.gain: stable, growth rate, min damping ratio",
    "critical_gain": "critical gain of the loop (controller.gain ignored), crossover, mode",
}
_SWEEP_KEYS = ("study", "model", "fe_mass", "modes", "samples", "seed", "grid", "random")
_RANGE_KEYS = {"start", "stop", "num", "scale", "values"}
_RANDOM_KEYS = {"low", "high", "mean", "std", "spread", "nominal", "distribution"}
_MAX_POINTS = 10_000_000


def _fail(where: str, message: str) -> ValueError:
    return ValueError(f"{where}: {message}")


# ------------------------------------------------------------------ specification
@dataclass(frozen=True)
class Sweep:
    """A validated sweep: nominal study values, the grid and the random parameters.

    Attributes
    ----------
    study : str
        Key of :data:`STUDIES`.
    base : dict
        Validated nominal ``{"section.key": value}`` of the study file.
    grid : tuple of (path, tuple of values)
        Grid axes in file order (full factorial).
    random : tuple of (path, dict)
        Random parameters: ``{"distribution": "uniform", "low", "high"}`` or
        ``{"distribution": "normal", "mean", "std"}``.
    samples : int
        Random samples per grid point (1 without random parameters).
    seed : int
    model : {'lumped', 'fe'}
    fe_mass : {'consistent', 'lumped'}
    modes : int
        Number of modes reported by study 'modes'.
    """

    study: str = "stability"
    base: Mapping = field(default_factory=dict)
    grid: tuple = ()
    random: tuple = ()
    samples: int = 1
    seed: int = 0
    model: str = "lumped"
    fe_mass: str = "consistent"
    modes: int = 5

    @property
    def parameters(self) -> tuple[str, ...]:
        """Swept parameter paths (grid first, then random)."""
        return tuple(p for p, _ in self.grid) + tuple(p for p, _ in self.random)

    @property
    def grid_size(self) -> int:
        return math.prod(len(v) for _, v in self.grid) if self.grid else 1

    @property
    def n_points(self) -> int:
        return self.grid_size * self.samples

    @property
    def outputs(self) -> tuple[str, ...]:
        """Output columns of the study."""
        if self.study == "modes":
            return tuple(f"f{k}_hz" for k in range(1, self.modes + 1)) + tuple(
                f"zeta{k}" for k in range(1, self.modes + 1))
        if self.study == "stability":
            return ("stable", "growth_rate", "min_damping", "f1_closed_hz", "zeta1_closed")
        return ("critical_gain", "crossover_hz", "unstable_mode")

    @property
    def columns(self) -> tuple[str, ...]:
        return ("sweep_id", "point", "sample") + self.parameters + self.outputs + ("status",)

    def to_dict(self) -> dict:
        """Canonical plain data (also what workers receive)."""
        return {"study": self.study, "base": dict(sorted(self.base.items())),
                "grid": [[p, list(v)] for p, v in self.grid],
                "random": [[p, dict(d)] for p, d in self.random], "samples": self.samples,
                "seed": self.seed, "model": self.model, "fe_mass": self.fe_mass,
                "modes": self.modes}

    @property
    def sweep_id(self) -> str:
        """Short hash of the sweep: a resumed file must hold the same sweep."""
        text = json.dumps(self.to_dict(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def random_values(self) -> np.ndarray:
        """The random draws, shape (samples, n_random) (reproducible from ``seed``)."""
        rng = np.random.default_rng(self.seed)
        out = np.empty((self.samples, len(self.random)))
        for j, (_, d) in enumerate(self.random):
            if d["distribution"] == "normal":
                out[:, j] = rng.normal(d["mean"], d["std"], self.samples)
            else:
                out[:, j] = rng.uniform(d["low"], d["high"], self.samples)
        return out

    def point(self, index: int, _draws: np.ndarray | None = None) -> dict:
        """Overrides ``{"section.key": value}`` of point ``index``."""
        g, s = divmod(int(index), self.samples)
        values = {}
        rest = g
        sizes = [len(v) for _, v in self.grid]
        for (path, axis), size in zip(reversed(self.grid), reversed(sizes)):
            rest, i = divmod(rest, size)
            values[path] = axis[i]
        values = {p: values[p] for p, _ in self.grid}
        if self.random:
            draws = self.random_values() if _draws is None else _draws
            for j, (path, _) in enumerate(self.random):
                values[path] = float(draws[s, j])
        return values

    def points(self, indices=None) -> list[tuple[int, dict]]:
        """``[(index, overrides), ...]`` for ``indices`` (default all)."""
        draws = self.random_values() if self.random else None
        idx = range(self.n_points) if indices is None else indices
        return [(int(i), self.point(i, draws)) for i in idx]


def _axis(where: str, spec, key) -> tuple:
    """Grid axis values from a list or {start, stop, num[, scale]} / {values}."""
    if isinstance(spec, list):
        values = spec
    elif isinstance(spec, Mapping):
        unknown = set(spec) - _RANGE_KEYS
        if unknown:
            bad = min(unknown)
            raise _fail(where, f"unknown range key {bad!r} (valid: start, stop, num, scale, "
                               "values)")
        if "values" in spec:
            values = list(spec["values"])
        else:
            missing = [k for k in ("start", "stop", "num") if k not in spec]
            if missing:
                raise _fail(where, f"a range needs start, stop and num; {missing[0]} missing")
            num = spec["num"]
            if isinstance(num, bool) or not isinstance(num, int) or num < 1:
                raise _fail(where, f"empty range: num must be an integer >= 1, got {num!r}")
            start, stop = spec["start"], spec["stop"]
            for name, v in (("start", start), ("stop", stop)):
                if isinstance(v, bool) or not isinstance(v, (int, float)) \
                        or not math.isfinite(v):
                    raise _fail(where, f"{name} must be a finite number, got {v!r}")
            scale = spec.get("scale", "linear")
            if scale not in ("linear", "log"):
                raise _fail(where, f"scale must be 'linear' or 'log', got {scale!r}")
            if scale == "log":
                if start <= 0 or stop <= 0:
                    raise _fail(where, f"a log range needs start, stop > 0, got {start!r}, "
                                       f"{stop!r}")
                values = np.geomspace(start, stop, num).tolist()
            else:
                values = np.linspace(start, stop, num).tolist()
            if key.kind == "int":
                values = sorted({round(v) for v in values})
    else:
        raise _fail(where, f"must be a list of values or a range table "
                           f"{{start, stop, num}}, got {spec!r}")
    if not values:
        raise _fail(where, "empty range: no values")
    return tuple(_check(where, key, v) for v in values)


def _check(where: str, key, value):
    from ..config import check_value

    try:
        return check_value(key, value)
    except ValueError as exc:
        raise _fail(where, str(exc)) from None


def _distribution(where: str, spec, key, nominal) -> dict:
    if not isinstance(spec, Mapping):
        raise _fail(where, f"must be a table, e.g. {{spread = 0.1}} or {{low = .., high = ..}}"
                           f" or {{mean = .., std = ..}}, got {spec!r}")
    unknown = set(spec) - _RANDOM_KEYS
    if unknown:
        raise _fail(where, f"unknown key {min(unknown)!r} (valid: low, high, mean, std, "
                           "spread, nominal, distribution)")
    if key.kind != "number":
        raise _fail(where, f"only numeric keys can be random, {key.path} is {key.kind}")
    for k, v in spec.items():
        if k != "distribution" and (isinstance(v, bool) or not isinstance(v, (int, float))
                                    or not math.isfinite(v)):
            raise _fail(where, f"{k} must be a finite number, got {v!r}")
    dist = spec.get("distribution", "normal" if "mean" in spec else "uniform")
    if dist not in ("uniform", "normal"):
        raise _fail(where, f"distribution must be 'uniform' or 'normal', got {dist!r}")
    if "spread" in spec:
        nom = float(spec.get("nominal", nominal if nominal is not None else math.nan))
        if not math.isfinite(nom):
            raise _fail(where, "spread needs a nominal value (none in the study file)")
        sp = float(spec["spread"])
        if sp <= 0:
            raise _fail(where, f"empty range: spread must be > 0, got {sp:g}")
        if dist == "normal":
            return {"distribution": "normal", "mean": nom, "std": abs(nom) * sp}
        return {"distribution": "uniform", "low": nom - abs(nom) * sp,
                "high": nom + abs(nom) * sp}
    if dist == "normal":
        if "mean" not in spec or "std" not in spec:
            raise _fail(where, "a normal distribution needs mean and std (or spread)")
        if spec["std"] <= 0:
            raise _fail(where, f"empty range: std must be > 0, got {spec['std']!r}")
        return {"distribution": "normal", "mean": float(spec["mean"]), "std": float(spec["std"])}
    if "low" not in spec or "high" not in spec:
        raise _fail(where, "a uniform distribution needs low and high (or spread)")
    if not spec["high"] > spec["low"]:
        raise _fail(where, f"empty range: high must be > low, got low = {spec['low']!r}, "
                           f"high = {spec['high']!r}")
    return {"distribution": "uniform", "low": float(spec["low"]), "high": float(spec["high"])}


def _flatten(where: str, table: Mapping, leaf_keys: set) -> list[tuple[str, object]]:
    """'section.key' = spec, or nested [grid.section] key = spec."""
    out = []
    for name, spec in table.items():
        if "." in name:
            out.append((name, spec))
        elif isinstance(spec, Mapping) and spec and not (set(spec) & leaf_keys):
            out.extend((f"{name}.{k}", v) for k, v in spec.items())
        else:
            out.append((name, spec))
    return out


def _key(where: str, path: str):
    from ..config import _BY_PATH, SCHEMA, SECTIONS, _unknown

    allowed = {k.path for k in SCHEMA if k.section not in ("output", "simulation",
                                                           "frequency")}
    if path in allowed:
        return _BY_PATH[path]
    if "." not in path:
        hits = [p for p in allowed if p.split(".")[1] == path]
        hint = f" (did you mean {hits[0]!r}?)" if hits else ""
        raise _fail(where, f"unknown parameter {path!r}{hint}; use 'section.key'")
    section, name = path.split(".", 1)
    if section not in SECTIONS or path in _BY_PATH:
        raise _fail(where, f"unknown parameter {path!r} (sweepable: "
                           f"{', '.join(sorted({p.split('.')[0] for p in allowed}))} keys)")
    msg = str(_unknown(f"parameter {path!r}", name, sorted(allowed), prefix=f"{section}."))
    raise _fail(where, msg)


def sweep_from_dict(data: Mapping, source: str = "sweep") -> Sweep:
    """Validate a parsed sweep file (study tables + ``[sweep]``) into a :class:`Sweep`.

    Raises
    ------
    ValueError
        One line naming the offending key, e.g.
        ``sweep.grid."beam.youngs_modulu": unknown parameter ...``.
    """
    from .._validation import check_choice, suggest
    from ..config import _BY_PATH, validate_values

    if not isinstance(data, Mapping):
        raise _fail(source, "a sweep file must be a table of tables")
    data = dict(data)
    sw = data.pop("sweep", None)
    if sw is None:
        raise _fail(source, "no [sweep] table (study, grid and/or random)")
    if not isinstance(sw, Mapping):
        raise _fail(source, "[sweep] must be a table")
    for k in sw:
        if k not in _SWEEP_KEYS:
            raise _fail(f"sweep.{k}", f"unknown key{suggest(k, _SWEEP_KEYS)} (valid: "
                                      + ", ".join(_SWEEP_KEYS) + ")")
    try:
        base = validate_values(data)
    except ValueError as exc:
        raise _fail(source, str(exc)) from None

    def choice(name, default, choices):
        try:
            return check_choice(f"sweep.{name}", sw.get(name, default), choices)
        except ValueError as exc:
            raise ValueError(str(exc)) from None

    def integer(name, default, low):
        v = sw.get(name, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise _fail(f"sweep.{name}", f"must be an integer >= {low}, got {v!r}")
        return v

    study = choice("study", "stability", tuple(STUDIES))
    model = choice("model", "lumped", ("lumped", "fe"))
    fe_mass = choice("fe_mass", "consistent", ("consistent", "lumped"))
    modes = integer("modes", 5, 1)
    seed = integer("seed", 0, 0)
    grid_t, rand_t = sw.get("grid", {}), sw.get("random", {})
    for name, t in (("grid", grid_t), ("random", rand_t)):
        if not isinstance(t, Mapping):
            raise _fail(f"sweep.{name}", f"must be a table of parameters, got {t!r}")
    grid = []
    for path, spec in _flatten("sweep.grid", grid_t, _RANGE_KEYS):
        where = f'sweep.grid."{path}"'
        key = _key(where, path)
        grid.append((path, _axis(where, spec, key)))
    random = []
    for path, spec in _flatten("sweep.random", rand_t, _RANDOM_KEYS):
        where = f'sweep.random."{path}"'
        key = _key(where, path)
        if any(p == path for p, _ in grid):
            raise _fail(where, "is also on the grid; sweep it one way only")
        nominal = base.get(path, _BY_PATH[path].default)
        random.append((path, _distribution(where, spec, key, nominal)))
    if not grid and not random:
        raise _fail("sweep", "nothing to sweep: add [sweep.grid] and/or [sweep.random]")
    if random:
        samples = integer("samples", 100, 1)
    else:
        if "samples" in sw and sw["samples"] != 1:
            raise _fail("sweep.samples", "applies only with [sweep.random] parameters")
        samples = 1
    spec = Sweep(study, base, tuple(grid), tuple(random), samples, seed, model, fe_mass, modes)
    if spec.n_points > _MAX_POINTS:
        raise _fail("sweep", f"{spec.n_points} points exceed the limit of {_MAX_POINTS}")
    if model == "fe" and "model.mass_model" in spec.parameters:
        raise _fail("sweep.model", "model.mass_model is a lumped-model key; use sweep.fe_mass")
    return spec


def load_sweep(path: str | os.PathLike) -> Sweep:
    """Read and validate a sweep file (TOML)."""
    from ..config import _read_toml

    p = Path(path)
    data = _read_toml(p, "sweep file")
    return sweep_from_dict(data, source=f"sweep file {p.name}")


# ------------------------------------------------------------------ evaluation
_MODEL_CACHE: dict = {}
_MODEL_KEYS = ("beam.", "model.", "damping.")


def _model(spec: dict, values: Mapping):
    """Model for the given values (cached per process: loops share the modal solve)."""
    key = (spec["model"], spec["fe_mass"],
           tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in values.items()
                        if k.startswith(_MODEL_KEYS))))
    model = _MODEL_CACHE.get(key)
    if model is None:
        from ..config import study_from_values

        model = study_from_values(values).model
        if spec["model"] == "fe":
            from ..fem import FEBeam

            model = FEBeam(model.beam, model.n_elements, spec["fe_mass"], model.damping)
        if len(_MODEL_CACHE) > 256:
            _MODEL_CACHE.clear()
        _MODEL_CACHE[key] = model
    return model


_LOOP_CACHE: dict = {}


def _loop(model, kp: float, common: dict):
    """Loop at unit gain, cached: points that differ only in the gain share its kernel."""
    key = (id(model), kp, tuple(sorted(common.items())))
    loop = _LOOP_CACHE.get(key)
    if loop is None or loop.model is not model:
        from ..control import FeedbackLoop, PDController, VelocityFeedback

        ctrl = PDController(kp, 1.0) if kp else VelocityFeedback(1.0)
        loop = FeedbackLoop(model, ctrl, **common)
        if len(_LOOP_CACHE) > 512:
            _LOOP_CACHE.clear()
        _LOOP_CACHE[key] = loop
    return loop


def evaluate_point(spec: dict, overrides: Mapping) -> dict:
    """The study's outputs at one point (``spec`` = :meth:`Sweep.to_dict`).

    Raises
    ------
    ValueError
        If the point's parameters are invalid (e.g. a random draw out of range).
    """
    from ..config import _BY_PATH, _cross_check, check_value

    values = dict(spec["base"])
    for path, v in overrides.items():
        values[path] = check_value(_BY_PATH[path], v)
    _cross_check(values)
    model = _model(spec, values)
    study = spec["study"]
    if study == "modes":
        k = min(spec["modes"], model.n_dof)
        m = model.modes(k)
        out = {f"f{i + 1}_hz": float(f) for i, f in enumerate(m.frequencies_hz)}
        out.update({f"zeta{i + 1}": float(z) for i, z in enumerate(model.damping_ratios(m))})
        return out

    def g(path):
        return values.get(path, _BY_PATH[path].default)

    common = {"actuator": g("loop.actuator"), "sensor": g("loop.sensor"),
                  "sensor_type": g("loop.quantity"), "sample_time": g("sampling.sample_time"),
                  "delay_samples": g("sampling.delay_samples")}
    if study == "critical_gain":
        from ..control import critical_gain

        r = critical_gain(model, kp=g("controller.kp"), **common)
        return {"critical_gain": math.inf if r.gain is None else float(r.gain),
                "crossover_hz": None if r.crossover_hz is None else float(r.crossover_hz),
                "unstable_mode": None if r.unstable_mode is None else int(r.unstable_mode)}
    kp, td = g("controller.kp"), g("controller.gain")
    a = _loop(model, kp, common).with_gain(td).analysis()
    first = a.modes[0]
    return {"stable": bool(a.stable), "growth_rate": float(a.growth_rate),
            "min_damping": float(min(r.closed_damping for r in a.modes)),
            "f1_closed_hz": float(first.closed_hz), "zeta1_closed": float(first.closed_damping)}


def _run_chunk(spec: dict, points: list) -> list[dict]:
    """Evaluate a chunk of ``(index, overrides)``; errors become the row's status."""
    import warnings

    rows = []
    for index, overrides in points:
        row = {"point": index, **overrides}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                row.update(evaluate_point(spec, overrides))
            row["status"] = "ok"
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            row["status"] = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        rows.append(row)
    return rows


# ------------------------------------------------------------------ output files
def _read_done(path: Path, spec: Sweep) -> tuple[list[dict], set[int]]:
    """Rows already in ``path`` (same sweep); truncates a torn last line.

    The file is checked first, in memory (UTF-8, this sweep's header, this
    sweep's id on every complete row); only a file that passes is touched, so an
    unrelated file is refused intact.
    """
    raw = path.read_bytes()
    cut = len(raw) if not raw or raw.endswith(b"\n") else raw.rfind(b"\n") + 1
    if cut == 0 and raw:  # not even a complete header line
        raise ValueError(f"output {str(path)!r} has no complete CSV header line; use "
                         "--restart to start it over")
    if not raw:
        return [], set()
    try:
        lines = raw[:cut].decode("utf-8").splitlines()
    except UnicodeDecodeError:
        raise ValueError(f"output {str(path)!r} is not a UTF-8 CSV file; use --restart to "
                         "start it over") from None
    reader = csv.DictReader(lines)
    if tuple(reader.fieldnames or ()) != spec.columns:
        raise ValueError(f"output {str(path)!r} holds a different sweep (other columns); "
                         "use --restart to start it over")
    rows, done = [], set()
    for r in reader:
        if r["sweep_id"] != spec.sweep_id:
            raise ValueError(f"output {str(path)!r} holds a different sweep (sweep_id "
                             f"{r['sweep_id']}, this one {spec.sweep_id}); use --restart to "
                             "start it over")
        try:
            done.add(int(r["point"]))
            rows.append(_parse_row(r, spec))
        except (TypeError, ValueError):
            raise ValueError(f"output {str(path)!r}: unreadable row (point "
                             f"{r.get('point')!r}); use --restart to start it over") from None
    if cut < len(raw):  # only now, the file being this sweep's: drop the torn last line
        with open(path, "r+b") as fh:
            fh.truncate(cut)
    return rows, done


def _parse_row(r: Mapping, spec: Sweep) -> dict:
    out: dict = {}
    for k, v in r.items():
        if k in ("sweep_id", "status"):
            out[k] = v
        elif k in ("point", "sample"):
            out[k] = int(v)
        elif v in ("", None):
            out[k] = None
        elif v in ("True", "False"):
            out[k] = v == "True"
        else:
            try:
                out[k] = int(v) if v.lstrip("-").isdigit() else float(v)
            except ValueError:
                out[k] = v
    return out


def _csv_value(v):
    if isinstance(v, float):
        return repr(v)
    return "" if v is None else v


def write_parquet(rows: list[dict], path: str | os.PathLike, columns=None) -> Path:
    """Write tidy rows as a Parquet file atomically (needs pyarrow)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover - depends on the environment
        raise ValueError("Parquet output needs pyarrow: pip install pyarrow") from None
    from .._io import atomic_path

    cols = list(columns) if columns is not None else list(rows[0]) if rows else []
    table = pa.table({c: [r.get(c) for r in rows] for c in cols})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return Path(path)


# ------------------------------------------------------------------ running
@dataclass(frozen=True, eq=False)
class SweepResult:
    """Rows of a finished sweep (sorted by point) and how the run went.

    Attributes
    ----------
    sweep : Sweep
    rows : list of dict
        One tidy record per point (columns :attr:`Sweep.columns`).
    computed : int
        Points computed in this run (the rest were resumed from the file).
    elapsed : float
        Wall time of this run [s].
    workers : int
        Worker processes used (0 = serially in this process).
    """

    sweep: Sweep
    rows: list
    computed: int
    elapsed: float
    workers: int

    @property
    def points_per_second(self) -> float:
        return self.computed / self.elapsed if self.elapsed > 0 else math.inf

    @property
    def failed(self) -> int:
        return sum(1 for r in self.rows if r.get("status") != "ok")

    def column(self, name: str) -> np.ndarray:
        """One column as a float array (None -> NaN)."""
        return np.array([np.nan if r.get(name) is None else float(r[name]) for r in self.rows])

    def as_dict(self) -> dict:
        return {"sweep_id": self.sweep.sweep_id, "study": self.sweep.study,
                "n_points": self.sweep.n_points, "computed": self.computed,
                "failed": self.failed, "elapsed_s": self.elapsed, "workers": self.workers,
                "parameters": list(self.sweep.parameters), "outputs": list(self.sweep.outputs),
                "rows": self.rows}

    def plot(self, x: str | None = None, y: str | None = None, color: str | None = None,
             ax=None):
        """Output ``y`` against parameter ``x`` (defaults: first of each)."""
        from ..plots.studies import plot_sweep

        params = self.sweep.parameters
        x = x or params[0]
        y = y or ("min_damping" if self.sweep.study == "stability" else self.sweep.outputs[0])
        if color is None and len(self.sweep.grid) > 1:
            color = self.sweep.grid[1][0]
        ok = [r for r in self.rows if r.get("status") == "ok"]
        return plot_sweep(ok, x, y, color=color, ax=ax)


def _chunks(points: list, size: int) -> list[list]:
    return [points[i:i + size] for i in range(0, len(points), size)]


#: BLAS thread limits for worker processes: one process per core, one thread each
#: (multi-threaded BLAS on the small matrices of a point is 10-100x slower under load)
_WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _process_pool(workers: int):
    """Process pool of fresh ('spawn') interpreters that start with :data:`_WORKER_ENV`."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))


class _worker_env:
    """Set :data:`_WORKER_ENV` (unless the user set them) while workers are spawned."""

    def __enter__(self):
        self.saved = {k: os.environ.get(k) for k in _WORKER_ENV}
        for k, v in _WORKER_ENV.items():
            os.environ.setdefault(k, v)
        return self

    def __exit__(self, *exc):
        for k, v in self.saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        return False


def run_sweep(sweep: Sweep, output: str | os.PathLike | None = None, workers: int | None = None,
              scheduler=None, chunk_size: int | None = None, restart: bool = False,
              progress: Callable[[int, int, float], None] | None = None) -> SweepResult:
    """Evaluate every point of ``sweep``, in parallel, appending rows to ``output``.

    Parameters
    ----------
    sweep : Sweep
    output : path, optional
        CSV file; rows are appended as chunks finish (a killed run keeps what
        finished). If it exists and holds this sweep, finished points are
        skipped (resume); ``restart=True`` starts it over.
    workers : int, optional
        Local worker processes (default: every core). Workers are fresh
        interpreters with one BLAS thread each (a multi-threaded BLAS on these
        small matrices can be 25x slower on a busy machine); 0 runs the points
        serially in this process instead.
    scheduler : str or distributed.Client, optional
        Run on a Dask cluster instead: a scheduler address
        (``"tcp://host:8786"``) or a client (needs ``beamavc[dask]``).
    chunk_size : int, optional
        Points per task (default: about 16 tasks per worker, <= 1000 points).
    progress : callable(done, total, elapsed_s), optional
        Called after every finished chunk (the CLI draws a progress line).

    Returns
    -------
    SweepResult
    """
    from .._validation import check_int

    t0 = time.perf_counter()
    rows: list[dict] = []
    done: set[int] = set()
    path = Path(output) if output is not None else None
    if path is not None and path.exists() and not restart:
        rows, done = _read_done(path, sweep)
    pending = [i for i in range(sweep.n_points) if i not in done]
    if workers is None:
        workers = os.cpu_count() or 1
    workers = check_int("workers", workers, 0)
    if chunk_size is None:
        chunk_size = max(1, min(1000, math.ceil(len(pending) / (16 * max(workers, 1)))))
    chunk_size = check_int("chunk_size", chunk_size, 1)
    spec = sweep.to_dict()
    chunks = _chunks(sweep.points(pending), chunk_size)
    sid, columns = sweep.sweep_id, sweep.columns
    n_done, total = len(done), sweep.n_points

    fh = None
    if path is not None:
        new = restart or not path.exists() or path.stat().st_size == 0
        fh = open(path, "w" if new else "a", newline="", encoding="utf-8")
        writer = csv.writer(fh, lineterminator="\n")
        if new:
            writer.writerow(columns)
            fh.flush()

    def finish(chunk_rows):
        nonlocal n_done
        for r in chunk_rows:
            r["sweep_id"] = sid
            r["sample"] = r["point"] % sweep.samples
        if fh is not None:
            writer.writerows([[_csv_value(r.get(c)) for c in columns] for r in chunk_rows])
            fh.flush()
        rows.extend({c: r.get(c) for c in columns} for r in chunk_rows)
        n_done += len(chunk_rows)
        if progress is not None:
            progress(n_done, total, time.perf_counter() - t0)

    used = workers
    try:
        if progress is not None:
            progress(n_done, total, 0.0)
        if scheduler is not None:
            used = _run_dask(scheduler, spec, chunks, finish)
        elif workers == 0 or not chunks:
            used = 0
            for ch in chunks:
                finish(_run_chunk(spec, ch))
        else:
            from concurrent.futures import as_completed

            with _process_pool(workers) as pool:
                with _worker_env():  # workers are spawned during submit()
                    futures = [pool.submit(_run_chunk, spec, ch) for ch in chunks]
                try:
                    for fut in as_completed(futures):
                        finish(fut.result())
                except BaseException:
                    for fut in futures:
                        fut.cancel()
                    raise
    finally:
        if fh is not None:
            fh.close()
    rows.sort(key=lambda r: r["point"])
    return SweepResult(sweep, rows, len(pending), time.perf_counter() - t0, used)


def _run_dask(scheduler, spec: dict, chunks: list, finish) -> int:
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover - depends on the environment
        raise ValueError("running on a Dask cluster needs dask.distributed: "
                         "pip install 'beamavc[dask]'") from None
    own = not isinstance(scheduler, Client)
    client = Client(scheduler, timeout="10s") if own else scheduler
    try:
        try:
            client.wait_for_workers(1, timeout=60)
        except TimeoutError:
            raise ValueError(f"the Dask cluster {client.scheduler.address} has no workers "
                             "(none joined within 60 s)") from None
        n = max(1, len(client.scheduler_info().get("workers", {})))
        futures = client.map(_run_chunk, [spec] * len(chunks), chunks, pure=False)
        for fut in as_completed(futures):
            finish(fut.result())
        return n
    finally:
        if own:
            client.close()

