"""The frames stage: decode a video, keep frames at a sampling rate, store them as JPEG rows of a Parquet table.

``extract_frames(video, out, sample_fps)`` writes ``frames/{category}/{video}.parquet`` (schema ``"frames"``,
version 1); ``read_frames(path)`` reads it back and ``decode_jpeg(bytes)`` gives an ``(H, W, 3) uint8`` **RGB**
image. Sampling rule (:mod:`hoi.frames.sampling`): the source frames nearest in time to ``0, 1/sample_fps,
2/sample_fps, ...`` (ties to the later frame), every frame when ``sample_fps >= source fps``. Broken videos
raise :class:`VideoError` naming the file; nothing is written then.
"""

from hoi.frames.sampling import sample_frame_ids
from hoi.frames.video import MIN_DECODED_FRACTION, FramesSummary, VideoError, extract_frames
from hoi.tables.frames import COLUMNS, SCHEMA, VERSION, FramesTable, decode_jpeg, encode_jpeg, read_frames

__all__ = [
    "COLUMNS",
    "MIN_DECODED_FRACTION",
    "SCHEMA",
    "VERSION",
    "FramesSummary",
    "FramesTable",
    "VideoError",
    "decode_jpeg",
    "encode_jpeg",
    "extract_frames",
    "read_frames",
    "sample_frame_ids",
]
