"""Default names and units of the signals and states of a :class:`StateSpace`.

Package-internal. Beam plants name their signals after the node and the
quantity (``force_node1`` [N] in, ``velocity_node5`` [m/s] out); modal
states are ``q1 .. qm, q1_dot .. qm_dot`` (modal coordinates of eq. 18 and
their rates); anything else gets ``u1``, ``y1``, ``x1`` and no unit.
"""

from __future__ import annotations

UNITS = {"displacement": "m", "velocity": "m/s", "acceleration": "m/s^2", "force": "N"}


def _given(value):
    return None if value is None else tuple(str(v) for v in value)


def default_signals(system) -> dict:
    """The five name/unit tuples of ``system`` with defaults filled in."""
    n, m, p = system.n_states, system.B.shape[1], system.C.shape[0]
    q = system.quantity or ""
    nodes_in = tuple(system.input_nodes)
    nodes_out = tuple(system.output_nodes)
    if len(nodes_in) == m and m:
        names_in = tuple(f"force_node{k}" for k in nodes_in)
        units_in = ("N",) * m
    else:
        names_in, units_in = tuple(f"u{i + 1}" for i in range(m)), ("",) * m
    if len(nodes_out) == p and p and q in UNITS:
        names_out = tuple(f"{q}_node{k}" for k in nodes_out)
        units_out = (UNITS[q],) * p
    else:
        names_out = tuple(f"y{i + 1}" for i in range(p))
        units_out = (UNITS.get(q, ""),) * p
    modes = system.modes
    if modes is not None and n == 2 * len(modes):
        k = len(modes)
        states = tuple(f"q{i + 1}" for i in range(k)) + tuple(f"q{i + 1}_dot" for i in range(k))
    else:
        states = tuple(f"x{i + 1}" for i in range(n))
    out = {"input_names": names_in, "output_names": names_out, "input_units": units_in,
           "output_units": units_out, "state_names": states}
    return {key: _given(getattr(system, key)) or default for key, default in out.items()}


def state_ordering(system) -> str:
    """One sentence describing the state vector of ``system``."""
    names = system.state_names
    modes = system.modes
    if modes is not None and system.n_states == 2 * len(modes):
        return (f"modal: x = [q_1..q_{len(modes)}, q_1'..q_{len(modes)}'], the "
                "mass-normalised modal coordinates y = V q (eq. 18) and their rates; "
                "omega and damping ratios in 'omega_rad_s' and 'damping_ratios', "
                "mode shapes in 'mode_shapes' (dof x mode"
                + (")" if getattr(modes, "dofs", None) is None else
                   "; the rows of the 0-based dofs in 'mode_shape_dofs' only)"))
    if names and names[0].startswith("dof"):
        half = len(names) // 2
        return (f"physical: x = [y_1..y_{half}, y_1'..y_{half}'], the model's degrees of "
                "freedom (eq. 25) and their rates")
    return f"x = [{', '.join(names[:4])}{', ...' if len(names) > 4 else ''}]"
