"""Plants in and out: MATLAB .mat (v5/v7), NumPy .npz, MatrixMarket .mtx.

Reading (:func:`read_plant`) accepts two kinds of file, told apart by their
keys (names are case-sensitive):

**First order** ``x' = A x + B u, y = C x + D u``
    ``A`` (n x n, may be sparse), ``B`` (n x m), ``C`` (p x n), optional
    ``D`` (p x m, default 0) and ``Ts`` (sampling period [s]; 0 or absent:
    continuous, MATLAB's convention).

**Second order** ``M y'' + C_d y' + K y = B u, z = s^k C_y y``
    ``M``, ``K`` (n x n, may be sparse), input matrix ``B`` (alias ``Bu``),
    output matrix ``Cy`` (alias ``C``); damping either as a matrix ``Cd``
    (aliases ``damping`` and MATLAB's ``D`` of ``M, D, K``), or Rayleigh
    coefficients ``alpha`` [1/s] and ``beta`` [s], or modal damping ratios
    ``zeta`` (one, or one per mode); none of these: undamped. The output
    quantity (k = 0, 1, 2) is the string ``quantity`` in the file or the
    ``quantity`` argument ('displacement' by default). The model is a
    :class:`beamavc.MatrixModel` (node i = degree of freedom i, so
    ``plant(imported.model, q, r)`` works for unit-vector transducers); the
    plant is its exact first-order form (eq. 25, states ``[y, y']``) with B
    and C_y as given.

Optional in both: ``InputName``, ``OutputName``, ``StateName``, ``InputUnit``,
``OutputUnit`` (cell arrays of strings in MATLAB, string arrays in .npz),
as :meth:`StateSpace.to_mat` writes them.

A folder of MatrixMarket files ``A.mtx, B.mtx, ...`` (one matrix per file,
named by key), or a mapping ``{key: file or array}``, is read the same way.

Writing (:func:`write_mat`, :func:`write_npz`, ``StateSpace.to_mat/to_npz``)
stores ``A, B, C, D, Ts`` with the signal names and units, ``quantity``,
``input_nodes``/``output_nodes``, a sentence ``state_ordering``, the modal
data of a modal plant (``omega_rad_s``, ``damping_ratios``, ``mode_shapes``)
and the model's parameters as a JSON string ``parameters`` (MATLAB:
``jsondecode(parameters)``). In MATLAB::

    S = load('plant.mat'); sys = ss(S.A, S.B, S.C, S.D, ...
        'InputName', S.InputName, 'OutputName', S.OutputName, ...
        'StateName', S.StateName, 'InputUnit', S.InputUnit, 'OutputUnit', S.OutputUnit);
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._arrays import as_dense, is_sparse
from .plant_export import FORMAT, NAME_KEYS, plant_dict, write_mat, write_npz

__all__ = ["FORMAT", "ImportedPlant", "plant_dict", "read_plant", "write_mat", "write_npz"]

FIRST_ORDER = ("A", "B", "C")
SECOND_ORDER = ("M", "K")
_FIELDS = {"InputName": "input_names", "OutputName": "output_names",
           "StateName": "state_names", "InputUnit": "input_units", "OutputUnit": "output_units"}


@dataclass(frozen=True, eq=False)
class ImportedPlant:
    """A plant read from a file.

    Attributes
    ----------
    system : StateSpace
        The first-order plant (for a second-order file its exact form of
        eq. 25, states ``[y, y']``).
    source : str
        The file (or folder) it came from.
    kind : {'first-order', 'second-order'}
    model : MatrixModel or None
        The structural model of a second-order file (None for first order).
    mass, stiffness, damping_matrix : matrix or None
        M [kg], K [N/m], C_d [N s/m] of a second-order file.
    damping : object or None
        What the file gave for the damping: a matrix, ``RayleighDamping`` or
        ``ModalDamping`` (None when undamped).
    input_matrix, output_matrix : ndarray or None
        B and C_y of a second-order file.
    quantity : str
    parameters : dict or None
        The ``parameters`` stored by :meth:`StateSpace.to_mat` (if any).
    """

    system: object
    source: str
    kind: str
    model: object = None
    mass: object = None
    stiffness: object = None
    damping_matrix: object = None
    damping: object = None
    input_matrix: np.ndarray | None = None
    output_matrix: np.ndarray | None = None
    quantity: str = ""
    parameters: dict | None = None


# ------------------------------------------------------------------ reading
#: every key :func:`read_plant` uses; other members of a file are never read
PLANT_KEYS = frozenset({"A", "B", "C", "D", "Ts", "M", "K", "Bu", "Cy", "Cd", "damping",
                        "alpha", "beta", "zeta", "quantity", "input_nodes", "output_nodes",
                        "parameters", "omega_rad_s", "damping_ratios", "mode_shapes",
                        "mode_shape_dofs",
                        *NAME_KEYS})


class _Raw(dict):
    """Key -> value of the plant keys of a file; ``names``: every key the file holds."""

    names: tuple = ()


def _load(source) -> dict:
    """Raw key -> value from a .mat, .npz, folder of .mtx, or a mapping.

    Only the keys of :data:`PLANT_KEYS` are read, each after its declared size
    was checked against the memory limit (a member of a few kB that inflates
    to gigabytes is refused, an unused one never decompressed); a FIFO, a
    device or a socket is refused without reading from it.
    """
    from .files import printable

    if isinstance(source, dict):
        out = _Raw()
        for k, v in source.items():
            out[str(k)] = _read_mtx(v) if isinstance(v, (str, os.PathLike)) else v
        out.names = tuple(out)
        return out
    path = Path(source)
    shown = printable(path)
    if not path.exists() and not path.is_symlink():
        raise ValueError(f"{shown}: no such file or folder")
    if path.is_dir():
        files = sorted(path.glob("*.mtx"))
        if not files:
            raise ValueError(f"{shown}: folder has no MatrixMarket (.mtx) files")
        out = _Raw()
        out.names = tuple(f.stem for f in files)
        for f in files:
            if f.stem in PLANT_KEYS:
                out[f.stem] = _read_mtx(f)
        return out
    suffix = path.suffix.lower()
    if suffix == ".mat":
        return _load_mat(path, shown)
    if suffix == ".npz":
        return _load_npz(path, shown)
    if suffix == ".mtx":
        raise ValueError(f"{shown}: a single MatrixMarket file holds one matrix; give the "
                         "folder with A.mtx, B.mtx, C.mtx (or M.mtx, K.mtx, B.mtx, Cy.mtx)")
    raise ValueError(f"{shown}: unknown plant file type {printable(suffix)!r}; expected "
                     ".mat, .npz or a folder of .mtx files")


def _check_size(shown: str, key: str, shape, itemsize: int) -> None:
    """Refuse a member whose declared size exceeds the memory limit (before reading it)."""
    from .._memory import check_memory

    n = 1.0
    for d in shape:
        n *= float(d)
    check_memory(f"{shown}: {key} ({' x '.join(str(int(d)) for d in shape) or 'scalar'})",
                 n * itemsize, "the file is too large for this machine")


def _load_mat(path: Path, shown: str) -> dict:
    """The plant variables of a .mat file; the others are never decompressed.

    A v5 file is scanned element by element (:func:`_mat_elements`): each
    variable's name, class and dimensions come from the first bytes of its
    (compressed) element, its declared size is checked against the memory
    limit, and only the plant's elements are handed to ``scipy.io.loadmat``.
    """
    import io

    import scipy.io

    from .files import open_regular

    with open_regular(path, "plant file") as fh:
        data = fh.read()
    try:
        elements = _mat_elements(data)
    except NotImplementedError:
        raise ValueError(f"{shown}: MATLAB v7.3 (HDF5) files are not supported; save "
                         "with save(..., '-v7') in MATLAB") from None
    except _NotV5:   # a v4 file: no compression there, scipy reads it as it is
        return _load_mat_v4(data, shown)
    except ValueError as exc:
        raise ValueError(f"{shown}: not a readable .mat file ({_reason(exc)})") from None
    out = _Raw()
    out.names = tuple(name for name, *_ in elements)
    wanted = [(name, cls, shape, nz, start, end) for name, cls, shape, nz, start, end
              in elements if name in PLANT_KEYS]
    if not wanted:
        return out
    for name, cls, shape, nz, _s, _e in wanted:
        if cls == _MX_SPARSE:
            _check_size(shown, name, (max(nz, 1), 3), 16)
        else:
            _check_size(shown, name, shape, 4 if cls == _MX_CHAR else 16)
    subset = data[:128] + b"".join(data[start:end] for *_, start, end in wanted)
    try:
        raw = scipy.io.loadmat(io.BytesIO(subset), squeeze_me=False, chars_as_strings=True)
    except MemoryError:
        raise
    except Exception as exc:
        raise ValueError(f"{shown}: not a readable .mat file ({_reason(exc)})") from None
    out.update({k: v for k, v in raw.items() if not k.startswith("__")})
    return out


def _load_mat_v4(data: bytes, shown: str) -> dict:
    import io

    import scipy.io

    out = _Raw()
    try:
        listed = scipy.io.whosmat(io.BytesIO(data))
        for name, shape, cls in listed:
            if name in PLANT_KEYS:
                _check_size(shown, name, shape, 16 if cls != "char" else 4)
        raw = scipy.io.loadmat(io.BytesIO(data), squeeze_me=False, chars_as_strings=True,
                               variable_names=[n for n, _, _ in listed if n in PLANT_KEYS])
    except MemoryError:
        raise
    except Exception as exc:
        from .._memory import ResourceError

        if isinstance(exc, ResourceError):
            raise
        raise ValueError(f"{shown}: not a readable .mat file ({_reason(exc)})") from None
    out.names = tuple(n for n, _, _ in listed)
    out.update({k: v for k, v in raw.items() if not k.startswith("__")})
    return out


class _NotV5(ValueError):
    """No MATLAB v5 header (a v4 file, or not a .mat file at all)."""


_MI_INT32, _MI_UINT32, _MI_MATRIX, _MI_COMPRESSED = 5, 6, 14, 15
_MX_CHAR, _MX_SPARSE = 4, 5


def _mat_elements(data: bytes) -> list[tuple]:
    """(name, class, dims, nzmax, start, end) of each top-level element of a v5 .mat file.

    Reads at most a few hundred decompressed bytes per element (its header):
    linear in the file size, whatever the elements would inflate to.
    NotImplementedError for a v7.3 (HDF5) file; ValueError for anything else
    that is not a v5 file.
    """
    import struct
    import zlib

    if len(data) < 128:
        raise _NotV5("shorter than the 128-byte MAT header")
    version = int.from_bytes(data[124:126], "little")
    if data[126:128] == b"IM":
        order = "<"
    elif data[126:128] == b"MI":
        order = ">"
        version = int.from_bytes(data[124:126], "big")
    else:
        raise _NotV5("no MAT-file endian indicator (not a MATLAB v5 file)")
    if version == 0x0200:
        raise NotImplementedError("v7.3")
    out, pos = [], 128
    while pos + 8 <= len(data):
        mdtype, nbytes = struct.unpack_from(order + "II", data, pos)
        start, body = pos, pos + 8
        end = body + nbytes
        if end > len(data):
            raise ValueError(f"element at byte {pos} declares {nbytes} bytes, the file ends "
                             f"{len(data) - body} bytes later (truncated?)")
        if mdtype == _MI_COMPRESSED:
            head = zlib.decompressobj().decompress(data[body:end], 512)
        elif mdtype == _MI_MATRIX:
            head = data[start:min(end, start + 512)]
        else:
            raise ValueError(f"element at byte {pos} is of type {mdtype}, expected a matrix")
        out.append((*_matrix_header(head, order), start, end))
        pos = end + (-(end - 128) % 8 if mdtype == _MI_MATRIX else 0)
    return out


def _matrix_header(head: bytes, order: str) -> tuple:
    """(name, class, dims, nzmax) from the first bytes of a miMATRIX element."""
    import struct

    try:
        mdtype, _size = struct.unpack_from(order + "II", head, 0)
        if mdtype != _MI_MATRIX:
            raise ValueError(f"a variable of type {mdtype}, expected a matrix (14)")
        ftype, fbytes = struct.unpack_from(order + "II", head, 8)
        flags, nzmax = struct.unpack_from(order + "II", head, 16)
        if ftype != _MI_UINT32 or fbytes != 8:
            raise ValueError("malformed array flags")
        dtype_, dbytes = struct.unpack_from(order + "II", head, 24)
        if dtype_ != _MI_INT32 or dbytes % 4 or dbytes > 4 * 32:
            raise ValueError("malformed dimensions")
        dims = struct.unpack_from(order + f"{dbytes // 4}i", head, 32)
        at = 32 + dbytes + (-dbytes % 8)
        first, = struct.unpack_from(order + "I", head, at)
        if first >> 16:                      # small data element: 2 + 2 + 4 bytes
            n = first >> 16
            name = head[at + 4:at + 4 + n]
        else:
            _ntype, n = struct.unpack_from(order + "II", head, at)
            name = head[at + 8:at + 8 + n]
        if len(name) != n or any(d < 0 for d in dims):
            raise ValueError("malformed variable name or dimensions")
    except struct.error:
        raise ValueError("a variable header is truncated") from None
    return name.decode("latin1"), flags & 0xFF, tuple(int(d) for d in dims), int(nzmax)


def _load_npz(path: Path, shown: str) -> dict:
    import zipfile

    from .files import open_regular

    out = _Raw()
    with open_regular(path, "plant file") as fh:
        try:
            zf = zipfile.ZipFile(fh)
        except (zipfile.BadZipFile, OSError, ValueError, EOFError, NotImplementedError) as exc:
            raise ValueError(f"{shown}: not a readable .npz file ({_reason(exc)})") from None
        with zf:
            members = {info.filename[:-4] if info.filename.endswith(".npy") else
                       info.filename: info for info in zf.infolist()}
            out.names = tuple(members)
            for key, info in members.items():
                if key not in PLANT_KEYS:
                    continue          # never decompressed
                out[key] = _npz_member(zf, info, shown, key)
    return out


def _npz_member(zf, info, shown: str, key: str):
    """One ``.npy`` member: header read, declared sizes checked, then the data."""
    import zipfile

    from .._memory import check_memory

    fmt = np.lib.format
    check_memory(f"{shown}: {key} ({info.file_size} bytes uncompressed)",
                 float(info.file_size), "the file is too large for this machine")
    try:
        with zf.open(info) as member:
            version = fmt.read_magic(member)
            if version == (1, 0):
                shape, fortran, dtype = fmt.read_array_header_1_0(member,
                                                                  max_header_size=10000)
            else:
                shape, fortran, dtype = fmt.read_array_header_2_0(member,
                                                                  max_header_size=10000)
            if dtype.hasobject:
                raise ValueError("object arrays are not read (no pickles)")
            count = 1
            for d in shape:
                count *= int(d)
            nbytes = count * dtype.itemsize
            if nbytes > info.file_size:
                raise ValueError(f"declares {nbytes} bytes of data in a member of "
                                 f"{info.file_size} bytes")
            _check_size(shown, key, shape, dtype.itemsize)
            data = member.read(nbytes)
            if len(data) != nbytes:
                raise ValueError(f"truncated: {len(data)} of {nbytes} bytes")
    except (ValueError, zipfile.BadZipFile, OSError, EOFError, TypeError, KeyError,
            SyntaxError, NotImplementedError) as exc:
        from .._memory import ResourceError

        if isinstance(exc, ResourceError):
            raise
        raise ValueError(f"{shown}: not a readable .npz file (member {key!r}: "
                         f"{_reason(exc)})") from None
    a = np.frombuffer(data, dtype=dtype, count=count)
    return (a.reshape(shape[::-1]).T if fortran else a.reshape(shape)).copy()


def _reason(exc: BaseException) -> str:
    from .files import printable

    text = " ".join(str(exc).split()) or type(exc).__name__
    return printable(text if len(text) <= 200 else text[:197] + "...")


def _read_mtx(path):
    from .files import printable
    from .matrix_market import read_mtx

    shown, stem = printable(path), printable(Path(path).stem)
    return read_mtx(path, check_size=lambda shape: _check_size(shown, stem, shape, 8))


def _real(src: str, key: str, a):
    """``a`` itself if real; its real part if complex with zero imaginary part; else refused."""
    if not np.iscomplexobj(a):
        return a
    imag = a.imag if not is_sparse(a) else a.tocsr().imag
    big = abs(imag).max() if is_sparse(imag) else (np.max(np.abs(imag)) if imag.size else 0)
    if big != 0:
        raise ValueError(f"{src}: {key} is complex (largest |imaginary part| "
                         f"{float(big):.3g}); a plant file holds real matrices")
    return a.real


def _matrix(src: str, key: str, value, dense: bool = True):
    """A 2-D float matrix (dense, or CSR when ``dense`` is false and it is sparse)."""
    if not is_sparse(value):
        try:
            value = np.asarray(value)
        except (TypeError, ValueError):
            raise ValueError(f"{src}: {key} must be a numeric matrix") from None
    value = _real(src, key, value)
    if is_sparse(value):
        a = value.tocsr().astype(float)
        if not np.all(np.isfinite(a.data)):
            raise ValueError(f"{src}: {key} has non-finite entries")
        return a.toarray() if dense else a
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{src}: {key} must be a numeric matrix, got "
                         f"{np.asarray(value).dtype}") from None
    if a.ndim == 0:
        a = a.reshape(1, 1)
    elif a.ndim == 1:
        a = a.reshape(-1, 1)
    elif a.ndim > 2:
        raise ValueError(f"{src}: {key} must be a 2-D matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{src}: {key} has non-finite entries")
    return a


def _scalar(src: str, key: str, value) -> float:
    try:
        a = np.asarray(_real(src, key, np.asarray(value)), dtype=float).ravel()
    except (TypeError, ValueError) as exc:
        if "complex" in str(exc):
            raise
        raise ValueError(f"{src}: {key} must be one finite number") from None
    if a.size != 1 or not np.isfinite(a[0]):
        raise ValueError(f"{src}: {key} must be one finite number, got {a.size} values")
    return float(a[0])


def _strings(value) -> tuple[str, ...]:
    """Strings from a MATLAB cell array / char matrix or a numpy string array."""
    a = np.asarray(value, dtype=object) if not isinstance(value, str) else np.array([value],
                                                                                    object)
    out = []
    for item in a.ravel():
        if isinstance(item, np.ndarray):
            item = "".join(str(x) for x in item.ravel()) if item.dtype.kind == "U" \
                and item.size > 1 and all(len(str(x)) <= 1 for x in item.ravel()) else \
                (str(item.ravel()[0]) if item.size else "")
        out.append(str(item).strip())
    return tuple(out)


def _string(value) -> str:
    s = _strings(value)
    return s[0] if s else ""


def _shape_error(src: str, key: str, a, expected: str, why: str) -> ValueError:
    return ValueError(f"{src}: {key} is {a.shape[0]} x {a.shape[1]}, expected {expected} "
                      f"({why})")


def _pick(raw: dict, *names):
    for n in names:
        if n in raw:
            return n, raw[n]
    return None, None


def read_plant(source, quantity: str | None = None) -> ImportedPlant:
    """Read a plant from a .mat/.npz file, a folder of .mtx files or a mapping.

    Parameters
    ----------
    source : path or dict
        See the module docstring for the keys.
    quantity : {'displacement', 'velocity', 'acceleration'}, optional
        Output quantity of a second-order file (overrides the file's
        ``quantity``; default the file's, else 'displacement').

    Returns
    -------
    ImportedPlant

    Raises
    ------
    ValueError
        One line naming the file and the problem: no plant matrices,
        mismatched shapes, non-finite or complex entries, ``input_nodes`` /
        ``output_nodes`` that do not match B and C, an unreadable file, a
        FIFO or device instead of a file (refused without reading from it).
    beamavc._memory.ResourceError
        (a ValueError) A member whose declared size, or a plant whose dense
        analysis, exceeds the memory limit (``BEAMAVC_MEMORY_LIMIT``,
        ``ulimit -v``, ...): refused before it is read. Members the plant
        does not use are never decompressed.
    """
    from .files import printable

    src = "<mapping>" if isinstance(source, dict) else printable(str(source))
    raw = _load(source)
    if all(k in raw for k in SECOND_ORDER):
        return _second_order(src, raw, quantity)
    if all(k in raw for k in FIRST_ORDER):
        return _first_order(src, raw)
    have = ", ".join(printable(k) for k in sorted(getattr(raw, "names", ()) or raw)) or "none"
    if len(have) > 300:
        have = have[:297] + "..."
    raise ValueError(f"{src}: no plant found: expected A, B, C [, D] (first order) or "
                     f"M, K, B, Cy (second order); keys in the file: {have}")


def _names(src: str, raw: dict) -> dict:
    out = {}
    for key in NAME_KEYS:
        if key in raw:
            out[_FIELDS[key]] = _strings(raw[key])
    return out


def _meta(raw: dict, src: str = "<mapping>", m: int | None = None,
          p: int | None = None) -> dict:
    """quantity, input/output nodes and parameters of a file, checked against the matrices.

    ``input_nodes`` must hold ``m`` (the inputs of B) and ``output_nodes`` ``p``
    (the outputs of C) node numbers >= 1, or none.
    """
    out = {}
    if "quantity" in raw:
        out["quantity"] = _string(raw["quantity"])
    for key, want, of in (("input_nodes", m, "inputs (columns of B)"),
                          ("output_nodes", p, "outputs (rows of C)")):
        if key in raw:
            a = np.asarray(raw[key]).ravel()
            try:
                f = np.asarray(a, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{src}: {key} must be node numbers (integers >= 1, "
                                 f"0 for a channel at no node), got {a.dtype}") from None
            if f.size and not (np.all(np.isfinite(f)) and np.all(f == np.round(f))
                               and np.all(f >= 0) and np.all(f < 2 ** 31)):
                # 0: a channel at no node (a patch, a strut's elongation), as written
                raise ValueError(f"{src}: {key} must be node numbers (integers >= 1, 0 for "
                                 f"a channel at no node), got "
                                 f"{printable_list(f)}")
            if want is not None and f.size not in (0, want):
                raise ValueError(f"{src}: {key} has {f.size} entries, expected {want} "
                                 f"(one per {of.split(' (')[0][:-1]}: the plant has {want} "
                                 f"{of})")
            out[key] = tuple(int(x) for x in f)
    if "parameters" in raw:
        try:
            out["parameters"] = json.loads(_string(raw["parameters"]))
        except ValueError:
            out["parameters"] = None
    return out


def printable_list(a, limit: int = 6) -> str:
    """``[1, 2, 3, ...]`` of the first ``limit`` values."""
    vals = [f"{x:g}" for x in np.asarray(a, dtype=float).ravel()[:limit]]
    return "[" + ", ".join(vals) + (", ...]" if np.size(a) > limit else "]")


def _rows(value) -> int:
    shape = getattr(value, "shape", None)
    if shape is None:
        shape = np.shape(value)
    return int(shape[0]) if len(shape) else 1


def _check_plant_memory(src: str, n_states: int) -> None:
    """An imported plant of ``n_states`` is analysed densely: refused beyond the limit."""
    from .._memory import check_memory, estimate_dense_eigen

    check_memory(f"{src}: dense analysis of an imported plant of {n_states} states",
                 estimate_dense_eigen(n_states),
                 "reduce the plant first (beamavc reduce) or raise BEAMAVC_MEMORY_LIMIT")


def _first_order(src: str, raw: dict) -> ImportedPlant:
    from ..lti.statespace import StateSpace

    _check_plant_memory(src, _rows(raw["A"]))
    A = _matrix(src, "A", raw["A"])
    B = _matrix(src, "B", raw["B"])
    C = _matrix(src, "C", raw["C"])
    n = A.shape[0]
    if A.shape != (n, n):
        raise _shape_error(src, "A", A, "a square matrix", "n x n")
    if B.shape[0] != n:
        raise _shape_error(src, "B", B, f"{n} x m", f"A is {n} x {n}")
    if C.shape[1] != n:
        raise _shape_error(src, "C", C, f"p x {n}", f"A is {n} x {n}")
    D = _matrix(src, "D", raw["D"]) if "D" in raw else np.zeros((C.shape[0], B.shape[1]))
    if D.shape != (C.shape[0], B.shape[1]):
        raise _shape_error(src, "D", D, f"{C.shape[0]} x {B.shape[1]}",
                           "outputs of C x inputs of B")
    Ts = _scalar(src, "Ts", raw["Ts"]) if "Ts" in raw else 0.0
    if Ts < 0:
        raise ValueError(f"{src}: Ts must be >= 0 [s] (0 = continuous), got {Ts}")
    meta = _meta(raw, src, B.shape[1], C.shape[0])
    names = _names(src, raw)
    _check_name_lengths(src, names, n, B.shape[1], C.shape[0])
    modes, zeta = _modal_structure(raw, A) if not Ts else (None, None)
    system = StateSpace(A, B, C, D, dt=Ts or None, input_nodes=meta.get("input_nodes", ()),
                        output_nodes=meta.get("output_nodes", ()),
                        quantity=meta.get("quantity", ""), parameters=meta.get("parameters"),
                        modes=modes, damping_ratios=zeta, **names)
    return ImportedPlant(system, src, "first-order", None, quantity=system.quantity,
                         parameters=meta.get("parameters"))


def _modal_structure(raw: dict, A: np.ndarray):
    """(Modes, damping ratios) of a modal plant file, or (None, None).

    A file of ``plant(..., form='modal')`` holds ``omega_rad_s``,
    ``damping_ratios`` and ``mode_shapes`` beside ``A = [[0, I], [-Omega^2,
    -2 Z Omega]]`` (states ``[q, q']``). When ``A`` has exactly that structure
    (to rounding) the modes are kept, so that the block-diagonal modal methods
    (gramians block by block, :mod:`beamavc.lti.reduction`) apply to the plant read
    back; anything else (an edited A, missing or inconsistent keys) is read as a
    plain first-order plant.
    """
    try:
        w = np.asarray(raw["omega_rad_s"], dtype=float).ravel()
        z = np.asarray(raw["damping_ratios"], dtype=float).ravel()
        shapes = np.asarray(raw.get("mode_shapes", np.zeros((0, w.size))), dtype=float)
    except (KeyError, TypeError, ValueError):
        return None, None
    m = w.size
    if shapes.ndim != 2 or shapes.shape[1] != m or z.size != m or A.shape != (2 * m, 2 * m) \
            or m == 0 or not (np.all(np.isfinite(w)) and np.all(np.isfinite(z))):
        return None, None
    model_a = np.zeros_like(A)
    model_a[:m, m:] = np.eye(m)
    model_a[m:, :m] = np.diag(-w * w)
    model_a[m:, m:] = np.diag(-2.0 * z * w)
    scale = max(float(np.max(np.abs(model_a))), 1.0)
    if not np.allclose(A, model_a, rtol=0.0, atol=1e-12 * scale):
        return None, None
    from .._arrays import readonly
    from ..models.modal import Modes

    tip = shapes.shape[0] - 1 if shapes.shape[0] else 0
    dofs = raw.get("mode_shape_dofs")           # held rows only (a large model's plant)
    if dofs is not None:
        dofs = np.asarray(dofs, dtype=float).ravel()
        if dofs.size != shapes.shape[0] or not np.all(np.isfinite(dofs)) \
                or np.any(dofs != np.round(dofs)) or np.any(dofs < 0) \
                or np.any(np.diff(dofs) <= 0):
            return None, None
        dofs = dofs.astype(np.intp)
        tip = int(dofs[-1]) if dofs.size else 0
    return Modes(readonly(w), readonly(shapes), tip, dofs), readonly(z)


def _check_name_lengths(src, names, n, m, p) -> None:
    want = {"input_names": m, "input_units": m, "output_names": p, "output_units": p,
            "state_names": n}
    for key, value in names.items():
        if len(value) != want[key]:
            label = {v: k for k, v in _FIELDS.items()}[key]
            raise ValueError(f"{src}: {label} has {len(value)} entries, expected {want[key]}")


def _second_order(src: str, raw: dict, quantity: str | None) -> ImportedPlant:
    from ..lti.second_order import SecondOrderSystem
    from ..lti.statespace import QUANTITIES, quantity_order
    from ..models.damping import ModalDamping, RayleighDamping

    _check_plant_memory(src, 2 * _rows(raw["M"]))
    M = _matrix(src, "M", raw["M"], dense=False)
    K = _matrix(src, "K", raw["K"], dense=False)
    n = M.shape[0]
    for key, a in (("M", M), ("K", K)):
        if a.shape != (n, n):
            raise _shape_error(src, key, a, f"{n} x {n}", "M and K square, same size")
    bkey, Braw = _pick(raw, "B", "Bu")
    ckey, Craw = _pick(raw, "Cy", "C")
    if bkey is None or ckey is None:
        missing = " and ".join(x for x, k in (("B (or Bu)", bkey), ("Cy (or C)", ckey))
                               if k is None)
        raise ValueError(f"{src}: second-order plant (M, K) without {missing}: give the "
                         "input matrix B (n x m) and the output matrix Cy (p x n)")
    B = _matrix(src, bkey, Braw)
    Cy = _matrix(src, ckey, Craw)
    if B.shape[0] != n:
        raise _shape_error(src, bkey, B, f"{n} x m", f"M is {n} x {n}")
    if Cy.shape[1] != n:
        raise _shape_error(src, ckey, Cy, f"p x {n}", f"M is {n} x {n}")
    _symmetric(src, "M", M)
    _symmetric(src, "K", K)
    dkey, Draw = _pick(raw, "Cd", "damping", "D")
    if dkey is not None:
        Cd = _matrix(src, dkey, Draw, dense=False)
        if Cd.shape != (n, n):
            raise _shape_error(src, dkey, Cd, f"{n} x {n}", "damping matrix, size of M")
        damping = Cd
    elif "alpha" in raw or "beta" in raw:
        alpha = _scalar(src, "alpha", raw["alpha"]) if "alpha" in raw else 0.0
        beta = _scalar(src, "beta", raw["beta"]) if "beta" in raw else 0.0
        damping = RayleighDamping(alpha, beta)
        Cd = alpha * M + beta * K
    elif "zeta" in raw:
        z = np.asarray(raw["zeta"], dtype=float).ravel()
        damping = ModalDamping(tuple(float(x) for x in z))
        Cd = _modal_damping_matrix(M, K, damping)
    else:
        damping, Cd = None, 0.0 * M
    meta = _meta(raw, src, B.shape[1], Cy.shape[0])
    q = quantity if quantity is not None else meta.get("quantity") or "displacement"
    try:
        q = QUANTITIES[quantity_order(q)]
    except ValueError as exc:
        raise ValueError(f"{src}: {exc}") from None
    so = SecondOrderSystem(M, Cd, K, B, Cy, q)
    try:
        system = so.to_state_space()
    except np.linalg.LinAlgError:
        raise ValueError(f"{src}: M is not positive definite (no inverse): a "
                         "second-order plant needs a positive definite mass matrix") from None
    model = _matrix_model(src, M, K, damping, Path(src).stem or "matrix")
    names = _names(src, raw)
    names.pop("state_names", None)     # the file's names are for its own realisation
    _check_name_lengths(src, names, system.n_states, B.shape[1], Cy.shape[0])
    from dataclasses import replace

    system = replace(system, parameters=meta.get("parameters"), **names)
    return ImportedPlant(system, src, "second-order", model, M, K, Cd, damping, B, Cy, q,
                         meta.get("parameters"))


def _matrix_model(src: str, M, K, damping, name: str):
    """The :class:`beamavc.MatrixModel` of a second-order file (its checks, with the file)."""
    from ..models.matrix import MatrixModel

    try:
        return MatrixModel(M, K, damping, name=name)
    except ValueError as exc:
        raise ValueError(f"{src}: {exc}") from None


def _symmetric(src: str, key: str, a) -> None:
    d = a - a.T
    big = abs(a).max() if is_sparse(a) else np.max(np.abs(a))
    asym = abs(d).max() if is_sparse(d) else np.max(np.abs(d))
    if asym > 1e-10 * max(float(big), 1e-300):
        raise ValueError(f"{src}: {key} must be symmetric (largest |{key} - {key}^T| = "
                         f"{float(asym):.3g})")


def _modal_damping_matrix(M, K, damping):
    """C = M V diag(2 zeta w) V^T M (mass-normalised V): exact modal damping."""
    import scipy.linalg as sla

    Md, Kd = as_dense(M), as_dense(K)
    lam, V = sla.eigh(Kd, Md)
    w = np.sqrt(np.clip(lam, 0.0, None))
    z = damping.ratios(w)
    MV = Md @ V
    return (MV * (2 * z * w)) @ MV.T
