"""Frames stage: sampling rule, decoded content, table round trip, broken videos.

The videos are written here with ``cv2.VideoWriter``. Every frame is identifiable: its top half is 8 vertical
black/white stripes spelling the frame number in binary (robust to lossy codecs), its bottom half a flat colour
that depends on the frame number with red far from blue (so an RGB/BGR swap is caught).
"""

from __future__ import annotations

import logging

import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest

from hoi.frames import (
    SCHEMA,
    VERSION,
    FramesSummary,
    VideoError,
    decode_jpeg,
    extract_frames,
    read_frames,
    sample_frame_ids,
)
from hoi.frames import video as video_mod
from hoi.io import SchemaError, table_metadata, write_table

W, H = 160, 128
N_FRAMES = 40
FPS = 10.0
BITS = 8
COLOUR_TOL = 15.0


def frame_colour(i: int) -> np.ndarray:
    """RGB of the bottom half of frame ``i``: R in 140..199, G in 60..139, B in 20..59."""
    return np.array([140 + (i * 7) % 60, 60 + (i * 11) % 80, 20 + (i * 13) % 40], dtype=np.float64)


def make_frame_rgb(i: int, w: int = W, h: int = H) -> np.ndarray:
    img = np.zeros((h, w, 3), np.uint8)
    sw = w // BITS
    for b in range(BITS):
        if (i >> b) & 1:
            img[: h // 2, b * sw : (b + 1) * sw] = 255
    img[h // 2 :] = frame_colour(i).astype(np.uint8)
    return img


def read_frame_number(rgb: np.ndarray) -> int:
    h, w = rgb.shape[:2]
    sw = w // BITS
    n = 0
    for b in range(BITS):
        stripe = rgb[h // 8 : 3 * h // 8, b * sw + sw // 4 : (b + 1) * sw - sw // 4]
        if stripe.mean() > 128:
            n |= 1 << b
    return n


def bottom_colour(rgb: np.ndarray) -> np.ndarray:
    h, w = rgb.shape[:2]
    return rgb[5 * h // 8 : 7 * h // 8, w // 8 : 7 * w // 8].reshape(-1, 3).mean(axis=0)


def write_video(path, fourcc: str, fps: float = FPS, n: int = N_FRAMES, w: int = W, h: int = H):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (w, h))
    if not writer.isOpened():
        writer.release()
        return None
    for i in range(n):
        writer.write(cv2.cvtColor(make_frame_rgb(i, w, h), cv2.COLOR_RGB2BGR))
    writer.release()
    return path


CODECS = {"mp4v-mp4": ("mp4v", ".mp4"), "mjpg-avi": ("MJPG", ".avi"), "avc1-mp4": ("avc1", ".mp4")}


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    root = tmp_path_factory.mktemp("videos")
    out = {}
    for name, (fourcc, ext) in CODECS.items():
        out[name] = write_video(root / f"{name}{ext}", fourcc)
    return out


@pytest.fixture(params=list(CODECS))
def video(request, videos):
    path = videos[request.param]
    if path is None:
        pytest.skip(f"this OpenCV build cannot write {CODECS[request.param][0]} to {CODECS[request.param][1]}")
    return path


# --- the sampling rule ------------------------------------------------------------------------------------------

HAND = {  # (source fps, sample fps, n frames) -> kept ids, worked out by hand from the nearest-time rule
    (10, 3, 40): [0, 3, 7, 10, 13, 17, 20, 23, 27, 30, 33, 37],
    (10, 4, 20): [0, 3, 5, 8, 10, 13, 15, 18],  # 2.5 -> 3 and 7.5 -> 8: ties go to the later frame
    (10, 4, 40): [0, 3, 5, 8, 10, 13, 15, 18, 20, 23, 25, 28, 30, 33, 35, 38],
    (10, 10, 40): list(range(40)),
    (10, 25, 40): list(range(40)),
    (10, 1, 40): [0, 10, 20, 30],
    (10, 0.3, 40): [0, 33],
    (10, 10, 5): [0, 1, 2, 3, 4],
    (10, 25, 5): [0, 1, 2, 3, 4],  # faster than the source: every frame, no repeats
    (7.5, 2, 20): [0, 4, 8, 11, 15, 19],  # 3.75, 7.5, 11.25, 15, 18.75
    (30, 12, 12): [0, 3, 5, 8, 10],
    (10, 3, 1): [0],
    (10, 3, 0): [],
}


@pytest.mark.parametrize("key", list(HAND), ids=[f"{a}fps@{b}x{c}" for a, b, c in HAND])
def test_sample_frame_ids_by_hand(key):
    src, rate, n = key
    ids = sample_frame_ids(n, src, rate)
    assert ids.dtype == np.int64
    assert ids.tolist() == HAND[key]


def brute_force(n, src, rate):
    """Nearest-time rule by exhaustive search: for each target time, the argmin over frames (ties -> later one),
    searching one frame past the end so that a target nearer to that missing frame is dropped."""
    if rate >= src:
        return list(range(n))
    times = np.arange(n + 1) / src
    out, k = [], 0
    while True:
        d = np.abs(times - k / rate)
        best = int(np.flatnonzero(d <= d.min() + 1e-9).max())
        if best >= n:
            return out
        out.append(best)
        k += 1


def test_sample_frame_ids_nearest_in_time():
    rng = np.random.default_rng(0)
    for _ in range(200):
        src = float(rng.choice([7.5, 10, 12, 24, 25, 29.97, 30, 50, 60]))
        rate = float(rng.uniform(0.2, 1.2) * src)
        n = int(rng.integers(1, 120))
        ids = sample_frame_ids(n, src, rate)
        assert ids.tolist() == brute_force(n, src, rate), (src, rate, n)
        assert np.all(np.diff(ids) > 0) and (len(ids) == 0 or ids[-1] < n)


@pytest.mark.parametrize("rate", [0, -1, float("nan"), float("inf")])
def test_sample_frame_ids_rejects_bad_rate(rate):
    with pytest.raises(ValueError, match="sample_fps"):
        sample_frame_ids(10, 10, rate)


# --- extraction -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("rate", [3.0, 4.0, 1.0, 10.0, 25.0])
def test_extract_ids_timestamps_and_content(video, tmp_path, rate):
    out = tmp_path / "frames" / "cat" / "v.parquet"
    summary = extract_frames(video, out, sample_fps=rate)
    expected = HAND[(10, rate, 40)]
    assert isinstance(summary, FramesSummary)
    assert summary.n_frames == len(expected)
    assert summary.source_fps == pytest.approx(FPS)
    assert summary.source_frame_count == N_FRAMES
    assert summary.duration_s == pytest.approx(N_FRAMES / FPS)
    assert (summary.width, summary.height) == (W, H)

    t = read_frames(out)
    assert len(t) == len(expected)
    assert t.frame_id.tolist() == expected
    np.testing.assert_allclose(t.timestamp, np.asarray(expected) / FPS, rtol=0, atol=1e-12)
    assert t.width.tolist() == [W] * len(expected) and t.height.tolist() == [H] * len(expected)
    assert t.source_fps == pytest.approx(FPS) and t.source_frame_count == N_FRAMES
    for fid, data in zip(t.frame_id, t.jpeg):
        rgb = decode_jpeg(data)
        assert rgb.shape == (H, W, 3) and rgb.dtype == np.uint8
        assert read_frame_number(rgb) == fid, "the row holds a different frame than its frame_id says"
        np.testing.assert_allclose(bottom_colour(rgb), frame_colour(int(fid)), atol=COLOUR_TOL)


def test_table_schema_and_metadata(videos, tmp_path):
    out = tmp_path / "v.parquet"
    extract_frames(videos["mjpg-avi"], out, sample_fps=3, jpeg_quality=80)
    meta = table_metadata(out)
    assert meta["schema"] == SCHEMA == "frames" and meta["version"] == VERSION == 1
    assert meta["source_fps"] == pytest.approx(FPS)
    assert meta["source_frame_count"] == N_FRAMES and meta["container_frame_count"] == N_FRAMES
    assert meta["sample_fps"] == 3.0 and meta["jpeg_quality"] == 80
    assert meta["source"] == str(videos["mjpg-avi"])
    assert [p.name for p in tmp_path.iterdir()] == ["v.parquet"], "temporary files left behind"
    schema = pq.read_schema(out)
    assert schema.names == ["frame_id", "timestamp", "width", "height", "jpeg"]
    assert str(schema.field("frame_id").type) == "int64" and str(schema.field("jpeg").type) == "binary"


def test_round_trip_bytes_and_image_helper(videos, tmp_path):
    out = tmp_path / "v.parquet"
    extract_frames(videos["mp4v-mp4"], out, sample_fps=2)
    t = read_frames(out)
    again = read_frames(out)
    assert t.jpeg == again.jpeg and all(isinstance(b, bytes) and b[:2] == b"\xff\xd8" for b in t.jpeg)
    np.testing.assert_array_equal(t.image(1), decode_jpeg(t.jpeg[1]))
    assert read_frame_number(t.image(1)) == 5


def test_jpeg_quality_is_used(videos, tmp_path):
    lo, hi = tmp_path / "lo.parquet", tmp_path / "hi.parquet"
    extract_frames(videos["mjpg-avi"], lo, sample_fps=2, jpeg_quality=10)
    extract_frames(videos["mjpg-avi"], hi, sample_fps=2, jpeg_quality=98)
    assert sum(map(len, read_frames(lo).jpeg)) < 0.9 * sum(map(len, read_frames(hi).jpeg))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"jpeg_quality": 101},
        {"jpeg_quality": -1},
        {"jpeg_quality": 9.5},
        {"sample_fps": 0},
        {"sample_fps": float("nan")},
    ],
)
def test_bad_arguments(videos, tmp_path, kwargs):
    args = {"sample_fps": 3, **kwargs}
    with pytest.raises(ValueError):
        extract_frames(videos["mjpg-avi"], tmp_path / "v.parquet", **args)
    assert not (tmp_path / "v.parquet").exists()


class SpyCapture:
    """Wraps a real capture and counts calls; optionally overrides properties."""

    def __init__(self, cap, props=None):
        self.cap, self.props, self.grabs, self.retrieves = cap, props or {}, 0, 0

    def isOpened(self):
        return self.cap.isOpened()

    def get(self, prop):
        return self.props.get(prop, self.cap.get(prop))

    def grab(self):
        self.grabs += 1
        return self.cap.grab()

    def retrieve(self):
        self.retrieves += 1
        return self.cap.retrieve()

    def read(self):  # extract_frames must not use read() (it converts every frame)
        raise AssertionError("read() converts every frame; use grab()/retrieve()")

    def release(self):
        self.cap.release()


def test_skipped_frames_are_not_retrieved(videos, tmp_path, monkeypatch):
    spies = []
    real = video_mod._open_capture

    def spy_open(path):
        spies.append(SpyCapture(real(path)))
        return spies[-1]

    monkeypatch.setattr(video_mod, "_open_capture", spy_open)
    summary = extract_frames(videos["mp4v-mp4"], tmp_path / "v.parquet", sample_fps=1)
    assert summary.n_frames == 4
    assert spies[0].retrieves == 4
    assert spies[0].grabs == N_FRAMES + 1  # every frame, then the failing grab at the end


def test_progress_is_logged(tmp_path, caplog):
    path = write_video(tmp_path / "long.avi", "MJPG", n=230, w=32, h=32)
    with caplog.at_level(logging.INFO, logger="hoi.frames"):
        extract_frames(path, tmp_path / "v.parquet", sample_fps=2)
    progress = [r.getMessage() for r in caplog.records if "decoded" in r.getMessage()]
    assert len(progress) == 2 and "decoded 100/230" in progress[0] and "decoded 200/230" in progress[1]
    assert any("wrote 46 of 230 frames" in r.getMessage() for r in caplog.records)


def test_decode_jpeg_is_rgb():
    rgb = np.zeros((16, 24, 3), np.uint8)
    rgb[..., 0] = 250  # pure red in RGB
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    out = decode_jpeg(buf.tobytes())
    assert out.shape == (16, 24, 3) and out.dtype == np.uint8
    assert out[..., 0].mean() > 240 and out[..., 2].mean() < 10
    with pytest.raises(ValueError, match="JPEG"):
        decode_jpeg(b"not a jpeg")
    with pytest.raises(ValueError, match="JPEG"):
        decode_jpeg(b"")


def test_read_frames_rejects_other_tables(tmp_path):
    other = tmp_path / "x.parquet"
    write_table(other, {"a": np.arange(3)}, schema="annotations", version=1)
    with pytest.raises(SchemaError, match="x.parquet"):
        read_frames(other)
    with pytest.raises(SchemaError, match="missing.parquet"):
        read_frames(tmp_path / "missing.parquet")


# --- broken videos ----------------------------------------------------------------------------------------------


def _truncate(src, dst, fraction=0.5):
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * fraction)])
    return dst


def _write(path, data: bytes):
    path.write_bytes(data)
    return path


def _mkdir(path):
    path.mkdir()
    return path


BROKEN = {  # name -> (make(src_dir, videos) -> path, what the message must say)
    "missing": (lambda d, v: d / "nope.mp4", "no such file"),
    "empty": (lambda d, v: _write(d / "empty.mp4", b""), "empty file (0 bytes)"),
    "directory": (lambda d, v: _mkdir(d / "dir.mp4"), "no numbered frame images"),  # a folder of frames, empty
    "random-bytes": (
        lambda d, v: _write(d / "rand.mp4", np.random.default_rng(1).bytes(20000)),
        "not a readable video",
    ),
    "text": (lambda d, v: _write(d / "notes.txt", b"hello\n" * 500), "text file"),
    "text-as-mp4": (lambda d, v: _write(d / "notes.mp4", "h\u00e9llo w\u00f6rld\n".encode() * 500), "text file"),
    "mp4-half": (lambda d, v: _truncate(v["mp4v-mp4"], d / "half.mp4"), "truncated"),
    "avi-half": (lambda d, v: _truncate(v["mjpg-avi"], d / "half.avi"), "truncated"),
    "avi-no-frames": (lambda d, v: write_video(d / "noframes.avi", "MJPG", n=0), "zero frames"),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_broken_video_raises_and_writes_nothing(case, videos, tmp_path):
    make, what = BROKEN[case]
    src_dir = tmp_path / "src"
    src_dir.mkdir()
    path = make(src_dir, videos)
    out_dir = tmp_path / "frames" / "cat"
    out = out_dir / "v.parquet"
    with pytest.raises(VideoError) as exc:
        extract_frames(path, out, sample_fps=3)
    msg = str(exc.value)
    assert str(path) in msg, msg
    assert what in msg, msg
    assert isinstance(exc.value, ValueError)
    assert not out.exists()
    assert not out_dir.exists() or not any(out_dir.iterdir()), "partial output left behind"


def test_truncated_avi_reports_both_counts(videos, tmp_path):
    path = _truncate(videos["mjpg-avi"], tmp_path / "half.avi")
    with pytest.raises(VideoError, match=rf"decoded (\d+) of the {N_FRAMES} frames") as exc:
        extract_frames(path, tmp_path / "v.parquet", sample_fps=3)
    decoded = int(exc.value.args[0].split("decoded ")[1].split()[0])
    assert 0 < decoded < 0.9 * N_FRAMES


def test_slightly_short_video_is_accepted(videos, tmp_path):
    # 92% of the bytes still decodes >= 90% of the claimed frames: accepted, with the decoded count reported
    path = _truncate(videos["mjpg-avi"], tmp_path / "short.avi", fraction=0.92)
    summary = extract_frames(path, tmp_path / "v.parquet", sample_fps=10)
    assert 0.9 * N_FRAMES <= summary.source_frame_count < N_FRAMES
    assert read_frames(tmp_path / "v.parquet").frame_id.tolist() == list(range(summary.source_frame_count))


def test_text_art_codec_is_rejected(tmp_path, monkeypatch):
    # FFmpeg's tty demuxer opens text (.txt, .ans, .nfo) as a 640x400 "video"; the text sniff catches plain text
    # before OpenCV sees it, and the codec check catches what the sniff lets through (here: a NUL byte up front)
    path = tmp_path / "art.ans"
    path.write_bytes(b"\x00" + b"hello\n" * 500)
    with pytest.raises(VideoError, match="text art") as exc:
        extract_frames(path, tmp_path / "v.parquet", sample_fps=3)
    assert str(path) in str(exc.value) and not (tmp_path / "v.parquet").exists()


@pytest.mark.parametrize("fps", [0.0, float("nan"), -5.0, float("inf")])
def test_bad_frame_rate(videos, tmp_path, monkeypatch, fps):
    real = video_mod._open_capture
    monkeypatch.setattr(video_mod, "_open_capture", lambda p: SpyCapture(real(p), {cv2.CAP_PROP_FPS: fps}))
    with pytest.raises(VideoError, match="frame rate") as exc:
        extract_frames(videos["mjpg-avi"], tmp_path / "v.parquet", sample_fps=3)
    assert str(videos["mjpg-avi"]) in str(exc.value)
    assert not (tmp_path / "v.parquet").exists()


def test_claims_frames_but_decodes_none(videos, tmp_path, monkeypatch):
    real = video_mod._open_capture

    class NoFrames(SpyCapture):
        def grab(self):
            return False

    monkeypatch.setattr(video_mod, "_open_capture", lambda p: NoFrames(real(p)))
    with pytest.raises(VideoError, match=rf"decoded no frame although the container claims {N_FRAMES}"):
        extract_frames(videos["mjpg-avi"], tmp_path / "v.parquet", sample_fps=3)
    assert not (tmp_path / "v.parquet").exists()


def test_a_folder_of_numbered_frames_is_a_video(tmp_path):
    """A release's frames (numbered JPEGs, already sampled): every image kept, its number the frame id, the JPEG
    bytes stored unchanged; an empty folder or a broken image is a clear error."""
    from hoi.frames.video import IMAGE_FOLDER_FPS

    rng = np.random.default_rng(0)
    folder = tmp_path / "images_temp/0007"
    folder.mkdir(parents=True)
    images = {}
    for fid in (30, 0, 12):
        img = rng.integers(0, 255, (24, 32, 3), dtype=np.uint8)
        cv2.imwrite(str(folder / f"{fid:06d}.jpg"), img)
        images[fid] = (folder / f"{fid:06d}.jpg").read_bytes()
    cv2.imwrite(str(folder / "000045.png"), rng.integers(0, 255, (24, 32, 3), dtype=np.uint8))
    (folder / "notes.txt").write_text("not a frame")
    summary = extract_frames(folder, tmp_path / "f.parquet", sample_fps=3)
    fr = read_frames(tmp_path / "f.parquet")
    assert fr.frame_id.tolist() == [0, 12, 30, 45] and summary.n_frames == 4
    np.testing.assert_allclose(fr.timestamp, fr.frame_id / IMAGE_FOLDER_FPS)
    assert [fr.jpeg[i] for i in range(3)] == [images[0], images[12], images[30]]
    assert decode_jpeg(fr.jpeg[3]).shape == (24, 32, 3) and (fr.width == 32).all()
    (folder / "000050.jpg").write_bytes(b"\xff\xd8 broken")
    with pytest.raises(VideoError, match="000050.jpg: not a readable image"):
        extract_frames(folder, tmp_path / "g.parquet", sample_fps=3)
    (tmp_path / "empty").mkdir()
    with pytest.raises(VideoError, match="no numbered frame images"):
        extract_frames(tmp_path / "empty", tmp_path / "h.parquet", sample_fps=3)
    assert not (tmp_path / "g.parquet").exists()


def test_a_frame_list_is_a_video(tmp_path):
    """A frame list (BEHAVE's per-Kinect images in their frame folders): the listed images in order, each id its
    frame id, JPEG bytes unchanged, relative paths against the list; a missing image, a bad id or an unsorted list
    is a clear error naming the list or the image."""
    from hoi.frames.video import IMAGE_FOLDER_FPS

    rng = np.random.default_rng(1)
    images = {}
    for fid in (90, 120, 150):
        d = tmp_path / "seq" / f"t{fid // 30:04d}.000"
        d.mkdir(parents=True)
        cv2.imwrite(str(d / "k1.color.jpg"), rng.integers(0, 255, (18, 24, 3), dtype=np.uint8))
        images[fid] = (d / "k1.color.jpg").read_bytes()
    lst = tmp_path / "lists" / "seq.k1.frames.csv"
    lst.parent.mkdir()
    lines = ["frame_id,path"] + [f"{fid},../seq/t{fid // 30:04d}.000/k1.color.jpg" for fid in images]
    lst.write_text("\n".join(lines) + "\n")
    summary = extract_frames(lst, tmp_path / "f.parquet", sample_fps=3)
    fr = read_frames(tmp_path / "f.parquet")
    assert fr.frame_id.tolist() == [90, 120, 150] and summary.n_frames == 3
    np.testing.assert_allclose(fr.timestamp, fr.frame_id / IMAGE_FOLDER_FPS)
    assert list(fr.jpeg) == [images[90], images[120], images[150]]
    bad = {
        "missing": (lines + ["180,../seq/t0006.000/k1.color.jpg"], "k1.color.jpg: frame 180 .* not readable"),
        "id": (lines[:1] + ["ninety,../seq/t0003.000/k1.color.jpg"], "frames.csv:2: frame_id 'ninety'"),
        "order": ([lines[0], lines[2], lines[1]], "unique and increasing"),
        "columns": (["frame,file"] + lines[1:], "columns frame_id,path"),
    }
    for name, (content, match) in bad.items():
        p = tmp_path / "lists" / f"{name}.frames.csv"
        p.write_text("\n".join(content) + "\n")
        with pytest.raises(VideoError, match=match):
            extract_frames(p, tmp_path / f"{name}.parquet", sample_fps=3)
        assert not (tmp_path / f"{name}.parquet").exists()
