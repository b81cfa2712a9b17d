"""The input contract (hoi.tables): the manifest, reading per-video tables, the correspondence codec."""

import numpy as np
import pytest

from hoi.io import SchemaError, write_table
from hoi.tables import (
    VideoEntry,
    by_video,
    decode_correspondence,
    encode_correspondence,
    gather_rows,
    read_concat,
    read_manifest,
    read_videos,
    write_manifest,
)


def test_manifest_round_trip_with_relative_paths(tmp_path):
    (tmp_path / "clips").mkdir()
    entries = [
        VideoEntry("cello", "a", str(tmp_path / "clips/a.mp4"), "train", str(tmp_path / "det.parquet")),
        VideoEntry("cello", "b", "/elsewhere/b.mp4", "test", str(tmp_path / "det.parquet"), str(tmp_path / "t.pq")),
        VideoEntry("violin", "a", str(tmp_path / "clips/va.mp4"), "test"),
    ]
    write_manifest(tmp_path / "m.csv", entries)
    text = (tmp_path / "m.csv").read_text().splitlines()
    assert text[0] == "category,video,path,split,detections,truth"
    assert text[1] == "cello,a,clips/a.mp4,train,det.parquet," and text[2].split(",")[2] == "/elsewhere/b.mp4"
    m = read_manifest(tmp_path / "m.csv", ["cello", "violin"])
    assert [m.entry(e.category, e.video) for e in entries] == entries
    assert m["cello"] == {"a": "train", "b": "test"} and m["sofa"] == {}
    only = read_manifest(tmp_path / "m.csv", ["violin"])  # other categories' rows are ignored
    assert set(only.entries) == {"violin"} and only.entry("violin", "a").detections is None


@pytest.mark.parametrize(
    "rows, message",
    [
        ("category,video,path\ncello,a,a.mp4\n", r"lacks columns \['split'\]"),
        ("category,video,path,split\ncello,a,a.mp4,val\n", r"m.csv:2: split must be one of"),
        ("category,video,path,split\ncello,a,a.mp4,train\ncello,a,b.mp4,test\n", r"m.csv:3: duplicate video cello/a"),
        ("category,video,path,split\ncello,a b,a.mp4,train\n", r"m.csv:2: video id 'a b'"),
        ("category,video,path,split\ncello,a,,train\n", r"m.csv:2: cello/a has an empty 'path'"),
    ],
)
def test_a_bad_manifest_names_the_file_and_line(tmp_path, rows, message):
    (tmp_path / "m.csv").write_text(rows)
    with pytest.raises(ValueError, match=message):
        read_manifest(tmp_path / "m.csv", ["cello"])
    with pytest.raises(FileNotFoundError, match="manifest not found"):
        read_manifest(tmp_path / "none.csv", ["cello"])


def _table(path, videos, frames, seed=0):
    rng = np.random.default_rng(seed)
    vid = [v for v in videos for _ in range(frames)]
    fid = np.tile(np.arange(frames)[::-1], len(videos))  # frames stored out of order
    cols = {
        "video": vid,
        "frame_id": fid,
        "x": rng.normal(size=(len(vid), 2, 3)),
        "tag": [f"t{i}" for i in range(len(vid))],
    }
    write_table(path, cols, "truth", 1)
    return cols


def test_gather_rows_matches_a_naive_lookup_across_shared_and_separate_files(tmp_path):
    shared = _table(tmp_path / "shared.parquet", ["a", "b"], 4, seed=1)
    own = _table(tmp_path / "c.parquet", ["c"], 3, seed=2)
    paths = {"a": tmp_path / "shared.parquet", "b": tmp_path / "shared.parquet", "c": tmp_path / "c.parquet"}
    rng = np.random.default_rng(0)
    video = rng.choice(["a", "b", "c"], 12)
    frame = np.array([rng.integers(3 if v == "c" else 4) for v in video])
    got = gather_rows(paths, "truth", video, frame, ["x", "tag"])
    for i, (v, f) in enumerate(zip(video, frame)):  # the naive lookup: scan the video's table for the frame
        t = own if v == "c" else shared
        j = next(j for j in range(len(t["video"])) if t["video"][j] == v and t["frame_id"][j] == f)
        np.testing.assert_array_equal(got["x"][i], t["x"][j])
        assert got["tag"][i] == t["tag"][j]
    with pytest.raises(ValueError, match=r"no truth table for the videos \['d'\]"):
        gather_rows(paths, "truth", ["d"], [0], ["x"])
    with pytest.raises(ValueError, match="no rows for video 'a' frames \\[9\\]"):
        gather_rows(paths, "truth", ["a"], [9], ["x"])


def test_read_videos_reads_a_shared_table_once_and_names_missing_videos(tmp_path, monkeypatch):
    import hoi.tables.select as select

    _table(tmp_path / "shared.parquet", ["a", "b"], 2)
    calls = []
    real = select.read_table
    monkeypatch.setattr(select, "read_table", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    out = read_videos({"a": tmp_path / "shared.parquet", "b": tmp_path / "shared.parquet"}, "truth")
    assert len(calls) == 1 and [len(out[v]["video"]) for v in "ab"] == [2, 2]
    assert set(out["b"]["video"]) == {"b"}
    both = read_concat({"b": tmp_path / "shared.parquet", "a": tmp_path / "shared.parquet"}, "truth")
    assert both["video"] == ["b", "b", "a", "a"] and both["x"].shape == (4, 2, 3)
    with pytest.raises(SchemaError, match="no rows for video 'z'"):
        read_videos({"z": tmp_path / "shared.parquet"}, "truth")
    with pytest.raises(SchemaError, match="is a 'truth' table, expected 'detections'"):
        read_videos({"a": tmp_path / "shared.parquet"}, "detections")
    assert by_video(["a", "b"], ["x", "y"]) == {"a": "x", "b": "y"} and by_video(["a"], []) == {}
    with pytest.raises(ValueError, match="1 files for 2 videos"):
        by_video(["a", "b"], ["x"])


def test_correspondence_codec_round_trip_and_bad_bytes():
    rng = np.random.default_rng(3)
    mask = rng.random((7, 9)) > 0.6
    coords = rng.normal(0, 0.3, (7, 9, 3))
    m, c = decode_correspondence(encode_correspondence(mask, coords))
    np.testing.assert_array_equal(m, mask)
    np.testing.assert_allclose(c[mask], coords[mask], atol=2e-3)  # float16 storage
    assert (c[~mask] == 0).all()
    with pytest.raises(ValueError, match="not a correspondence map"):
        decode_correspondence(b"garbage")
    with pytest.raises(ValueError, match=r"coords \(H, W, 3\)"):
        encode_correspondence(mask, coords[:, :, :2])


def test_imports_point_one_way():
    """No stage imports a producer (hoi.synth, hoi.data); the contracts (hoi.tables) import only hoi.io, except
    :func:`hoi.tables.truth.true_items`, which imports hoi.geometry (torch) inside the function."""
    import ast
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "src/hoi"

    def imports(path):
        out = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                out.add(node.module)
            elif isinstance(node, ast.Import):
                out.update(a.name for a in node.names)
        return {m for m in out if m.startswith("hoi")}

    stages = ("frames", "annotate", "occlusion", "knn", "flow", "fit", "metrics", "viz")
    for stage in stages:
        for f in (src / stage).rglob("*.py"):
            bad = {m for m in imports(f) if m.startswith(("hoi.synth", "hoi.data"))}
            assert not bad, (f, bad)
    for f in (src / "tables").rglob("*.py"):
        allowed = ("hoi.tables", "hoi.io", "hoi.geometry") if f.name == "truth.py" else ("hoi.tables", "hoi.io")
        assert {m for m in imports(f) if not m.startswith(allowed)} == set(), f
    top = {n.module for n in ast.parse((src / "tables/truth.py").read_text()).body if isinstance(n, ast.ImportFrom)}
    assert "hoi.geometry" not in top  # only inside true_items: importing hoi.tables stays torch-free
