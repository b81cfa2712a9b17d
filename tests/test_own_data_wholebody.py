"""COCO-WholeBody in the COCO importer (hoi.data.coco): the 22 joints against values worked out by hand, COCO-17
unchanged, a wrong keypoint count named with its file."""

import json

import numpy as np
import pytest

from hoi.data.coco import COCO17_TO_SMPL22, WHOLEBODY_PARTS, convert_coco, map_keypoints
from hoi.io import read_table
from hoi.tables import detections as det_table
from hoi.tables.joints import SMPL_JOINT_NAMES

J = {n: i for i, n in enumerate(SMPL_JOINT_NAMES)}


def _wholebody():
    """133 ``[x, y, score]`` keypoints: a person upright, mid-hips (50, 100), mid-shoulders (50, 0), mid-ears
    (50, -40), heels at y 200 and mid-toes at y 220; detector scores (not flags)."""
    kp = np.zeros((133, 3))
    kp[:, 2] = 0.99
    kp[:, :2] = np.random.default_rng(0).uniform(0, 300, (133, 2))  # the face, hands, ... (unused but the wrists)
    kp[3], kp[4] = (45, -40, 0.6), (55, -40, 0.5)  # ears
    kp[5], kp[6] = (30, 0, 0.7), (70, 0, 0.95)  # shoulders
    kp[11], kp[12] = (40, 100, 0.9), (60, 100, 0.8)  # hips
    kp[17], kp[18], kp[19] = (30, 220, 0.4), (50, 220, 0.3), (40, 200, 0.35)  # left big toe, small toe, heel
    kp[20], kp[21], kp[22] = (70, 220, 0.9), (50, 220, 0.9), (60, 200, 0.9)  # right
    return kp


def test_wholebody_gives_all_22_joints_as_worked_out_by_hand():
    kp133 = _wholebody()
    kp, conf = map_keypoints(kp133.reshape(-1).tolist(), "t")
    # by hand: H = (50, 100), S = (50, 0), S - H = (0, -100); N = H + 1.21 (S - H) = (50, -21); E = (50, -40)
    want = {
        "pelvis": ((50, 92), 0.7),  # H + 0.08 (S - H); the lowest of the hips' and shoulders' scores
        "spine1": ((50, 70), 0.7),
        "spine2": ((50, 45), 0.7),
        "spine3": ((50, 17), 0.7),
        "neck": ((50, -21), 0.7),
        "l_collar": ((50 - 0.36 * 20, -21 + 0.36 * 21), 0.7),  # N + 0.36 ((30, 0) - N) = (42.8, -13.44)
        "r_collar": ((50 + 0.36 * 20, -21 + 0.36 * 21), 0.7),
        "head": ((50, -21 - 0.38 * 19), 0.5),  # N + 0.38 (E - N) = (50, -28.22); the right ear's 0.5
        "l_foot": ((40, 200 + 0.81 * 20), 0.3),  # heel (40, 200) + 0.81 (mid-toes (40, 220) - heel)
        "r_foot": ((60, 216.2), 0.9),
    }
    for name, (xy, c) in want.items():
        np.testing.assert_allclose(kp[J[name]], xy, atol=1e-9, err_msg=name)
        assert conf[J[name]] == pytest.approx(c), name
    for smpl, coco in COCO17_TO_SMPL22.items():  # the 12 direct ones, as COCO-17 gives them
        np.testing.assert_array_equal(kp[smpl], kp133[coco, :2])
        assert conf[smpl] == kp133[coco, 2]
    assert (conf > 0).all()


def test_an_unlabelled_source_leaves_its_derived_joints_missing_and_a_wrist_falls_back_on_its_hand():
    kp133 = _wholebody()
    kp133[:, 2] = 2  # ground-truth visibility flags
    kp133[4, 2] = 0  # the right ear unlabelled: no head
    kp133[19, 2] = 1  # the left heel labelled, not visible: 0.5
    kp133[9, 2] = 0  # the left wrist unlabelled: the left hand's root (91) stands in
    kp133[91] = (12, 34, 2)
    kp, conf = map_keypoints(kp133.reshape(-1), "t")
    assert conf[J["head"]] == 0 and (kp[J["head"]] == 0).all()
    assert conf[J["l_foot"]] == 0.5 and conf[J["neck"]] == 1.0
    np.testing.assert_array_equal(kp[J["l_wrist"]], (12, 34))
    assert conf[J["l_wrist"]] == 1.0
    np.testing.assert_array_equal(kp[J["r_wrist"]], kp133[10, :2])  # the body's own wrist where it has one


def test_coco17_input_is_mapped_as_before():
    rng = np.random.default_rng(1)
    kp17 = np.concatenate([rng.uniform(0, 100, (17, 2)), rng.uniform(0.1, 0.9, (17, 1))], 1)
    kp, conf = map_keypoints(kp17.reshape(-1), "t")
    for smpl, coco in COCO17_TO_SMPL22.items():
        np.testing.assert_array_equal(kp[smpl], kp17[coco, :2])
        assert conf[smpl] == kp17[coco, 2]
    others = [j for j in range(22) if j not in COCO17_TO_SMPL22]
    assert len(others) == 10 and (conf[others] == 0).all() and (kp[others] == 0).all()
    np.testing.assert_array_equal(map_keypoints(kp17, "t")[0], kp)  # [[x, y, v], ...] reads the same


def _export(tmp_path, person: dict):
    doc = {
        "images": [{"id": 1, "frame_id": 0, "width": 320, "height": 240}],
        "categories": [{"id": 1, "name": "person"}, {"id": 2, "name": "tennis racket"}],
        "annotations": [
            {"image_id": 1, "category_id": 1, "bbox": [20, 0, 60, 230], **person},
            {"image_id": 1, "category_id": 2, "bbox": [80, 40, 30, 60]},
        ],
    }
    path = tmp_path / "wholebody.json"
    path.write_text(json.dumps(doc))
    return path


def test_the_wholebody_releases_layout_and_one_list_of_133_make_the_same_table(tmp_path):
    kp133 = _wholebody()
    flat = kp133.reshape(-1).tolist()
    tables = []
    layouts = (
        {"keypoints": flat},  # a whole-body detector's 133 in one list
        {
            k: kp133[a : a + n].reshape(-1).tolist()  # the release's five lists
            for (k, n), a in zip(WHOLEBODY_PARTS, np.cumsum([0] + [n for _, n in WHOLEBODY_PARTS]))
        },
    )
    for i, person in enumerate(layouts):
        out = tmp_path / f"det{i}.parquet"
        convert_coco(_export(tmp_path, person), out, "serve_01", "tennis_racket")
        tables.append(read_table(out, det_table.SCHEMA, det_table.VERSION)[0])
    for t in tables:
        np.testing.assert_allclose(t["keypoints"][0], map_keypoints(flat, "t")[0])
        assert (t["keypoint_conf"][0] > 0).all()


@pytest.mark.parametrize(
    "person, message",
    [
        ({"keypoints": [1, 2, 0.5] * 25}, r"'keypoints' must be 17 .* or 133 .*, got 75 numbers"),
        ({"keypoints": [1, 2, 0.5] * 17, "foot_kpts": [1, 2, 0.5] * 6}, r"COCO-WholeBody keypoints .* without"),
        (
            {k: [1, 2, 0.5] * (n - (k == "face_kpts")) for k, n in WHOLEBODY_PARTS},
            r"'face_kpts' must be 68 \[x, y, v\] triples \(204 numbers\), got 201",
        ),
    ],
)
def test_another_keypoint_count_is_an_error_naming_the_file(tmp_path, person, message):
    with pytest.raises(ValueError, match=message) as e:
        convert_coco(_export(tmp_path, person), tmp_path / "det.parquet", "serve_01", "tennis_racket")
    assert "wholebody.json (image 1, frame 0) person" in str(e.value)
    assert not (tmp_path / "det.parquet").exists()
