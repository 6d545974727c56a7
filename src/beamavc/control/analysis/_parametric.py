"""The closed loop as a pencil ``s E(p) - A(p)`` polynomial in its uncertain parameters.

For the certifier (:mod:`.certify`) and mu's LFT (:mod:`.mu`). The loop's physical (not modal)
matrices are used, so that every parameter enters by an exact law and no
mode is left out:

* ``youngs_modulus``: K = (E / E0) K0 (checked on the model: K is linear in E),
* ``density``: M = (rho / rho0) M0 (checked likewise),
* ``alpha``, ``beta``: C = alpha M + beta K (Rayleigh damping only),
* ``tip_mass`` [kg]: a point mass on the free end's translation, M += m e e^T
  (the kinetic energy m y_N'^2 / 2 of the lumped model's node N),
* ``sensor_position``, ``actuator_position`` [m]: the row that reads
  (or loads) the displacement at x; on the lumped model it is affine in x
  within an element (linear interpolation of the element ends), so the
  range must lie in one element,
* ``gain``: the controller's gain (its realisation is affine in it; checked).

State x = [q, q', x_k] (displacements, velocities, controller states):

    E = diag(I, M, I),
    A = [[0, I, 0], [-K + b Dd c^T, -C + b Dv c^T, b Ck], [Bd c^T, Bv c^T, Ak]]

with the controller (Ak, [Bd Bv], Ck, [Dd Dv]) on the displacement and
velocity of the sensor (feedback sign included, as in
:meth:`FeedbackLoop.realization`); a MIMO loop has one column b_i per actuator
and one row c_j per sensor, and ``b Dd c^T`` is the sum over the pairs. Every
entry of E and A is a polynomial (a sum of monomials) in the parameter values;
:class:`Pencil` stores it as ``{monomial: matrix}``. The certificate is about
this pencil: the model's matrices as assembled in floating point, scaled by the
exact laws above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._arrays import as_dense

__all__ = ["PARAMETERS", "Pencil", "loop_pencil"]

#: the parameters the certifier can vary, with their units
PARAMETERS = {"youngs_modulus": "Pa", "density": "kg/m^3", "alpha": "1/s", "beta": "s",
              "tip_mass": "kg", "sensor_position": "m", "actuator_position": "m",
              "gain": "controller gain"}
#: monomial of the frequency variable (w or u = 1/w) in a chart
FREQ = "@w"


def _terms_add(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = out[k] + v if k in out else v
    return out


def _mono(*names) -> tuple:
    return tuple(sorted(n for n in names if n))


def _product(a: dict, b: dict, op) -> dict:
    """Terms of the product of two polynomials, ``op`` combining the coefficients."""
    out: dict = {}
    for ka, va in a.items():
        for kb, vb in b.items():
            k = tuple(sorted(ka + kb))
            v = op(va, vb)
            out[k] = out[k] + v if k in out else v
    return out


@dataclass(frozen=True, eq=False)
class Pencil:
    """``s E(p) - A(p)``: E and A as ``{monomial: matrix}`` over named variables.

    Attributes
    ----------
    e_terms, a_terms : dict
        Monomial (sorted tuple of variable names, () the constant) -> matrix.
    variables : dict
        Variable name -> (value at the nominal point, scale): the user's value
        of parameter ``name`` is ``scale * variable`` (youngs_modulus and
        density are factors of their nominal values; positions are the
        fraction t in [0, 1] of their range).
    offsets : dict
        Variable name -> offset: user value = offset + scale * variable.
    n_dof : int
        Degrees of freedom of the structure (state size 2 n_dof + controller).
    inputs, outputs : ndarray or None
        The open loop's B_o (states x actuators) and C_o (actuators x states):
        L = -C_o (s E - A)^-1 B_o (:func:`loop_pencil` with ``open_loop``).
    """

    e_terms: dict
    a_terms: dict
    variables: dict
    offsets: dict
    n_dof: int
    inputs: np.ndarray | None = None
    outputs: np.ndarray | None = None

    @property
    def n_states(self) -> int:
        return next(iter(self.a_terms.values())).shape[0]

    def values(self, point: dict) -> dict:
        """Variable values: the nominal ones with ``point`` (variable values) on top."""
        out = {k: v[0] for k, v in self.variables.items()}
        out.update(point)
        return out

    def matrices(self, point: dict) -> tuple[np.ndarray, np.ndarray]:
        """(E, A) at the variable values ``point`` (others nominal), floating point."""
        vals = self.values(point)

        def ev(terms):
            out = 0.0
            for mono, G in terms.items():
                out = out + math.prod(vals[v] for v in mono) * G
            return out

        return ev(self.e_terms), ev(self.a_terms)

    def eigenvalues(self, point: dict) -> np.ndarray:
        """Closed-loop poles at ``point`` (dense, floating point) [rad/s]."""
        from scipy.linalg import eigvals, solve

        E, A = self.matrices(point)
        return eigvals(solve(E, A, check_finite=False), check_finite=False)

    def user_value(self, name: str, value: float) -> float:
        """The parameter's value in the user's units from the variable's value."""
        return self.offsets.get(name, 0.0) + self.variables[name][1] * value

    def chart(self, direction: complex, reverse: bool) -> dict:
        """Terms of the chart matrix: ``w d E - A`` (forward) or ``E - u conj(d) A``
        (reverse, u = 1/w), the frequency variable as :data:`FREQ`."""
        d = complex(direction)
        out: dict = {}
        if not reverse:
            parts = [((*m, FREQ), d * G) for m, G in self.e_terms.items()] + \
                    [(m, -G.astype(complex)) for m, G in self.a_terms.items()]
        else:
            parts = [(m, G.astype(complex)) for m, G in self.e_terms.items()] + \
                    [((*m, FREQ), -d.conjugate() * G) for m, G in self.a_terms.items()]
        for m, G in parts:
            k = tuple(sorted(m))
            out[k] = out[k] + G if k in out else G
        return {k: v for k, v in out.items() if np.any(v)}


# ---------------------------------------------------------------- from a loop
def _dense(a) -> np.ndarray:
    return np.asarray(as_dense(a), dtype=float)


def _check_linear(name, model, base_matrix, changed_matrix_attr) -> None:
    """K (or M) of the model with the parameter ``name`` doubled must be twice K0 (M0)."""
    from ...models.protocol import check_physical_parameters

    check_physical_parameters("uncertain parameter", model, name)
    twice = model.with_physical_parameter(name, 2 * model.physical_parameter(name))
    new = _dense(getattr(twice, changed_matrix_attr))
    if not np.allclose(new, 2 * base_matrix, rtol=1e-12, atol=0):
        raise ValueError(f"{name}: the {type(model).__name__}'s {changed_matrix_attr} is not "
                         f"proportional to {name}; the certifier cannot vary it on this model")


def _position_rows(model, name, lo, hi):
    """Rows at lo and hi [m] of a displacement read (sensor) or loaded (actuator) at x,
    through the public transducer API; they must be affine in between."""
    from ...lti.plant import plant_matrices
    from ...transducers import DisplacementSensor, PointForce

    P = np.concatenate([[0.0], np.asarray(model.dof_map.node_positions_m, dtype=float)])
    if not P[0] < lo <= hi <= P[-1] * (1 + 1e-12):
        raise ValueError(f"{name} range [{lo:g}, {hi:g}] m must lie on the beam (0, "
                         f"{P[-1]:g}] m")
    inside = P[(P > lo * (1 + 1e-12)) & (P < hi * (1 - 1e-12))]
    if inside.size:
        raise ValueError(f"{name} range [{lo:g}, {hi:g}] m crosses the node at "
                         f"{inside[0]:g} m; the row is affine within one element only: "
                         "keep the range inside one element")

    def row(x):
        x = float(x)
        if name == "sensor_position":
            pm = plant_matrices(model, 1, DisplacementSensor(position=x), "displacement")
            return np.asarray(pm.output_matrix, dtype=float).ravel()
        pm = plant_matrices(model, PointForce(position=x), 1, "displacement")
        return np.asarray(pm.input_matrix, dtype=float).ravel()

    r_lo, r_hi = row(lo), row(hi)
    for f in (0.25, 0.5, 0.75):
        if not np.allclose(row(lo + f * (hi - lo)), r_lo + f * (r_hi - r_lo), rtol=0,
                           atol=1e-12 * max(1.0, np.abs(r_hi).max())):
            raise ValueError(f"{name}: the {type(model).__name__}'s row is not affine in the "
                             f"position over [{lo:g}, {hi:g}] m (only the lumped model's is)")
    return r_lo, r_hi


def _controller_parts(loop):
    """(Ak, Bk, C0, C1, D0, D1): the realisation is Ak, Bk, C0 + g C1, D0 + g D1."""
    if not loop.is_mimo and not hasattr(loop.controller, "with_gain"):   # MIMO: multiplier
        raise ValueError(f"the controller {type(loop.controller).__name__} has no scalar gain")
    r = [loop.with_gain(g).realization().controller for g in (0.0, 1.0, 2.0)]
    for k in ("A", "B"):
        if not (np.array_equal(getattr(r[0], k), getattr(r[1], k))
                and np.array_equal(getattr(r[0], k), getattr(r[2], k))):
            raise ValueError("the controller's state matrices change with its gain; the "
                             "certifier needs a realisation affine in the gain")
    C0, C1 = r[0].C, r[1].C - r[0].C
    D0, D1 = np.atleast_2d(r[0].D), np.atleast_2d(r[1].D) - np.atleast_2d(r[0].D)
    scale = 1.0 + np.abs(r[2].D).max(initial=0) + np.abs(r[2].C).max(initial=0)
    if not (np.allclose(r[2].C, C0 + 2 * C1, atol=1e-12 * scale)
            and np.allclose(r[2].D, D0 + 2 * D1, atol=1e-12 * scale)):
        raise ValueError("the controller's realisation is not affine in its gain")
    return r[0].A, r[0].B, C0, C1, D0, D1


def loop_pencil(loop, ranges: dict, *, open_loop: bool = False) -> Pencil:
    """The :class:`Pencil` of a continuous FeedbackLoop on a model's nodes (SISO or MIMO).

    Parameters
    ----------
    loop : FeedbackLoop
    ranges : dict
        Parameter name (:data:`PARAMETERS`) -> (low, high) in its units; the
        parameters named become variables of the pencil (the others enter at
        their nominal values; they are variables too, at fixed values).
    open_loop : bool
        The loop opened at the actuator inputs: the pencil without the
        controller's action on the structure, and in ``inputs``/``outputs``
        the constant B_o, C_o with the loop transfer L = -C_o (s E - A)^-1 B_o
        (the controller's output u = C_o x, the feedback sign included;
        closing gives A + B_o C_o). ``gain`` and the positions cannot then vary.

    Raises
    ------
    ValueError
        A loop the pencil does not cover (sampled, truncated to ``n_modes``,
        on a bare plant, transducer objects, an acceleration signal), a
        parameter the loop cannot vary (alpha or beta without Rayleigh damping,
        a position of a MIMO loop), an unknown parameter.
    """
    from ..._validation import suggest
    from ...models.damping import RayleighDamping
    from ...models.matrix import MatrixDamping

    for name in ranges:
        if name not in PARAMETERS:
            raise ValueError(f"uncertain parameter {name!r} must be one of "
                             f"{', '.join(PARAMETERS)}{suggest(name, PARAMETERS)}")
    if loop.is_sampled:
        raise ValueError("sampled loops are not covered (continuous loops only); got "
                         f"sample_time = {loop.sample_time:g} s")
    if loop.on_plant:
        raise ValueError("the parametric pencil needs the loop's structural model; a loop on "
                         "a bare plant has no physical matrices to vary")
    model = loop.model
    if loop.n_modes is not None and loop.n_modes < model.n_dof:
        raise ValueError(f"the parametric pencil works on the full model (all {model.n_dof} "
                         f"degrees of freedom); the loop keeps n_modes = {loop.n_modes}: "
                         "drop n_modes")
    if loop.has_transducers:
        raise ValueError("the loop's actuators and sensors must be nodes for the parametric "
                         "pencil (vary their positions with actuator_position / "
                         "sensor_position)")
    damp = model.damping
    rayleigh = isinstance(damp, RayleighDamping)
    structural = {"youngs_modulus", "density", "tip_mass"} & set(ranges)
    if not rayleigh and ({"alpha", "beta"} & set(ranges)):
        raise ValueError(f"alpha and beta vary Rayleigh damping (C = alpha M + beta K); the "
                         f"model has {type(damp).__name__}")
    if not rayleigh and not (damp is None or isinstance(damp, MatrixDamping)) and structural:
        raise ValueError(f"{sorted(structural)[0]}: the model's {type(damp).__name__} "
                         "depends on the modes, so C is not a known law of M and K; vary "
                         "it on a model with Rayleigh damping (or a fixed damping matrix)")
    mimo = loop.is_mimo
    if mimo:
        signals = [loop.quantity] * loop.n_sensors
        sensor_nodes = [int(r) for r in loop.sensors]
        actuator_nodes = [int(q) for q in loop.actuators]
        held = {"sensor_position", "actuator_position"} & set(ranges)
        if held:
            raise ValueError(f"{sorted(held)[0]}: positions vary on a SISO loop only (a MIMO "
                             "loop has several actuators and sensors)")
    else:
        signals = list(loop.gain_split.signals)
        sensor_nodes = [loop.sensor_node] * len(signals)
        actuator_nodes = [loop.actuator_node]
    bad = [s for s in signals if s not in ("displacement", "velocity")]
    if bad:
        raise ValueError(f"the controller reads the sensor's {bad[0]}; the parametric "
                         "pencil takes displacement and velocity signals only")
    if open_loop:
        held = {"gain", "sensor_position", "actuator_position"} & set(ranges)
        if held:
            raise ValueError(f"{sorted(held)[0]} cannot vary on the open loop (it enters "
                             "its input or output, not the pencil)")
    n = model.n_dof
    M0, K0 = _dense(model.mass_matrix), _dense(model.stiffness_matrix)
    scales = {}
    for name, matrix, attr in (("youngs_modulus", K0, "stiffness_matrix"),
                               ("density", M0, "mass_matrix")):
        if name in ranges:
            _check_linear(name, model, matrix, attr)
            scales[name] = float(model.physical_parameter(name))
    variables = {"youngs_modulus": (1.0, scales.get("youngs_modulus", 1.0)),
                 "density": (1.0, scales.get("density", 1.0)),
                 "tip_mass": (0.0, 1.0), "gain": (float(loop.gain), 1.0)}
    if rayleigh:
        variables.update(alpha=(float(damp.alpha), 1.0), beta=(float(damp.beta), 1.0))
    offsets = {}
    et = np.zeros((n, n))
    et[model.tip_dof, model.tip_dof] = 1.0
    Mp = {_mono("density"): M0, _mono("tip_mass"): et}
    Kp = {_mono("youngs_modulus"): K0}
    if rayleigh:
        Cp = _terms_add(_product({_mono("alpha"): 1.0}, Mp, lambda a, b: a * b),
                        _product({_mono("beta"): 1.0}, Kp, lambda a, b: a * b))
    else:                                    # a fixed damping matrix (or none varied)
        Cp = {(): _dense(model.damping_matrix)}

    def row_poly(name, node, kind):
        if name in ranges:
            lo, hi = (float(v) for v in ranges[name])
            r_lo, r_hi = _position_rows(model, name, lo, hi)
            variables[name] = (0.5, hi - lo)
            offsets[name] = lo
            return {(): r_lo, _mono(name): r_hi - r_lo}
        vec = model.input_vector(node) if kind == "b" else model.output_vector(node)
        return {(): np.asarray(vec, dtype=float)}

    bps = [row_poly("actuator_position", q, "b") for q in actuator_nodes]
    cps = [row_poly("sensor_position", r, "c") for r in sensor_nodes]
    try:                                     # the gain is a variable when it can be one
        Ak, Bk, C0, C1, D0, D1 = _controller_parts(loop)
    except ValueError:
        if "gain" in ranges:
            raise
        ctrl = loop.realization().controller     # fixed at its value: any realisation
        Ak, Bk, C0, D0 = (np.atleast_2d(np.asarray(x, dtype=float))
                          for x in (ctrl.A, ctrl.B, ctrl.C, ctrl.D))
        C1, D1 = np.zeros_like(C0), np.zeros_like(D0)
    Ak = Ak if Ak.size else np.zeros((0, 0))
    g0 = variables["gain"][0]
    m = Ak.shape[0]
    N = 2 * n + m

    def dpoly(i, j):                    # D entry (actuator i, signal j): D0 + gain D1
        out = {(): float(D0[i, j])} if D0[i, j] else {}
        if D1[i, j]:
            out[_mono("gain")] = float(D1[i, j])
        return out

    def place(terms, i0, j0, dst):
        for mono, G in terms.items():
            G = np.atleast_2d(G)
            big = dst.setdefault(mono, np.zeros((N, N)))
            big[i0:i0 + G.shape[0], j0:j0 + G.shape[1]] += G

    E: dict = {}
    A: dict = {}
    place({(): np.eye(n)}, 0, 0, E)
    place(Mp, n, n, E)
    if m:
        place({(): np.eye(m)}, 2 * n, 2 * n, E)
    place({(): np.eye(n)}, 0, n, A)
    place({k: -v for k, v in Kp.items()}, n, 0, A)
    place({k: -v for k, v in Cp.items()}, n, n, A)
    Co = np.zeros((len(actuator_nodes), N))
    for j, (sig, cp) in enumerate(zip(signals, cps)):
        col = 0 if sig == "displacement" else n
        for i, bp in enumerate(bps):
            if open_loop:                    # the controller at the loop's gain
                Co[i, col:col + n] += (D0[i, j] + g0 * D1[i, j]) * cp[()]
            else:
                place(_product(dpoly(i, j), _product(bp, cp, np.outer), lambda a, b: a * b),
                      n, col, A)
        if m:
            place(_product({(): Bk[:, [j]]}, cp, lambda a, b: np.outer(a, b)), 2 * n, col, A)
    if m:
        for i, bp in enumerate(bps):
            cpoly = {(): C0[i]} if np.any(C0[i]) else {}
            if np.any(C1[i]):
                cpoly[_mono("gain")] = C1[i]
            if open_loop:
                Co[i, 2 * n:] = C0[i] + g0 * C1[i]
            else:
                place(_product(bp, cpoly, lambda a, b: np.outer(a, b)), n, 2 * n, A)
        place({(): Ak}, 2 * n, 2 * n, A)
    E = {k: v for k, v in E.items() if np.any(v)}
    A = {k: v for k, v in A.items() if np.any(v)}
    if not open_loop:
        return Pencil(E, A, variables, offsets, n)
    Bo = np.zeros((N, len(actuator_nodes)))
    for i, bp in enumerate(bps):
        Bo[n:2 * n, i] = bp[()]
    return Pencil(E, A, variables, offsets, n, Bo, Co)
