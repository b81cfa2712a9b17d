"""Reading per-frame tables by video: a ``{video: path}`` map (from a rule's inputs) to each video's rows, every
file read once however many videos share it, and one video's rows in a given frame order."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np

from hoi.io import SchemaError, read_table


def take_rows(table: Mapping, rows: Sequence[int] | np.ndarray) -> dict:
    """The rows ``rows`` of a column dict (numpy columns indexed, list columns picked)."""
    rows = np.asarray(rows, dtype=np.int64)
    return {k: (v[rows] if isinstance(v, np.ndarray) else [v[int(i)] for i in rows]) for k, v in table.items()}


def read_videos(
    paths: Mapping[str, str | os.PathLike],
    schema: str,
    version: int | None = None,
    columns: Sequence[str] | None = None,
    _cache: dict | None = None,
) -> dict[str, dict]:
    """``{video: rows of that video}`` from ``{video: table path}`` (tables with a ``video`` column).

    ``_cache``: a dict the caller keeps between calls, so that a table shared by many videos is read once.

    Raises:
        SchemaError: a table that cannot be read as ``schema`` (named), or a video with no rows in its table.
    """
    cache: dict = {} if _cache is None else _cache
    out: dict[str, dict] = {}
    cols = None if columns is None else list(dict.fromkeys(["video", *columns]))
    for video, path in paths.items():
        key = (os.fspath(path), schema, None if cols is None else tuple(cols))
        if key not in cache:
            cache[key] = read_table(path, schema, version, columns=cols)[0]
        table = cache[key]
        rows = np.flatnonzero(np.asarray(table["video"], dtype=object) == video)
        if not len(rows):
            raise SchemaError(f"{path}: no rows for video {video!r}")
        out[video] = take_rows(table, rows)
    return out


def select_rows(table: Mapping, video: str, frame_ids: np.ndarray, where: str) -> dict:
    """Rows of a table for one video's frames, in ``frame_ids`` order (ValueError naming ``where`` and the first
    missing frames if any is missing)."""
    vids = np.asarray(table["video"], dtype=object)
    fids = np.asarray(table["frame_id"])
    pos = {int(f): i for i, (v, f) in enumerate(zip(vids, fids)) if v == video}
    missing = [int(f) for f in frame_ids if int(f) not in pos]
    if missing:
        raise ValueError(f"{where}: no rows for video {video!r} frames {missing[:5]}")
    return take_rows(table, [pos[int(f)] for f in frame_ids])


def gather_rows(
    paths: Mapping[str, str | os.PathLike],
    schema: str,
    video: Sequence[str],
    frame_id: Sequence[int],
    columns: Sequence[str],
    version: int | None = None,
) -> dict:
    """The rows of the frames ``(video[i], frame_id[i])``, in that order, from per-video tables ``{video: path}``.

    Returns:
        ``{column: values}`` with ``len(video)`` rows (numpy columns stacked, list columns as lists).
    Raises:
        ValueError: a video with no table in ``paths``, or a frame missing from its table (named).
    """
    video = np.asarray(video).astype(str)
    frame_id = np.asarray(frame_id, dtype=np.int64)
    missing = sorted(set(video.tolist()) - set(paths))
    if missing:
        raise ValueError(f"no {schema} table for the videos {missing[:5]}")
    tables = read_videos({v: paths[v] for v in dict.fromkeys(video.tolist())}, schema, version, [*columns, "frame_id"])
    parts = {}
    for v, table in tables.items():
        sel = np.flatnonzero(video == v)
        parts[v] = (sel, select_rows(table, v, frame_id[sel], os.fspath(paths[v])))
    out: dict = {}
    for c in columns:
        first = next(iter(parts.values()))[1][c]
        if isinstance(first, np.ndarray):
            col = np.empty((len(video), *first.shape[1:]), dtype=first.dtype)
            for sel, rows in parts.values():
                col[sel] = rows[c]
        else:
            col = [None] * len(video)
            for sel, rows in parts.values():
                for i, value in zip(sel, rows[c]):
                    col[int(i)] = value
        out[c] = col
    return out


def read_concat(
    paths: Mapping[str, str | os.PathLike],
    schema: str,
    version: int | None = None,
    columns: Sequence[str] | None = None,
) -> dict:
    """The rows of every video of ``{video: path}``, one table (videos in the map's order)."""
    parts = list(read_videos(paths, schema, version, columns).values())
    if not parts:
        raise ValueError(f"no {schema} tables given")
    return concat_columns(parts)


def concat_columns(parts: Sequence[Mapping]) -> dict:
    """Tables of the same columns, one after the other (numpy columns concatenated, list columns joined)."""
    return {
        k: (
            np.concatenate([p[k] for p in parts])
            if isinstance(parts[0][k], np.ndarray)
            else sum((list(p[k]) for p in parts), [])
        )
        for k in parts[0]
    }


def by_video(videos: Sequence[str], files: Sequence) -> dict:
    """``{video: file}`` from a rule's video list and its parallel input list (empty when ``files`` is: the dataset
    has no such tables). ValueError when the lengths differ."""
    files = list(files)
    if not files:
        return {}
    if len(files) != len(videos):
        raise ValueError(f"{len(files)} files for {len(videos)} videos")
    return {str(v): f for v, f in zip(videos, files)}


def video_of_table(path: str | os.PathLike) -> str:
    """The video of a per-video table ``.../{video}.parquet`` (the inverse of :func:`video_tables`)."""
    return os.path.basename(os.fspath(path)).split(".")[0]


def video_tables(folder: str | os.PathLike, videos: Sequence[str]) -> dict[str, str]:
    """``{video: folder/{video}.parquet}``: the per-video tables a stage keeps in one folder per split (the
    annotations, the occlusion maps), for the videos a job reads."""
    return {str(v): os.path.join(os.fspath(folder), f"{v}.parquet") for v in videos}
