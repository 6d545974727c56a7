"""Time simulation of the beam, open or closed loop (section 4, eq. 25-26, Fig. 6-8).

This module holds :func:`simulate` only; the work is split by job into
package-internal modules: :mod:`._inputs` (input resolution), :mod:`._plant`
(plant assembly, closed through :mod:`beamavc.control.closed_loop`),
:mod:`._outputs` (outputs and energies), :mod:`._eigen` (structured
eigen-solvers), :mod:`._solvers` (the exact linear solvers), :mod:`._rows`
(row-only modes of a large model).

:func:`simulate` assembles the linear system in modal coordinates
(``y = V q``, states ``[q, q']`` of all N modes, plus the controller's and
the actuator's states) and solves it exactly on the output grid with
:mod:`._engine` (no ODE solver): continuous loops through the
eigen-decomposition of the closed-loop matrix, sampled-data loops through
the exact ZOH recurrence at the controller period followed by the exact
inter-sample response. A nonlinear actuator (saturation, Bouc-Wen
hysteresis) goes to :mod:`.actuator` (fixed-step RK4, accuracy stated there).
"""

from __future__ import annotations

import math

import numpy as np

from .._blas import small_problem
from .._memory import check_memory, estimate_record
from .._validation import check_int, check_nonnegative, check_positive, check_sample_period
from ._inputs import check_nodes, output_steps_per_sample, resolve_initial, resolve_loop
from ._outputs import select_nodes
from ._plant import PlantSystem
from ._rows import simulate_rows
from ._solvers import solve_continuous, solve_sampled
from .actuator import check_actuator
from .disturbances import check_disturbances
from .result import SimulationResult

__all__ = ["MAX_SAMPLES", "output_steps_per_sample", "simulate"]

#: largest number of output samples per run (memory guard)
MAX_SAMPLES = 20_000_000

@small_problem
def simulate(model, duration: float = 1.0, sample_rate: float = 10_000.0, *,
             initial="release", controller=None, actuator: int | None = None,
             sensor: int | None = None, sensor_type: str | None = None,
             sample_time: float | None = None, delay_samples: int | None = None,
             disturbances=(), gravity: bool = False,
             sensor_noise: float = 0.0, noise_seed: int = 0, actuator_model=None,
             displacement_limit: float | None = None, substeps: int | None = None,
             inputs=None, quantity: str | None = None, nodes=None) -> SimulationResult:
    """Time response of the beam, open or closed loop, exact for held inputs.

    Parameters
    ----------
    model : LumpedBeam
        The structure with its passive damping (all N modes are simulated).
    duration : float
        Simulated time T [s] > 0; samples at ``t_k = k / fs``, k = 0..floor(T fs).
    sample_rate : float
        Output sample rate fs [Hz] > 0 (also the hold interval of the
        disturbance signals).
    initial : 'release' | 'rest' | InitialCondition | array_like
        Initial state: the release test of eq. 26 (10 N static tip force,
        default), at rest, or ``[y, y']`` (2N values).
    controller : FeedbackLoop, controller, StateSpace or None
        None: open loop. A :class:`beamavc.control.FeedbackLoop` (its own
        actuator, sensor and sampling are used), a controller of
        :mod:`beamavc.control` or a number (T_D, velocity feedback), combined
        with ``actuator``, ``sensor``, ``sensor_type``, ``sample_time``,
        ``delay_samples`` into a FeedbackLoop; or a ``StateSpace`` from the
        sensor signal (``sensor_type`` of node ``sensor``) to the actuator
        force, feedback sign included, continuous or discrete (``dt = Ts``).
        With a FeedbackLoop, any of the five loop settings below given
        explicitly must equal the loop's own (ValueError otherwise).
    actuator, sensor : int, optional
        Nodes (1..N) of the actuator force and the sensor; default 1 and N.
    quantity : {'displacement', 'velocity', 'acceleration'}, optional
        Sensor quantity; default 'velocity' (``sensor_type``: its deprecated
        spelling).
    sample_time : float, optional
        Controller period Ts [s]; ``Ts * fs`` must be an integer.
    delay_samples : int, optional
        Computation delay d [samples] of a sampled controller; default 0.
    disturbances : sequence of Disturbance
        External forces (:mod:`.disturbances`).
    gravity : bool
        Add the beam's weight (``model.gravity_load()``) for t >= 0 and start
        from the static equilibrium under it (the initial state is taken
        relative to it). A :class:`~beamavc.models.matrix.MatrixModel` needs
        its ``gravity_direction``; a model that does not know the direction
        of gravity raises a one-line ValueError naming gravity.
    sensor_noise : float
        Standard deviation of white Gaussian noise added to every signal the
        controller reads (per sample: at Ts for a sampled controller, at the
        output rate for an analogue one) [sensor units]. Seeded by
        ``noise_seed``.
    actuator_model : Actuator, optional
        Non-ideal actuator (:class:`.actuator.Actuator`): first-order lag
        (linear, exact), saturation and Bouc-Wen hysteresis (nonlinear: RK4).
    displacement_limit : float, optional
        An unstable loop is stopped when any |y_n| exceeds this [m]; default
        the beam length (far beyond the small-deflection model).
    substeps : int, optional
        RK4 steps per output step on the nonlinear path (default: automatic).
    inputs : array_like, shape (K, m), optional
        A bare plant only: external plant inputs w held over each output step.
    nodes : sequence of int, optional
        Nodes (1..N) recorded in ``displacements`` etc. (``result.nodes``; the
        tip is always added); default every node (row-only modes: the tip).

    A bare plant (a continuous ``StateSpace``, a ``(plant, controller)`` pair,
    a FeedbackLoop on a plant): see
    :func:`~beamavc.simulation.plant_response.simulate_bare_plant`.

    Returns
    -------
    SimulationResult

    Notes
    -----
    Equation of motion eq. 16 in modal coordinates (eq. 18): ``q'' + diag(2
    zeta w) q' + diag(w^2) q = V^T F``; the state-space form of eq. 25.
    The discretisation is exact (matrix exponential); the disturbance
    signals are held (ZOH or FOH, see :mod:`.disturbances`); impulses are
    exact jumps. Accuracy on a free decay of the paper's beam (N = 5): ~5e-13
    of y_N(0) over 1 s (tests: expm, solve_ivp, python-control). For large N
    the closed-loop matrix spans |lambda| from ~1e2 to ~1e8 rad/s (N = 100)
    and every dense method, the expm reference included, agrees only to
    ~1e-9 over 1 s (eps ||A|| t).

    ``result.method`` says how the response was computed: 'modal' (the
    eigenvectors of the loop are well conditioned) or 'stepping' (the
    matrix-exponential recurrence, used when cond > 1e6, e.g. for a
    critically damped mode), or 'rk4' (nonlinear actuator).

    Which eigen-solver gave the modal solution is in
    ``result.metadata['eigen_path']`` (and, where the fast path could not be
    used, why in ``metadata['eigen_path_fallback']``):

    * open loop: closed form per mode, O(N) per output sample and mode;
    * continuous loop with static SISO feedback (velocity, displacement, PD,
      acceleration; no actuator lag): ``A_cl = A_ol + b k^T`` is a rank-one
      update of the modal plant: secular-equation roots by Newton from
      ``lambda_i + u_i v_i`` (O(N^2); a dense start where that fails), factored
      eigenvectors ``(mu - Lambda)^-1 u``, certified by their condition (<= 1e6);
    * dynamic controllers, an actuator lag, ill-conditioned rank-one
      eigenvectors: the dense eigen-decomposition of A_cl (O(N^3));
    * sampled loops: the dense eigen-decomposition of the discrete loop at Ts.

    Row-only modes of a large model: open loop or static SISO feedback from rest
    or the release state is solved from the needed rows in O(N^2) (:mod:`._rows`,
    no energies); else the complete modes (``metadata['row_only_fallback']``).
    """
    from ..control.analysis.modal_damping import quantity_argument
    from ..control.loop import FeedbackLoop
    from ..lti.statespace import StateSpace

    sensor_type = quantity_argument(quantity, sensor_type, default=None)
    T = check_positive("duration", duration, "s")
    fs = check_positive("sample_rate", sample_rate, "Hz")
    product = T * fs
    if not math.isfinite(product) or product >= MAX_SAMPLES:
        raise ValueError(f"duration * sample_rate must give at most {MAX_SAMPLES} samples, "
                         f"got {product:.4g}")
    n_samples = math.floor(product * (1 + 1e-12)) + 1
    if isinstance(model, (tuple, StateSpace)) or \
            (isinstance(model, FeedbackLoop) and model.on_plant):
        from .plant_response import simulate_bare_plant

        return simulate_bare_plant(model, np.arange(n_samples) / fs, initial,
                                   controller, inputs, actuator=actuator, sensor=sensor,
                                   sensor_type=sensor_type, sample_time=sample_time,
                                   delay_samples=delay_samples, disturbances=disturbances,
                                   gravity=gravity, sensor_noise=sensor_noise,
                                   actuator_model=actuator_model)
    if inputs is not None:
        raise ValueError("inputs (held plant inputs) apply to a bare plant; a structural "
                         "model takes disturbances (beamavc.simulation.disturbances)")
    if isinstance(model, FeedbackLoop):          # simulate(loop, ...): the loop's model
        if controller is not None:
            raise ValueError("simulate(loop): the FeedbackLoop is the controller; do not "
                             "give controller= as well")
        model, controller = model.model, model
    if not hasattr(model, "n_dof"):   # a one-line TypeError naming it, not AttributeError
        from ..models.protocol import check_model

        check_model("model", model)
    if n_samples < 2:
        raise ValueError(f"duration * sample_rate must give at least 2 samples, got "
                         f"duration {T:g} s at {fs:g} Hz")
    if sample_time is not None:
        sample_time = check_sample_period("sample_time", sample_time)
    sensor_noise = check_nonnegative("sensor_noise", sensor_noise)
    noise_seed = check_int("noise_seed", noise_seed, 0)
    if displacement_limit is None:
        displacement_limit = model.dof_map.extent_m if model.dof_map.extent_m > 0 else 1.0
    displacement_limit = check_positive("displacement_limit", displacement_limit, "m")
    h, t = 1.0 / fs, np.arange(n_samples) / fs
    from ..transducers import has_transducers

    if has_transducers(actuator, sensor) and controller is not None \
            and not isinstance(controller, FeedbackLoop) and not hasattr(controller, "A"):
        controller = FeedbackLoop(model, controller, actuator=actuator, sensor=sensor,
                                  quantity="velocity" if sensor_type is None else sensor_type,
                                  sample_time=sample_time,
                                  delay_samples=0 if delay_samples is None else delay_samples)
        actuator = sensor = sensor_type = sample_time = delay_samples = None
    elif has_transducers(actuator, sensor):
        raise ValueError("transducers as actuator or sensor need a controller or a "
                         "FeedbackLoop (an open-loop simulation has no actuator)")
    if getattr(controller, "has_transducers", False):
        # the loop acts on the structure with its transducers (patch stiffness and mass)
        if controller.model is not model and controller.model != model:
            raise ValueError("the FeedbackLoop was built on a different model than the one "
                             "simulated")
        model = controller.structure
    ic = resolve_initial(model, initial)
    node_list = check_nodes(model, nodes)
    dists = check_disturbances(disturbances, model, T, fs, gravity)
    res, why_not_rows = simulate_rows(model, controller, ic, dists, gravity, actuator_model,
                                      sensor_noise, node_list, t, displacement_limit,
                                      dict(actuator=actuator, sensor=sensor, quantity=sensor_type,
                                           sample_time=sample_time, delay_samples=delay_samples),
                                      simulate)
    if res is not None:
        return res
    check_memory(f"a simulation record of {n_samples} samples", estimate_record(
        n_samples, 4 * int(model.n_dof) + 8), "shorten the duration or lower the sample rate")
    loop = resolve_loop(model, controller, actuator, sensor, sensor_type, sample_time,
                         delay_samples)
    if actuator_model is not None and check_actuator(actuator_model).is_nonlinear:
        from .actuator import simulate_nonlinear

        base = PlantSystem(model, loop, dists, t, ic, 0.0, gravity)
        if base.n_inputs != 1:        # saturation / hysteresis of one actuator's force
            raise ValueError(f"actuator_model: a nonlinear actuator (saturation, hysteresis) "
                             f"applies to one actuator; the loop has {base.n_inputs}")
        res = simulate_nonlinear(base, t, loop, actuator_model, sensor_noise, noise_seed,
                                 displacement_limit, substeps)
        return select_nodes(res, model, node_list, why_not_rows)
    sys = PlantSystem(model, loop, dists, t, ic, 0.0 if actuator_model is None else
                      actuator_model.time_constant, gravity)
    if loop.ctrl is None or loop.ctrl.dt is None:
        res = solve_continuous(sys, loop, t, h, sensor_noise, noise_seed, displacement_limit)
    else:
        res = solve_sampled(sys, loop, t, h, sensor_noise, noise_seed, displacement_limit)
    return select_nodes(res, model, node_list, why_not_rows)

