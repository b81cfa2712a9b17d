"""Reader for the WildHOI authors' released layout -> this project's annotation tables.

The release (Huo et al., ACM MM 2024; code at github.com/huochf/WildHOI) is a tree of pickles per object
category. This module reads one category and writes one ``annotations/{category}/{video_id}.parquet`` per
person-object track (schema :mod:`hoi.tables.annotations`). Every pickle goes through
:func:`hoi.io.safe_pickle.safe_load_pickle` (numpy arrays and builtins only); a pickle referencing any other
global is refused with :class:`~hoi.io.safe_pickle.UnsafePickleError` naming the file.

Public API::

    wildhoi_videos(root, category, layout=DEFAULT_LAYOUT) -> {video_id: split}     # directory listing only
    read_wildhoi_video(root, category, video_id, layout=...) -> (columns, metadata)
    read_wildhoi_category(root, category, layout=...) -> {video_id: columns}
    convert_wildhoi(root, category, out_dir, layout=...) -> [out_dir/{video_id}.parquet written]
    write_wildhoi_video(root, category, video_id, out_path, layout=...) -> out_path   # one DAG job

Video ids
    ``{hoi}`` in the release names one person-object pair track inside the source video ``{video}`` (the
    authors' tracker numbers tracks ``000, 001, ...`` per video; videos are ``0000, 0001, ...``). Each
    ``(video, hoi)`` becomes one annotation video with id ``f"{video}_{hoi}"``, e.g. ``0007_002``. The split
    of a track is the split of its source video.

Layout (:class:`WildHOILayout`, paths relative to ``root``; ``{obj}`` is the release's name of the category,
:data:`RELEASE_NAMES`: ``baseball_bat -> baseball``, ``tennis_racket -> tennis``, others unchanged)

=================  ===========================================  ===================================================
file               default template                             content
=================  ===========================================  ===================================================
2D keypoints       ``{obj}/hoi_kps/{video}/{hoi}_hoi_kps.pkl``  arrays over frames (:data:`HOI_KPS_FIELDS`); defines
                                                                the rows of the table (one per frame id)
body fit           ``{obj}/smplx_tuned/{video}/{hoi}_smplx.pkl`` per-frame records (:data:`SMPLX_FIELDS`)
object pose        ``{obj}/object_pose/{video}/{hoi}_obj_RT.pkl`` per-frame records (:data:`OBJECT_POSE_FIELDS`)
masks (optional)   ``{obj}/hoi_mask/{video}/{hoi}/{frame}.pkl``  one pickle per frame (:data:`MASK_KEYS`)
image (optional)   ``{obj}/images_temp/{video}/{frame}.jpg``     only its header is read, for the image size
split              ``{obj}/train_test_split.json`` then         ``{obj: {"train_videos": [...], "test_videos":
                   ``train_test_split.json``                    [...], "test_frames": ["{video}_{hoi}_{frame}"]}}``
                                                                (the ``{obj}`` level may be absent)
test annotations   ``{obj}/annotation_hoi/test/{video}_{hoi}_   per-frame dict (:data:`TEST_FIELDS`), looked up for
(optional)         {frame}.pkl`` then ``annotation_hoi/{obj}/   the frames of test videos only
                   test/...``
=================  ===========================================  ===================================================

Containers: a file may hold per-frame records (a list of dicts, or a dict ``{frame_id: dict}``) or a dict of
arrays over frames (first axis = frame); every field is looked up the same way in both. Records without frame
ids are aligned with the keypoint file by position (the lengths must match); with frame ids, by id (ids are
compared as integers, so ``"000123" == 123``); a keypoint frame missing from the body or pose file is an error.

Fields (:class:`Field`): our name, the accepted keys (first present wins), the per-frame shape and what a
non-finite value means. A value is accepted when its shape equals the target, or has the same number of
elements (e.g. ``(1, 3) -> (3,)``, ``(63,) -> (21, 3)``, ``(1,) -> ()``); ``truncate`` fields may be longer on
their first axis and keep the first rows (the release stores more joints / object keypoints than the 22 + K
used here, and the authors' own loader keeps the first ones); ``scalar_ok`` accepts one number for both axes
(a single focal length). ``None`` in a shape means any length (betas). Errors are :class:`ValueError` naming
the file and the field: missing key, wrong shape, non-numeric values, and NaN/inf in a field whose
``nonfinite`` policy is ``"error"``. Fields with policy ``"drop"`` (2D keypoints, the object pose) may be
non-finite in single frames - the release marks failed frames that way - and such frames are kept in the
table with ``kept=False`` and a ``drop_reason``.

Conversion rules
    * Body frame and camera (docs/conventions.md): the release's ``cam_R, cam_T`` map the pelvis-centred SMPL-X body
      (zero global orientation) to the camera, ``X_cam = cam_R X + cam_T`` - the same convention as ours (the
      authors build their 2D keypoints as ``(J - J_pelvis) @ cam_R.T + cam_T``).
    * Object pose: the release's ``rotmat, trans`` are in the camera frame (``X_cam = V @ rotmat.T + trans``).
      Assumed - this is what the authors' own evaluation code does - and converted to the body frame:
      ``R_rel = cam_R^T rotmat``, ``t_rel = cam_R^T (trans - cam_T)``. Test annotations already hold the
      body-frame pose (``obj_rel_rotmat``, ``obj_rel_trans``, ``object_scale``) and are used directly; they also
      replace ``betas`` and ``body_pose`` of that frame (the manual pseudo ground truth beats the pipeline's).
      ``obj_scale`` is 1 elsewhere. A per-category ``template_align`` ``(R_a, t_a)`` (release mesh vertices
      ``= V_ours @ R_a.T + t_a``) maps the pose onto our template's canonical frame:
      ``obj_R = R_rel R_a``, ``obj_t = R_rel t_a + t_rel``; it defaults to the identity (unverified, see below).
    * 2D / 2.5D: ``hoi_kps_2d`` = the 22 SMPL-order joints then the first K object keypoints of the keypoint
      file (pixels); ``x25d = pixels_to_25d(hoi_kps_2d, K, cam_R, cam_T)`` (the rays of non-finite keypoints
      are NaN; the camera centre row is always set).
      ``keypoints`` = the joint part (the release's are projections of the fitted body, not a detector's),
      ``keypoint_conf`` = 1 where finite, else 0.
    * kept: the object pose succeeded (``success > success_threshold``, or a test annotation exists), the
      object pose is finite, and every 2D keypoint is finite; ``drop_reason`` names the first failed check.
    * Masks: the release stores SAM masks cropped to their tight box (``np.packbits`` of the crop, the
      inclusive box ``x1, y1, x2, y2`` and the crop shape); they are pasted into a full ``(height, width)``
      image and repacked with :func:`hoi.tables.pack_mask` (empty bytes when the file or the entry is missing).
      ``person_box`` / ``object_box`` are the mask boxes ``(x1, y1, x2 + 1, y2 + 1)`` (NaN when missing);
      ``box_iou`` their IoU.
    * Image size, first that applies: a full-image (unpacked 2-D) mask; an ``image_shape`` entry ``(H, W)``
      in the mask file; the JPEG header of the frame image; else ``round(2 * princpt)`` enlarged to contain
      the mask boxes. The last is a guess: in the authors' pipeline ``princpt`` is the centre of the SMPLer-X
      person crop, not of the image, so without images the sizes (and the pasted masks) are only
      approximately right. ``metadata["image_size_source"]`` lists which rules were used.
    * ``timestamp = frame_id / fps`` (``layout.fps``, 30 by default: the authors sample at ``30 // fps``);
      bicycle ``obj_articulation`` (``steer``) from the pose file's ``rot_angle`` when present, else 0;
      the residual columns are NaN (not computed for released data).

Uncertain (not checked against the real files; adjust the layout, not the code): the key names above are
taken from the authors' pipeline scripts, not from the released archive; whether the release ships
``smplx_tuned`` / ``hoi_mask`` / images at all; torch tensors inside ``smplx_tuned`` (SMPLer-X's ``focal`` and
``princpt`` may have been pickled as 0-d torch tensors, which the safe loader refuses); the order and meaning
of the release's object keypoints vs. our template's; and the release meshes' canonical frames (the extents
in the authors' code suggest baseball, cello and violin have their long axis along Z, ours along Y, so
``template_align`` is needed for those before ``obj_R`` / ``obj_t`` can be compared with our templates).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hoi.data.wildhoi_layout import (
    DEFAULT_LAYOUT,
    HOI_KPS_FIELDS,
    MASK_KEYS,
    OBJECT_POSE_FIELDS,
    RELEASE_NAMES,
    SMPLX_FIELDS,
    SPLIT_KEYS,
    TEST_FIELDS,
    Field,
    WildHOILayout,
    _load_split,
    _lookup,
    _track_of,
    release_name,
    wildhoi_frames_folder,
    wildhoi_videos,
)
from hoi.geometry import pixels_to_25d
from hoi.io import write_table
from hoi.io.safe_pickle import safe_load_pickle
from hoi.objects import load_template
from hoi.tables import detections as det_table
from hoi.tables import pack_mask, video_tables
from hoi.tables import truth as truth_table
from hoi.tables.annotations import REQUIRED_COLUMNS, SCHEMA, VERSION, box_iou
from hoi.tables.joints import SMPL_JOINT_NAMES

#: Our category name -> the release's directory / split-key name (others are the same).


# ----------------------------------------------------------------------------------------------- fields


def _target(field: Field, n_obj_kps: int) -> tuple:
    return tuple(n_obj_kps if d == "K" else d for d in field.shape)


def _conform(a: np.ndarray, field: Field, target: tuple, lead: int, where: str, key: str) -> np.ndarray:
    """Reshape ``a`` (``lead`` leading frame axes, then one frame's value) to ``(*lead_dims, *target)``."""
    head, frame = a.shape[:lead], a.shape[lead:]
    if None in target:  # any-length 1-D (betas): accept (n,), (1, n), ...
        if len(target) != 1:
            raise AssertionError("only 1-D shapes may have a free length")
        n = int(np.prod(frame)) if frame else 1
        if frame and max(frame) == n:
            return a.reshape(head + (n,))
        raise ValueError(f"{where}: field {field.name!r} (key {key!r}) has per-frame shape {frame}, expected a vector")
    if field.truncate and len(frame) == len(target) and frame[1:] == target[1:] and frame[0] >= target[0]:
        return a[(slice(None),) * lead + (slice(0, target[0]),)]
    size = int(np.prod(target)) if target else 1
    fsize = int(np.prod(frame)) if frame else 1
    if frame == target or fsize == size:
        return a.reshape(head + target)
    if field.scalar_ok and fsize == 1:
        return np.broadcast_to(a.reshape(head + (1,) * len(target)), head + target).copy()
    raise ValueError(
        f"{where}: field {field.name!r} (key {key!r}) has per-frame shape {frame}, expected "
        f"{target}" + (" or longer on the first axis" if field.truncate else "")
    )


def _as_float(value, field: Field, where: str, key: str, frame=None) -> np.ndarray:
    if value is None and field.nonfinite == "drop":
        return np.array(np.nan)
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        at = f" (frame {frame})" if frame is not None else ""
        raise ValueError(
            f"{where}: field {field.name!r} (key {key!r}){at} is not numeric ({type(value).__name__}: {e})"
        ) from None


def _check_finite(a: np.ndarray, field: Field, where: str, key: str, frame_ids: Sequence) -> None:
    if field.nonfinite == "drop":
        return
    bad = ~np.isfinite(a.reshape(len(a), -1)).all(1)
    if bad.any():
        frames = [frame_ids[i] for i in np.flatnonzero(bad)[:5]]
        raise ValueError(f"{where}: field {field.name!r} (key {key!r}) holds NaN or infinite values (frames {frames})")


class _Frames:
    """A release file as frames: ``records`` (list of dicts) or ``arrays`` (dict of arrays over frames)."""

    def __init__(self, obj: Any, where: str, id_keys: Sequence[str], need_ids: bool):
        self.where = where
        self.n_arrays = 0
        self.records: list[Mapping] | None = None
        self.arrays: Mapping | None = None
        ids: list | None = None
        if isinstance(obj, (list, tuple)):
            if not all(isinstance(r, Mapping) for r in obj):
                raise ValueError(f"{where}: expected a list of per-frame dicts")
            self.records = list(obj)
            got = [_lookup(r, id_keys)[0] is not None for r in self.records]
            if any(got) and not all(got):
                raise ValueError(f"{where}: some frames lack a frame id (keys {tuple(id_keys)})")
            if self.records and all(got):
                ids = [_lookup(r, id_keys)[1] for r in self.records]
        elif isinstance(obj, Mapping) and obj and all(isinstance(v, Mapping) for v in obj.values()):
            self.records = list(obj.values())  # {frame_id: record}
            ids = list(obj.keys())
        elif isinstance(obj, Mapping):
            self.arrays = obj
            key, value = _lookup(obj, id_keys)
            if key is not None:
                ids = list(np.asarray(value).reshape(-1).tolist())
            else:  # no ids: the frame count is the first axis of the first array
                first = next((np.shape(v) for v in obj.values() if np.ndim(v) >= 1), None)
                self.n_arrays = first[0] if first else 0
        else:
            raise ValueError(f"{where}: expected per-frame records or a dict of arrays, got {type(obj).__name__}")
        if ids is None and need_ids:
            raise ValueError(f"{where}: missing field 'frame_id' (looked for keys {tuple(id_keys)})")
        self.raw_ids = ids
        self.ids = None if ids is None else [_int_frame(f, where) for f in ids]
        if self.ids is not None and len(set(self.ids)) != len(self.ids):
            raise ValueError(f"{where}: duplicate frame ids")

    def __len__(self):
        if self.records is not None:
            return len(self.records)
        return len(self.ids) if self.ids is not None else self.n_arrays

    def get(self, field: Field, n_obj_kps: int = 0, rows: Sequence[int] | None = None) -> np.ndarray:
        """``(len(rows), *shape)`` float64 of ``field`` at ``rows`` (all frames when None), validated."""
        target = _target(field, n_obj_kps)
        if self.records is not None:
            rows = range(len(self.records)) if rows is None else rows
            out, used = [], None
            for i in rows:
                rec = self.records[i]
                key, value = _lookup(rec, field.keys)
                fid = self.raw_ids[i] if self.raw_ids is not None else i
                if key is None:
                    if field.required:
                        raise ValueError(
                            f"{self.where}: missing field {field.name!r} (frame {fid}; looked for keys {field.keys})"
                        )
                    out.append(np.full(target, field.default, dtype=np.float64))
                    continue
                used = key
                a = _as_float(value, field, self.where, key, fid)
                if a.ndim == 0 and np.isnan(a) and field.nonfinite == "drop":
                    a = np.full(target, np.nan)
                out.append(_conform(a, field, target, 0, self.where, key))
            if None in target and len({a.shape for a in out}) > 1:
                raise ValueError(f"{self.where}: field {field.name!r} changes length between frames")
            arr = np.stack(out) if out else np.zeros((0,) + tuple(d or 0 for d in target))
            key = used or field.keys[0]
        else:
            key, value = _lookup(self.arrays, field.keys)
            if key is None:
                if field.required:
                    raise ValueError(f"{self.where}: missing field {field.name!r} (looked for keys {field.keys})")
                n = len(self) if rows is None else len(rows)
                return np.full((n,) + target, field.default, dtype=np.float64)
            a = _as_float(value, field, self.where, key)
            if a.ndim == 0 or a.shape[0] != len(self):
                raise ValueError(
                    f"{self.where}: field {field.name!r} (key {key!r}) has shape {a.shape}, expected "
                    f"{len(self)} frames on its first axis"
                )
            arr = _conform(a, field, target, 1, self.where, key)
            if rows is not None:
                arr = arr[np.asarray(rows, dtype=np.int64)]
        fids = self.raw_ids if rows is None or self.raw_ids is None else [self.raw_ids[i] for i in rows]
        _check_finite(arr, field, self.where, key, fids if fids is not None else list(range(len(arr))))
        return arr

    def rows_for(self, frame_ids: Sequence[int], other: str) -> list[int]:
        """Row index of each of ``frame_ids`` (by id, else by position when lengths match)."""
        if self.ids is None:
            if len(self) != len(frame_ids):
                raise ValueError(
                    f"{self.where}: {len(self)} frames without frame ids, but {other} has "
                    f"{len(frame_ids)}; cannot align them"
                )
            return list(range(len(frame_ids)))
        pos = {f: i for i, f in enumerate(self.ids)}
        missing = [f for f in frame_ids if f not in pos]
        if missing:
            raise ValueError(f"{self.where}: no entry for frames {missing[:5]} of {other}")
        return [pos[f] for f in frame_ids]


def _int_frame(f, where: str) -> int:
    if isinstance(f, (bytes, bytearray)):
        f = f.decode()
    try:
        return int(f)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: frame id {f!r} is not an integer") from None


def _check_rotations(R: np.ndarray, name: str, where: str, atol: float, frame_ids: Sequence) -> None:
    ok = np.isfinite(R.reshape(len(R), -1)).all(1)
    if not ok.any():
        return
    err = np.abs(np.einsum("tji,tjk->tik", R[ok], R[ok]) - np.eye(3)).max((1, 2))
    det = np.linalg.det(R[ok])
    bad = (err > atol) | (det < 0)
    if bad.any():
        fids = [frame_ids[i] for i in np.flatnonzero(ok)[bad][:5]]
        raise ValueError(f"{where}: field {name!r} is not a rotation matrix (frames {fids})")


def _load(path: Path):
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing WildHOI file")
    return safe_load_pickle(path)


# ------------------------------------------------------------------------------------------------- masks


def _mask_entry(entry, where: str, which: str, keys: Mapping[str, tuple[str, ...]]):
    """``None``, ``("full", mask)`` or ``("crop", crop, x1, y1)``."""
    if entry is None:
        return None
    if isinstance(entry, np.ndarray) and entry.ndim == 2:
        return ("full", entry.astype(bool))
    if not isinstance(entry, Mapping):
        raise ValueError(f"{where}: {which} mask must be a dict or a 2-D array, got {type(entry).__name__}")
    _, packed = _lookup(entry, keys["mask"])
    if packed is None:
        return None
    _, box = _lookup(entry, keys["box"])
    _, shape = _lookup(entry, keys["shape"])
    if box is None or shape is None:
        raise ValueError(f"{where}: {which} mask lacks its box or shape (keys {keys['box']}, {keys['shape']})")
    try:
        x1, y1, x2, y2 = (int(round(float(v))) for v in np.asarray(box).reshape(-1))
        h, w = (int(v) for v in np.asarray(shape).reshape(-1)[:2])
    except (TypeError, ValueError):
        raise ValueError(f"{where}: {which} mask box {box!r} / shape {shape!r} malformed") from None
    if (y2 - y1 + 1, x2 - x1 + 1) != (h, w) or h <= 0 or w <= 0:
        raise ValueError(f"{where}: {which} mask box {[x1, y1, x2, y2]} does not fit its shape {(h, w)}")
    data = np.asarray(packed)
    if data.ndim == 2 and data.shape == (h, w):  # stored unpacked
        return ("crop", data.astype(bool), x1, y1)
    data = data.astype(np.uint8).reshape(-1)
    if len(data) != (h * w + 7) // 8:
        raise ValueError(f"{where}: {which} mask has {len(data)} packed bytes, expected {(h * w + 7) // 8} for {h}x{w}")
    return ("crop", np.unpackbits(data, count=h * w).astype(bool).reshape(h, w), x1, y1)


def _entry_box(e) -> np.ndarray:
    if e is None:
        return np.full(4, np.nan)
    if e[0] == "full":
        ys, xs = np.nonzero(e[1])
        if not len(xs):
            return np.full(4, np.nan)
        return np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], dtype=np.float64)
    _, crop, x1, y1 = e
    return np.array([x1, y1, x1 + crop.shape[1], y1 + crop.shape[0]], dtype=np.float64)


def _paste(e, H: int, W: int) -> bytes:

    if e is None:
        return b""
    if e[0] == "full":
        m = e[1]
        if m.shape != (H, W):
            canvas = np.zeros((H, W), bool)
            h, w = min(H, m.shape[0]), min(W, m.shape[1])
            canvas[:h, :w] = m[:h, :w]
            m = canvas
        return pack_mask(m)
    _, crop, x1, y1 = e
    canvas = np.zeros((H, W), bool)
    ys, xs = max(0, y1), max(0, x1)
    ye, xe = min(H, y1 + crop.shape[0]), min(W, x1 + crop.shape[1])
    if ye > ys and xe > xs:
        canvas[ys:ye, xs:xe] = crop[ys - y1 : ye - y1, xs - x1 : xe - x1]
    return pack_mask(canvas)


def _image_size(path: Path) -> tuple[int, int] | None:
    if not path.is_file():
        return None
    from PIL import Image

    try:
        with Image.open(path) as im:
            return int(im.size[0]), int(im.size[1])
    except OSError as e:
        raise ValueError(f"{path}: unreadable image ({e})") from None


# ---------------------------------------------------------------------------------------------- reading


def read_wildhoi_video(
    root: str | os.PathLike,
    category: str,
    video_id: str,
    layout: WildHOILayout = DEFAULT_LAYOUT,
    split: str | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The annotation columns and table metadata of one track ``video_id = f"{video}_{hoi}"``."""
    cols, meta, _ = _read_track(root, category, video_id, layout, split)
    return cols, meta


def _read_track(
    root: str | os.PathLike,
    category: str,
    video_id: str,
    layout: WildHOILayout = DEFAULT_LAYOUT,
    split: str | None = None,
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """:func:`read_wildhoi_video`, and the release pipeline's own body and object estimates of every frame
    (before the test annotations replace them; body frame, aligned to our template) and which frames the test
    annotations cover: ``(columns, metadata, estimates)``.

    Args:
        split: the track's split; looked up in the split JSON when None.
    Raises:
        ValueError: a field is missing, misshapen or non-finite (the message names the file and the field).
        FileNotFoundError: a required file is missing (keypoints, body fit, object pose, split).
        UnsafePickleError: a pickle references a disallowed global.
    """
    root = Path(root)
    obj = release_name(category)
    template = load_template(category)
    video, hoi = _track_of(root, obj, video_id, layout)
    if split is None:
        split = _load_split(root, obj, layout).of(video, hoi)
        if split is None:
            raise ValueError(f"{video_id}: the split file does not list video {video}")
    fmt = dict(obj=obj, video=video, hoi=hoi)
    art_names = sorted(template.articulation)

    # 1. 2D keypoints and camera (define the rows)
    kp = _read_keypoints(root, layout, fmt, template.num_keypoints)
    # 2. body fit
    betas, body_pose, sx_path = _read_body(root, layout, fmt, kp)
    # 3. object pose (camera frame) -> body frame
    R_rel, t_rel, success, articulation = _read_object_pose(root, layout, fmt, kp, art_names)
    obj_scale = np.ones(len(kp.frame_ids))
    # 4. test annotations (body-frame pose, replaces the pipeline's for those frames, in place)
    pipeline = {"betas": betas.copy(), "body_pose": body_pose.copy(), "obj_R": R_rel.copy(), "obj_t": t_rel.copy()}
    if split == "test":
        annotated = _apply_test_annotations(root, layout, fmt, kp, sx_path, betas, body_pose, R_rel, t_rel, obj_scale)
    else:
        annotated = np.zeros(len(kp.frame_ids), bool)
    # 5. the release mesh's canonical frame -> our template's
    align = layout.template_align.get(category)
    if align is not None:
        R_rel, t_rel = _align_to_template(R_rel, t_rel, align)
        pipeline["obj_R"], pipeline["obj_t"] = _align_to_template(pipeline["obj_R"], pipeline["obj_t"], align)
    # 6. kept / drop_reason and 2.5D
    hoi_kps_2d = np.concatenate([kp.smpl_kps, kp.obj_kps], 1)
    kept, reasons = _kept_frames(hoi_kps_2d, R_rel, t_rel, success, annotated, layout.success_threshold)
    x25d = _rays_25d(hoi_kps_2d, kp.K, kp.cam_R, kp.cam_T)
    # 7. masks, boxes, image size
    masks = _read_masks(root, layout, fmt, kp.raw_ids, kp.princpt)
    # 8. the table
    body = {"betas": betas, "body_pose": body_pose}
    pose = {"obj_R": R_rel, "obj_t": t_rel, "obj_scale": obj_scale, "obj_articulation": articulation}
    cols = _track_columns(video_id, split, layout.fps, kp, body, pose, kept, reasons, masks, hoi_kps_2d, x25d)
    meta = _track_metadata(category, video_id, split, layout, template, fmt, art_names, masks, kp, annotated, align)
    return cols, meta, {**pipeline, "annotated": annotated}


@dataclass
class _TrackKeypoints:
    """One track's keypoint file, which defines the rows of its table (``T`` frames, ``K_o`` object keypoints).

    Attributes:
        path: the keypoint file.
        frame_ids: ``(T,)`` integer frame ids.
        raw_ids: ``(T,)`` frame ids as the release's file names spell them (``"000123"``).
        smpl_kps: ``(T, 22, 2)`` pixels, the SMPL-order joints (NaN where the release failed).
        obj_kps: ``(T, K_o, 2)`` pixels, the first ``K_o`` object keypoints of the file.
        cam_R: ``(T, 3, 3)`` body-to-camera rotations (checked to be rotations).
        cam_T: ``(T, 3)`` body-to-camera translations.
        focal: ``(T, 2)`` ``fx, fy`` (positive).
        princpt: ``(T, 2)`` ``cx, cy``.
        K: ``(T, 4)`` ``fx, fy, cx, cy``.
    """

    path: Path
    frame_ids: list[int]
    raw_ids: list[str]
    smpl_kps: np.ndarray
    obj_kps: np.ndarray
    cam_R: np.ndarray
    cam_T: np.ndarray
    focal: np.ndarray
    princpt: np.ndarray
    K: np.ndarray


def _read_keypoints(root: Path, layout: WildHOILayout, fmt: dict, n_obj_kps: int) -> _TrackKeypoints:
    """Read and check the 2D keypoints and the camera of one track (``fmt``: ``obj``, ``video``, ``hoi``).

    Raises:
        ValueError: a field is missing, misshapen or non-finite; ``cam_R`` is not a rotation; a focal length
            is not positive.
    """
    kp_path = root / layout.hoi_kps.format(**fmt)
    kp = _Frames(_load(kp_path), str(kp_path), layout.frame_id_keys, need_ids=True)
    fields = {f.name: f for f in layout.hoi_kps_fields}
    raw_ids = [f if isinstance(f, str) else layout.frame_format.format(int(f)) for f in kp.raw_ids]
    smpl_kps = kp.get(fields["smpl_kps"])
    obj_kps = kp.get(fields["object_kps"], n_obj_kps)
    cam_R = kp.get(fields["cam_R"])
    cam_T = kp.get(fields["cam_T"])
    focal = kp.get(fields["focal"])
    princpt = kp.get(fields["princpt"])
    _check_rotations(cam_R, "cam_R", str(kp_path), layout.rotation_atol, kp.raw_ids)
    if (focal <= 0).any():
        raise ValueError(f"{kp_path}: field 'focal' has non-positive values")
    K = np.concatenate([focal, princpt], 1)
    return _TrackKeypoints(kp_path, kp.ids, raw_ids, smpl_kps, obj_kps, cam_R, cam_T, focal, princpt, K)


def _read_body(
    root: Path, layout: WildHOILayout, fmt: dict, kp: _TrackKeypoints
) -> tuple[np.ndarray, np.ndarray, Path]:
    """The body fit at the keypoint file's frames: ``betas (T, n_betas)``, ``body_pose (T, 21, 3)`` and the
    body file's path.

    Raises:
        ValueError: a field is missing, misshapen or non-finite, or a keypoint frame has no body record.
    """
    sx_path = root / layout.smplx.format(**fmt)
    sx = _Frames(_load(sx_path), str(sx_path), layout.frame_id_keys, need_ids=False)
    sx_rows = sx.rows_for(kp.frame_ids, str(kp.path))
    sfields = {f.name: f for f in layout.smplx_fields}
    betas = sx.get(sfields["betas"], rows=sx_rows)
    body_pose = sx.get(sfields["body_pose"], rows=sx_rows)
    return betas, body_pose, sx_path


def _read_object_pose(
    root: Path, layout: WildHOILayout, fmt: dict, kp: _TrackKeypoints, art_names: Sequence[str]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The release pipeline's object pose at the keypoint file's frames, converted from the camera frame to the
    body frame (``R_rel = cam_R^T rotmat``, ``t_rel = cam_R^T (trans - cam_T)``).

    Returns:
        ``R_rel (T, 3, 3)``, ``t_rel (T, 3)`` (NaN where the release failed), ``success (T,)`` and
        ``articulation (T, max(1, A))`` for the ``A`` articulation names (radians; 0 where absent or NaN).
    Raises:
        ValueError: a field is missing or misshapen, ``rotmat`` is not a rotation, or a keypoint frame has no
            pose record.
    """
    op_path = root / layout.object_pose.format(**fmt)
    op = _Frames(_load(op_path), str(op_path), layout.frame_id_keys, need_ids=False)
    op_rows = op.rows_for(kp.frame_ids, str(kp.path))
    ofields = {f.name: f for f in layout.object_pose_fields}
    R_obj = op.get(ofields["rotmat"], rows=op_rows)
    t_obj = op.get(ofields["trans"], rows=op_rows)
    success = op.get(ofields["success"], rows=op_rows)
    _check_rotations(
        R_obj, "rotmat", str(op_path), layout.rotation_atol, [op.raw_ids[i] if op.raw_ids else i for i in op_rows]
    )
    R_rel = kp.cam_R.transpose(0, 2, 1) @ R_obj
    t_rel = np.einsum("tji,tj->ti", kp.cam_R, t_obj - kp.cam_T)
    articulation = np.zeros((len(kp.frame_ids), max(1, len(art_names))))
    for j, name in enumerate(art_names):
        fname = layout.articulation_fields.get(name)
        if fname in ofields:
            articulation[:, j] = np.nan_to_num(op.get(ofields[fname], rows=op_rows), nan=0.0)
    return R_rel, t_rel, success, articulation


def _apply_test_annotations(
    root: Path,
    layout: WildHOILayout,
    fmt: dict,
    kp: _TrackKeypoints,
    sx_path: Path,
    betas: np.ndarray,
    body_pose: np.ndarray,
    R_rel: np.ndarray,
    t_rel: np.ndarray,
    obj_scale: np.ndarray,
) -> np.ndarray:
    """Overwrite, in place, the frames that have a test annotation file with its body-frame pose and body:
    ``betas (T, n_betas)``, ``body_pose (T, 21, 3)``, ``R_rel (T, 3, 3)``, ``t_rel (T, 3)``, ``obj_scale (T,)``.

    Returns:
        ``(T,)`` bool, the annotated frames.
    Raises:
        ValueError: an annotation is not a dict, has a field missing or misshapen, a different number of betas
            than the body file (``sx_path``), intrinsics that disagree with the keypoint file, or a non-rotation.
    """
    tfields = {f.name: f for f in layout.test_fields}
    annotated = np.zeros(len(kp.frame_ids), bool)
    for i, fr in enumerate(kp.raw_ids):
        path = next((p for p in (root / t.format(frame=fr, **fmt) for t in layout.test) if p.is_file()), None)
        if path is None:
            continue
        vals = _read_test_annotation(path, tfields, layout, kp, i, betas.shape[1:], sx_path)
        betas[i], body_pose[i] = vals["betas"], vals["body_pose"]
        R_rel[i], t_rel[i], obj_scale[i] = vals["obj_R"], vals["obj_t"], vals["obj_scale"]
        annotated[i] = True
    return annotated


def _read_test_annotation(
    path: Path,
    tfields: Mapping[str, Field],
    layout: WildHOILayout,
    kp: _TrackKeypoints,
    i: int,
    betas_shape: tuple,
    sx_path: Path,
) -> dict[str, np.ndarray]:
    """The checked fields of the test annotation ``path`` of keypoint row ``i``: ``{name: value}`` with
    ``betas (n_betas,)``, ``body_pose (21, 3)``, ``obj_R (3, 3)``, ``obj_t (3,)``, ``obj_scale ()``,
    ``focal (2,)``, ``princpt (2,)``.

    Raises:
        ValueError: see :func:`_apply_test_annotations`.
    """
    fr = kp.raw_ids[i]
    rec = _load(path)
    if not isinstance(rec, Mapping):
        raise ValueError(f"{path}: expected a dict, got {type(rec).__name__}")
    ta = _Frames([rec], str(path), (), need_ids=False)
    vals = {name: ta.get(f)[0] for name, f in tfields.items()}
    if vals["betas"].shape != betas_shape:
        raise ValueError(f"{path}: field 'betas' has {vals['betas'].shape[0]} values, {sx_path} has {betas_shape[0]}")
    for name, ref in (("focal", kp.focal[i]), ("princpt", kp.princpt[i])):
        if not np.allclose(vals[name], ref, rtol=layout.intrinsics_rtol, atol=1e-2):
            raise ValueError(
                f"{path}: field {name!r} {vals[name].tolist()} disagrees with {kp.path} ({ref.tolist()}) for frame {fr}"
            )
    _check_rotations(vals["obj_R"][None], "obj_R", str(path), layout.rotation_atol, [fr])
    return vals


def _align_to_template(R: np.ndarray, t: np.ndarray, align: tuple[Sequence, Sequence]) -> tuple[np.ndarray, np.ndarray]:
    """Map body-frame poses ``R (T, 3, 3)``, ``t (T, 3)`` of the release mesh onto our template's canonical frame
    (``align = (R_a (3, 3), t_a (3,))``, release vertices ``= V_ours @ R_a.T + t_a``): ``(R R_a, R t_a + t)``."""
    R_a, t_a = np.asarray(align[0], np.float64).reshape(3, 3), np.asarray(align[1], np.float64).reshape(3)
    t = np.einsum("tij,j->ti", R, t_a) + t
    return R @ R_a, t


def _kept_frames(
    hoi_kps_2d: np.ndarray,
    R_rel: np.ndarray,
    t_rel: np.ndarray,
    success: np.ndarray,
    annotated: np.ndarray,
    success_threshold: float,
) -> tuple[np.ndarray, list[str]]:
    """Which frames are kept, and why the others are not.

    Args:
        hoi_kps_2d: ``(T, 22 + K_o, 2)`` pixels.
        R_rel, t_rel: ``(T, 3, 3)``, ``(T, 3)`` the body-frame object pose.
        success: ``(T,)`` the release's object pose success (ignored where ``annotated``).
        annotated: ``(T,)`` bool, frames with a test annotation.
    Returns:
        ``kept (T,)`` bool and ``T`` drop reasons (``""`` for a kept frame; the first failed check).
    """
    n = len(hoi_kps_2d)
    kps_ok = np.isfinite(hoi_kps_2d.reshape(n, -1)).all(1)
    pose_ok = np.isfinite(np.concatenate([R_rel.reshape(n, -1), t_rel], 1)).all(1)
    kept = np.zeros(n, bool)
    reasons = []
    for i in range(n):
        if not annotated[i] and not (success[i] > success_threshold):
            reasons.append(f"object pose failed (success {success[i]:.2f})")
        elif not pose_ok[i]:
            reasons.append("object pose not finite")
        elif not kps_ok[i]:
            reasons.append("2D keypoints not finite")
        else:
            reasons.append("")
            kept[i] = True
    return kept, reasons


def _rays_25d(hoi_kps_2d: np.ndarray, K: np.ndarray, cam_R: np.ndarray, cam_T: np.ndarray) -> np.ndarray:
    """2.5D of the keypoints: ``(T, 22 + K_o + 1, 3)`` body-frame ray directions, then the camera centre row.

    Args:
        hoi_kps_2d: ``(T, 22 + K_o, 2)`` pixels; the rays of non-finite keypoints are NaN.
        K: ``(T, 4)``; cam_R: ``(T, 3, 3)``; cam_T: ``(T, 3)``.
    """
    kp_finite = np.isfinite(hoi_kps_2d).all(-1)  # (n, 22 + K); non-finite keypoints get NaN rays
    x25d = pixels_to_25d(
        torch.from_numpy(np.where(kp_finite[..., None], hoi_kps_2d, 0.0)),
        torch.from_numpy(K),
        torch.from_numpy(cam_R),
        torch.from_numpy(cam_T),
    ).numpy()
    x25d[:, :-1][~kp_finite] = np.nan
    return x25d


@dataclass
class _TrackMasks:
    """The masks of one track's ``T`` frames pasted into their images.

    Attributes:
        person_box, object_box: ``(T, 4)`` ``x1, y1, x2 + 1, y2 + 1`` (NaN without a mask).
        person_mask, object_mask: ``T`` :func:`hoi.tables.pack_mask` bytes (empty without a mask).
        width, height: ``(T,)`` int64 image size.
        sources: which image size rules were used (module docstring).
    """

    person_box: np.ndarray
    object_box: np.ndarray
    person_mask: list[bytes]
    object_mask: list[bytes]
    width: np.ndarray
    height: np.ndarray
    sources: set[str]


def _read_masks(
    root: Path, layout: WildHOILayout, fmt: dict, raw_ids: Sequence[str], princpt: np.ndarray
) -> _TrackMasks:
    """Masks, boxes and image size of every frame ``raw_ids`` (``T``); ``princpt (T, 2)`` for the last
    image size rule.

    Raises:
        ValueError: a mask file or entry is malformed, or a frame image is unreadable.
    """
    n = len(raw_ids)
    out = _TrackMasks(
        person_box=np.full((n, 4), np.nan),
        object_box=np.full((n, 4), np.nan),
        person_mask=[b""] * n,
        object_mask=[b""] * n,
        width=np.zeros(n, np.int64),
        height=np.zeros(n, np.int64),
        sources=set(),
    )
    for i, fr in enumerate(raw_ids):
        entries, size, src = _mask_file(root / layout.mask.format(frame=fr, **fmt), layout.mask_keys)
        if size is None:
            size = _image_size(root / layout.image.format(frame=fr, **fmt))
            src = "image"
        pb, ob = _entry_box(entries["person"]), _entry_box(entries["object"])
        if size is None:
            size = _size_from_princpt(princpt[i], pb, ob)
            src = "2*princpt"
        out.sources.add(src)
        out.width[i], out.height[i] = size
        out.person_box[i], out.object_box[i] = pb, ob
        out.person_mask[i] = _paste(entries["person"], size[1], size[0])
        out.object_mask[i] = _paste(entries["object"], size[1], size[0])
    return out


def _mask_file(mpath: Path, mk: Mapping[str, tuple[str, ...]]) -> tuple[dict, tuple[int, int] | None, str | None]:
    """One frame's mask file: ``({"person": entry, "object": entry}, (width, height) or None, size source)``
    (entries as :func:`_mask_entry`; no entries and no size when the file is missing). The size comes from a
    full-image ``(H, W)`` mask, else from the file's ``image_shape`` ``(H, W)``."""
    entries, size, src = {"person": None, "object": None}, None, None
    if mpath.is_file():
        m = safe_load_pickle(mpath)
        if not isinstance(m, Mapping):
            raise ValueError(f"{mpath}: expected a dict of masks, got {type(m).__name__}")
        for which in ("person", "object"):
            entries[which] = _mask_entry(_lookup(m, mk[which])[1], str(mpath), which, mk)
        full = [e[1].shape for e in entries.values() if e is not None and e[0] == "full"]
        if full:
            size, src = (full[0][1], full[0][0]), "mask"
        elif _lookup(m, mk["image_shape"])[0] is not None:
            hw = np.asarray(_lookup(m, mk["image_shape"])[1]).reshape(-1)
            size, src = (int(hw[1]), int(hw[0])), "mask image_shape"
    return entries, size, src


def _size_from_princpt(princpt: np.ndarray, person_box: np.ndarray, object_box: np.ndarray) -> tuple[int, int]:
    """The image size guess ``(width, height)``: ``round(2 * princpt)`` (``princpt (2,)``) enlarged to contain
    the mask boxes ``(4,)`` (NaN when missing); at least 1."""
    boxes = np.stack([person_box, object_box])
    ext = np.nanmax(boxes[:, 2:], 0) if np.isfinite(boxes).any() else np.zeros(2)
    ext = np.nan_to_num(ext)
    return (
        max(1, int(round(2 * princpt[0])), int(ext[0])),
        max(1, int(round(2 * princpt[1])), int(ext[1])),
    )


def _track_columns(
    video_id: str,
    split: str,
    fps: float,
    kp: _TrackKeypoints,
    body: Mapping[str, np.ndarray],
    pose: Mapping[str, np.ndarray],
    kept: np.ndarray,
    reasons: list[str],
    masks: _TrackMasks,
    hoi_kps_2d: np.ndarray,
    x25d: np.ndarray,
) -> dict[str, Any]:
    """The annotation columns of one track (schema :mod:`hoi.tables.annotations`), ``T`` rows.

    Args:
        body: ``betas (T, n_betas)``, ``body_pose (T, 21, 3)``.
        pose: ``obj_R (T, 3, 3)``, ``obj_t (T, 3)``, ``obj_scale (T,)``, ``obj_articulation (T, max(1, A))``.
        kept: ``(T,)`` bool; reasons: ``T`` strings.
        hoi_kps_2d: ``(T, 22 + K_o, 2)``; x25d: ``(T, 22 + K_o + 1, 3)``.
    """
    n = len(kp.frame_ids)
    cols = {
        "video": [video_id] * n,
        "frame_id": np.asarray(kp.frame_ids, np.int64),
        "timestamp": np.asarray(kp.frame_ids, np.float64) / fps,
        "split": [split] * n,
        "kept": kept,
        "drop_reason": reasons,
        "width": masks.width,
        "height": masks.height,
        "person_box": masks.person_box,
        "object_box": masks.object_box,
        "box_iou": box_iou(masks.person_box, masks.object_box),
        "person_mask": masks.person_mask,
        "object_mask": masks.object_mask,
        "keypoints": kp.smpl_kps.copy(),
        "keypoint_conf": np.isfinite(kp.smpl_kps).all(-1).astype(np.float64),
        "betas": body["betas"],
        "body_pose": body["body_pose"],
        "cam_R": kp.cam_R,
        "cam_T": kp.cam_T,
        "K": kp.K,
        "obj_R": pose["obj_R"],
        "obj_t": pose["obj_t"],
        "obj_scale": pose["obj_scale"],
        "obj_articulation": pose["obj_articulation"],
        "hoi_kps_2d": hoi_kps_2d,
        "x25d": x25d,
        "body_residual_px": np.full(n, np.nan),
        "body_residual_px_init": np.full(n, np.nan),
        "object_residual_px": np.full(n, np.nan),
    }
    missing = set(REQUIRED_COLUMNS) - set(cols)
    assert not missing, missing
    return cols


def _track_metadata(
    category: str,
    video_id: str,
    split: str,
    layout: WildHOILayout,
    template,
    fmt: dict,
    art_names: list[str],
    masks: _TrackMasks,
    kp: _TrackKeypoints,
    annotated: np.ndarray,
    align,
) -> dict[str, Any]:
    """The table metadata of one track (``annotated``: ``(T,)`` bool, the test-annotated frames)."""
    return {
        "category": category,
        "video": video_id,
        "split": split,
        "source": "wildhoi",
        "body": "smplx",
        "keypoint_names": [f"joint:{j}" for j in SMPL_JOINT_NAMES] + list(template.keypoint_names),
        "wildhoi_video": fmt["video"],
        "wildhoi_hoi": fmt["hoi"],
        "wildhoi_object": fmt["obj"],
        "articulation_names": art_names,
        "fps": layout.fps,
        "image_size_source": sorted(masks.sources),
        "test_annotated_frames": [int(f) for f, a in zip(kp.frame_ids, annotated) if a],
        "template_align": "given" if align is not None else "identity (unverified)",
    }


def read_wildhoi_category(
    root: str | os.PathLike,
    category: str,
    layout: WildHOILayout = DEFAULT_LAYOUT,
) -> dict[str, dict[str, Any]]:
    """``{video_id: columns}`` for every track of the category that the split lists (see module docstring)."""
    return {
        vid: read_wildhoi_video(root, category, vid, layout, split=s)[0]
        for vid, s in wildhoi_videos(root, category, layout).items()
    }


def write_wildhoi_video(
    root: str | os.PathLike,
    category: str,
    video_id: str,
    out_path: str | os.PathLike,
    layout: WildHOILayout = DEFAULT_LAYOUT,
    split: str | None = None,
) -> Path:
    """Convert one track and write its annotation table (atomically) to ``out_path``."""
    cols, meta = read_wildhoi_video(root, category, video_id, layout, split=split)
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    write_table(out_path, cols, SCHEMA, VERSION, meta)
    return out_path


def convert_wildhoi(
    root: str | os.PathLike, category: str, out_dir: str | os.PathLike, layout: WildHOILayout = DEFAULT_LAYOUT
) -> list[Path]:
    """Write ``{out_dir}/{video_id}.parquet`` (a folder of annotation tables) for every listed track; returns the
    paths. Nothing is written when any track fails validation (all are read first)."""
    videos = wildhoi_videos(root, category, layout)
    tables = {vid: read_wildhoi_video(root, category, vid, layout, split=s) for vid, s in videos.items()}
    paths = video_tables(out_dir, list(tables))
    for vid, (cols, meta) in tables.items():
        write_table(paths[vid], cols, SCHEMA, VERSION, meta)
    return [Path(p) for p in paths.values()]


def contract_tables(cols: dict, estimates: dict, n_clicks: int = 1) -> tuple[dict, dict | None]:
    """One converted track -> its rows of the input contract: the detections table (:mod:`hoi.tables.detections`;
    the release pipeline's own body and object estimates, no clicks, no correspondence map: a test frame's map is
    rendered from its annotated pose, as the paper does) and, for a test track, the truth table of its
    test-annotated frames (:mod:`hoi.tables.truth`; None for a train track). The detections of a test track are
    its test-annotated frames only: they are WildHOI-test's frames, the ones fitted and scored."""
    n = len(cols["frame_id"])
    rows = np.flatnonzero(estimates["annotated"]) if cols["split"][0] == "test" else np.arange(n)
    cam_R, cam_T, K = cols["cam_R"][rows], cols["cam_T"][rows], cols["K"][rows]
    clicks = np.full((len(rows), n_clicks, 3), np.nan)
    clicks[..., 2] = -1
    det = {
        "video": [cols["video"][i] for i in rows],
        "frame_id": cols["frame_id"][rows],
        "person_box": cols["person_box"][rows],
        "object_box": cols["object_box"][rows],
        "person_mask": [cols["person_mask"][i] for i in rows],
        "object_mask": [cols["object_mask"][i] for i in rows],
        "keypoints": cols["keypoints"][rows],
        "keypoint_conf": cols["keypoint_conf"][rows],
        "object_clicks": clicks,
        "est_betas": estimates["betas"][rows],
        "est_body_pose": estimates["body_pose"][rows],
        "est_cam_R": cam_R,
        "est_cam_T": cam_T,
        "est_focal": K[:, :2],
        "est_princpt": K[:, 2:],
        "est_obj_R": cam_R @ estimates["obj_R"][rows],
        "est_obj_t": np.einsum("tij,tj->ti", cam_R, estimates["obj_t"][rows]) + cam_T,
        "correspondence": [b""] * len(rows),
    }
    if cols["split"][0] != "test":
        return det, None
    keys = ("betas", "body_pose", "cam_R", "cam_T", "K", "obj_R", "obj_t", "obj_scale", "obj_articulation")
    truth = {
        "video": det["video"],
        "frame_id": det["frame_id"],
        "timestamp": cols["timestamp"][rows],
        "split": ["test"] * len(rows),
        **{k: cols[k][rows] for k in keys},
        "width": cols["width"][rows],
        "height": cols["height"][rows],
    }
    return det, truth


def write_wildhoi_contract(
    root: str | os.PathLike,
    category: str,
    videos: Mapping[str, str],
    annotations: Mapping[str, Mapping[str, str | os.PathLike]],
    detections: Mapping[str, str | os.PathLike],
    truth: str | os.PathLike,
    layout: WildHOILayout = DEFAULT_LAYOUT,
) -> dict[str, int]:
    """Convert a category's tracks ``{video_id: split}``: each track's annotation table (``annotations[split]
    [video_id]``), and the contract's tables: one detections table per split (``detections[split]``) and the
    truth table of the test tracks' annotated frames (``truth``). Every track is read before anything is written.
    Returns the frames written per table."""
    tracks = {v: _read_track(root, category, v, layout, split=s) for v, s in videos.items()}
    dets: dict[str, list] = {"train": [], "test": []}
    truths = []
    for v, (cols, meta, est) in tracks.items():
        split = videos[v]
        write_table(annotations[split][v], cols, SCHEMA, VERSION, meta)
        det, tru = contract_tables(cols, est)
        dets[split].append(det)
        if tru is not None:
            truths.append(tru)
    counts = {}
    meta = {"category": category, "source": "wildhoi"}

    def stack(parts: list[dict]) -> dict:
        return {
            k: (
                np.concatenate([p[k] for p in parts])
                if isinstance(parts[0][k], np.ndarray)
                else sum((p[k] for p in parts), [])
            )
            for k in parts[0]
        }

    for split, parts in dets.items():
        if not parts:
            raise ValueError(f"{root}: the release lists no {split} tracks of {category}")
        write_table(detections[split], stack(parts), det_table.SCHEMA, det_table.VERSION, meta)
        counts[f"{split}.detections"] = sum(len(p["frame_id"]) for p in parts)
    if not sum(len(t["frame_id"]) for t in truths):
        raise ValueError(f"{root}: no test annotation of any {category} test track (annotation_hoi/.../test)")
    write_table(truth, stack(truths), truth_table.SCHEMA, truth_table.VERSION, meta)
    counts["test.truth"] = sum(len(t["frame_id"]) for t in truths)
    return counts


__all__ = [
    "DEFAULT_LAYOUT",
    "Field",
    "HOI_KPS_FIELDS",
    "MASK_KEYS",
    "OBJECT_POSE_FIELDS",
    "RELEASE_NAMES",
    "SMPLX_FIELDS",
    "SPLIT_KEYS",
    "TEST_FIELDS",
    "WildHOILayout",
    "convert_wildhoi",
    "read_wildhoi_category",
    "read_wildhoi_video",
    "release_name",
    "wildhoi_videos",
    "wildhoi_frames_folder",
    "write_wildhoi_contract",
    "write_wildhoi_video",
]
