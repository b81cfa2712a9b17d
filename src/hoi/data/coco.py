"""COCO-style detections of one video -> the detections table (:mod:`hoi.tables.detections`).

The export people have from their detectors and annotation tools: a JSON file with ``images``, ``annotations``
and ``categories`` as in COCO, one image per video frame, plus the annotator's part-labelled object points.

Input (one file per video)
    ``images``: ``{"id", "width", "height"}`` and the frame's index in the video, ``frame_id`` (0-based, counting
    decoded frames); without ``frame_id`` the image ``id`` is the frame index.
    ``categories``: ``{"id", "name"}``; the person category is named ``person``, the object's is the hoi category
    name (``tennis_racket``) or one of its :data:`ALIASES` (COCO's ``sports ball``, ``baseball bat``, ...).
    ``annotations``: ``{"image_id", "category_id", "bbox": [x, y, w, h]}`` and, optionally, ``score``,
    ``segmentation`` (polygons ``[[x1, y1, x2, y2, ...], ...]``, or RLE ``{"size": [h, w], "counts": ...}``
    with ``counts`` a list of run lengths or COCO's compressed string; the masks are pycocotools', as
    ``COCO.annToMask`` makes them: :func:`segmentation_mask`), ``keypoints`` (the person's keypoints as
    ``[x, y, v] * n``: COCO's 17, or COCO-WholeBody's 133, told apart by their count; the WholeBody release's own
    layout, 17 ``keypoints`` plus ``foot_kpts`` (6), ``face_kpts`` (68), ``lefthand_kpts`` (21) and
    ``righthand_kpts`` (21), is put together in that order into the 133) and ``object_points`` (the object's
    ``[[u, v, "part name"], ...]`` clicks, part names of the category's template).

Mapping, COCO-17 (:data:`COCO17_TO_SMPL22`)
    ============  ==========================  ====================================================
    SMPL joint    COCO-17 keypoint            note
    ============  ==========================  ====================================================
    l_hip         11 left_hip
    r_hip         12 right_hip
    l_knee        13 left_knee
    r_knee        14 right_knee
    l_ankle       15 left_ankle
    r_ankle       16 right_ankle
    l_shoulder    5 left_shoulder
    r_shoulder    6 right_shoulder
    l_elbow       7 left_elbow
    r_elbow       8 right_elbow
    l_wrist       9 left_wrist
    r_wrist       10 right_wrist
    the other 10  (none)                      pelvis, spines, feet, neck, collars, head: confidence 0
    ============  ==========================  ====================================================

    COCO's face keypoints (nose, eyes, ears) have no SMPL joint and are dropped.

COCO-WholeBody (:data:`WHOLEBODY_DERIVED`): all 22 joints
    The 12 joints above come from the same 17 body keypoints; the wrists fall back on the hands' root keypoints
    (91 left, 112 right) where the body's wrist is unlabelled. The other 10 are derived from the keypoints around
    them, with ``H`` the mid-hips (11, 12), ``S`` the mid-shoulders (5, 6), ``E`` the mid-ears (3, 4), and per side
    the heel and ``T`` the mid-toes (big and small toe: 17, 18 left; 20, 21 right; heels 19, 22):

    ============  ======================================  ==============================================
    SMPL joint    derived as                              from the WholeBody keypoints
    ============  ======================================  ==============================================
    pelvis        ``H + 0.08 (S - H)``                    hips 11, 12; shoulders 5, 6
    spine1        ``H + 0.30 (S - H)``                    hips, shoulders
    spine2        ``H + 0.55 (S - H)``                    hips, shoulders
    spine3        ``H + 0.83 (S - H)``                    hips, shoulders
    neck          ``N = H + 1.21 (S - H)``                hips, shoulders
    l_collar      ``N + 0.36 (l_shoulder - N)``           hips, shoulders
    r_collar      ``N + 0.36 (r_shoulder - N)``           hips, shoulders
    head          ``N + 0.38 (E - N)``                    hips, shoulders, ears 3, 4
    l_foot        ``l_heel + 0.81 (T_left - l_heel)``     17, 18, 19
    r_foot        ``r_heel + 0.81 (T_right - r_heel)``    20, 21, 22
    ============  ======================================  ==============================================

    The fractions place each joint where the default body (Anny, :mod:`hoi.body.anny_body`) has it in its rest
    pose: each joint projected on its line (mid-hips to mid-shoulders, neck to shoulder, neck to mid-ears, heel
    to mid-toes), the lines' ends taken from the rest skeleton's joints and, for the ears, heels and toe tips,
    from the rest mesh's extreme vertices; rounded to 0.01. (The pelvis sits above the hip joints, the neck
    above the shoulders: 0.08 and 1.21.) They are 2D approximations of 3D joints, best for a torso and feet seen
    from the front, the back or the side; SMPL's skeleton puts some of these joints a few centimetres elsewhere.
    A derived joint's confidence is the lowest of its source keypoints' (an unlabelled source: confidence 0 and
    the joint left at ``(0, 0)``, as a missing one). The face and finger keypoints are otherwise dropped.

Keypoints, frames, estimates
    The third value of each keypoint is a visibility flag in ground-truth exports (all of them 0, 1 or 2:
    confidence 0, 0.5, 1) or a detector's score (anything else: clipped to [0, 1]); an unlabelled keypoint (0) is
    at zero confidence. A frame with several people or objects keeps the one with the highest ``score`` (else
    the largest box). A frame without a person or an object gets NaN boxes and empty masks (the annotation drops
    it, with its reason). The export carries no body or object estimate and no correspondence map: the annotation
    starts the body from the mean shape facing the camera (unless an HMR tool's estimate is added to the table
    with :mod:`hoi.data.hmr`) and the object from its clicks, and a test frame's correspondence map is rendered
    from its annotated object pose (:mod:`hoi.tables.detections`).

Errors are ValueError naming the file, the frame (image id) and the field.

Command line: ``python -m hoi.data.coco export.json detections.parquet --video serve_01 --category tennis_racket``.
"""

from __future__ import annotations

import argparse
import json
import os
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from pycocotools import mask as mask_utils

from hoi.io import write_table
from hoi.objects import load_template
from hoi.tables import detections as det_table
from hoi.tables import pack_mask
from hoi.tables.joints import NUM_JOINTS, SMPL_JOINT_NAMES

#: SMPL joint index -> COCO-17 keypoint index (the table in the module docstring)
COCO17_TO_SMPL22 = {1: 11, 2: 12, 4: 13, 5: 14, 7: 15, 8: 16, 16: 5, 17: 6, 18: 7, 19: 8, 20: 9, 21: 10}
#: keypoints of the two formats (told apart by their count)
NUM_COCO, NUM_WHOLEBODY = 17, 133
#: the COCO-WholeBody release's keypoint lists, in the order they make its 133 keypoints
WHOLEBODY_PARTS = (
    ("keypoints", 17),
    ("foot_kpts", 6),
    ("face_kpts", 68),
    ("lefthand_kpts", 21),
    ("righthand_kpts", 21),
)
#: COCO-WholeBody keypoints the derivations use (0-16 are COCO-17's; 23-90 the face; 91-132 the hands)
WB = {
    "l_ear": 3,
    "r_ear": 4,
    "l_shoulder": 5,
    "r_shoulder": 6,
    "l_hip": 11,
    "r_hip": 12,
    "l_big_toe": 17,
    "l_small_toe": 18,
    "l_heel": 19,
    "r_big_toe": 20,
    "r_small_toe": 21,
    "r_heel": 22,
    "l_hand_root": 91,
    "r_hand_root": 112,
}
#: SMPL joint -> the fraction of its line in the module docstring's WholeBody table
WHOLEBODY_FRACTIONS = {
    "pelvis": 0.08,
    "spine1": 0.30,
    "spine2": 0.55,
    "spine3": 0.83,
    "neck": 1.21,
    "collar": 0.36,
    "head": 0.38,
    "foot": 0.81,
}


def _wholebody_weights() -> np.ndarray:
    """``(22, 133)``: each SMPL joint as a weighted sum of WholeBody keypoints (the module docstring's table; the
    wrists' fallback on the hands is applied in :func:`map_keypoints`). A joint's sources are its row's nonzero
    weights."""
    f = WHOLEBODY_FRACTIONS
    w = np.zeros((NUM_JOINTS, NUM_WHOLEBODY))

    def point(*pairs) -> np.ndarray:
        row = np.zeros(NUM_WHOLEBODY)
        for weight, src in pairs:
            row = row + weight * (src if isinstance(src, np.ndarray) else np.eye(NUM_WHOLEBODY)[WB[src]])
        return row

    H = point((0.5, "l_hip"), (0.5, "r_hip"))
    S = point((0.5, "l_shoulder"), (0.5, "r_shoulder"))
    E = point((0.5, "l_ear"), (0.5, "r_ear"))
    along = lambda a, b, t: (1 - t) * a + t * b  # noqa: E731 - a + t (b - a)
    neck = along(H, S, f["neck"])
    for smpl, coco in COCO17_TO_SMPL22.items():
        w[smpl, coco] = 1.0
    for name in ("pelvis", "spine1", "spine2", "spine3"):
        w[SMPL_JOINT_NAMES.index(name)] = along(H, S, f[name])
    w[SMPL_JOINT_NAMES.index("neck")] = neck
    w[SMPL_JOINT_NAMES.index("head")] = along(neck, E, f["head"])
    for side in "lr":
        w[SMPL_JOINT_NAMES.index(f"{side}_collar")] = along(neck, point((1.0, f"{side}_shoulder")), f["collar"])
        toes = point((0.5, f"{side}_big_toe"), (0.5, f"{side}_small_toe"))
        w[SMPL_JOINT_NAMES.index(f"{side}_foot")] = along(point((1.0, f"{side}_heel")), toes, f["foot"])
    return w


#: ``(22, 133)`` SMPL joints from COCO-WholeBody keypoints (:func:`_wholebody_weights`, the module docstring)
WHOLEBODY_DERIVED = _wholebody_weights()
#: COCO category names of the hoi categories (besides the hoi name itself)
ALIASES = {
    "baseball_bat": ("baseball bat",),
    "basketball": ("sports ball", "ball"),
    "skateboard": ("skate board",),
    "tennis_racket": ("tennis racket", "racket"),
}
MAX_CLICKS = 24


#: polygon coordinates (pixels) beyond which a polygon is taken for an error: pycocotools rasterises at 5x in C
#: ``int`` and allocates memory by the outline's length, so wild numbers would overflow or exhaust memory
MAX_COORD = 1e6


def segmentation_mask(seg, height: int, width: int, where: str) -> np.ndarray:
    """A COCO ``segmentation`` -> ``(height, width)`` bool mask, as pycocotools makes it (``COCO.annToMask``).

    Polygons ``[[x1, y1, x2, y2, ...], ...]`` are rasterised by ``pycocotools.mask.frPyObjects`` and merged (their
    union; an empty list is an empty mask); an uncompressed RLE ``{"size": [h, w], "counts": [int, ...]}`` is
    converted by ``frPyObjects`` and a compressed one (``counts`` a string) taken as it is, both decoded by
    ``pycocotools.mask.decode``. pycocotools' C code trusts its input, so it is checked first: bad input raises
    ValueError naming ``where`` and the problem (wrong types, polygons of an odd or too small number of coordinates
    or non-finite ones, RLE runs that do not add up to the RLE's size, an RLE size that is not the image's)."""
    if height < 1 or width < 1:
        raise ValueError(f"{where}: the image is {height}x{width} pixels")
    if isinstance(seg, Mapping):
        rle = _rle(seg, height, width, where)
    elif isinstance(seg, list | tuple):
        rle = _polygons_rle(seg, height, width, where)
        if rle is None:
            return np.zeros((height, width), bool)
    else:
        raise ValueError(f"{where}: segmentation must be polygons or an RLE dict, got {type(seg).__name__}")
    with warnings.catch_warnings():  # pycocotools' mask class predates numpy 2's copy keyword of __array__
        warnings.filterwarnings("ignore", "__array__ implementation doesn't accept a copy", DeprecationWarning)
        m = mask_utils.decode(rle)  # (h, w) uint8, column-major
    return np.ascontiguousarray(m, dtype=bool)


def _polygons_rle(polygons: Sequence, height: int, width: int, where: str) -> dict | None:
    """Checked COCO polygons -> the compressed RLE of their union (``frPyObjects`` + ``merge``); None for none."""
    checked = []
    for i, poly in enumerate(polygons):
        what = f"{where}: polygon {i} of {len(polygons)}"
        try:
            pts = np.asarray(poly, dtype=np.float64)
        except (TypeError, ValueError):
            pts = None
        if pts is None or pts.ndim != 1:
            raise ValueError(f"{what} is not a list of numbers [x1, y1, x2, y2, ...] ({type(poly).__name__})")
        if len(pts) < 6 or len(pts) % 2:
            raise ValueError(f"{what} has {len(pts)} coordinates, a polygon needs an even number, at least 6")
        if not np.isfinite(pts).all():
            raise ValueError(f"{what} holds non-finite coordinates (NaN or inf)")
        if np.abs(pts).max() > MAX_COORD:
            raise ValueError(f"{what} has coordinates beyond +-{MAX_COORD:g} pixels")
        checked.append(pts.tolist())
    if not checked:
        return None
    return mask_utils.merge(mask_utils.frPyObjects(checked, height, width))


def _rle(rle: Mapping, height: int, width: int, where: str) -> dict:
    """A checked COCO RLE (column-major runs starting with background) -> pycocotools' compressed RLE."""
    try:
        h, w = (int(x) for x in rle["size"])
        counts = rle["counts"]
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"{where}: an RLE segmentation needs 'size' [h, w] and 'counts'") from None
    if isinstance(counts, str | bytes):
        runs = _rle_string_counts(counts, where)
        out = {"size": [h, w], "counts": counts.encode("ascii") if isinstance(counts, str) else bytes(counts)}
    elif isinstance(counts, list | tuple):
        try:
            c = np.asarray(counts, dtype=np.float64)
        except (TypeError, ValueError):
            c = None
        if c is None or c.ndim != 1 or not np.isfinite(c).all() or (c != np.round(c)).any():
            raise ValueError(f"{where}: RLE 'counts' must be a list of whole numbers (run lengths)")
        runs = c.astype(np.int64).tolist()
        out = None
    else:
        raise ValueError(f"{where}: RLE 'counts' must be a list of run lengths or a compressed string")
    if any(r < 0 for r in runs):
        raise ValueError(f"{where}: RLE counts hold a negative run length")
    if sum(runs) != h * w:
        raise ValueError(f"{where}: RLE counts sum to {sum(runs)}, the mask has {h} x {w} = {h * w} pixels")
    if (h, w) != (height, width):
        raise ValueError(f"{where}: the RLE mask is {h}x{w}, the image {height}x{width}")
    return out if out is not None else mask_utils.frPyObjects({"size": [h, w], "counts": runs}, h, w)


def _rle_string_counts(s: str | bytes, where: str) -> list[int]:
    """The run lengths in COCO's compressed RLE string (6-bit groups of a variable-length integer, from the fourth run
    on each run the difference to the run two before), read to check them: pycocotools' reader runs past the end of
    a truncated string and leaves the pixels past the runs' sum undefined."""
    try:
        data = s.encode("ascii") if isinstance(s, str) else bytes(s)
    except UnicodeEncodeError:
        raise ValueError(f"{where}: the compressed RLE string is not ASCII") from None
    counts: list[int] = []
    p = 0
    while p < len(data):
        x, k, more = 0, 0, True
        while more:
            if p >= len(data):
                raise ValueError(f"{where}: truncated compressed RLE string")
            c = data[p] - 48
            if not 0 <= c < 64:
                raise ValueError(f"{where}: the compressed RLE string holds {chr(data[p])!r}, not one of '0'..'o'")
            x |= (c & 0x1F) << (5 * k)
            more = bool(c & 0x20)
            p += 1
            k += 1
            if not more and (c & 0x10):
                x |= -1 << (5 * k)
        if len(counts) > 2:
            x += counts[-2]
        counts.append(x)
    return counts


def map_keypoints(values: Sequence[float], where: str) -> tuple[np.ndarray, np.ndarray]:
    """``[x, y, v] * 17`` (COCO) or ``* 133`` (COCO-WholeBody) -> ``(22, 2)`` SMPL-order keypoints and ``(22,)``
    confidences (:data:`COCO17_TO_SMPL22`; :data:`WHOLEBODY_DERIVED`). ValueError naming ``where`` for another
    count or non-finite values."""
    a = np.array(values, dtype=np.float64)  # a copy: the wrists' fallback writes to it
    if a.ndim == 2 and a.shape[1] == 3:  # [[x, y, v], ...]
        a = a.reshape(-1)
    if a.ndim != 1 or a.size not in (3 * NUM_COCO, 3 * NUM_WHOLEBODY):
        raise ValueError(
            f"{where}: 'keypoints' must be 17 [x, y, v] triples (COCO, 51 numbers) or 133 (COCO-WholeBody, "
            f"399 numbers), got {a.size} numbers"
        )
    a = a.reshape(-1, 3)
    if not np.isfinite(a).all():
        raise ValueError(f"{where}: 'keypoints' hold non-finite values")
    v = a[:, 2]
    flags = np.isin(v, (0, 1, 2)).all()
    conf_in = np.select([v == 0, v == 1], [0.0, 0.5], 1.0) if flags else np.clip(v, 0, 1)
    kp, conf = np.zeros((NUM_JOINTS, 2)), np.zeros(NUM_JOINTS)
    if len(a) == NUM_COCO:
        for smpl, coco in COCO17_TO_SMPL22.items():
            kp[smpl], conf[smpl] = a[coco, :2], conf_in[coco]
        return kp, conf
    for wrist, root in ((20, WB["l_hand_root"]), (21, WB["r_hand_root"])):
        body = COCO17_TO_SMPL22[wrist]
        if conf_in[body] == 0 and conf_in[root] > 0:  # the body's wrist unlabelled: the hand's root
            a[body], conf_in[body] = a[root], conf_in[root]
    for j, row in enumerate(WHOLEBODY_DERIVED):
        sources = np.flatnonzero(row)
        conf[j] = conf_in[sources].min()
        if conf[j] > 0:
            kp[j] = row[sources] @ a[sources, :2]
    return kp, conf


def _keypoint_values(ann: Mapping, where: str) -> list | None:
    """An annotation's keypoints as one list: ``keypoints`` as given, or the WholeBody release's five lists
    (:data:`WHOLEBODY_PARTS`) put together; None where it has none."""
    parts = [k for k, _ in WHOLEBODY_PARTS[1:] if ann.get(k) is not None]
    if not parts:
        return ann.get("keypoints")
    if missing := [k for k, _ in WHOLEBODY_PARTS if ann.get(k) is None]:
        raise ValueError(f"{where}: COCO-WholeBody keypoints ({parts}) without {missing}")
    out = []
    for k, n in WHOLEBODY_PARTS:
        vals = np.asarray(ann[k], dtype=np.float64).reshape(-1)
        if vals.size != 3 * n:
            raise ValueError(f"{where}: {k!r} must be {n} [x, y, v] triples ({3 * n} numbers), got {vals.size}")
        out.extend(vals.tolist())
    return out


def _best(anns: list[dict]) -> dict | None:
    if not anns:
        return None
    return max(anns, key=lambda a: (float(a.get("score", 0.0)), float(np.prod(a["bbox"][2:]))))


def _box(ann: dict, where: str) -> np.ndarray:
    b = np.asarray(ann.get("bbox", ()), dtype=np.float64)
    if b.shape != (4,) or not np.isfinite(b).all() or (b[2:] < 0).any():
        raise ValueError(f"{where}: 'bbox' must be [x, y, w, h] with w, h >= 0")
    return np.array([b[0], b[1], b[0] + b[2], b[1] + b[3]])


def coco_detections(path: str | os.PathLike, video: str, category: str) -> dict:
    """Read a COCO-style export of one video (module docstring) -> detections table columns, by frame."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a readable JSON file ({e})") from None
    for key in ("images", "annotations", "categories"):
        if not isinstance(doc.get(key), list):
            raise ValueError(f"{path}: missing the list {key!r}")
    names = {}
    for c in doc["categories"]:
        try:
            names[c["id"]] = str(c["name"])
        except (KeyError, TypeError):
            raise ValueError(f"{path}: a category without 'id' and 'name'") from None
    object_names = {category, category.replace("_", " "), *ALIASES.get(category, ())}
    person_ids = {i for i, n in names.items() if n == "person"}
    object_ids = {i for i, n in names.items() if n in object_names}
    if not object_ids:
        raise ValueError(f"{path}: no category named {sorted(object_names)} (categories: {sorted(names.values())})")
    template = load_template(category)
    parts = {n: i for i, n in enumerate(template.part_names)}
    by_image: dict = {}
    for a in doc["annotations"]:
        if not isinstance(a, Mapping) or "image_id" not in a or "category_id" not in a:
            raise ValueError(f"{path}: an annotation without 'image_id' and 'category_id'")
        by_image.setdefault(a["image_id"], []).append(a)
    cols: dict[str, list] = {k: [] for k in det_table.REQUIRED + ("correspondence",)}
    seen = set()
    images = sorted(doc["images"], key=lambda im: int(im.get("frame_id", im.get("id", -1))))
    for im in images:
        try:
            image_id, H, W = im["id"], int(im["height"]), int(im["width"])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"{path}: an image without 'id', 'width' and 'height'") from None
        frame = int(im.get("frame_id", image_id))
        where = f"{path} (image {image_id}, frame {frame})"
        if frame < 0 or frame in seen:
            raise ValueError(f"{where}: frame_id must be unique and >= 0")
        seen.add(frame)
        anns = by_image.get(image_id, [])
        person = _best([a for a in anns if a["category_id"] in person_ids])
        obj = _best([a for a in anns if a["category_id"] in object_ids])
        kp, conf = np.zeros((NUM_JOINTS, 2)), np.zeros(NUM_JOINTS)
        clicks = np.full((MAX_CLICKS, 3), np.nan)
        clicks[:, 2] = -1
        row = {"person_box": np.full(4, np.nan), "object_box": np.full(4, np.nan)}
        masks = {"person_mask": b"", "object_mask": b""}
        for which, ann in (("person", person), ("object", obj)):
            if ann is None:
                continue
            row[f"{which}_box"] = _box(ann, f"{where} {which}")
            if ann.get("segmentation") is not None:
                masks[f"{which}_mask"] = pack_mask(segmentation_mask(ann["segmentation"], H, W, f"{where} {which}"))
        if person is not None and (values := _keypoint_values(person, f"{where} person")) is not None:
            kp, conf = map_keypoints(values, f"{where} person")
        if obj is not None and obj.get("object_points"):
            pts = obj["object_points"]
            if len(pts) > MAX_CLICKS:
                raise ValueError(f"{where} object: {len(pts)} object_points, at most {MAX_CLICKS}")
            for j, p in enumerate(pts):
                try:
                    u, v, part = float(p[0]), float(p[1]), str(p[2])
                except (TypeError, ValueError, IndexError):
                    raise ValueError(f"{where} object: object_points must be [u, v, 'part name']") from None
                if part not in parts:
                    raise ValueError(f"{where} object: unknown part {part!r} (parts of {category}: {list(parts)})")
                clicks[j] = (u, v, parts[part])
            order = np.argsort(np.where(clicks[:, 2] < 0, np.inf, clicks[:, 2]), kind="stable")
            clicks = clicks[order]
        cols["video"].append(video)
        cols["frame_id"].append(frame)
        cols["person_box"].append(row["person_box"])
        cols["object_box"].append(row["object_box"])
        cols["person_mask"].append(masks["person_mask"])
        cols["object_mask"].append(masks["object_mask"])
        cols["keypoints"].append(kp)
        cols["keypoint_conf"].append(conf)
        cols["object_clicks"].append(clicks)
        cols["correspondence"].append(b"")
    if not cols["video"]:
        raise ValueError(f"{path}: no images")
    return {k: (np.stack(v) if isinstance(v[0], np.ndarray) else v) for k, v in cols.items()}


def convert_coco(path, out_path, video: str, category: str) -> int:
    """Write the detections table of one video from its COCO-style export; returns the number of frames."""
    cols = coco_detections(path, video, category)
    write_table(
        out_path,
        cols,
        det_table.SCHEMA,
        det_table.VERSION,
        {"category": category, "video": video, "source": f"coco:{Path(path).name}"},
    )
    return len(cols["video"])


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m hoi.data.coco", description=__doc__.splitlines()[0])
    ap.add_argument("export", help="the video's COCO-style JSON")
    ap.add_argument("out", help="the detections table to write (.parquet)")
    ap.add_argument("--video", required=True, help="the video's id in the manifest")
    ap.add_argument("--category", required=True, help="the object category (e.g. tennis_racket)")
    a = ap.parse_args(argv)
    n = convert_coco(a.export, a.out, a.video, a.category)
    print(f"{a.out}: {n} frames of {a.category}/{a.video}")


if __name__ == "__main__":
    main()
