"""``make test-labelstudio``: one object-pose review round against a real Label Studio server (conftest.py), as an
annotator would run it: a project with the review config and Uncertainty sampling, a round of frames with the
model's clicks as predictions of different confidences, the frames served least confident first, some accepted
(the prediction's clicks, verdict correct) and some corrected (clicks moved, deleted, added; verdict wrong), the
JSON export read back to pixels and part labels; a loop round as the workflow writes it, in the outline and in the
keypoints click protocol (the keypoint sheet shown on every task). Skipped unless ``HOI_LABEL_STUDIO`` names the
executable."""

import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import requests

from hoi.review.labelstudio import LabelStudioClient, LabelStudioError
from hoi.review.tasks import VERDICT, ReviewItem, choice_item, keypoint_item, label_config, read_export

pytestmark = [
    pytest.mark.skipif(
        not os.environ.get("HOI_LABEL_STUDIO"),
        reason="a real Label Studio server test: make test-labelstudio (HOI_LABEL_STUDIO)",
    ),
    pytest.mark.slow,
]

PARTS = ["head", "neck & body", 'tail "end"']
MODEL = "pose-r1"
NAN = [np.nan, np.nan, -1]


def _items(server) -> list[ReviewItem]:
    (a, (wa, ha)), (b, (wb, hb)) = server.sizes.items()
    url = lambda name: f"/data/local-files/?d=frames/{name}"
    rows = {
        "v001/000010": (a, wa, ha, 0.8, [[10.25, 20.5, 0], [31.3, 40.7, 1], [50.01, 12.99, 2], NAN]),
        "v001/000020": (a, wa, ha, 0.2, [[11.0, 21.0, 0], [33.3, 41.1, 2], NAN, NAN]),
        "v002/000010": (b, wb, hb, 0.6, [[0.0, 0.0, 1], [80.0, 60.0, 2], [40.123, 30.456, 0], NAN]),
        "v002/000020": (b, wb, hb, 0.4, [[7.77, 55.55, 2], [66.6, 3.3, 1], NAN, NAN]),
    }
    return [
        ReviewItem(key, url(name), url(name), w, h, np.array(clicks, float), score, MODEL)
        for key, (name, w, h, score, clicks) in rows.items()
    ]


def test_a_review_round_on_a_real_server(label_studio):
    server = label_studio
    client = LabelStudioClient(server.url, server.token)
    assert client.health()
    items = _items(server)
    by_key = {it.key: it for it in items}

    config = label_config(PARTS)
    pid = client.create_project("hoi review test", config, sampling="Uncertainty sampling", model_version=MODEL)
    project = client.project(pid)
    assert project["sampling"] == "Uncertainty sampling" and project["model_version"] == MODEL
    assert project["parsed_label_config"]["clicks"]["labels"] == PARTS
    client.add_local_storage(pid, server.frames)

    ids = client.import_round(pid, items, PARTS)
    assert len(ids) == len(items) == len(set(ids))
    tasks = {t["id"]: t for t in client.tasks(pid, page_size=3)}  # 2 pages
    assert sorted(tasks) == sorted(ids)
    for task_id, item in zip(ids, items):
        task = tasks[task_id]
        assert task["data"]["key"] == item.key
        (pred,) = task["predictions"]
        assert pred["model_version"] == MODEL and pred["score"] == pytest.approx(item.score)
        assert len(pred["result"]) == int((item.clicks[:, 2] >= 0).sum())

    # the frames are served to the annotator (Local Files storage under the document root)
    name = next(iter(server.sizes))
    r = requests.get(server.url + items[0].image, headers={"Authorization": f"Token {server.token}"}, timeout=30)
    assert r.status_code == 200 and r.content == (server.frames / name).read_bytes()

    # annotate as a person would, in the order the server hands the tasks out
    accept = {"v001/000010", "v002/000020"}
    expected = {}
    served = []
    while (task := client.next_task(pid)) is not None:
        key = task["data"]["key"]
        served.append(key)
        assert len(served) <= len(items), served
        item = by_key[key]
        (pred,) = task["predictions"]
        W, H = item.width, item.height
        valid = item.clicks[item.clicks[:, 2] >= 0]
        if key in accept:
            result = [dict(r) for r in pred["result"]] + [choice_item("correct", "verdict")]
            expected[key] = ("correct", valid)
        else:  # move the first click, delete the last, add one
            moved = valid.copy()
            moved[0, :2] = np.clip(moved[0, :2] + [3.3, -2.7], 0, [W, H])
            moved = np.vstack([moved[:-1], [[W / 3, H / 7, 2]]])
            result = [keypoint_item(u, v, PARTS[int(p)], W, H, id=f"k{j}") for j, (u, v, p) in enumerate(moved)] + [
                choice_item("wrong", "verdict")
            ]
            expected[key] = ("wrong", moved)
        client.annotate(task["id"], result, lead_time=2.5, parent_prediction=pred["id"])
    assert served == sorted(by_key, key=lambda k: by_key[k].score), "Uncertainty sampling: lowest score first"

    export = client.export(pid)
    assert len(export) == len(items)
    answers = read_export(export, PARTS)
    assert sorted(a.key for a in answers) == sorted(expected)
    user_ids = {a.annotator for a in answers}
    assert len(user_ids) == 1 and isinstance(user_ids.pop(), int)
    for a in answers:
        verdict, clicks = expected[a.key]
        assert a.verdict == verdict and not a.cancelled
        assert a.clicks.shape == clicks.shape
        np.testing.assert_allclose(a.clicks[:, :2], clicks[:, :2], atol=0.01, rtol=0)
        np.testing.assert_array_equal(a.clicks[:, 2], clicks[:, 2])  # the part labels

    # errors name the method, the path and the status, never the token
    with pytest.raises(LabelStudioError) as e:
        client.project(pid + 1000)
    assert e.value.status == 404 and e.value.method == "GET" and f"/api/projects/{pid + 1000}/" in str(e.value)
    assert server.token not in str(e.value)
    with pytest.raises(LabelStudioError) as e:
        LabelStudioClient(server.url, "wrong-" + server.token).project(pid)
    assert e.value.status == 401 and "wrong-" not in str(e.value)


def _frames_table(path, images):
    from hoi.io import write_table
    from hoi.tables.frames import encode_jpeg

    cols = {
        "frame_id": np.arange(len(images), dtype=np.int64),
        "timestamp": np.arange(len(images), dtype=np.float64),
        "width": np.full(len(images), images[0].shape[1], np.int32),
        "height": np.full(len(images), images[0].shape[0], np.int32),
        "jpeg": [encode_jpeg(im[..., ::-1].copy()) for im in images],
    }
    meta = {"source": "test", "source_fps": 1.0, "source_frame_count": len(images), "sample_fps": 1.0}
    write_table(path, cols, "frames", 1, meta)


def test_a_loop_round_through_label_studio(label_studio, tmp_path):
    """A loop round as the workflow writes it (hoi.review.rounds), pushed to the server, reviewed as a person would
    (one frame accepted, one corrected, one skipped), pulled and read back as the round's answers; the same round
    written with the keypoints click protocol is imported with the keypoint sheet in every task, served."""
    from hoi.geometry.camera import annotation_intrinsics
    from hoi.objects import load_template
    from hoi.objpose.outline import outline_clicks
    from hoi.objpose.predict import render_labels
    from hoi.objpose.protocol import ClickProtocol
    from hoi.review.__main__ import pull_export, push_round
    from hoi.review.rounds import answers_from_export, write_labelstudio_round
    from hoi.tables import loop as lt

    server = label_studio
    tpl = load_template("skateboard")
    W = H = 96
    K = annotation_intrinsics(W, H, 55.0)
    rng = np.random.default_rng(0)
    R = np.stack([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(3)])
    R *= np.sign(np.linalg.det(R))[:, None, None]
    t = np.array([[0.0, 0.0, 2.5], [0.1, 0.0, 2.8], [-0.1, 0.05, 3.0]])
    labels = [render_labels(tpl, R[i], t[i], K, W, H) for i in range(3)]
    clicks = np.stack([outline_clicks(lb, len(tpl.part_names), max_clicks=12, min_part_px=4) for lb in labels])
    images = [np.full((H, W, 3), 90 + 40 * i, np.uint8) for i in range(3)]
    frames = tmp_path / "frames.parquet"
    _frames_table(frames, images)
    tasks = {
        "video": ["v000"] * 3,
        "frame_id": np.arange(3, dtype=np.int64),
        "kind": ["review"] * 3,
        "score": np.array([0.8, 0.2, 0.5]),
        "R": R,
        "t": t,
        "K": np.tile(K, (3, 1)),
        "clicks": clicks,
    }
    tasks_path = tmp_path / "r1.tasks.parquet"
    lt.write(tasks_path, tasks, lt.TASKS, {"category": "skateboard", "round": 1})
    round_dir = server.files_root / "loop" / "r1"
    write_labelstudio_round("skateboard", tasks_path, {"v000": str(frames)}, round_dir, server.files_root)
    client = LabelStudioClient(server.url, server.token)
    project, ids = push_round(client, round_dir, "skateboard r1")
    assert len(ids) == 3
    assert all("reference" not in t_["data"] for t_ in client.tasks(project))  # outline: no keypoint sheet
    assert client.next_task(project)["data"]["key"] == "v000/1"  # the least confident frame first
    by_key = {t_["data"]["key"]: t_ for t_ in client.tasks(project)}
    moved = clicks[2].copy()
    moved[0, :2] += [3.25, -2.5]
    for key, verdict, c in (("v000/0", "correct", clicks[0]), ("v000/2", "wrong", moved)):
        result = [
            keypoint_item(u, v, tpl.part_names[int(p)], W, H, id=f"k{j}") for j, (u, v, p) in enumerate(c) if p >= 0
        ]
        client.annotate(by_key[key]["id"], [*result, choice_item(verdict, VERDICT)])
    out = tmp_path / "export.json"
    pull_export(client, project, out)
    with pytest.raises(ValueError, match="1 of the round's 3 tasks are not annotated yet"):
        answers_from_export("skateboard", str(out), tasks_path, tmp_path / "early.parquet")
    client.annotate(by_key["v000/1"]["id"], [], was_cancelled=True)
    pull_export(client, project, out)
    answers_path = tmp_path / "answers.parquet"
    answers_from_export("skateboard", str(out), tasks_path, answers_path)
    ans, _ = lt.read(answers_path, lt.ANSWERS)
    assert list(ans["verdict"]) == ["correct", "wrong", "wrong"]  # a skipped review counts as wrong
    assert not np.isfinite(ans["clicks"][0][:, 0]).any() and not np.isfinite(ans["clicks"][1][:, 0]).any()
    got = ans["clicks"][2]
    valid = moved[:, 2] >= 0
    np.testing.assert_allclose(got[: valid.sum()], moved[valid], atol=0.01)  # the correction, to 0.01 px

    # the keypoints protocol: the server takes the config with the sheet (a read-only Image) and every task names it
    kp_dir = server.files_root / "loop" / "r1-keypoints"
    protocol = ClickProtocol.from_settings({"protocol": "keypoints", "per_part": 6})
    write_labelstudio_round("skateboard", tasks_path, {"v000": str(frames)}, kp_dir, server.files_root, protocol)
    sheet = kp_dir / "images" / "keypoints.png"
    url = f"/data/local-files/?d={sheet.relative_to(server.files_root).as_posix()}"
    kp_project, kp_ids = push_round(client, kp_dir, "skateboard r1 keypoints")
    assert len(kp_ids) == 3
    config = ET.fromstring(client.project(kp_project)["label_config"])
    assert {e.get("name"): e.get("value") for e in config.iter("Image")}["reference"] == "$reference"
    kp_tasks = client.tasks(kp_project)
    assert sorted(t_["data"]["key"] for t_ in kp_tasks) == ["v000/0", "v000/1", "v000/2"]
    assert [t_["data"]["reference"] for t_ in kp_tasks] == [url] * 3
    r = requests.get(server.url + url, headers={"Authorization": f"Token {server.token}"}, timeout=30)
    assert r.status_code == 200 and r.content == sheet.read_bytes()  # the sheet is served to the person
