"""The input contract (hoi.tables): the manifest, reading per-video tables, the correspondence codec."""

from pathlib import Path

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


#: the layers of docs/architecture.md, top to bottom; every package and module of hoi is in one
LAYERS = {
    "stages": {"frames", "annotate", "knn", "prior", "fit", "metrics", "loop"},
    "producers": {"synth", "data"},
    "libraries": {
        *("body", "objects", "render", "geometry", "items", "flow", "occlusion", "viz", "warmstart"),
        *("objpose", "review"),
    },
    "contracts": {"tables", "io", "config", "seeding", "tracking", "joblog", "settings", "scheduling", "progress"},
}


def _hoi_imports(path: Path, source: str | None = None) -> list[tuple[int, str]]:
    """``(line, module)`` of every import of a hoi module in a file, at the top or inside a function, relative
    imports resolved against the file's package."""
    import ast

    package = list(path.relative_to(SRC.parent).parts[:-1])  # ["hoi", <package>, ...]
    out = []
    for node in ast.walk(ast.parse(source if source is not None else path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                module = ".".join(package[: len(package) - node.level + 1] + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module == "hoi":  # ``from hoi import fit`` / ``from .. import fit``: the names are the modules
                out += [(node.lineno, f"hoi.{a.name}") for a in node.names]
            else:
                out.append((node.lineno, module))
    return [(line, m) for line, m in out if m == "hoi" or m.startswith("hoi.")]


def _layer_violations(path: Path, source: str | None = None) -> list[str]:
    """What a file of hoi imports against the layering: a stage, producer or library importing a stage (other
    than its own package), anything but a producer importing a producer, a contract importing above the contracts."""
    own = path.relative_to(SRC).parts[0].removesuffix(".py")
    layer = {p: name for name, ps in LAYERS.items() for p in ps}
    bad = []
    for line, m in _hoi_imports(path, source):
        target = m.split(".")[1] if "." in m else None
        if target is None or target == own or target not in layer:  # not a package: hoi.__version__
            continue
        where = f"{path.relative_to(SRC)}:{line} imports {m}"
        if layer[target] == "stages":
            bad.append(f"{where} (a stage; stages stand side by side and only the workflow calls them)")
        elif layer[target] == "producers" and layer[own] != "producers":
            bad.append(f"{where} (a producer; nothing reads a producer but through the tables)")
        elif layer[own] == "contracts" and layer[target] != "contracts":
            bad.append(f"{where} (the contracts import only the contracts)")
    return bad


SRC = Path(__file__).resolve().parents[1] / "src/hoi"


def test_every_package_has_a_layer_and_the_imports_point_one_way():
    """Parse every import of the library (top-level and inside functions): no stage imports another stage, no
    library or producer imports a stage, no stage or library imports a producer, and the contracts import only the
    contracts."""

    placed = set().union(*LAYERS.values())
    packages = {p.name.removesuffix(".py") for p in SRC.iterdir() if p.name != "__init__.py" and p.name != "py.typed"}
    packages -= {"__pycache__"}
    assert packages == placed, f"unplaced: {sorted(packages - placed)}, gone: {sorted(placed - packages)}"
    bad = [
        v for f in sorted(SRC.rglob("*.py")) if f.name != "__init__.py" or f.parent != SRC for v in _layer_violations(f)
    ]
    assert bad == [], "\n".join(bad)


def test_the_layering_check_finds_what_it_forbids():
    """The checker itself, on sources written for it: a stage importing a stage (also relative and inside a
    function), a library importing a producer, a contract importing a library; its own package is allowed."""
    fit = SRC / "fit/example.py"
    assert _layer_violations(fit, "def f():\n    from hoi.metrics.stage import category_metrics\n") == [
        "fit/example.py:2 imports hoi.metrics.stage (a stage; stages stand side by side and only the workflow "
        "calls them)"
    ]
    assert len(_layer_violations(SRC / "knn/example.py", "from ..prior import stage\n")) == 1
    assert len(_layer_violations(SRC / "knn/example.py", "from .. import prior\n")) == 1
    assert len(_layer_violations(SRC / "metrics/example.py", "from hoi import fit, io\n")) == 1  # io is allowed
    assert len(_layer_violations(SRC / "tables/knn.py", "import hoi.geometry\n")) == 1
    assert _layer_violations(fit, "from .optimize import fit_frames\nfrom hoi.flow import load_flow\n") == []
    assert "a producer" in _layer_violations(SRC / "flow/example.py", "import hoi.synth.world\n")[0]
    assert "only the contracts" in _layer_violations(SRC / "tables/example.py", "from hoi.body import x\n")[0]
    inside = "def f():\n    from hoi.geometry import points_to_25d\n"
    assert len(_layer_violations(SRC / "tables/truth.py", inside)) == 1  # no exception left


def test_video_of_table_inverts_video_tables(tmp_path):
    from hoi.tables import video_of_table, video_tables

    paths = video_tables(tmp_path / "annotations" / "cello" / "train", ["v000", "v031", "0004_000"])
    assert {v: video_of_table(p) for v, p in paths.items()} == {v: v for v in paths}
