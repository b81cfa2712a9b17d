"""The COCO-style importer (hoi.data.coco): masks, keypoints, the table it writes, clear errors."""

import json

import numpy as np
import pytest
from pycocotools import mask as mask_utils

from hoi.data.coco import COCO17_TO_SMPL22, convert_coco, map_keypoints, segmentation_mask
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
    """COCO's compressed RLE string, written from its description: from the fourth run on, the difference to the run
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


def test_a_hand_written_rle_decodes_column_major_from_background():
    # 2 x 3, runs 1 background, 2 foreground, 3 background down the columns: (1, 0), (0, 1)
    want = np.array([[0, 1, 0], [1, 0, 0]], bool)
    for counts in ([1, 2, 3], "123"):  # uncompressed; compressed (runs < 16 are one character each, chr(48 + n))
        m = segmentation_mask({"size": [2, 3], "counts": counts}, 2, 3, "t")
        assert m.shape == (2, 3) and m.dtype == bool
        np.testing.assert_array_equal(m, want)
    # a mask starting with foreground: a first run of 0
    np.testing.assert_array_equal(segmentation_mask({"size": [1, 2], "counts": [0, 1, 1]}, 1, 2, "t"), [[1, 0]])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rle_round_trips(seed):
    rng = np.random.default_rng(seed)
    mask = rng.random((13, 17)) > 0.7
    mask[3:9, 4:12] = True  # long runs (multi-group numbers)
    counts = _runs(mask)
    for rle in (
        {"size": [13, 17], "counts": counts},  # written out pixel by pixel
        {"size": [13, 17], "counts": _compress(counts)},  # compressed from the format's description
        mask_utils.encode(np.asfortranarray(mask, dtype=np.uint8)),  # pycocotools' encoder (counts as bytes)
    ):
        rle = {"size": rle["size"], "counts": rle["counts"]}
        if isinstance(rle["counts"], bytes):
            rle = json.loads(json.dumps({**rle, "counts": rle["counts"].decode()}))  # as it comes from a JSON file
        m = segmentation_mask(rle, 13, 17, "t")
        assert m.shape == (13, 17) and m.dtype == bool
        np.testing.assert_array_equal(m, mask)


def test_an_axis_aligned_rectangle_covers_the_pixels_of_pycocotools_convention():
    # pycocotools rounds the vertices half up to a 1/5 pixel grid, r(x) = int(5 x + 0.5), and takes column i
    # (row j) when r(x0) <= 5 i + 2 < r(x1): integer corners cover [x0, x1) x [y0, y1), w * h pixels
    m = segmentation_mask([[15, 4, 21, 4, 21, 12, 15, 12]], 20, 30, "t")
    want = np.zeros((20, 30), bool)
    want[4:12, 15:21] = True
    assert m.shape == (20, 30) and m.dtype == bool and m.sum() == 6 * 8
    np.testing.assert_array_equal(m, want)
    # corners on pixel centres: x 0.5 -> r = 3 <= 5 i + 2 -> i >= 1; x 3.5 -> 18 > 5 i + 2 -> i <= 3;
    # y 0.5 -> j >= 1, y 2.5 -> 13 > 5 j + 2 -> j <= 2: columns 1..3, rows 1..2, either winding
    want = np.zeros((4, 5), bool)
    want[1:3, 1:4] = True
    for poly in ([0.5, 0.5, 3.5, 0.5, 3.5, 2.5, 0.5, 2.5], [0.5, 0.5, 0.5, 2.5, 3.5, 2.5, 3.5, 0.5]):
        np.testing.assert_array_equal(segmentation_mask([poly], 4, 5, "t"), want)
    # fractional corners: x 2.2 -> 11 <= 5 i + 2 -> i >= 2, x 6.7 -> 34 > 5 i + 2 -> i <= 6; y 1.3 -> 7 -> j >= 1,
    # y 4.9 -> 25 > 5 j + 2 -> j <= 4
    want = np.zeros((8, 10), bool)
    want[1:5, 2:7] = True
    np.testing.assert_array_equal(segmentation_mask([[2.2, 1.3, 6.7, 1.3, 6.7, 4.9, 2.2, 4.9]], 8, 10, "t"), want)
    # beyond the image: clipped to it
    np.testing.assert_array_equal(segmentation_mask([[-3, -3, 9, -3, 9, 9, -3, 9]], 4, 5, "t"), np.ones((4, 5)))


def test_several_polygons_make_their_union():
    a, b = [2, 1, 6, 1, 6, 5, 2, 5], [4, 3, 9, 3, 9, 7, 4, 7]  # 4 x 4 and 5 x 4, overlapping in 2 x 2
    m = segmentation_mask([a, b], 10, 12, "t")
    want = np.zeros((10, 12), bool)
    want[1:5, 2:6] = True
    want[3:7, 4:9] = True
    assert m.sum() == 16 + 20 - 4
    np.testing.assert_array_equal(m, want)
    np.testing.assert_array_equal(segmentation_mask([], 10, 12, "t"), np.zeros((10, 12), bool))


@pytest.mark.parametrize(
    "seg, message",
    [
        ([[1, 2, 3, 4, 5, 6, 7]], r"polygon 0 of 1 has 7 coordinates, a polygon needs an even number, at least 6"),
        ([[1, 2, 3, 4]], r"polygon 0 of 1 has 4 coordinates"),  # pycocotools would take 4 numbers for a box
        ([[0, 0, 4, 0, 4, 4], [1, 1, float("nan"), 2, 3, 3]], r"polygon 1 of 2 holds non-finite coordinates"),
        ([[0, 0, 4, 0, 4, float("inf")]], r"non-finite"),
        ([[0, 0, 4, 0, 4, 1e9]], r"beyond \+-1e\+06 pixels"),
        ([1, 2, 3, 4, 5, 6], r"polygon 0 of 6 is not a list of numbers"),  # a flat list, not a list of polygons
        ([["a", 2, 3, 4, 5, 6]], r"not a list of numbers"),
        ([[[1, 2], [3, 4], [5, 6]]], r"not a list of numbers"),
        ("polygon", r"segmentation must be polygons or an RLE dict, got str"),
        (3, r"segmentation must be polygons or an RLE dict, got int"),
        ({"counts": [12]}, r"needs 'size' \[h, w\] and 'counts'"),
        ({"size": [3, 4], "counts": {"a": 1}}, r"'counts' must be a list of run lengths or a compressed string"),
        ({"size": [3, 4], "counts": [5, 2.5, 4.5]}, r"'counts' must be a list of whole numbers"),
        ({"size": [3, 4], "counts": [5, "x"]}, r"'counts' must be a list of whole numbers"),
        ({"size": [3, 4], "counts": [5, 2]}, r"RLE counts sum to 7, the mask has 3 x 4 = 12 pixels"),
        ({"size": [3, 4], "counts": [13, -1]}, r"RLE counts hold a negative run length"),
        ({"size": [3, 4], "counts": "12:H"}, r"RLE counts hold a negative run length"),  # 1, 2, 10, then 2 - 8
        ({"size": [3, 4], "counts": "12"}, r"RLE counts sum to 3, the mask has 3 x 4 = 12 pixels"),
        ({"size": [3, 4], "counts": "1P"}, r"truncated compressed RLE string"),  # 'P' = 48 + 0x20: more to come
        ({"size": [3, 4], "counts": "1 "}, r"holds ' ', not one of '0'..'o'"),
        ({"size": [3, 4], "counts": "1é"}, r"not ASCII"),
        ({"size": [4, 3], "counts": [12]}, r"the RLE mask is 4x3, the image 3x4"),
    ],
)
def test_bad_segmentations_name_the_place_and_the_problem(seg, message):
    with pytest.raises(ValueError, match=r"^export\.json \(image 7\): " + ".*" + message):
        segmentation_mask(seg, 3, 4, "export.json (image 7)")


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
    object_mask = np.zeros((20, 30), bool)
    object_mask[4:12, 15:21] = True  # the polygon's integer corners: [15, 21) x [4, 12)
    np.testing.assert_array_equal(unpack_mask(det["object_mask"][0], 20, 30), object_mask)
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
        (
            {"annotations": [{"image_id": 7, "category_id": 2, "bbox": [1, 1, 2, 2], "segmentation": [[1, 1, 2]]}]},
            r"image 7, frame 0\) object: polygon 0 of 1 has 3 coordinates",
        ),
        (
            {
                "annotations": [
                    {
                        "image_id": 7,
                        "category_id": 1,
                        "bbox": [1, 1, 2, 2],
                        "segmentation": {"size": [30, 20], "counts": [600]},
                    }
                ]
            },
            r"image 7, frame 0\) person: the RLE mask is 30x20, the image 20x30",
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
