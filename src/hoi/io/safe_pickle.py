"""A restricted unpickler for third-party pickles (SMPL model files, the WildHOI release).

Only numpy arrays/dtypes/scalars, scipy sparse matrices, plain builtins and chumpy ``Ch`` arrays (read as numpy)
may be reconstructed; any other global in the stream raises :class:`UnsafePickleError` before it is imported,
so a hostile file cannot run code.
"""

from __future__ import annotations

import codecs
import io
import os
import pickle
from typing import Any

import numpy as np


class UnsafePickleError(pickle.UnpicklingError):
    """The pickle references a global outside the allow-list."""


class _ChumpyArray:
    """Stand-in for ``chumpy.ch.Ch``: keeps the pickled state; :meth:`array` returns its value as numpy."""

    def __init__(self, *args, **kwargs):
        self.state: Any = None

    def __setstate__(self, state):
        self.state = state

    def array(self) -> np.ndarray:
        st = self.state
        if isinstance(st, dict) and "x" in st:
            return np.asarray(st["x"])
        raise UnsafePickleError(
            "a chumpy object without a stored value 'x' (derived chumpy expressions are not supported)"
        )


def _allowed() -> dict[tuple[str, str], Any]:
    import builtins
    import collections
    import copyreg

    import scipy.sparse as sp
    from numpy._core import multiarray as _ma  # numpy >= 2; old pickles name numpy.core

    allowed: dict[tuple[str, str], Any] = {}
    for mod in ("numpy.core.multiarray", "numpy._core.multiarray"):
        allowed[(mod, "_reconstruct")] = _ma._reconstruct
        allowed[(mod, "scalar")] = _ma.scalar
    from numpy._core import numeric as _num

    for mod in ("numpy.core.numeric", "numpy._core.numeric"):
        allowed[(mod, "_frombuffer")] = _num._frombuffer  # protocol-5 numpy arrays
    allowed[("_codecs", "encode")] = codecs.encode  # bytes in protocol-2 pickles written by Python 3
    allowed[("numpy", "ndarray")] = np.ndarray
    allowed[("numpy", "dtype")] = np.dtype
    for name in ("float64", "float32", "float16", "int64", "int32", "int16", "uint8", "uint32", "bool_"):
        allowed[("numpy", name)] = getattr(np, name)
    for mod in ("builtins", "__builtin__"):
        for name in (
            "dict",
            "list",
            "tuple",
            "set",
            "frozenset",
            "complex",
            "slice",
            "bytearray",
            "int",
            "float",
            "str",
            "bool",
            "object",
        ):
            allowed[(mod, name)] = getattr(builtins, name)
    allowed[("collections", "OrderedDict")] = collections.OrderedDict
    for mod in ("copy_reg", "copyreg"):
        allowed[(mod, "_reconstructor")] = copyreg._reconstructor
    for cls in ("csc_matrix", "csr_matrix", "coo_matrix"):
        for mod in ("scipy.sparse", f"scipy.sparse.{cls[:3]}", f"scipy.sparse._{cls[:3]}"):
            allowed[(mod, cls)] = getattr(sp, cls)
    for mod in ("chumpy.ch", "chumpy"):
        allowed[(mod, "Ch")] = _ChumpyArray
    return allowed


_ALLOWED = None


class _RestrictedUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        global _ALLOWED
        if _ALLOWED is None:
            _ALLOWED = _allowed()
        try:
            return _ALLOWED[(module, name)]
        except KeyError:
            raise UnsafePickleError(
                f"refusing to load global {module}.{name}: only numpy arrays, scipy sparse "
                "matrices, chumpy arrays and builtins are allowed"
            ) from None


def _to_numpy(obj):
    if isinstance(obj, _ChumpyArray):
        return obj.array()
    if isinstance(obj, dict):
        return {k: _to_numpy(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_to_numpy(v) for v in obj]
    if isinstance(obj, tuple):
        return tuple(_to_numpy(v) for v in obj)
    return obj


def safe_load_pickle(path_or_bytes: str | os.PathLike | bytes, encoding: str = "latin1") -> Any:
    """Load a pickle with the allow-list above; chumpy arrays come back as numpy arrays.

    Args:
        path_or_bytes: a file path or the pickle bytes.
        encoding: for Python 2 pickles (SMPL files are ``latin1``).
    Raises:
        UnsafePickleError: the stream references a disallowed global (the message names it and the file).
        FileNotFoundError: the path does not exist.
    """
    if isinstance(path_or_bytes, (bytes, bytearray)):
        data, where = bytes(path_or_bytes), "<bytes>"
    else:
        where = os.fspath(path_or_bytes)
        with open(where, "rb") as f:
            data = f.read()
    try:
        obj = _RestrictedUnpickler(io.BytesIO(data), encoding=encoding).load()
    except UnsafePickleError as e:
        raise UnsafePickleError(f"{where}: {e}") from None
    except Exception as e:  # truncated or corrupt stream
        raise pickle.UnpicklingError(f"{where}: not a readable pickle ({type(e).__name__}: {e})") from None
    return _to_numpy(obj)
