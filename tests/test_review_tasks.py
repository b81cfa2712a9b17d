"""hoi.review without a server: review items to Label Studio tasks, a hand-made export (built as Label Studio
builds one) back to pixels and part labels, the label config, bad inputs, and the REST client's configuration
and errors (against a stub HTTP server). The real-server round is tests/labelstudio (make test-labelstudio)."""

import http.server
import json
import threading
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from hoi.review.labelstudio import LabelStudioClient, LabelStudioError, client_from_env
from hoi.review.tasks import (
    ReviewAnswer,
    ReviewItem,
    annotations_of,
    choice_item,
    choice_of,
    keypoint_item,
    label_config,
    read_export,
    round_tasks,
    write_round,
)

PARTS = ["head", "neck & body", 'tail "end" <3>']
NAN = [np.nan, np.nan, -1]


def _items():
    return [
        ReviewItem(
            "v003/000040",
            "/data/local-files/?d=cello/v003_000040.png",
            "/data/local-files/?d=cello/v003_000040_pose.png",
            256,
            192,
            np.array([[102.4, 57.6, 0], [10.01, 180.37, 2], [255.5, 0.5, 1], NAN, NAN]),
            0.41,
            "pose-r1",
        ),
        ReviewItem(
            "v003/000050", "a.png", "a_pose.png", 640, 480, np.array([[0.0, 0.0, 1], [640, 480, 2]]), 0.9, "pose-r1"
        ),
        ReviewItem("v004/000010", "b.png", "", 100, 50, np.array([[33.333, 16.667, 0]]), 0.05, "pose-r1"),
        ReviewItem("v004/000020", "c.png", "c_pose.png", 100, 50, np.array([[50, 25, 1]]), 0.5, "pose-r1"),
        ReviewItem("v004/000030", "d.png", "d_pose.png", 100, 50, np.array([[5, 5, 0]]), 0.7, "pose-r1"),
    ]


def _annotation(ident, result, *, cancelled=False, at="2026-01-02T10:00:00.000000Z", by=1):
    """An annotation as Label Studio 1.23's JSON export writes it."""
    return {
        "id": ident,
        "completed_by": by,
        "result": result,
        "was_cancelled": cancelled,
        "ground_truth": False,
        "created_at": at,
        "updated_at": at,
        "lead_time": 4.2,
        "prediction": {},
        "result_count": len(result),
        "task": None,
        "project": 1,
        "parent_prediction": None,
    }


def _export(tasks):
    """The JSON export of a project whose tasks were imported from ``tasks`` (``round_tasks``' output) and then
    annotated: task 0 accepted (the prediction's result copied, verdict correct); task 1 corrected (a click moved,
    one deleted, one added, verdict wrong); task 2 skipped (cancelled); task 3 not annotated; task 4 annotated
    twice (the later annotation counts, whatever the ids), then skipped by another annotator."""

    def to_pct(u, v, W, H):
        return {"x": 100 * u / W, "y": 100 * v / H}

    out = []
    for i, t in enumerate(tasks):
        pred = t["predictions"][0]["result"]
        task = {"id": 100 + i, "data": dict(t["data"]), "predictions": [200 + i], "annotations": [], "drafts": []}
        if i == 0:
            task["annotations"] = [
                _annotation(1, [dict(r) for r in pred] + [choice_item("correct", "verdict", id="v")])
            ]
        elif i == 1:
            moved = json.loads(json.dumps(pred[0]))
            moved["value"].update(to_pct(12.34, 5.67, 640, 480))  # the annotator dragged the first click
            added = keypoint_item(320.5, 240.25, PARTS[0], 640, 480, id="new")
            task["annotations"] = [_annotation(2, [moved, added, choice_item("wrong", "verdict", id="v")], by=3)]
        elif i == 2:
            task["annotations"] = [_annotation(3, [], cancelled=True)]
        elif i == 4:
            early = [keypoint_item(1, 1, PARTS[1], 100, 50), choice_item("wrong", "verdict")]
            late = [keypoint_item(7.5, 8.25, PARTS[2], 100, 50), choice_item("correct", "verdict")]
            task["annotations"] = [
                _annotation(9, early, at="2026-01-02T10:00:00.000000Z"),
                _annotation(5, late, at="2026-01-02T11:30:00.000000Z"),
                _annotation(11, [], cancelled=True, at="2026-01-03T09:00:00Z", by=2),
            ]
        out.append(task)
    return out


def test_round_tasks_are_label_studio_imports_with_percent_keypoints():
    tasks = round_tasks(_items(), PARTS)
    assert len(tasks) == 5
    t = tasks[0]
    assert t["data"] == {
        "image": "/data/local-files/?d=cello/v003_000040.png",
        "overlay": "/data/local-files/?d=cello/v003_000040_pose.png",
        "key": "v003/000040",
    }
    assert "overlay" not in tasks[2]["data"]  # an item without an overlay
    (pred,) = t["predictions"]
    assert pred["model_version"] == "pose-r1" and pred["score"] == 0.41
    assert len(pred["result"]) == 3  # the padding rows are left out
    k = pred["result"][0]
    assert k["type"] == "keypointlabels" and k["from_name"] == "clicks" and k["to_name"] == "image"
    assert (k["original_width"], k["original_height"], k["image_rotation"]) == (256, 192, 0)
    assert k["value"]["keypointlabels"] == ["head"] and k["value"]["width"] > 0
    # x = 100 u / W, y = 100 v / H: 102.4 px of 256 is 40 %, 57.6 px of 192 is 30 %
    assert k["value"]["x"] == pytest.approx(40.0) and k["value"]["y"] == pytest.approx(30.0)
    for r, (u, v, part) in zip(pred["result"], _items()[0].clicks[:3]):
        assert r["value"]["x"] == pytest.approx(100 * u / 256) and r["value"]["y"] == pytest.approx(100 * v / 192)
        assert r["value"]["keypointlabels"] == [PARTS[int(part)]]
    assert len({r["id"] for r in pred["result"]}) == 3
    json.dumps(tasks, allow_nan=False)  # valid JSON


def test_an_export_reads_back_to_pixels_part_labels_and_verdicts(tmp_path):
    items = _items()
    path = tmp_path / "round" / "r1.json"
    xml = write_round(path, items, PARTS)
    assert xml == path.with_suffix(".xml") and ET.fromstring(xml.read_text()).tag == "View"
    assert sorted(p.name for p in path.parent.iterdir()) == ["r1.json", "r1.xml"]  # no temporary left
    tasks = json.loads(path.read_text())
    assert tasks == round_tasks(items, PARTS)

    export = tmp_path / "export.json"
    export.write_text(json.dumps(_export(tasks)))
    answers = read_export(export, PARTS)
    assert read_export(json.loads(export.read_text()), PARTS) == answers  # a path or the parsed list
    by_key = {a.key: a for a in answers}
    assert [a.key for a in answers] == ["v003/000040", "v003/000050", "v004/000010", "v004/000030"]  # 3: none

    accepted = by_key["v003/000040"]
    assert accepted.verdict == "correct" and not accepted.cancelled and accepted.annotator == 1
    assert (accepted.task_id, accepted.annotation_id) == (100, 1)
    np.testing.assert_allclose(accepted.clicks, items[0].clicks[:3], atol=0.01, rtol=0)
    np.testing.assert_array_equal(accepted.clicks[:, 2], [0, 2, 1])

    corrected = by_key["v003/000050"]
    assert corrected.verdict == "wrong" and corrected.annotator == 3
    np.testing.assert_allclose(corrected.clicks, [[12.34, 5.67, 1], [320.5, 240.25, 0]], atol=0.01, rtol=0)

    skipped = by_key["v004/000010"]
    assert skipped.cancelled and skipped.verdict == "" and skipped.clicks.shape == (0, 3)

    twice = by_key["v004/000030"]  # the later of two annotations (smaller id), not the later cancelled skip
    assert twice.annotation_id == 5 and twice.verdict == "correct"
    np.testing.assert_allclose(twice.clicks, [[7.5, 8.25, 2]], atol=0.01, rtol=0)


def test_the_pixel_round_trip_is_exact_to_a_hundredth_of_a_pixel():
    rng = np.random.default_rng(0)
    W, H = 1917, 1079
    clicks = np.column_stack([rng.uniform(0, W, 200), rng.uniform(0, H, 200), rng.integers(0, 3, 200)])
    item = ReviewItem("v/1", "i.png", "o.png", W, H, clicks, 0.5, "m")
    (task,) = round_tasks([item], PARTS)
    result = json.loads(json.dumps(task["predictions"][0]["result"]))  # through JSON, as the server keeps it
    task = {"id": 1, "data": task["data"], "annotations": [_annotation(1, result)]}
    (answer,) = read_export([task], PARTS)
    assert np.abs(answer.clicks[:, :2] - clicks[:, :2]).max() < 0.01
    np.testing.assert_array_equal(answer.clicks[:, 2], clicks[:, 2])


def test_the_generic_helpers_pick_the_latest_annotation_and_a_choice():
    task = {
        "annotations": [
            _annotation(1, [choice_item("left", "vote")], at="2026-01-01T00:00:00Z"),
            _annotation(2, [choice_item("draw", "vote")], at="2026-01-01T00:00:00Z"),  # same time: larger id
            _annotation(3, [choice_item("right", "vote")], at="2026-01-02T00:00:00Z", cancelled=True),
        ]
    }
    chosen = annotations_of(task)
    assert chosen["id"] == 2 and choice_of(chosen["result"], "vote") == "draw"
    assert choice_of(chosen["result"], "other") == ""
    assert annotations_of({"annotations": []}) is None and annotations_of({}) is None
    with pytest.raises(ValueError, match="several choices"):
        choice_of([choice_item("left", "vote"), choice_item("right", "vote")], "vote")


def test_the_label_config_is_xml_with_one_label_per_part():
    for overlay in (True, False):
        root = ET.fromstring(label_config(PARTS, overlay=overlay))
        images = {e.get("name"): e.get("value") for e in root.iter("Image")}
        assert images == ({"image": "$image", "overlay": "$overlay"} if overlay else {"image": "$image"})
        (kp,) = root.iter("KeyPointLabels")
        assert kp.get("name") == "clicks" and kp.get("toName") == "image"
        assert [lab.get("value") for lab in kp.iter("Label")] == PARTS  # escaped and parsed back
        (verdict,) = root.iter("Choices")
        assert verdict.get("name") == "verdict" and verdict.get("toName") == "image"
        assert verdict.get("required") == "true" and verdict.get("choice") == "single"
        assert [c.get("value") for c in verdict.iter("Choice")] == ["correct", "wrong"]


def test_the_label_config_shows_the_keypoint_sheet_only_with_a_reference():
    for reference in (False, True):
        for verdict in (True, False):
            root = ET.fromstring(label_config(PARTS, verdict=verdict, reference=reference))
            images = {e.get("name"): e.get("value") for e in root.iter("Image")}
            assert ("reference" in images) == reference
            if reference:
                assert images["reference"] == "$reference"
            (kp,) = root.iter("KeyPointLabels")
            assert kp.get("toName") == "image"  # the clicks go on the frame, never on the sheet
            assert not [e for e in root.iter() if e.get("toName") == "reference"]  # the sheet is read-only
            header = root.find("Header").get("value")
            assert ("keypoint of the sheet" in header) == reference and ("outline" in header) != reference
            assert ("judge the predicted pose" in header) == verdict


def test_a_round_with_a_reference_names_it_in_every_task(tmp_path):
    sheet = "/data/local-files/?d=cello/r0/labelstudio/images/keypoints.png"
    tasks = round_tasks(_items(), PARTS, reference=sheet)
    assert [t["data"]["reference"] for t in tasks] == [sheet] * len(_items())
    assert all("reference" not in t["data"] for t in round_tasks(_items(), PARTS))
    xml = write_round(tmp_path / "r.json", _items(), PARTS, reference=sheet)
    assert {e.get("name") for e in ET.fromstring(xml.read_text()).iter("Image")} == {"image", "overlay", "reference"}
    assert all(t["data"]["reference"] == sheet for t in json.loads((tmp_path / "r.json").read_text()))
    with pytest.raises(ValueError, match="reference must be"):
        round_tasks(_items(), PARTS, reference=None)


def _loop_round(tmp_path, category, n=2, size=48):
    """A round-0 click-task table of ``n`` frames of video ``v000`` and its frames table (plain grey frames)."""
    from hoi.io import write_table
    from hoi.tables import loop as lt
    from hoi.tables.frames import encode_jpeg

    images = [np.full((size, size, 3), 80 + 40 * i, np.uint8) for i in range(n)]
    frames = tmp_path / "v000.frames.parquet"
    cols = {
        "frame_id": np.arange(n, dtype=np.int64),
        "timestamp": np.arange(n, dtype=np.float64),
        "width": np.full(n, size, np.int32),
        "height": np.full(n, size, np.int32),
        "jpeg": [encode_jpeg(im) for im in images],
    }
    write_table(
        frames, cols, "frames", 1, {"source": "test", "source_fps": 1.0, "source_frame_count": n, "sample_fps": 1.0}
    )
    clicks = np.full((n, 4, 3), np.nan)
    clicks[:, :, 2] = -1
    tasks = {
        "video": ["v000"] * n,
        "frame_id": np.arange(n, dtype=np.int64),
        "kind": ["click"] * n,
        "score": np.zeros(n),
        "R": np.full((n, 3, 3), np.nan),
        "t": np.full((n, 3), np.nan),
        "K": np.tile([50.0, 50.0, size / 2, size / 2], (n, 1)),
        "clicks": clicks,
    }
    path = tmp_path / "r0.tasks.parquet"
    lt.write(path, tasks, lt.TASKS, {"category": category, "round": 0})
    return path, {"v000": str(frames)}


@pytest.mark.parametrize(
    "category, protocol, sheet",
    [
        ("skateboard", {"protocol": "keypoints", "per_part": 6}, True),
        ("cello", {"protocol": "keypoints", "per_part": 3}, True),
        ("skateboard", {"protocol": "outline", "per_part": 4}, False),
        ("skateboard", None, False),  # no protocol: the outline, as rounds were written before
        ("basketball", {"protocol": "keypoints", "per_part": 6}, False),  # a ball is clicked on its outline
    ],
)
def test_a_keypoints_round_shows_the_keypoint_sheet_beside_every_frame(tmp_path, category, protocol, sheet):
    import cv2

    from hoi.objects import load_template
    from hoi.objpose.protocol import ClickProtocol, keypoint_sheet
    from hoi.review.rounds import write_labelstudio_round

    tasks_path, frames = _loop_round(tmp_path, category)
    root = tmp_path / "results"
    out = root / "loop" / category / "r0" / "labelstudio"
    click_protocol = None if protocol is None else ClickProtocol.from_settings(protocol)
    path = write_labelstudio_round(category, tasks_path, frames, out, root, click_protocol)
    tasks = json.loads(path.read_text())
    xml = ET.fromstring((out / "tasks.xml").read_text())
    names = {e.get("name") for e in xml.iter("Image")}
    header = xml.find("Header").get("value")
    png = out / "images" / "keypoints.png"
    assert len(tasks) == 2
    if sheet:
        assert "reference" in names and "keypoint of the sheet" in header
        url = "/data/local-files/?d=" + png.relative_to(root).as_posix()
        assert [t["data"]["reference"] for t in tasks] == [url, url]
        img = cv2.imread(str(png))
        expected = keypoint_sheet(load_template(category), protocol["per_part"])
        assert img is not None and img.shape == expected.shape == (360, 1080, 3)
        np.testing.assert_array_equal(img[..., ::-1], expected)  # a PNG: the sheet exactly
    else:
        assert "reference" not in names and "outline" in header
        assert all("reference" not in t["data"] for t in tasks) and not png.exists()
    assert all((root / t["data"]["image"].split("?d=")[1]).is_file() for t in tasks)


def test_write_labelstudio_round_needs_a_click_protocol(tmp_path):
    from hoi.review.rounds import write_labelstudio_round

    tasks_path, frames = _loop_round(tmp_path, "cello", n=1)
    with pytest.raises(TypeError, match="ClickProtocol"):
        write_labelstudio_round("cello", tasks_path, frames, tmp_path / "out", tmp_path, {"protocol": "keypoints"})


@pytest.mark.parametrize(
    "names, match",
    [
        ([], "empty"),
        (["head", "head"], "unique"),
        (["head", " "], "non-empty"),
        ("head", "sequence"),
        ([" a"], "white"),
    ],
)
def test_bad_part_names(names, match):
    with pytest.raises(ValueError, match=match):
        label_config(names)


def _item(clicks, score=0.5, key="v9/000001"):
    return ReviewItem(key, "i.png", "o.png", 100, 50, np.array(clicks, float), score, "m")


@pytest.mark.parametrize(
    "item, match",
    [
        (_item([[np.nan, 3, 0]]), "click 0 is not finite"),
        (_item([[1, 2, 0], [np.inf, 3, 1]]), "click 1 is not finite"),
        (_item([[1, 2, 3]]), "part 3.0, not an index"),
        (_item([[1, 2, 0.5]]), "not an index"),
        (_item([[101, 2, 0]]), "outside the 100 x 50 image"),
        (_item([[1, -0.1, 0]]), "outside"),
        (_item([[1, 2, 0]], score=np.nan), "score"),
        (_item([[1, 2, 0]], score=1.5), "score"),
    ],
)
def test_bad_review_items_name_the_key(item, match):
    with pytest.raises(ValueError, match=match) as e:
        round_tasks([item], PARTS)
    assert "v9/000001" in str(e.value)


def test_bad_review_items_repeated_key_and_shape():
    with pytest.raises(ValueError, match="repeated"):
        round_tasks([_item([[1, 2, 0]]), _item([[1, 2, 0]])], PARTS)
    with pytest.raises(ValueError, match=r"\(M, 3\)"):
        _item([1, 2, 0])


def _one_task(result, data=None, ident=7):
    return [
        {"id": ident, "data": {"key": "v1/000001"} if data is None else data, "annotations": [_annotation(1, result)]}
    ]


def test_bad_exports_name_the_file_and_the_task(tmp_path):
    kp = keypoint_item(10, 10, "head", 100, 50)
    cases = [
        (_one_task([keypoint_item(10, 10, "nose", 100, 50)]), "unknown part label 'nose'"),
        (_one_task([kp], data={"image": "x.png"}), "no data.key"),
        (_one_task([{**kp, "original_width": None}]), "original_width"),
        (_one_task([{k: v for k, v in kp.items() if k != "original_height"}]), "original_height"),
        (_one_task([kp, choice_item("maybe", "verdict")]), "verdict 'maybe'"),
        (_one_task([choice_item("correct", "verdict"), choice_item("wrong", "verdict")]), "several choices"),
        (_one_task([kp]) + _one_task([kp], ident=8), "second answer for this key"),
        ({"not": "a list"}, "no data.key"),
    ]
    for i, (obj, match) in enumerate(cases):
        path = tmp_path / f"export{i}.json"
        path.write_text(json.dumps(obj))
        with pytest.raises(ValueError, match=match) as e:
            read_export(path, PARTS)
        assert str(path) in str(e.value), e.value
        if "key" not in match:
            assert "task 7" in str(e.value) and "v1/000001" in str(e.value)
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text('[{"id": 1, "data": ')
    with pytest.raises(ValueError, match="not a Label Studio JSON export") as e:
        read_export(corrupt, PARTS)
    assert str(corrupt) in str(e.value)
    with pytest.raises(ValueError, match="list of tasks"):
        read_export(42, PARTS)


def test_answers_and_items_are_frozen_and_compare_their_clicks():
    a = ReviewAnswer("k", "correct", [[1.0, 2.0, 0]], False, 1)
    assert a == ReviewAnswer("k", "correct", np.array([[1.0, 2.0, 0]]), False, 1)
    assert a != ReviewAnswer("k", "correct", [[1.0, 2.5, 0]], False, 1)
    assert _item([NAN]) == _item([NAN])  # padding compares equal
    with pytest.raises(ValueError):
        a.clicks[0, 0] = 5  # read-only
    with pytest.raises(AttributeError):
        a.verdict = "wrong"


def test_client_from_env_names_the_missing_variable(monkeypatch):
    monkeypatch.delenv("LABEL_STUDIO_URL", raising=False)
    monkeypatch.setenv("LABEL_STUDIO_API_KEY", "sekrit-token")
    with pytest.raises(LabelStudioError, match="LABEL_STUDIO_URL is not set"):
        client_from_env()
    monkeypatch.setenv("LABEL_STUDIO_URL", "http://127.0.0.1:9/")
    monkeypatch.setenv("LABEL_STUDIO_API_KEY", "")
    with pytest.raises(LabelStudioError, match="LABEL_STUDIO_API_KEY is not set"):
        client_from_env()
    monkeypatch.setenv("LABEL_STUDIO_API_KEY", "sekrit-token")
    client = client_from_env()
    assert client.url == "http://127.0.0.1:9" and "sekrit" not in repr(client)
    assert client.health() is False  # nothing listens there


class _Stub(http.server.BaseHTTPRequestHandler):
    """Answers like Label Studio: 401 for a wrong token (echoing it, to check the client hides it), a project, and
    the 404 of an empty queue."""

    def do_GET(self):
        auth = self.headers.get("Authorization")
        if auth != "Token good-token":
            return self._send(401, {"detail": f"Invalid token {auth}.", "status_code": 401})
        if self.path.startswith("/api/projects/1/next"):
            return self._send(404, {"detail": "There are no tasks for reviewer@example.com", "status_code": 404})
        if self.path.startswith("/api/projects/2/next"):
            return self._send(404, {"detail": "No Project matches the given query.", "status_code": 404})
        return self._send(200, {"id": 1, "title": "p"})

    def _send(self, status, body):
        data = json.dumps(body).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, *args):
        pass


@pytest.fixture
def stub_server():
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Stub)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def test_client_errors_carry_method_path_status_and_message_never_the_token(stub_server):
    with pytest.raises(LabelStudioError) as e:
        LabelStudioClient(stub_server, "bad-token-123").project(1)
    err = e.value
    assert (err.method, err.path, err.status) == ("GET", "/api/projects/1/", 401)
    assert "Invalid token" in str(err) and "bad-token-123" not in str(err) and "GET /api/projects/1/" in str(err)
    good = LabelStudioClient(stub_server, "good-token")
    assert good.project(1)["title"] == "p"
    assert good.next_task(1) is None  # an empty queue
    with pytest.raises(LabelStudioError, match="No Project"):
        good.next_task(2)  # a missing project is an error, not an empty queue
