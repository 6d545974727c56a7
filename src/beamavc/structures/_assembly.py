"""Sparse assembly of element matrices (internal to :mod:`beamavc.structures`)."""

from __future__ import annotations

import numpy as np


def assemble(n: int, element_dofs: np.ndarray, blocks: np.ndarray):
    """Sum of element matrices into an n x n sparse CSR matrix.

    Parameters
    ----------
    n : int
        Number of global degrees of freedom.
    element_dofs : ndarray of int, shape (E, k)
        Global (0-based) dofs of each element's k local dofs.
    blocks : ndarray, shape (E, k, k) or (k, k)
        Element matrices (one for all elements when 2-D).
    """
    import scipy.sparse as sp

    idx = np.asarray(element_dofs, dtype=np.int64)
    E, k = idx.shape
    B = np.broadcast_to(np.asarray(blocks, dtype=float), (E, k, k))
    rows = np.repeat(idx, k, axis=1).ravel()
    cols = np.tile(idx, (1, k)).ravel()
    A = sp.coo_matrix((B.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    A.sum_duplicates()
    return A


def sequence_items(name: str, value, what: str) -> list:
    """``value`` as a list: a sequence (not a string), else one ValueError line."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple, range,
                                                                 np.ndarray)):
        raise ValueError(f"{name} must be a sequence of {what}, got {value!r}"[:200])
    return list(value)


def member_layout(node_ids, coordinates_m, members, *, planar: bool, what: str):
    """The checked node ids, coordinates (n, 3) [m], id -> row map and members.

    Parameters
    ----------
    node_ids : sequence of int
    coordinates_m : array_like, shape (n, 3) (or (n, 2) with z = 0 when ``planar``)
    members : sequence of (int, int)
        The node ids each member joins.
    planar : bool
        Accept 2-D coordinates (z = 0).
    what : str
        The member's name in messages ('bar', 'member').

    Returns
    -------
    ids : list of int
    xyz : ndarray, shape (n, 3)
    where : dict
        Node id -> row of ``xyz``.
    pairs : list of (int, int)
    """
    from .._validation import check_array, check_int

    ids = [check_int("node_ids", i) for i in sequence_items("node_ids", node_ids, "node ids")]
    c = check_array("coordinates_m", coordinates_m, "node coordinates [m], shape (n, 3)")
    low = 2 if planar else 3
    if c.ndim != 2 or c.shape[0] != len(ids) or not low <= c.shape[1] <= 3:
        raise ValueError(f"coordinates_m must have shape ({len(ids)}, 3), got {c.shape}")
    xyz = np.zeros((len(ids), 3))
    xyz[:, :c.shape[1]] = c
    where = {n: k for k, n in enumerate(ids)}
    if len(where) != len(ids):
        raise ValueError("node_ids must be unique, got a repeated id")
    pairs = [tuple(check_int(f"members[{i}]", v)
                   for v in sequence_items(f"members[{i}]", m, "two node ids"))
             for i, m in enumerate(sequence_items("members", members,
                                                  f"(node id, node id) {what}s"))]
    if not pairs:
        raise ValueError(f"members must name at least one {what} (a pair of node ids), got "
                         "none")
    for i, m in enumerate(pairs):
        if len(m) != 2 or m[0] not in where or m[1] not in where:
            raise ValueError(f"members[{i}] must be two node ids of node_ids, got {m}")
    return ids, xyz, where, pairs


def assemble_members(where: dict, pairs, dofs_per_node: int, element):
    """Sparse K and M of members joining nodes, ``dofs_per_node`` dofs each.

    ``element(e, i, j)`` returns member e's (K_e, M_e) in global axes on the
    dofs of node ids i then j.
    """
    Ke, Me, dofs = [], [], []
    d = np.arange(dofs_per_node)
    for e, (i, j) in enumerate(pairs):
        k, m = element(e, i, j)
        Ke.append(k)
        Me.append(m)
        dofs.append(np.concatenate([dofs_per_node * where[i] + d, dofs_per_node * where[j] + d]))
    n = dofs_per_node * len(where)
    return assemble(n, np.array(dofs), np.array(Ke)), assemble(n, np.array(dofs), np.array(Me))


def held_dofs(supports, directions) -> list:
    """(node id, direction) pairs held at zero from ``supports`` ((id, dir) or (id, 'all'))."""
    held = []
    for s in sequence_items("supports", supports, "(node id, direction) pairs"):
        if not (isinstance(s, (tuple, list)) and len(s) == 2
                and (s[1] == "all" or s[1] in directions)):
            raise ValueError(f"supports must be (node id, direction) pairs with direction "
                             f"one of {', '.join(directions)} or 'all', got {s!r}"[:200])
        node, d = s
        held.extend((int(node), x) for x in (directions if d == "all" else (d,)))
    return held
