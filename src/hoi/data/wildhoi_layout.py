"""Where the WildHOI release's files lie and how its tracks split (torch-free: the workflow lists a run's videos with
it while it parses the rules): :class:`WildHOILayout` (the file patterns and field names, described in
:mod:`hoi.data.wildhoi`), :func:`wildhoi_videos` (a category's tracks and their splits, from a directory listing and
the split file) and :func:`wildhoi_frames_folder` (a track's frame images). The converter is :mod:`hoi.data.wildhoi`.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import Any

from hoi.tables.joints import NUM_BODY_POSE, NUM_JOINTS

RELEASE_NAMES: dict[str, str] = {"baseball_bat": "baseball", "tennis_racket": "tennis"}


@dataclass(frozen=True)
class Field:
    """One field of a release file: where to find it and what it must look like.

    Attributes:
        name: our name for it (used in error messages and in the code).
        keys: accepted key names, first present wins.
        shape: per-frame shape; ints, ``None`` (any length) or ``"K"`` (the category's object keypoint count).
        required: a missing optional field takes ``default``.
        nonfinite: ``"error"`` (ValueError) or ``"drop"`` (the frame is dropped; ``None`` values read as NaN).
        truncate: the first axis may be longer than ``shape[0]``; the first rows are kept.
        scalar_ok: a single number fills the whole shape (e.g. one focal length for ``fx`` and ``fy``).
        default: value of a missing optional field.
    """

    name: str
    keys: tuple[str, ...]
    shape: tuple[Any, ...]
    required: bool = True
    nonfinite: str = "error"
    truncate: bool = False
    scalar_ok: bool = False
    default: float | None = None


#: Keys tried for the frame id of a record (records) or the frame id array (arrays over frames).
FRAME_ID_KEYS: tuple[str, ...] = ("frame_id", "frame_ids", "frame", "frames", "frame_idx")

#: ``{obj}/hoi_kps/{video}/{hoi}_hoi_kps.pkl``: arrays over frames (frame ids required).
HOI_KPS_FIELDS: tuple[Field, ...] = (
    Field("smpl_kps", ("smpl_kps_seq", "smpl_kps"), (NUM_JOINTS, 2), nonfinite="drop", truncate=True),
    Field("object_kps", ("object_kps_seq", "object_kps"), ("K", 2), nonfinite="drop", truncate=True),
    Field("cam_R", ("cam_R_seq", "cam_R"), (3, 3)),
    Field("cam_T", ("cam_T_seq", "cam_T"), (3,)),
    Field("focal", ("focal_seq", "focal"), (2,), scalar_ok=True),
    Field("princpt", ("princpt_seq", "princpt"), (2,)),
)

#: ``{obj}/smplx_tuned/{video}/{hoi}_smplx.pkl``: per-frame records (the camera there is not used: the
#: keypoint file's camera is the one its 2D keypoints were projected with).
SMPLX_FIELDS: tuple[Field, ...] = (
    Field("betas", ("betas", "smplx_betas", "shape"), (None,)),
    Field("body_pose", ("body_pose", "smplx_body_pose"), (NUM_BODY_POSE, 3)),
)

#: ``{obj}/object_pose/{video}/{hoi}_obj_RT.pkl``: per-frame records, camera frame.
OBJECT_POSE_FIELDS: tuple[Field, ...] = (
    Field("rotmat", ("rotmat", "obj_rotmat", "R"), (3, 3), nonfinite="drop"),
    Field("trans", ("trans", "obj_trans", "T", "t"), (3,), nonfinite="drop"),
    Field("success", ("success", "valid"), (), required=False, nonfinite="drop", default=1.0),
    Field("rot_angle", ("rot_angle",), (), required=False, nonfinite="drop", default=0.0),
)

#: Test annotation of one frame (body frame; ``focal``/``princpt`` must agree with the keypoint file).
TEST_FIELDS: tuple[Field, ...] = (
    Field("betas", ("smplx_betas", "betas"), (None,)),
    Field("body_pose", ("smplx_body_pose", "body_pose"), (NUM_BODY_POSE, 3)),
    Field("obj_R", ("obj_rel_rotmat", "object_rel_rotmat"), (3, 3)),
    Field("obj_t", ("obj_rel_trans", "object_rel_trans"), (3,)),
    Field("obj_scale", ("object_scale", "obj_scale"), ()),
    Field("focal", ("focal",), (2,), scalar_ok=True),
    Field("princpt", ("princpt",), (2,)),
)

#: Mask file keys: entries for the person and the object, and inside an entry the packed crop, its inclusive
#: box ``x1, y1, x2, y2`` and its shape ``(h, w)``. An entry may also be a full-image 2-D array.
MASK_KEYS: dict[str, tuple[str, ...]] = {
    "person": ("human", "person"),
    "object": ("object",),
    "mask": ("mask",),
    "box": ("mask_box", "box"),
    "shape": ("mask_shape", "shape"),
    "image_shape": ("image_shape", "img_shape"),
}

#: Split JSON keys (lists of video ids, or of ``{video}_{hoi}`` / ``{video}_{hoi}_{frame}`` ids).
SPLIT_KEYS: dict[str, tuple[str, ...]] = {
    "train": ("train_videos", "train"),
    "test": ("test_videos", "test"),
    "test_frames": ("test_frames",),
}


@dataclass(frozen=True)
class WildHOILayout:
    """Where the release's files are and how their contents map to ours (module docstring)."""

    hoi_kps: str = "{obj}/hoi_kps/{video}/{hoi}_hoi_kps.pkl"
    smplx: str = "{obj}/smplx_tuned/{video}/{hoi}_smplx.pkl"
    object_pose: str = "{obj}/object_pose/{video}/{hoi}_obj_RT.pkl"
    mask: str = "{obj}/hoi_mask/{video}/{hoi}/{frame}.pkl"
    image: str = "{obj}/images_temp/{video}/{frame}.jpg"
    split: tuple[str, ...] = ("{obj}/train_test_split.json", "train_test_split.json")
    test: tuple[str, ...] = (
        "{obj}/annotation_hoi/test/{video}_{hoi}_{frame}.pkl",
        "annotation_hoi/{obj}/test/{video}_{hoi}_{frame}.pkl",
    )
    hoi_kps_fields: tuple[Field, ...] = HOI_KPS_FIELDS
    smplx_fields: tuple[Field, ...] = SMPLX_FIELDS
    object_pose_fields: tuple[Field, ...] = OBJECT_POSE_FIELDS
    test_fields: tuple[Field, ...] = TEST_FIELDS
    frame_id_keys: tuple[str, ...] = FRAME_ID_KEYS
    mask_keys: Mapping[str, tuple[str, ...]] = dc_field(default_factory=lambda: dict(MASK_KEYS))
    split_keys: Mapping[str, tuple[str, ...]] = dc_field(default_factory=lambda: dict(SPLIT_KEYS))
    #: frame ids stored as integers are formatted with this for file names.
    frame_format: str = "{:06d}"
    fps: float = 30.0
    success_threshold: float = 0.5
    #: articulation name -> object pose field holding it (radians).
    articulation_fields: Mapping[str, str] = dc_field(default_factory=lambda: {"steer": "rot_angle"})
    #: category -> ``(R_a (3, 3), t_a (3,))`` with release mesh vertices ``= V_ours @ R_a.T + t_a``.
    template_align: Mapping[str, tuple[Sequence, Sequence]] = dc_field(default_factory=dict)
    #: tolerance of the test annotation's intrinsics against the keypoint file's (relative, pixels).
    intrinsics_rtol: float = 1e-3
    rotation_atol: float = 1e-2


DEFAULT_LAYOUT = WildHOILayout()


def release_name(category: str) -> str:
    """The release's name of one of our categories (``baseball_bat -> baseball``)."""
    return RELEASE_NAMES.get(category, category)


def _lookup(container: Mapping, keys: Sequence[str]):
    for k in keys:
        if k in container:
            return k, container[k]
    return None, None


# ------------------------------------------------------------------------------------------------ layout


def _template_regex(template: str) -> re.Pattern:
    parts = re.split(r"(\{\w+\})", template)
    out = []
    for p in parts:
        m = re.fullmatch(r"\{(\w+)\}", p)
        out.append(f"(?P<{m.group(1)}>[^/]+?)" if m else re.escape(p))
    return re.compile("".join(out) + r"\Z")


def _scan_tracks(root: Path, obj: str, layout: WildHOILayout) -> list[tuple[str, str]]:
    """``(video, hoi)`` of every keypoint file, sorted, from a directory listing."""
    tmpl = layout.hoi_kps.replace("{obj}", obj)
    rx = _template_regex(tmpl)
    pattern = re.sub(r"\{\w+\}", "*", tmpl)
    tracks = set()
    for p in root.glob(pattern):
        m = rx.match(p.relative_to(root).as_posix())
        if m and p.is_file():
            tracks.add((m.group("video"), m.group("hoi")))
    return sorted(tracks)


def _find_split_file(root: Path, obj: str, layout: WildHOILayout) -> Path:
    tried = [root / t.format(obj=obj) for t in layout.split]
    for p in tried:
        if p.is_file():
            return p
    raise FileNotFoundError(f"no WildHOI split file; looked for {[str(p) for p in tried]}")


@dataclass
class _Split:
    path: Path
    train: set
    test: set
    has_test_list: bool

    def of(self, video: str, hoi: str) -> str | None:
        ids = {video, f"{video}_{hoi}"}
        tr, te = bool(ids & self.train), bool(ids & self.test)
        if tr and te:
            raise ValueError(f"{self.path}: video {video} (track {hoi}) is listed as both train and test")
        if tr:
            return "train"
        if te or not self.has_test_list:
            return "test"  # only a train list: the rest is test
        return None


def _load_split(root: Path, obj: str, layout: WildHOILayout) -> _Split:
    path = _find_split_file(root, obj, layout)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a readable JSON file ({e})") from None
    if isinstance(data, dict) and isinstance(data.get(obj), dict):
        data = data[obj]
    keys = layout.split_keys
    if not isinstance(data, dict) or not any(k in data for ks in keys.values() for k in ks):
        raise ValueError(
            f"{path}: no split for {obj!r} (expected keys {keys['train'] + keys['test']}, optionally under {obj!r})"
        )

    def ids(kind):
        k, v = _lookup(data, keys[kind])
        if k is None:
            return None
        if not isinstance(v, (list, tuple)):
            raise ValueError(f"{path}: {k!r} must be a list of ids")
        return {str(x) for x in v}

    train, test, frames = ids("train"), ids("test"), ids("test_frames")
    test_set = set(test or ())
    for f in frames or ():  # "{video}_{hoi}_{frame}"
        parts = f.split("_")
        test_set.add(parts[0])
    if train is None and test is None and frames is None:
        raise ValueError(f"{path}: no train or test list for {obj!r}")
    return _Split(path, set(train or ()), test_set, has_test_list=test is not None or frames is not None)


def wildhoi_videos(root: str | os.PathLike, category: str, layout: WildHOILayout = DEFAULT_LAYOUT) -> dict[str, str]:
    """``{video_id: split}`` of the category's tracks (``video_id = f"{video}_{hoi}"``), sorted by id.

    Cheap (a directory listing and the split JSON, no pickle is opened), for listing the DAG's videos at parse
    time. Tracks whose source video the split does not list are left out (when the JSON has a test list;
    with only a train list every other video is ``test``).
    """
    root = Path(root)
    obj = release_name(category)
    split = _load_split(root, obj, layout)
    out = {}
    for video, hoi in _scan_tracks(root, obj, layout):
        s = split.of(video, hoi)
        if s is not None:
            out[f"{video}_{hoi}"] = s
    return out


def _track_of(root: Path, obj: str, video_id: str, layout: WildHOILayout) -> tuple[str, str]:
    parts = video_id.split("_")
    for k in range(1, len(parts)):  # direct look-up first (no listing)
        video, hoi = "_".join(parts[:k]), "_".join(parts[k:])
        if (root / layout.hoi_kps.format(obj=obj, video=video, hoi=hoi)).is_file():
            return video, hoi
    for video, hoi in _scan_tracks(root, obj, layout):
        if f"{video}_{hoi}" == video_id:
            return video, hoi
    raise FileNotFoundError(
        f"{root}: no WildHOI keypoint file for video id {video_id!r} (pattern {layout.hoi_kps.replace('{obj}', obj)})"
    )


def wildhoi_frames_folder(
    root: str | os.PathLike, category: str, video_id: str, layout: WildHOILayout = DEFAULT_LAYOUT
) -> str:
    """The folder of a track's frame images (its source video's ``images_temp/{video}``): the track's "video" in
    the manifest, read by the frames stage as a folder of numbered frames."""
    root = Path(root)
    obj = release_name(category)
    video, hoi = _track_of(root, obj, video_id, layout)
    return str((root / layout.image.format(obj=obj, video=video, hoi=hoi, frame="0")).parent)
