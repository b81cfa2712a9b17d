"""Mean occlusion maps per category: the average of the frames' occlusion maps (``occlusion/{category}.mean.npz``)."""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from hoi.io import SchemaError, atomic_path

from .video import OcclusionTable, read_occlusion_table

MEAN_SCHEMA = "occlusion_mean"
MEAN_VERSION = 1


@dataclass(frozen=True, eq=False)
class MeanOcclusion:
    """Mean occlusion maps ``c̄_h`` (``body``, ``(Vb,)``) and ``c̄_o`` (``object``, ``(Vo,)``), float64 in [0, 1],
    over ``n_frames`` frames (each frame weighs the same, whatever its video); ``category`` if known."""

    body: np.ndarray
    object: np.ndarray
    n_frames: int
    category: str | None = None


def mean_occlusion(tables: Iterable, *, category: str | None = None, allow_empty: bool = False) -> MeanOcclusion:
    """Average the occlusion maps of all frames of ``tables`` (the training videos of one category).

    Args:
        tables: :class:`OcclusionTable` objects or paths of occlusion tables.
        category: expected category (checked against every table); default: that of the first table.
        allow_empty: with no frames at all, return all-zero maps with ``n_frames = 0`` (vertex counts from the
            tables; at least one table is needed) instead of raising.
    Raises:
        ValueError: no tables, no frames (unless ``allow_empty``), tables of different categories or vertex counts.
    """
    sum_b = sum_o = None
    n = 0
    count = 0
    cat = category
    for k, t in enumerate(tables):
        if not isinstance(t, OcclusionTable):
            t = read_occlusion_table(t)
        if cat is None:
            cat = t.category
        elif t.category != cat:
            raise ValueError(f"table {k} ({t.video!r}) is of category {t.category!r}, expected {cat!r}")
        if sum_b is None:
            sum_b = np.zeros(t.num_body_vertices, dtype=np.int64)
            sum_o = np.zeros(t.num_object_vertices, dtype=np.int64)
        elif (t.num_body_vertices, t.num_object_vertices) != (len(sum_b), len(sum_o)):
            raise ValueError(
                f"table {k} ({t.video!r}) has {t.num_body_vertices} body / {t.num_object_vertices} "
                f"object vertices, earlier tables {len(sum_b)} / {len(sum_o)}"
            )
        sum_b += t.body_bits.sum(axis=0, dtype=np.int64)
        sum_o += t.object_bits.sum(axis=0, dtype=np.int64)
        n += len(t)
        count += 1
    if count == 0:
        raise ValueError("mean_occlusion needs at least one occlusion table")
    if n == 0:
        if not allow_empty:
            raise ValueError("the occlusion tables hold no frames: the mean occlusion map is undefined")
        return MeanOcclusion(np.zeros(len(sum_b)), np.zeros(len(sum_o)), 0, cat)
    return MeanOcclusion(sum_b / n, sum_o / n, n, cat)


def save_mean_occlusion(path: str | os.PathLike, mean: MeanOcclusion) -> None:
    """Write ``mean`` as an ``.npz`` (``np.savez``, plain arrays only, no pickles), atomically."""
    if not isinstance(mean, MeanOcclusion):
        raise ValueError(f"mean must be a MeanOcclusion, got {type(mean).__name__}")
    body, obj = _checked_map(mean.body, "body"), _checked_map(mean.object, "object")
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as f:  # a file object: np.savez must not append another ".npz"
            np.savez(
                f,
                schema=np.array(MEAN_SCHEMA),
                version=np.array(MEAN_VERSION, dtype=np.int64),
                body=body,
                object=obj,
                n_frames=np.array(int(mean.n_frames), dtype=np.int64),
                category=np.array("" if mean.category is None else str(mean.category)),
            )


def load_mean_occlusion(path: str | os.PathLike, category: str | None = None) -> MeanOcclusion:
    """Read a file written by :func:`save_mean_occlusion` (``allow_pickle=False``).

    Raises:
        SchemaError (a ValueError): missing file or keys, another schema/version/category, values out of [0, 1].
    """
    if not os.path.exists(path):
        raise SchemaError(f"{path}: no such mean occlusion file")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as e:
        raise SchemaError(f"{path}: not a readable npz without pickles ({e})") from None
    missing = [k for k in ("schema", "version", "body", "object", "n_frames", "category") if k not in data]
    if missing:
        raise SchemaError(f"{path}: missing arrays {missing}")
    if str(data["schema"]) != MEAN_SCHEMA or int(data["version"]) != MEAN_VERSION:
        raise SchemaError(
            f"{path}: is {str(data['schema'])!r} v{int(data['version'])}, expected {MEAN_SCHEMA!r} v{MEAN_VERSION}"
        )
    cat = str(data["category"]) or None
    if category is not None and cat != category:
        raise SchemaError(f"{path}: mean occlusion of category {cat!r}, expected {category!r}")
    try:
        body, obj = _checked_map(data["body"], "body"), _checked_map(data["object"], "object")
    except ValueError as e:
        raise SchemaError(f"{path}: {e}") from None
    return MeanOcclusion(body, obj, int(data["n_frames"]), cat)


def _checked_map(a, name: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 1 or not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise ValueError(f"{name} map must be a numeric (V,) array, got shape {a.shape}, dtype {a.dtype}")
    a = a.astype(np.float64)
    if not np.isfinite(a).all() or (a.size and (a.min() < 0 or a.max() > 1)):
        raise ValueError(f"{name} map must be finite and in [0, 1]")
    return a
