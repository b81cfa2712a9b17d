"""Parquet tables, one row per frame, with a schema name and version in the file metadata (docs/conventions.md).

Arrays go in fixed-size list columns: a ``(N, *shape)`` numpy array becomes a column of ``N`` flat fixed-size
lists, and its shape is recorded in the metadata so :func:`read_table` can hand back ``(N, *shape)`` arrays.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from hoi.io.atomic import atomic_path

META_KEY = b"hoi"


class SchemaError(ValueError):
    """A table is not what the reader expects (wrong schema, version, or a missing column)."""


def fixed_list_array(values: np.ndarray) -> pa.Array:
    """``(N, *shape)`` numeric array -> pyarrow FixedSizeListArray of length ``N`` with ``prod(shape)`` items."""
    values = np.ascontiguousarray(values)
    n = values.shape[0]
    width = int(np.prod(values.shape[1:])) if values.ndim > 1 else 1
    flat = pa.array(values.reshape(n * width))
    return pa.FixedSizeListArray.from_arrays(flat, width)


def write_table(
    path: str | os.PathLike,
    columns: Mapping[str, Any],
    schema: str,
    version: int,
    metadata: Mapping[str, Any] | None = None,
) -> None:
    """Write a table atomically.

    Args:
        columns: name -> 1-D sequence (scalars, strings, bytes) or ``(N, *shape)`` numpy array (array column).
        schema: the table kind (e.g. ``"frames"``); version: its integer version.
        metadata: extra JSON-serialisable file-level metadata.
    """
    arrays, shapes = {}, {}
    n_rows = None
    for name, col in columns.items():
        if isinstance(col, np.ndarray) and col.ndim > 1:
            arrays[name] = fixed_list_array(col)
            shapes[name] = list(col.shape[1:])
            length = col.shape[0]
        else:
            arrays[name] = pa.array(col.tolist() if isinstance(col, np.ndarray) and col.dtype == object else col)
            length = len(arrays[name])
        if n_rows is None:
            n_rows = length
        elif length != n_rows:
            raise ValueError(f"column {name!r} has {length} rows, expected {n_rows}")
    table = pa.table(arrays)
    meta = {"schema": schema, "version": int(version), "shapes": shapes, **(dict(metadata) if metadata else {})}
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta, default=str).encode()})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def table_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """The ``hoi`` metadata dict of a table (schema, version, shapes, extras)."""
    try:
        md = pq.read_schema(path).metadata or {}
    except (OSError, pa.ArrowInvalid) as e:
        raise SchemaError(f"{path}: not a readable Parquet file ({e})") from None
    if META_KEY not in md:
        raise SchemaError(f"{path}: no hoi metadata (not written by hoi)")
    return json.loads(md[META_KEY])


def read_table(
    path: str | os.PathLike, schema: str, version: int | None = None, columns: list[str] | None = None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Read a table written by :func:`write_table`.

    Returns:
        ``(columns, metadata)``: array columns as ``(N, *shape)`` numpy arrays, others as numpy arrays or lists
        (bytes/strings).
    Raises:
        SchemaError: missing file, wrong schema name or version, missing requested column (the message names them).
    """
    path = Path(path)
    if not path.exists():
        raise SchemaError(f"{path}: no such table")
    meta = table_metadata(path)
    if meta.get("schema") != schema:
        raise SchemaError(f"{path}: is a {meta.get('schema')!r} table, expected {schema!r}")
    if version is not None and meta.get("version") != version:
        raise SchemaError(f"{path}: {schema} schema version {meta.get('version')}, this code reads version {version}")
    table = pq.read_table(path)
    names = columns if columns is not None else table.column_names
    missing = [c for c in names if c not in table.column_names]
    if missing:
        raise SchemaError(f"{path}: missing columns {missing}")
    out: dict[str, Any] = {}
    for name in names:
        col = table.column(name).combine_chunks()
        if name in meta["shapes"]:
            flat = col.values.to_numpy(zero_copy_only=False) if len(col) else np.zeros(0)
            out[name] = flat.reshape([len(col)] + meta["shapes"][name])
        elif pa.types.is_binary(col.type) or pa.types.is_string(col.type) or pa.types.is_large_binary(col.type):
            out[name] = col.to_pylist()
        else:
            out[name] = col.to_numpy(zero_copy_only=False)
    return out, meta
