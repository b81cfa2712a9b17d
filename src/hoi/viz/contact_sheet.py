"""Contact sheets: a grid of frames from several videos of a category, labelled, written as one PNG."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from hoi.io import atomic_path, read_table
from hoi.tables import take_rows, truth


def read_video_frame(path: str | os.PathLike, index: int) -> np.ndarray:
    """Frame ``index`` of a video as ``(H, W, 3)`` uint8 RGB (ValueError naming the file if unreadable)."""
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    try:
        if not cap.isOpened():
            raise ValueError(f"{path}: cannot open video")
        cap.set(cv2.CAP_PROP_POS_FRAMES, index)
        ok, frame = cap.read()
        if not ok:
            raise ValueError(f"{path}: cannot read frame {index}")
        return cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
    finally:
        cap.release()


def contact_sheet(
    tiles: Sequence[np.ndarray], labels: Sequence[str], columns: int, tile_size: int = 160, title: str | None = None
) -> np.ndarray:
    """Grid of ``(H, W, 3)`` RGB tiles resized to ``tile_size``, each labelled; returns ``(H', W', 3)`` uint8."""
    if not tiles:
        raise ValueError("contact sheet needs at least one tile")
    rows = (len(tiles) + columns - 1) // columns
    header = 28 if title else 0
    sheet = np.full((header + rows * tile_size, columns * tile_size, 3), 255, np.uint8)
    for k, (tile, label) in enumerate(zip(tiles, labels)):
        r, c = divmod(k, columns)
        t = cv2.resize(tile, (tile_size, tile_size), interpolation=cv2.INTER_AREA)
        cv2.rectangle(t, (0, 0), (tile_size, 14), (255, 255, 255), -1)
        cv2.putText(t, label[:28], (2, 11), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (0, 0, 0), 1, cv2.LINE_AA)
        sheet[header + r * tile_size : header + (r + 1) * tile_size, c * tile_size : (c + 1) * tile_size] = t
    if title:
        cv2.putText(sheet, title, (6, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    return sheet


def write_png(path: str | os.PathLike, image: np.ndarray) -> None:
    """Write an RGB image as PNG, atomically."""
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
            raise OSError(f"{path}: could not write PNG")


def world_contact_sheet(videos_dir: str | os.PathLike, gt: dict, category: str, columns: int, rows: int) -> np.ndarray:
    """A sheet of one interacting frame per video (as many videos as fit), labelled video/split/archetype."""
    videos = list(dict.fromkeys(gt["video"]))[: columns * rows]
    tiles, labels = [], []
    for v in videos:
        idx = [i for i, x in enumerate(gt["video"]) if x == v]
        inter = [i for i in idx if gt["interacting"][i]] or idx
        i = inter[len(inter) // 2]
        tiles.append(read_video_frame(Path(videos_dir) / f"{v}.mp4", int(gt["frame_id"][i])))
        labels.append(f"{v} {gt['split'][i]} {gt['archetype'][i]}")
    return contact_sheet(tiles, labels, columns, title=f"{category}: {len(videos)} videos (one frame each)")


#: the truth columns a world contact sheet reads
WORLD_SHEET_COLUMNS = ("video", "frame_id", "split", "archetype", "interacting")


def write_world_contact_sheet(
    videos_dir: str | os.PathLike, truth_paths: Sequence, category: str, columns: int, rows: int, out_png
) -> int:
    """The synthetic world's contact sheet of a category (:func:`world_contact_sheet`) from its truth tables (train
    and test), in video order as the videos were rendered, written to ``out_png``; returns the number of videos."""
    parts = [read_table(p, truth.SCHEMA, truth.VERSION, columns=list(WORLD_SHEET_COLUMNS))[0] for p in truth_paths]
    gt = {k: np.concatenate([np.asarray(t[k]) for t in parts]) for k in WORLD_SHEET_COLUMNS}
    gt = take_rows(gt, np.lexsort((gt["frame_id"], gt["video"])))
    write_png(out_png, world_contact_sheet(videos_dir, gt, category, columns, rows))
    return min(len(set(gt["video"].tolist())), columns * rows)
