"""The frames table ``frames/{category}/{video}.parquet`` (schema ``"frames"``, version 1) and JPEG decoding.

Columns, one row per sampled frame: ``frame_id`` (int64, index of the frame in the source video), ``timestamp``
(float64 seconds, ``frame_id / source_fps``), ``width``, ``height`` (int32 pixels of that frame), ``jpeg`` (binary:
a standard JPEG file; its colours are correct in any decoder). File metadata (besides schema and version):
``source`` (video path as given), ``source_fps``, ``source_frame_count`` (frames actually decoded),
``container_frame_count`` (what the container claims; ``None`` when unknown), ``duration_s``
(``source_frame_count / source_fps``), ``sample_fps``, ``jpeg_quality``.

Colour order: the pipeline's images are **RGB** ``(H, W, 3) uint8``. OpenCV works in BGR; :func:`decode_jpeg`
converts, so callers never see BGR.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from hoi.io import read_table

SCHEMA = "frames"
VERSION = 1
COLUMNS = ("frame_id", "timestamp", "width", "height", "jpeg")


@dataclass
class FramesTable:
    """A frames table in memory.

    Attributes:
        frame_id: ``(N,)`` int64 source-frame indices, increasing.
        timestamp: ``(N,)`` float64 seconds (``frame_id / source_fps``).
        width, height: ``(N,)`` int32 image sizes in pixels.
        jpeg: ``N`` JPEG byte strings; :meth:`image` / :func:`decode_jpeg` give RGB arrays.
        source_fps, source_frame_count: of the source video (from the file metadata).
        metadata: the whole ``hoi`` metadata dict of the file.
    """

    frame_id: np.ndarray
    timestamp: np.ndarray
    width: np.ndarray
    height: np.ndarray
    jpeg: list[bytes]
    source_fps: float
    source_frame_count: int
    metadata: dict[str, Any] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.frame_id)

    def image(self, i: int) -> np.ndarray:
        """Row ``i`` decoded as an ``(H, W, 3) uint8`` **RGB** array."""
        return decode_jpeg(self.jpeg[i])


def read_frames(path: str | os.PathLike) -> FramesTable:
    """Read a frames table written by :func:`hoi.frames.extract_frames`.

    Raises:
        hoi.io.SchemaError: missing file, not a frames table, wrong version or missing columns (names the file).
    """
    cols, meta = read_table(Path(path), SCHEMA, VERSION, columns=list(COLUMNS))
    return FramesTable(
        frame_id=np.asarray(cols["frame_id"], dtype=np.int64),
        timestamp=np.asarray(cols["timestamp"], dtype=np.float64),
        width=np.asarray(cols["width"], dtype=np.int32),
        height=np.asarray(cols["height"], dtype=np.int32),
        jpeg=list(cols["jpeg"]),
        source_fps=float(meta["source_fps"]),
        source_frame_count=int(meta["source_frame_count"]),
        metadata=meta,
    )


def encode_jpeg(image_bgr: np.ndarray, quality: int = 90) -> bytes:
    """Encode an OpenCV **BGR** ``(H, W, 3) uint8`` image (as decoded by ``cv2.VideoCapture``) as JPEG bytes."""
    ok, buf = cv2.imencode(".jpg", image_bgr, [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)])
    if not ok:
        raise RuntimeError(f"cv2.imencode failed for an image of shape {image_bgr.shape}")
    return buf.tobytes()


def decode_jpeg(data: bytes) -> np.ndarray:
    """Decode JPEG bytes to an ``(H, W, 3) uint8`` array in **RGB** order (not OpenCV's BGR).

    Raises:
        ValueError: ``data`` is not a decodable image.
    """
    buf = np.frombuffer(data, dtype=np.uint8)
    bgr = cv2.imdecode(buf, cv2.IMREAD_COLOR) if buf.size else None
    if bgr is None:
        raise ValueError(f"not a decodable JPEG ({len(data)} bytes)")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


class FrameImages:
    """The images of frames by video and frame id, from ``{video: frames table path}``: each table is read once,
    when one of its frames is first asked for."""

    def __init__(self, frames: dict[str, str | os.PathLike]):
        self.frames = frames
        self._tables: dict[str, tuple[FramesTable, dict[int, int]]] = {}

    def image(self, video: str, frame_id: int, where: str = "") -> np.ndarray:
        """The ``(H, W, 3)`` uint8 RGB image of ``video``'s frame ``frame_id``.

        Raises:
            ValueError: no frames table for the video, or none of its rows is the frame (naming ``where``, the
                table that listed it, and the frames table).
        """
        if video not in self._tables:
            if video not in self.frames:
                raise ValueError(f"{where}: no frames table for video {video!r}")
            ft = read_frames(self.frames[video])
            self._tables[video] = (ft, {int(f): i for i, f in enumerate(ft.frame_id)})
        ft, pos = self._tables[video]
        if int(frame_id) not in pos:
            raise ValueError(f"{self.frames[video]}: no frame {int(frame_id)} of video {video!r} (listed in {where})")
        return ft.image(pos[int(frame_id)])
