"""The plant of a model with its transducers: input and output matrices, the state space.

:func:`plant` is the one builder of a model's plant (``form='modal'`` or
``'physical'``); :func:`plant_matrices` resolves actuators and sensors (nodes or
transducers) to the matrices every plant form shares, :func:`second_order` keeps the
plant in mechanical form. Nodes are numbered as in the paper: 1 next to the clamp, N
at the free end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_choice, check_int, check_nodes
from ..models.modal import modes_with_rows
from ..models.protocol import ExactStiffness, check_model, rayleigh_coefficients
from .second_order import SecondOrderSystem
from .statespace import FORMS, QUANTITIES, StateSpace, quantity_order

__all__ = ["PlantMatrices", "plant", "plant_matrices", "second_order", "second_order_system",
           "transducer_dofs", "transducer_matrices"]

@dataclass(frozen=True, eq=False)
class PlantMatrices:
    """What a plant is built from: the structure, B_f, S, D_f, the order k, names.

    Attributes
    ----------
    model : StructuralModel
        The structure (the model equipped with its transducers' mass and
        stiffness when transducers are given).
    input_matrix : ndarray, shape (n_dof, m)
        B_f: generalised load per unit input [N, N m or V].
    output_matrix : ndarray, shape (p, n_dof)
        S: displacement-level output per unit displacement.
    feedthrough : ndarray, shape (p, m)
        D_f: direct (electrical) coupling of the displacement-level outputs.
    order : int
        k: outputs are s^k (S u + D_f w).
    input_nodes, output_nodes : tuple of int
        Nodes of node actuators and sensors (0 for a transducer without a node).
    inputs, outputs : tuple of Channel
        Names and units (outputs already of order k).
    """

    model: object
    input_matrix: np.ndarray
    output_matrix: np.ndarray
    feedthrough: np.ndarray
    order: int
    input_nodes: tuple
    output_nodes: tuple
    inputs: tuple
    outputs: tuple

    @property
    def quantity(self) -> str:
        return QUANTITIES[self.order]


def plant_matrices(model, actuator=1, sensor=None, quantity: str | int | None = None, *,
                   level: bool = False) -> PlantMatrices:
    """Resolve actuators and sensors (nodes or transducers) into :class:`PlantMatrices`.

    Parameters
    ----------
    model : StructuralModel
    actuator, sensor : node, transducer or sequence of them
        Nodes (1..N) are point forces and motion sensors of ``quantity``;
        transducers (:mod:`beamavc.transducers`) bring their own vectors and
        may change the structure (FE or lumped beam models).
    quantity : {'displacement', 'velocity', 'acceleration'} or {0, 1, 2}, optional
        Output derivative; default the sensors' own, else 'displacement'.
    level : bool
        Displacement-level outputs (k = 0) whatever the sensors' own quantity
        (a loop derives the rates it needs from them).
    """
    from ..transducers import Channel, has_transducers

    model = check_model("model", model)
    n_nodes = model.n_nodes
    sensor = n_nodes if sensor is None else sensor
    if has_transducers(actuator, sensor):
        from ..transducers import resolve

        ins, k = resolve(model, actuator, sensor, None if level else quantity, level=level)
        nodes_in = tuple(getattr(a, "node", None) or 0 for a in ins.actuators)
        nodes_out = tuple(getattr(t, "node", None) or 0 for t in ins.sensors)
        return PlantMatrices(ins.model, ins.input_matrix, ins.output_matrix, ins.feedthrough, k,
                             nodes_in, nodes_out, ins.inputs, ins.outputs)
    q_nodes = check_nodes("actuator", actuator, n_nodes)
    r_nodes = check_nodes("sensor", sensor, n_nodes)
    k = quantity_order("displacement" if quantity is None else quantity)
    Bf, S = transducer_matrices(model, q_nodes, r_nodes)
    units = ("m", "m/s", "m/s^2")
    return PlantMatrices(model, Bf, S, np.zeros((len(r_nodes), len(q_nodes))), k, q_nodes,
                         r_nodes, tuple(Channel(f"force at node {q}", "force", "N")
                                        for q in q_nodes),
                         tuple(Channel(f"{QUANTITIES[k]} at node {r}", QUANTITIES[k], units[k])
                               for r in r_nodes))


def _signal_names(pm: PlantMatrices) -> dict:
    """Signal names and units of a transducer plant (its channels); {} for node plants,
    whose default names (``force_node1``, ``velocity_node5``) apply."""
    if all(n > 0 for n in pm.input_nodes + pm.output_nodes) and all(
            c.quantity == "force" for c in pm.inputs) and all(
            c.quantity in QUANTITIES for c in pm.outputs):
        return {}
    return {"input_names": tuple(c.signal for c in pm.inputs),
            "input_units": tuple(c.unit for c in pm.inputs),
            "output_names": tuple(c.signal for c in pm.outputs),
            "output_units": tuple(c.unit for c in pm.outputs)}


def _check_proper(pm: PlantMatrices) -> None:
    if pm.order and np.any(pm.feedthrough):
        i, j = np.argwhere(pm.feedthrough != 0)[0]
        raise ValueError(f"sensor {pm.outputs[i].name!r} reads the {pm.inputs[j].quantity} "
                         f"of actuator {pm.inputs[j].name!r} directly (a feed-through D: the "
                         f"axial-strain coupling of one-face patches, a charge-driven patch's "
                         f"own voltage); "
                         f"its {pm.outputs[i].quantity} is not a proper state-space output; "
                         "read it as 'displacement' (the signal itself) or, for patches, use "
                         "pairs (faces=2)")


def plant(model, actuator=1, sensor=None, quantity: str | int | None = None,
          n_modes: int | None = None, form: str = "modal", *, level: bool = False
          ) -> StateSpace:
    """State-space model of the beam from actuator input(s) to sensor output(s).

    Parameters
    ----------
    model : StructuralModel (LumpedBeam, FEBeam, MatrixModel, ...)
        The structure (with its damping).
    actuator : int, transducer or sequence of them
        Node(s) q where a force acts (1..N), or transducers (PointForce,
        PointMoment, PiezoPatch); default node 1, next to the clamp.
    sensor : int, transducer or sequence of them, optional
        Node(s) r that are measured (1..N), or transducers; default N, the
        free end.
    quantity : {'displacement', 'velocity', 'acceleration'} or {0, 1, 2}, optional
        Measured quantity s^k y_r (a charge read as 'velocity' is the current
        dq/dt); default the sensors' own, else 'displacement'.
    n_modes : int, optional
        Keep only the lowest ``n_modes`` modes (``form='modal'``); default all.
    form : {'modal', 'physical'}
        Realisation; see the module docstring.
    level : bool
        Displacement-level outputs whatever the sensors' own quantity (see
        :func:`plant_matrices`; ``quantity`` must then be 'displacement').

    Returns
    -------
    StateSpace
        Inputs and outputs named in ``inputs``/``outputs`` (SI units: forces
        [N], voltages [V]; displacement [m], charge [C], ...).
    """
    pm = plant_matrices(model, actuator, sensor, quantity, level=level)
    _check_proper(pm)
    model, k = pm.model, pm.order
    form = check_choice("form", form, FORMS)
    Bf, S = pm.input_matrix, pm.output_matrix
    meta = {"input_nodes": pm.input_nodes, "output_nodes": pm.output_nodes,
            "quantity": QUANTITIES[k], "inputs": pm.inputs, "outputs": pm.outputs,
            "parameters": model.describe(), **_signal_names(pm)}
    n_in, n_out = Bf.shape[1], S.shape[0]
    if form == "modal":
        m = model.n_dof if n_modes is None else check_int("n_modes", n_modes, 1, model.n_dof)
        modes = modes_with_rows(model, m, transducer_dofs(Bf, S))
        m = modes.count                    # a modal model may hold fewer modes than DOFs
        w = modes.omega
        z = np.asarray(model.damping_ratios(modes), dtype=float)
        Vq = modes.project(Bf).T                       # (n_in, m): V^T B_f
        Vr = modes.project(S.T).T                      # (n_out, m): S V
        B = np.vstack([np.zeros((m, n_in)), Vq.T])
        if k == 0:
            C, D = np.hstack([Vr, np.zeros_like(Vr)]), np.array(pm.feedthrough, dtype=float)
        elif k == 1:
            C, D = np.hstack([np.zeros_like(Vr), Vr]), np.zeros((n_out, n_in))
        else:
            C, D = np.hstack([-Vr * w ** 2, -Vr * (2 * z * w)]), Vr @ Vq.T
        # A = [[0, I], [-Omega^2, -2 Z Omega]] stays implicit (formed only when read)
        return StateSpace(None, B, C, D, modes=modes, damping_ratios=z, **meta)
    if n_modes is not None:
        raise ValueError("n_modes applies to form 'modal' only")
    from dataclasses import replace

    from .plant import second_order_system

    return replace(second_order_system(pm).to_state_space(), parameters=meta["parameters"],
                   **_signal_names(pm))


def transducer_matrices(model, actuators, sensors, actuator_kind: str = "translation",
                        sensor_kind: str = "translation") -> tuple[np.ndarray, np.ndarray]:
    """Force distribution B_f (n_dof, m) and sensor selection S (p, n_dof) of a model.

    Columns of B_f are ``model.input_vector(q, actuator_kind)``, rows of S
    ``model.output_vector(r, sensor_kind)`` (structural-model protocol).

    Parameters
    ----------
    model : StructuralModel
    actuators, sensors : sequence of int
        1-based nodes (already validated).
    actuator_kind, sensor_kind : {'translation', 'rotation'}
        Force [N] or moment [N m] inputs; displacement [m] or rotation [rad] outputs.
    """
    Bf = np.column_stack([model.input_vector(q, actuator_kind) for q in actuators])
    S = np.vstack([model.output_vector(r, sensor_kind) for r in sensors])
    return Bf, S


def transducer_dofs(input_matrix, output_matrix) -> np.ndarray:
    """The degrees of freedom the transducers reach: ascending indices of the nonzero
    rows of the force distribution B_f (n_dof, m) and of the nonzero columns of the
    sensor selection S (p, n_dof), dense or sparse (the mode-shape rows a plant needs)."""
    def nonzero(X, axis):
        if hasattr(X, "tocsr"):                              # scipy.sparse
            return np.asarray(X.tocsr().nonzero()[1 - axis], dtype=np.intp)
        return np.flatnonzero(np.any(np.asarray(X) != 0, axis=axis))

    return np.union1d(nonzero(input_matrix, 1), nonzero(output_matrix, 0)).astype(np.intp)


def second_order(model, actuator=1, sensor=None,
                 quantity: str | int | None = None) -> SecondOrderSystem:
    """The mechanical form of the beam with actuator and sensor selection.

    Parameters
    ----------
    model : StructuralModel (LumpedBeam, FEBeam, MatrixModel, ...)
    actuator, sensor : int, transducer or sequence of them
        1-based nodes (default actuator 1, sensor N) or transducers (see
        :func:`plant`).
    quantity : {'displacement', 'velocity', 'acceleration'} or {0, 1, 2}, optional

    Returns
    -------
    SecondOrderSystem
    """
    return second_order_system(plant_matrices(model, actuator, sensor, quantity))


def second_order_system(pm: PlantMatrices) -> SecondOrderSystem:
    """The :class:`SecondOrderSystem` of resolved :class:`PlantMatrices`."""
    model = pm.model
    # optional hook: K = scale * pattern exactly (the lumped model: K_delta/dL^2 D^T D)
    exact = model.stiffness_factors() if isinstance(model, ExactStiffness) else None
    ray = rayleigh_coefficients(model)
    return SecondOrderSystem(model.mass_matrix, model.damping_matrix, model.stiffness_matrix,
                             pm.input_matrix, pm.output_matrix, QUANTITIES[pm.order],
                             pm.input_nodes, pm.output_nodes, exact, ray,
                             feedthrough=pm.feedthrough, inputs=pm.inputs, outputs=pm.outputs)
