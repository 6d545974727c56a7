"""Writing plant files: MATLAB .mat (v5) and NumPy .npz (see :mod:`beamavc.io.plants`).

Used by :meth:`beamavc.lti.statespace.StateSpace.to_mat` / ``to_npz``; knows
nothing of the StateSpace class (it reads the attributes it writes), so the
state-space module can call it without an import cycle. The keys are those
:func:`beamavc.io.plants.read_plant` reads back.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["FORMAT", "NAME_KEYS", "plant_dict", "write_mat", "write_npz"]

FORMAT = "beamavc-plant-1"
#: signal-name keys (MATLAB ss property names)
NAME_KEYS = ("InputName", "OutputName", "StateName", "InputUnit", "OutputUnit")


def plant_dict(system, parameters: dict | None = None) -> dict:
    """Everything a plant file holds, as plain Python data (the JSON of ``beamavc plant``)."""
    from .._memory import check_memory

    n = int(system.n_states)
    check_memory(f"the plain-data (JSON) state matrix of a plant of {n} states",
                 40.0 * n * n, "write a .npz or .mat file (--npz, --mat) or use fewer modes")
    return {k: v.tolist() if isinstance(v, np.ndarray) else v
            for k, v in _fields(system, parameters).items()}


class _ModalA:
    """The implicit state matrix of a modal plant (``system.modal_form``), written to a
    .npz member row block by row block (O(states) memory, never the dense n x n)."""

    def __init__(self, system):
        self.w = np.asarray(system.modes.omega, dtype=float)
        self.c = 2.0 * np.asarray(system.damping_ratios, dtype=float) * self.w
        self.shape = (2 * self.w.size, 2 * self.w.size)

    def write_npy(self, fh) -> None:
        n, m = self.shape[0], self.w.size
        np.lib.format.write_array_header_2_0(
            fh, {"descr": np.dtype(float).str, "fortran_order": False, "shape": self.shape}) \
            if n * n * 8 >= 2 ** 32 else np.lib.format.write_array_header_1_0(
                fh, {"descr": np.dtype(float).str, "fortran_order": False,
                     "shape": self.shape})
        step = max(1, (1 << 21) // max(n, 1))
        buf = np.zeros((step, n))                  # one block, its few nonzeros reset
        for lo in range(0, n, step):
            hi = min(n, lo + step)
            block = buf[:hi - lo]
            r = np.arange(lo, hi)
            top = r < m                                    # rows of q: q' (the identity)
            k = r[~top] - m                                # rows of q': -w^2 q - c q'
            it, ib = np.flatnonzero(top), np.flatnonzero(~top)
            block[it, r[top] + m] = 1.0
            block[ib, k] = -self.w[k] ** 2
            block[ib, k + m] = -self.c[k]
            fh.write(block.data)
            block[it, r[top] + m] = 0.0
            block[ib, k] = 0.0
            block[ib, k + m] = 0.0


def _run_length_deflate(member) -> None:
    """Deflate a zip member with zlib's run-length strategy (Z_RLE: matches at distance
    one only): a standard deflate stream, as small for the long zero runs of a modal
    A and about 3x faster to make than the default strategy. Uses the private
    compressor slot of :mod:`zipfile`'s member writer; the default stays without it."""
    import zlib

    comp = getattr(member, "_compressor", None)
    if comp is not None and getattr(member, "_file_size", 1) == 0:
        member._compressor = zlib.compressobj(zlib.Z_DEFAULT_COMPRESSION, zlib.DEFLATED,
                                              -15, 8, zlib.Z_RLE)


def _fields(system, parameters, implicit: bool = False) -> dict:
    """The entries of :func:`plant_dict`, matrices as arrays (not yet lists); with
    ``implicit``, an implicit modal A (:class:`_ModalA`) is kept so."""
    from .. import __version__
    from .._signals import state_ordering

    A = _ModalA(system) if implicit and getattr(system, "modal_form", False) \
        and system.__dict__.get("_A") is None else np.asarray(system.A)
    d = {"format": FORMAT, "beamavc_version": __version__,
         "A": A, "B": np.asarray(system.B), "C": np.asarray(system.C),
         "D": np.asarray(system.D), "Ts": 0.0 if system.dt is None else float(system.dt),
         "InputName": list(system.input_names), "OutputName": list(system.output_names),
         "StateName": list(system.state_names), "InputUnit": list(system.input_units),
         "OutputUnit": list(system.output_units), "quantity": system.quantity,
         "input_nodes": list(system.input_nodes), "output_nodes": list(system.output_nodes),
         "state_ordering": state_ordering(system),
         "parameters": parameters if parameters is not None else system.parameters}
    if system.modes is not None and system.n_states == 2 * len(system.modes):
        d["omega_rad_s"] = np.asarray(system.modes.omega)
        d["damping_ratios"] = np.asarray(system.damping_ratios) \
            if system.damping_ratios is not None else None
        d["mode_shapes"] = np.asarray(system.modes.shapes)
        if system.modes.dofs is not None:          # the rows of these DOFs only (0-based)
            d["mode_shape_dofs"] = np.asarray(system.modes.dofs)
    return d


def _arrays(system, parameters, implicit: bool = False) -> dict:
    d = _fields(system, parameters, implicit)
    out = {}
    for k, v in d.items():
        if k in NAME_KEYS:
            out[k] = np.array(v, dtype=object) if v else np.zeros((0,), dtype=object)
        elif k == "parameters":
            out[k] = json.dumps(v, allow_nan=True, default=str) if v is not None else ""
        elif isinstance(v, str):
            out[k] = v
        elif v is None:
            continue
        elif isinstance(v, _ModalA):
            out[k] = v
        else:
            out[k] = np.asarray(v, dtype=float)
    for k in ("B", "C", "D") if isinstance(d["A"], _ModalA) else ("A", "B", "C", "D"):
        out[k] = np.asarray(getattr(system, k), dtype=float).reshape(getattr(system, k).shape)
    out["input_nodes"] = np.asarray(system.input_nodes, dtype=float)
    out["output_nodes"] = np.asarray(system.output_nodes, dtype=float)
    return out


def write_mat(system, path, parameters: dict | None = None) -> Path:
    """Write ``system`` to a MATLAB .mat file (v5, readable by MATLAB and Octave).

    Parameters
    ----------
    system : StateSpace
    path : path
        Written atomically (a complete file or none).
    parameters : dict, optional
        Model parameters to store (default ``system.parameters``).

    Returns
    -------
    Path
    """
    import scipy.io

    from .files import atomic_path

    data = _arrays(system, parameters)
    with atomic_path(path, suffix=".mat") as tmp, open(tmp, "wb") as fh:
        scipy.io.savemat(fh, data, format="5", oned_as="column", do_compression=True)
        _fix_mat_date(fh)
    return Path(path)


def _fix_mat_date(fh) -> None:
    """With ``SOURCE_DATE_EPOCH`` set, its date in the MAT header (scipy writes the
    current time there), so two runs write the same bytes."""
    import os
    import time

    text = os.environ.get("SOURCE_DATE_EPOCH")
    try:
        stamp = time.asctime(time.gmtime(int(str(text).strip())))
    except (TypeError, ValueError, OverflowError, OSError):
        return          # unset (or refused by the CLI before): scipy's own date stays
    desc = f"MATLAB 5.0 MAT-file Platform: {os.name}, Created on: {stamp}".encode("ascii")
    fh.seek(0)
    fh.write(desc[:116].ljust(116, b"\0"))
    fh.seek(0, 2)


def write_npz(system, path, parameters: dict | None = None) -> Path:
    """Write ``system`` to a NumPy .npz file (same keys as :func:`write_mat`).

    Strings are stored as unicode arrays (read without pickling). The members
    are written as :func:`numpy.savez_compressed` writes them; the implicit
    state matrix of a modal plant (:attr:`~beamavc.lti.statespace.StateSpace.modal_form`)
    row block by row block, so a plant of 10^4 modes never holds its dense A.
    """
    import zipfile

    from .files import atomic_path

    data = {k: (np.array(v, dtype=str) if isinstance(v, np.ndarray) and v.dtype == object
                else v) for k, v in _arrays(system, parameters, implicit=True).items()}
    with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh, \
            zipfile.ZipFile(fh, mode="w", compression=zipfile.ZIP_DEFLATED,
                            allowZip64=True) as zf:
        for key, val in data.items():
            with zf.open(key + ".npy", "w", force_zip64=True) as member:
                if isinstance(val, _ModalA):
                    _run_length_deflate(member)
                    val.write_npy(member)
                else:
                    np.lib.format.write_array(member, np.asanyarray(val), allow_pickle=False)
    return Path(path)
