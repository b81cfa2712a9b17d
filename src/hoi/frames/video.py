"""Decode a video with OpenCV and write its sampled frames as a frames table (see :mod:`hoi.tables.frames`).

Decoding is sequential: ``grab()`` every source frame, ``retrieve()`` (colour conversion) only the kept ones, so
skipped frames cost a decode but no conversion or JPEG encode. The kept frames follow the rule in
:mod:`hoi.frames.sampling`. Decoded frames are what the video shows: OpenCV's FFmpeg backend applies the
container's rotation flag, so ``width``/``height`` are those of the decoded (displayed) image.

All rows are held in memory and written at the end in one atomic write, so a failure leaves no output file.
"""

from __future__ import annotations

import logging
import math
import os
import struct
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from hoi.frames.sampling import check_rates, keeps_every_frame, target_frame
from hoi.io import write_table
from hoi.tables.frames import SCHEMA, VERSION, encode_jpeg

log = logging.getLogger(__name__)

#: A video whose container claims N frames but decodes fewer than this fraction of N is reported as truncated.
MIN_DECODED_FRACTION = 0.9


class VideoError(ValueError):
    """A video cannot be used: missing, empty, not a video, truncated, bad frame rate or no frames.

    The message names the file and what is wrong.
    """


@dataclass(frozen=True)
class FramesSummary:
    """What :func:`extract_frames` did.

    Attributes:
        n_frames: rows written (sampled frames).
        source_fps: frame rate the container reports.
        source_frame_count: frames actually decoded from the source.
        duration_s: ``source_frame_count / source_fps``.
        width, height: size of the first decoded frame in pixels.
    """

    n_frames: int
    source_fps: float
    source_frame_count: int
    duration_s: float
    width: int
    height: int

    def to_dict(self) -> dict:
        return asdict(self)


def _open_capture(path: Path) -> cv2.VideoCapture:
    """Open ``path`` with OpenCV's FFmpeg backend (never the image-sequence backend); a seam for tests."""
    if cv2.videoio_registry.hasBackend(cv2.CAP_FFMPEG):
        return cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    return cv2.VideoCapture(str(path))


def _claimed_frame_count(cap: cv2.VideoCapture) -> int | None:
    """The container's frame count, or ``None`` when it does not know (OpenCV gives -1, 0 or huge negatives)."""
    n = cap.get(cv2.CAP_PROP_FRAME_COUNT)
    if not math.isfinite(n) or n <= 0:
        return None
    return int(round(n))


def extract_frames(
    video_path: str | os.PathLike,
    out_path: str | os.PathLike,
    sample_fps: float,
    jpeg_quality: int = 90,
    log_every: int = 100,
) -> FramesSummary:
    """Decode ``video_path``, keep the frames nearest to ``0, 1/sample_fps, 2/sample_fps, ...`` and write them.

    Args:
        video_path: any video OpenCV's FFmpeg backend reads (mp4, avi, mov, mkv, ...), a folder of a video's
            frames as numbered JPEGs (:func:`extract_image_folder`; a release's frames, already sampled), or a
            frame list ``*.frames.csv`` (:func:`extract_image_list`; BEHAVE's per-Kinect images).
        out_path: the frames table to write (``frames/{category}/{video}.parquet``); parent folders are created.
        sample_fps: target rate; ``>= source fps`` keeps every frame.
        jpeg_quality: 0-100, passed to ``cv2.imencode``.
        log_every: log progress every this many source frames (INFO on the ``hoi.frames.video`` logger).

    Returns:
        A :class:`FramesSummary`.

    Raises:
        VideoError: missing or empty file, not a video (OpenCV cannot open it or decodes no frame), zero/NaN fps,
            zero frames, truncated (container claims N frames but fewer than 90% decode). Nothing is written.
        ValueError: bad ``sample_fps`` or ``jpeg_quality``.
    """
    video_path, out_path = Path(video_path), Path(out_path)
    if video_path.is_dir():
        return extract_image_folder(video_path, out_path, jpeg_quality)
    if video_path.name.endswith(FRAME_LIST_SUFFIX):
        return extract_image_list(video_path, out_path, jpeg_quality)
    size = _checked_video_file(video_path, sample_fps, jpeg_quality)
    cap = _open_capture(video_path)
    try:
        if not cap.isOpened():
            raise VideoError(
                f"{video_path}: not a readable video: OpenCV cannot open it ({size} bytes)"
                + _container_hint(video_path, size)
            )
        codec = _fourcc(cap)
        if codec.strip("\x00 ").lower() in _TEXT_CODECS:
            # FFmpeg's tty demuxer renders .txt/.ans/.nfo files as a video of the text
            raise VideoError(f"{video_path}: not a video: FFmpeg reads it as text art (codec {codec!r})")
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        claimed = _claimed_frame_count(cap)
        if not math.isfinite(fps) or fps <= 0:
            raise VideoError(f"{video_path}: invalid frame rate {fps!r} (must be finite and positive)")
        log.info(
            "%s: %.6g fps, container claims %s frames; sampling at %.6g fps",
            video_path,
            fps,
            claimed if claimed is not None else "an unknown number of",
            sample_fps,
        )

        frame_ids, widths, heights, jpegs, n_decoded = _decode_sampled(
            cap, video_path, fps, claimed, sample_fps, jpeg_quality, log_every
        )
    finally:
        cap.release()

    if n_decoded == 0 or not frame_ids:
        if claimed is None:
            raise VideoError(f"{video_path}: zero frames (the video contains no decodable frame)")
        raise VideoError(
            f"{video_path}: not a readable video: decoded no frame although the container claims "
            f"{claimed}" + _container_hint(video_path, size)
        )
    if claimed is not None and n_decoded < MIN_DECODED_FRACTION * claimed:
        raise VideoError(
            f"{video_path}: truncated or corrupt: decoded {n_decoded} of the {claimed} frames the "
            f"container claims (< {MIN_DECODED_FRACTION:.0%})" + _container_hint(video_path, size)
        )

    summary = FramesSummary(
        n_frames=len(frame_ids),
        source_fps=fps,
        source_frame_count=n_decoded,
        duration_s=n_decoded / fps,
        width=widths[0],
        height=heights[0],
    )
    _write_frames(out_path, frame_ids, widths, heights, jpegs, summary, video_path, claimed, sample_fps, jpeg_quality)
    log.info(
        "%s: wrote %d of %d frames (%dx%d) to %s",
        video_path,
        summary.n_frames,
        n_decoded,
        summary.width,
        summary.height,
        out_path,
    )
    return summary


def _checked_video_file(video_path: Path, sample_fps: float, jpeg_quality) -> int:
    """The checks before decoding (the rates, the JPEG quality, a non-empty regular file that is not text); returns
    the file's size in bytes."""
    check_rates(1.0, sample_fps)
    if (
        isinstance(jpeg_quality, bool)
        or not isinstance(jpeg_quality, (int, np.integer))
        or not 0 <= jpeg_quality <= 100
    ):
        raise ValueError(f"jpeg_quality must be an integer in 0..100, got {jpeg_quality!r}")
    if not video_path.exists():
        raise VideoError(f"{video_path}: no such file")
    if not video_path.is_file():
        raise VideoError(f"{video_path}: not a regular file")
    size = video_path.stat().st_size
    if size == 0:
        raise VideoError(f"{video_path}: empty file (0 bytes)")
    if _looks_like_text(video_path):
        raise VideoError(f"{video_path}: not a video: it is a text file")
    return size


def _decode_sampled(cap, video_path: Path, fps: float, claimed, sample_fps: float, jpeg_quality: int, log_every: int):
    """Decode every frame of an open capture, keeping (as JPEG) those the sampling rule picks:
    ``(frame_ids, widths, heights, jpegs, frames decoded)``."""
    every = keeps_every_frame(fps, sample_fps)
    frame_ids: list[int] = []
    widths: list[int] = []
    heights: list[int] = []
    jpegs: list[bytes] = []
    k, next_id = 0, 0
    i = 0
    while cap.grab():
        if i == next_id:
            ok, frame = cap.retrieve()
            if not ok or frame is None:
                break  # treated like the end of the stream; the caller's count check catches truncation
            if frame.ndim == 2:
                frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
            elif frame.shape[2] == 4:
                frame = cv2.cvtColor(frame, cv2.COLOR_BGRA2BGR)
            frame_ids.append(i)
            heights.append(int(frame.shape[0]))
            widths.append(int(frame.shape[1]))
            jpegs.append(encode_jpeg(frame, jpeg_quality))
            k += 1
            next_id = i + 1 if every else target_frame(k, fps, sample_fps)
        i += 1
        if log_every and i % log_every == 0:
            log.info(
                "%s: decoded %d/%s frames, kept %d",
                video_path,
                i,
                claimed if claimed is not None else "?",
                len(frame_ids),
            )
    return frame_ids, widths, heights, jpegs, i


def _write_frames(
    out_path, frame_ids, widths, heights, jpegs, summary: FramesSummary, source, claimed, sample_fps, quality
):
    """The frames table (:mod:`hoi.tables.frames`) of the kept frames, with the source's figures as metadata."""
    ids = np.asarray(frame_ids, dtype=np.int64)
    write_table(
        out_path,
        {
            "frame_id": ids,
            "timestamp": ids / summary.source_fps,
            "width": np.asarray(widths, dtype=np.int32),
            "height": np.asarray(heights, dtype=np.int32),
            "jpeg": jpegs,
        },
        schema=SCHEMA,
        version=VERSION,
        metadata={
            "source": str(source),
            "source_fps": summary.source_fps,
            "source_frame_count": summary.source_frame_count,
            "container_frame_count": claimed,
            "duration_s": summary.duration_s,
            "sample_fps": None if sample_fps is None else float(sample_fps),
            "jpeg_quality": int(quality),
        },
    )


#: the frame rate of a folder of numbered frames: its numbers count the source video's frames at this rate
IMAGE_FOLDER_FPS = 30.0


def extract_image_folder(
    folder: str | os.PathLike, out_path: str | os.PathLike, jpeg_quality: int = 90, fps: float = IMAGE_FOLDER_FPS
) -> FramesSummary:
    """A folder of one video's frames, ``{frame number}.jpg`` (a release's frames, e.g. WildHOI's
    ``images_temp/{video}/000123.jpg``) -> the frames table, every image kept (a release is sampled already):
    ``frame_id`` is the number in the name, ``timestamp = frame_id / fps``. JPEGs are stored as they are; other
    images (``.png``) are encoded at ``jpeg_quality``.

    Raises:
        VideoError: no numbered image in the folder, or one that does not decode (the message names it).
    """
    folder = Path(folder)
    files = sorted(
        (int(p.stem), p) for p in folder.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png") and p.stem.isdigit()
    )
    if not files:
        raise VideoError(f"{folder}: no numbered frame images (000123.jpg) in the folder")
    return _extract_images(files, folder, out_path, jpeg_quality, fps)


#: the name ending of a frame list (a video given as its frame images, one per line)
FRAME_LIST_SUFFIX = ".frames.csv"


def extract_image_list(
    list_path: str | os.PathLike, out_path: str | os.PathLike, jpeg_quality: int = 90, fps: float = IMAGE_FOLDER_FPS
) -> FramesSummary:
    """A frame list, CSV ``frame_id,path`` (one image per frame, ids counting source frames at ``fps``; relative
    paths against the list's folder; BEHAVE's ``k1.color.jpg`` of each frame folder) -> the frames table, as
    :func:`extract_image_folder`.

    Raises:
        VideoError: an unreadable list, a bad line, or an image that is missing or does not decode (naming it).
    """
    import csv

    list_path = Path(list_path)
    try:
        with open(list_path, newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames is None or not {"frame_id", "path"} <= set(reader.fieldnames):
                raise VideoError(f"{list_path}: a frame list needs the columns frame_id,path")
            files = []
            for line, row in enumerate(reader, start=2):
                try:
                    fid = int(row["frame_id"])
                except (TypeError, ValueError):
                    raise VideoError(f"{list_path}:{line}: frame_id {row['frame_id']!r} is not an integer") from None
                files.append((fid, list_path.parent / row["path"]))
    except (OSError, UnicodeDecodeError) as e:
        raise VideoError(f"{list_path}: not a readable frame list ({e})") from None
    if not files:
        raise VideoError(f"{list_path}: the frame list is empty")
    ids = [f for f, _ in files]
    if len(set(ids)) != len(ids) or ids != sorted(ids):
        raise VideoError(f"{list_path}: frame ids must be unique and increasing")
    return _extract_images(files, list_path, out_path, jpeg_quality, fps)


def video_in_folder(folder: str | os.PathLike, video: str) -> Path:
    """The file of ``video`` in a producer's folder of videos: ``{video}.mp4`` (the synthetic world) or
    ``{video}.frames.csv`` (the BEHAVE converter's frame lists).

    Raises:
        VideoError: neither is there (the message names the folder).
    """
    for name in (f"{video}.mp4", f"{video}{FRAME_LIST_SUFFIX}"):
        if (p := Path(folder) / name).is_file():
            return p
    raise VideoError(f"{folder}: no video {video}.mp4 or frame list {video}{FRAME_LIST_SUFFIX}")


def _extract_images(files, source: Path, out_path, jpeg_quality: int, fps: float) -> FramesSummary:
    out_path = Path(out_path)
    ids, widths, heights, jpegs = [], [], [], []
    for fid, p in files:
        try:
            data = Path(p).read_bytes()
        except OSError as e:
            raise VideoError(f"{p}: frame {fid} of {source} is not readable ({e})") from None
        image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise VideoError(f"{p}: not a readable image ({len(data)} bytes)")
        ids.append(fid)
        heights.append(int(image.shape[0]))
        widths.append(int(image.shape[1]))
        jpegs.append(data if Path(p).suffix.lower() in (".jpg", ".jpeg") else encode_jpeg(image, jpeg_quality))
    ids = np.asarray(ids, dtype=np.int64)
    n_source = int(ids[-1]) + 1
    summary = FramesSummary(
        n_frames=len(ids),
        source_fps=fps,
        source_frame_count=n_source,
        duration_s=n_source / fps,
        width=widths[0],
        height=heights[0],
    )
    _write_frames(out_path, ids, widths, heights, jpegs, summary, source, None, None, jpeg_quality)
    log.info("%s: wrote %d frame images to %s", source, len(ids), out_path)
    return summary


# --- text detection; container diagnostics (the latter only make error messages more specific) ---------------

_TEXT_CODECS = {"ansi", "bint", "xbin", "idf"}  # FFmpeg text-art decoders
_TEXT_BYTES = frozenset(range(0x20, 0x7F)) | frozenset(b"\t\n\r\f") | frozenset(range(0x80, 0x100))


def _fourcc(cap: cv2.VideoCapture) -> str:
    v = cap.get(cv2.CAP_PROP_FOURCC)
    if not math.isfinite(v) or v < 0:
        return ""
    v = int(v)
    return "".join(chr((v >> (8 * k)) & 0xFF) for k in range(4))


def _looks_like_text(path: Path, n: int = 512) -> bool:
    """True when the first ``n`` bytes are text (UTF-8, no control bytes); no video container starts like that.

    YUV4MPEG2 (``.y4m``) has a text header followed by raw pixels, so it is let through.
    """
    with open(path, "rb") as f:
        head = f.read(n)
    if head.startswith(b"YUV4MPEG2"):
        return False
    if not all(b in _TEXT_BYTES for b in head):
        return False
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as e:
        return e.start >= len(head) - 3  # a multi-byte character cut at the end of the sample
    return True


_MP4_TOP_BOXES = {
    b"ftyp",
    b"styp",
    b"moov",
    b"mdat",
    b"free",
    b"skip",
    b"wide",
    b"pdin",
    b"uuid",
    b"moof",
    b"mfra",
    b"sidx",
    b"meta",
}


def _container_hint(path: Path, size: int) -> str:
    """A short ``"; ..."`` suffix explaining a broken MP4/MOV or AVI container, or ``""``."""
    try:
        with open(path, "rb") as f:
            head = f.read(12)
            if len(head) >= 12 and head[:4] == b"RIFF" and head[8:12] in (b"AVI ", b"AVIX"):
                declared = struct.unpack("<I", head[4:8])[0] + 8
                if declared > size:
                    return f"; AVI (RIFF) header declares {declared} bytes but the file has {size} (truncated)"
                return ""
            if len(head) >= 8 and head[4:8] in _MP4_TOP_BOXES:
                return _mp4_hint(f, size)
    except OSError:
        return ""
    return ""


def _mp4_hint(f, size: int) -> str:
    offset, types = 0, []
    while offset + 8 <= size:
        f.seek(offset)
        hdr = f.read(16)
        box_size, box_type = struct.unpack(">I", hdr[:4])[0], hdr[4:8]
        if box_size == 1 and len(hdr) >= 16:
            box_size = struct.unpack(">Q", hdr[8:16])[0]
        elif box_size == 0:
            box_size = size - offset
        if box_size < 8:
            return f"; MP4 box at byte {offset} has an invalid size {box_size} (corrupt)"
        types.append(box_type.decode("latin-1"))
        if offset + box_size > size:
            return (
                f"; MP4 box '{types[-1]}' at byte {offset} declares {box_size} bytes but the file ends at {size} "
                f"(truncated)" + ("" if "moov" in types else "; no 'moov' index box before it")
            )
        offset += box_size
    if "moov" not in types:
        return f"; MP4 has no 'moov' index box (top-level boxes: {', '.join(types)}): truncated or never finalised"
    return ""
