"""``make test-labelstudio``: one object-pose review round against a real Label Studio server (conftest.py), as an
annotator would run it: a project with the review config and Uncertainty sampling, a round of frames with the
model's clicks as predictions of different confidences, the frames served least confident first, some accepted
(the prediction's clicks, verdict correct) and some corrected (clicks moved, deleted, added; verdict wrong), the
JSON export read back to pixels and part labels. Skipped unless ``HOI_LABEL_STUDIO`` names the executable."""

import os

import numpy as np
import pytest
import requests

from hoi.review.labelstudio import LabelStudioClient, LabelStudioError
from hoi.review.tasks import ReviewItem, choice_item, keypoint_item, label_config, read_export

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
