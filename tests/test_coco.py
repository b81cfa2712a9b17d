"""The COCO-style importer (hoi.data.coco): masks, keypoints, the table it writes, clear errors."""

import json

import numpy as np
import pytest

from hoi.data.coco import COCO17_TO_SMPL22, convert_coco, decode_rle, map_keypoints, polygon_mask
from hoi.io import read_table
from hoi.tables import detections as det_table
from hoi.tables import unpack_mask


def _runs(mask):
    """Uncompressed COCO RLE of a mask, written out pixel by pixel (column-major, starting with background)."""
    flat = mask.T.reshape(-1)
    counts, current, n = [], False, 0
    for px in flat:
        if px == current:
            n += 1
        else:
            counts.append(n)
            current, n = px, 1
    counts.append(n)
    return counts


def _compress(counts):
    """COCO's compressed RLE string, written from its description: from the third run on, the difference to the run
    two before; each number as 5-bit groups, low first, 0x20 marks a following group, the last group's 0x10 bit is
    the sign; each group + 48 as a character."""
    out = []
    for i, c in enumerate(counts):
        x = c - counts[i - 2] if i > 2 else c
        while True:
            group = x & 0x1F
            x >>= 5
            more = not ((x == 0 and not group & 0x10) or (x == -1 and group & 0x10))
            out.append(chr(48 + (group | (0x20 if more else 0))))
            if not more:
                break
    return "".join(out)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rle_decoding_matches_the_pixels(seed):
    rng = np.random.default_rng(seed)
    mask = rng.random((13, 17)) > 0.7
    mask[3:9, 4:12] = True  # long runs (multi-group numbers)
    counts = _runs(mask)
    np.testing.assert_array_equal(decode_rle({"size": [13, 17], "counts": counts}, "t"), mask)
    np.testing.assert_array_equal(decode_rle({"size": [13, 17], "counts": _compress(counts)}, "t"), mask)
    with pytest.raises(ValueError, match="t: RLE counts sum to"):
        decode_rle({"size": [13, 18], "counts": counts}, "t")
    with pytest.raises(ValueError, match="needs 'size'"):
        decode_rle({"counts": counts}, "t")


def _side(a, b, p):
    """Signed distance of ``p`` from the line ``a -> b`` (positive on the left)."""
    e, q = b - a, p - a
    return (e[0] * q[1] - e[1] * q[0]) / np.hypot(*e)


def test_polygon_mask_fills_the_pixel_centres_inside():
    m = polygon_mask([[2.2, 1.3, 6.7, 1.3, 6.7, 4.9, 2.2, 4.9]], 8, 10, "t")
    want = np.zeros((8, 10), bool)
    want[1:5, 2:7] = True  # centres (i + 0.5) inside 2.2..6.7 and 1.3..4.9
    np.testing.assert_array_equal(m, want)
    tri = np.array([[1.0, 1.0], [15.0, 2.0], [4.0, 11.0]])
    m = polygon_mask([tri.reshape(-1).tolist()], 12, 16, "t")
    for y in range(12):  # the naive point-in-triangle test (signed distances to the three edges) agrees
        for x in range(16):
            p = np.array([x + 0.5, y + 0.5])
            d = [_side(tri[k], tri[(k + 1) % 3], p) for k in range(3)]
            if min(abs(v) for v in d) > 1e-6:
                assert m[y, x] == (all(v > 0 for v in d) or all(v < 0 for v in d)), (x, y)
    with pytest.raises(ValueError, match="t: a polygon needs"):
        polygon_mask([[1, 2, 3]], 4, 4, "t")


def test_keypoints_follow_the_mapping_table():
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 100, (17, 2))
    v = np.array([2, 2, 2, 2, 2, 2, 1, 2, 0, 2, 2, 2, 2, 2, 2, 2, 1])
    kp, conf = map_keypoints(np.concatenate([xy, v[:, None]], 1).reshape(-1).tolist(), "t")
    assert kp.shape == (22, 2) and conf.shape == (22,)
    assert conf[20] == 1.0 and np.allclose(kp[20], xy[9])  # l_wrist <- COCO left_wrist
    assert conf[17] == 0.5 and np.allclose(kp[17], xy[6])  # r_shoulder, labelled but not visible
    assert conf[18] == 1.0 and conf[19] == 0.0  # l_elbow <- COCO 7; r_elbow <- COCO 8, unlabelled
    assert conf[[0, 3, 6, 9, 10, 11, 12, 13, 14, 15]].sum() == 0  # no COCO keypoint
    assert sorted(COCO17_TO_SMPL22.values()) == list(range(5, 17))
    scores = np.concatenate([xy, np.full((17, 1), 0.37)], 1)  # a detector's scores, not flags
    assert np.allclose(map_keypoints(scores.reshape(-1), "t")[1][list(COCO17_TO_SMPL22)], 0.37)
    with pytest.raises(ValueError, match="t: 'keypoints' must be 17"):
        map_keypoints([1, 2, 3], "t")


def _export(tmp_path, **changes):
    person_mask = np.zeros((20, 30), bool)
    person_mask[2:18, 5:15] = True
    doc = {
        "images": [
            {"id": 7, "frame_id": 0, "width": 30, "height": 20},
            {"id": 8, "frame_id": 3, "width": 30, "height": 20},
        ],
        "categories": [{"id": 1, "name": "person"}, {"id": 2, "name": "tennis racket"}],
        "annotations": [
            {
                "image_id": 7,
                "category_id": 1,
                "bbox": [5, 2, 10, 16],
                "score": 0.9,
                "segmentation": {"size": [20, 30], "counts": _runs(person_mask)},
                "keypoints": [10, 5, 2] * 17,
            },
            {"image_id": 7, "category_id": 1, "bbox": [0, 0, 3, 3], "score": 0.2},
            {
                "image_id": 7,
                "category_id": 2,
                "bbox": [15, 4, 6, 8],
                "segmentation": [[15, 4, 21, 4, 21, 12, 15, 12]],
                "object_points": [[16, 5, "head"], [20, 11, "handle"]],
            },
            {"image_id": 8, "category_id": 1, "bbox": [5, 2, 10, 16]},
        ],
        **changes,
    }
    path = tmp_path / "export.json"
    path.write_text(json.dumps(doc))
    return path, person_mask


def test_an_export_becomes_a_detections_table(tmp_path):
    from hoi.objects import load_template

    path, person_mask = _export(tmp_path)
    assert convert_coco(path, tmp_path / "det.parquet", "serve_01", "tennis_racket") == 2
    det, meta = read_table(tmp_path / "det.parquet", det_table.SCHEMA, det_table.VERSION)
    assert set(det_table.REQUIRED) <= set(det) and not set(det_table.BODY_ESTIMATE) & set(det)
    assert det["video"] == ["serve_01"] * 2 and det["frame_id"].tolist() == [0, 3]
    np.testing.assert_allclose(det["person_box"][0], [5, 2, 15, 18])  # the higher-scored person
    np.testing.assert_array_equal(unpack_mask(det["person_mask"][0], 20, 30), person_mask)
    assert unpack_mask(det["object_mask"][0], 20, 30)[4:12, 15:21].all()
    assert np.isnan(det["object_box"][1]).all() and det["object_mask"][1] == b""  # no object in frame 3
    parts = list(load_template("tennis_racket").part_names)
    clicks = det["object_clicks"][0]
    labelled = clicks[clicks[:, 2] >= 0]
    assert sorted(labelled[:, 2].astype(int).tolist()) == sorted([parts.index("head"), parts.index("handle")])
    assert np.isnan(clicks[len(labelled) :, :2]).all() and meta["category"] == "tennis_racket"


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"categories": [{"id": 1, "name": "person"}]}, r"no category named"),
        ({"images": [{"id": 7, "width": 30}]}, r"an image without 'id', 'width' and 'height'"),
        (
            {
                "annotations": [
                    {"image_id": 7, "category_id": 2, "bbox": [1, 1, 2, 2], "object_points": [[1, 1, "wing"]]}
                ]
            },
            r"image 7, frame 0\) object: unknown part 'wing'",
        ),
        ({"annotations": [{"image_id": 7, "category_id": 1, "bbox": [1, 1]}]}, r"image 7, frame 0\) person: 'bbox'"),
        (
            {"annotations": [{"image_id": 7, "category_id": 1, "bbox": [1, 1, 2, 2], "keypoints": [1, 2]}]},
            r"person: 'keypoints' must be 17",
        ),
    ],
)
def test_a_bad_export_names_the_file_the_frame_and_the_field(tmp_path, changes, message):
    path, _ = _export(tmp_path, **changes)
    with pytest.raises(ValueError, match=message) as e:
        convert_coco(path, tmp_path / "det.parquet", "v", "tennis_racket")
    assert "export.json" in str(e.value) and not (tmp_path / "det.parquet").exists()
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ValueError, match="bad.json: not a readable JSON file"):
        convert_coco(tmp_path / "bad.json", tmp_path / "det.parquet", "v", "tennis_racket")
