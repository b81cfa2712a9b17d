"""Reader for the BEHAVE dataset (Bhatnagar et al., CVPR 2022) -> the input contract (:mod:`hoi.tables`).

Each Kinect view of a sequence is one video of the manifest, ``{sequence}.k{kinect}`` (e.g.
``Date03_Sub04_boxsmall.k1``); the split is the official ``split.json``; the frames are the sequence's frame
folders ``t*.000``, which in the release are BEHAVE's key frames (one per second; the 30 fps registrations are a
separate download this reader does not use). The layout and the meaning of every field follow the dataset's
public toolkit (``xiexh20/behave-dataset``: ``data/frame_data.py``, ``data/kinect_calib.py``, ``data/utils.py``,
``data/seq_utils.py``, ``data/const.py``, ``tools/parse_obj_pose.py``).

Layout (paths relative to the BEHAVE root; ``{seq}`` a sequence, ``{t}`` a frame folder, ``{k}`` a Kinect)

=======================  ===================================================  ==========================================
file                     path                                                 read as
=======================  ===================================================  ==========================================
split                    ``split.json``                                       ``{"train": [seq...], "test": [seq...]}``;
                                                                              sequences in neither are not read
sequence info            ``sequences/{seq}/info.json``                        ``cat`` (the object), ``gender``,
                                                                              ``kinects`` (ids; default 0-2),
                                                                              ``config`` and ``intrinsic`` (folders,
                                                                              relative to the sequence folder)
intrinsics               ``{intrinsic}/{k}/calibration.json``                 ``color``: ``fx, fy, cx, cy, width,
                                                                              height`` (``opencv[4:]``: distortion,
                                                                              not applied)
extrinsics               ``{config}/{k}/config.json``                         ``rotation`` (9), ``translation`` (3):
                                                                              Kinect ``k``'s colour camera to the
                                                                              world (Kinect 1's colour camera)
colour image             ``sequences/{seq}/{t}/k{k}.color.jpg``               a frame of video ``{seq}.k{k}``; frame
                                                                              folders without it are skipped
person mask              ``.../{t}/k{k}.person_mask.{jpg,png}``               grey > 127
object mask              ``.../{t}/k{k}.obj_rend_mask.{jpg,png}``, else        grey > 127
                         ``k{k}.obj_mask.{jpg,png}``
2D body keypoints        ``.../{t}/k{k}.color.json``                          OpenPose ``body_joints`` (25 x 3, BODY_25)
person fit               ``.../{t}/person/fit02/person_fit.pkl``              SMPL+H ``pose`` (156), ``betas`` (10),
                                                                              ``trans`` (3), world frame
object fit               ``.../{t}/{obj}/fit01/{obj}_fit.pkl``, ``{obj}`` the  ``angle`` (axis-angle, 3), ``trans`` (3):
                         toolkit's detector name (``chair``, ``sports ball``)  the centred template to the world
                         then ``cat``
object template          ``objects/{cat}/{mesh}`` (:data:`TEMPLATE_MESHES`,    the simplified mesh the fits were
                         e.g. ``boxsmall/boxsmall_f1000.ply``)                registered with, minus its vertex mean
=======================  ===================================================  ==========================================

Every pickle goes through :func:`hoi.io.safe_pickle.safe_load_pickle` (numpy arrays and builtins only); frames
without a person fit or an object fit are skipped (the toolkit: not every frame has a registration), and the
count is logged.

Conversion (docs/conventions.md)
    * Body: the toolkit's SMPL+H layer centres the posed body at its pelvis and adds ``trans``
      (``center_idx=0``), so a body-frame point ``X`` (pelvis at the origin, zero global orientation) is
      ``R_go X + trans`` in the world, ``R_go`` the rotation of ``pose[:3]``. ``body_pose = pose[3:66]``; the hand
      poses ``pose[66:]`` are dropped (flat hands, :mod:`hoi.body.smpl_body`).
    * Camera of Kinect ``k``: world to camera ``R_k = R_cfg^T``, ``t_k = -R_cfg^T t_cfg``; ``cam_R = R_k R_go``,
      ``cam_T = R_k trans + t_k``. ``K = (fx, fy, cx + 0.5, cy + 0.5)``: Azure Kinect calibrations put pixel
      centres at integers, ours at half-integers.
    * Object: the world pose ``R_o = Rot(angle)``, ``t_o = trans`` of the centred template becomes, relative to
      the body, ``obj_R = R_go^T R_o``, ``obj_t = R_go^T (t_o - trans_body)`` (the same for every Kinect),
      ``obj_scale = 1`` (the scans are at real size).
    * Templates: :func:`hoi.objects.template_from_mesh` (keypoints, parts and symmetry by its documented rules),
      written to ``behave/objects/{cat}.npz``.
    * Detections: boxes are the masks' bounding boxes (NaN for an empty or missing mask); keypoints are the
      OpenPose detections mapped to the 22 body joints by :data:`BODY25_TO_SMPL22` (plus half a pixel, as
      ``K``; confidence 0 where the file is missing); no body estimate (the release has no HMR output: the
      annotation starts from the mean shape). BEHAVE has no 2D object annotation, so the annotation's
      part-labelled clicks are the projections of the fitted object: for each template part, the vertex of that
      part nearest its keypoint. This is a perfect 2D part detector, the counterpart of the paper's BEHAVE
      setting, which trains the flow on 2D keypoints rendered from the ground truth; the fits and the metrics
      then measure the lifting to 3D, not the 2D detection.
    * Truth: the body, camera and object above, the joints and object keypoints in the body frame, their
      projections, ``interacting = True``, ``contact`` when the body and the object come within 2 cm, and
      ``archetype = "{seq}@{t}"``: the other Kinects of the same instant are the true other views of one
      interaction (the ``gt`` grouping of the paper's "2D + GT grouping" row).

Errors are ValueError (or :class:`~hoi.io.safe_pickle.UnsafePickleError`) naming the file: a missing split file,
sequence info or calibration, a fit with a disallowed pickle class or a missing field, a mask whose size is not
the calibration's image size.
"""

from __future__ import annotations

import functools
import json
import logging
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from hoi.io import write_table
from hoi.io.atomic import write_bytes
from hoi.io.safe_pickle import safe_load_pickle
from hoi.objects import save_template, template_from_mesh
from hoi.objects.mesh_template import read_mesh
from hoi.tables import concat_columns, pack_mask
from hoi.tables import detections as det_table
from hoi.tables import truth as truth_table
from hoi.tables.joints import NUM_BODY_POSE, NUM_JOINTS

log = logging.getLogger(__name__)

#: the 20 objects (toolkit ``data/const.py``)
BEHAVE_OBJECTS = (
    "backpack",
    "basketball",
    "boxlarge",
    "boxlong",
    "boxmedium",
    "boxsmall",
    "boxtiny",
    "chairblack",
    "chairwood",
    "keyboard",
    "monitor",
    "plasticcontainer",
    "stool",
    "suitcase",
    "tablesmall",
    "tablesquare",
    "toolbox",
    "trashbin",
    "yogaball",
    "yogamat",
)
#: the simplified meshes the object fits were registered with (toolkit ``data/utils.py``), under ``objects/``
TEMPLATE_MESHES = {o: f"{o}/{o}_f1000.ply" for o in BEHAVE_OBJECTS} | {
    "chairblack": "chairblack/chairblack_f2500.ply",
    "chairwood": "chairwood/chairwood_f2500.ply",
    "monitor": "monitor/monitor_closed_f1000.ply",
    "tablesquare": "tablesquare/tablesquare_f2000.ply",
}
#: the object-fit folder names of the toolkit's ``get_obj_name(convert=True)`` (its detector's class names)
_FIT_NAMES = {"chairblack": "chair", "chairwood": "chair", "basketball": "sports ball", "yogaball": "sports ball"}
#: SMPL joint index -> OpenPose BODY_25 index. The joints whose definitions agree: hips, knees, ankles,
#: shoulders, elbows, wrists. OpenPose's MidHip, Neck and toes sit elsewhere than SMPL's pelvis, neck and feet
#: joints, so those stay at confidence 0 (as in :data:`hoi.data.coco.COCO17_TO_SMPL22`).
BODY25_TO_SMPL22 = {1: 12, 2: 9, 4: 13, 5: 10, 7: 14, 8: 11, 16: 5, 17: 2, 18: 6, 19: 3, 20: 7, 21: 4}
#: the source frame rate: frame ids count 30 fps frames (``t0003.000`` is frame 90)
SOURCE_FPS = 30.0
CONTACT_M = 0.02


def _json(path: Path, what: str) -> dict:
    if not path.is_file():
        raise ValueError(f"{path}: {what} not found")
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: {what} is not readable JSON ({e})") from None


def _field(d: Mapping, key: str, n: int | None, path: Path) -> np.ndarray:
    if not isinstance(d, Mapping) or key not in d:
        raise ValueError(f"{path}: missing field {key!r}")
    try:
        a = np.asarray(d[key], dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: field {key!r} is not numeric") from None
    if n is not None and a.size != n:
        raise ValueError(f"{path}: field {key!r} has {a.size} values, expected {n}")
    if not np.isfinite(a).all():
        raise ValueError(f"{path}: field {key!r} holds NaN or infinity")
    return a


def read_split(root: str | os.PathLike) -> dict[str, str]:
    """``{sequence: "train" | "test"}`` from ``split.json``."""
    path = Path(root) / "split.json"
    doc = _json(path, "the BEHAVE split file")
    out: dict[str, str] = {}
    for split in ("train", "test"):
        seqs = doc.get(split)
        if not isinstance(seqs, list):
            raise ValueError(f"{path}: missing the list {split!r}")
        for s in seqs:
            if out.setdefault(str(s), split) != split:
                raise ValueError(f"{path}: sequence {s!r} is in both train and test")
    return out


def sequence_info(root: str | os.PathLike, seq: str) -> dict:
    """A sequence's ``info.json`` with ``config`` and ``intrinsic`` resolved against the sequence folder."""
    folder = Path(root) / "sequences" / seq
    path = folder / "info.json"
    info = _json(path, "the sequence info")
    for key in ("cat", "config", "intrinsic"):
        if not info.get(key):
            raise ValueError(f"{path}: missing field {key!r}")
    info["config"] = folder / info["config"]
    info["intrinsic"] = folder / info["intrinsic"]
    info["kinects"] = [int(k) for k in info.get("kinects") or (0, 1, 2)]
    return info


@functools.lru_cache(maxsize=4)
def _catalog(root: str) -> tuple[tuple[str, str, str, tuple[int, ...]], ...]:
    """``(sequence, split, object, kinects)`` of every split sequence on disk (read once per root)."""
    out = []
    for seq, split in read_split(root).items():
        if not (Path(root) / "sequences" / seq).is_dir():
            log.warning("%s: the split lists sequence %s, which is not on disk", root, seq)
            continue
        info = sequence_info(root, seq)
        out.append((seq, split, str(info["cat"]), tuple(info["kinects"])))
    return tuple(out)


def behave_videos(root: str | os.PathLike, category: str) -> dict[str, str]:
    """``{video: split}`` of a category: every Kinect of every split sequence whose object is ``category``, in
    split-file order (reads ``split.json`` and the sequences' ``info.json`` only, once per root)."""
    return {f"{seq}.k{k}": split for seq, split, cat, ks in _catalog(os.fspath(root)) if cat == category for k in ks}


def _video_parts(video: str) -> tuple[str, int]:
    seq, _, k = video.rpartition(".k")
    if not seq or not k.isdigit():
        raise ValueError(f"not a BEHAVE video id {video!r} (expected <sequence>.k<kinect>)")
    return seq, int(k)


def kinect_camera(info: Mapping, kinect: int) -> dict:
    """Kinect ``kinect``'s colour camera: ``K (4,)`` (ours: half-integer pixel centres), ``width``, ``height`` and
    the world-to-camera ``R (3, 3)``, ``t (3,)`` (module docstring)."""
    cal_path = Path(info["intrinsic"]) / str(kinect) / "calibration.json"
    color = _json(cal_path, f"the calibration of Kinect {kinect}").get("color")
    if not isinstance(color, Mapping):
        raise ValueError(f"{cal_path}: missing field 'color'")
    fx, fy, cx, cy, w, h = (
        float(_field(color, k, 1, cal_path)[0]) for k in ("fx", "fy", "cx", "cy", "width", "height")
    )
    cfg_path = Path(info["config"]) / str(kinect) / "config.json"
    cfg = _json(cfg_path, f"the pose of Kinect {kinect}")
    R_cfg = _field(cfg, "rotation", 9, cfg_path).reshape(3, 3)
    t_cfg = _field(cfg, "translation", 3, cfg_path)
    if not np.allclose(R_cfg @ R_cfg.T, np.eye(3), atol=1e-4) or np.linalg.det(R_cfg) < 0:
        raise ValueError(f"{cfg_path}: 'rotation' is not a rotation matrix")
    return {
        "K": np.array([fx, fy, cx + 0.5, cy + 0.5]),
        "width": int(w),
        "height": int(h),
        "R": R_cfg.T,
        "t": -R_cfg.T @ t_cfg,
    }


def frame_folders(root: str | os.PathLike, seq: str) -> list[tuple[int, Path]]:
    """``[(frame_id, folder)]`` of a sequence's frame folders ``t*.000`` (frame id: the 30 fps frame index)."""
    out = []
    for p in sorted((Path(root) / "sequences" / seq).iterdir()):
        if p.is_dir() and p.name.startswith("t"):
            try:
                out.append((int(round(float(p.name[1:]) * SOURCE_FPS)), p))
            except ValueError:
                continue
    return out


def _mask(folder: Path, names: tuple[str, ...], width: int, height: int) -> tuple[np.ndarray | None, Path | None]:
    import cv2

    for name in names:
        p = folder / name
        if p.is_file():
            m = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
            if m is None:
                raise ValueError(f"{p}: not a readable mask image")
            if m.shape != (height, width):
                raise ValueError(
                    f"{p}: mask of {m.shape[1]} x {m.shape[0]} pixels, the calibration's image is {width} x {height}"
                )
            return m > 127, p
    return None, None


def _box(mask: np.ndarray | None) -> np.ndarray:
    if mask is None or not mask.any():
        return np.full(4, np.nan)
    ys, xs = np.nonzero(mask)
    return np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], dtype=np.float64)


def _openpose(path: Path) -> tuple[np.ndarray, np.ndarray]:
    kp, conf = np.zeros((NUM_JOINTS, 2)), np.zeros(NUM_JOINTS)
    if not path.is_file():
        return kp, conf
    doc = _json(path, "the OpenPose detections")
    j = _field(doc, "body_joints", None, path)
    if j.size < 75:
        raise ValueError(f"{path}: field 'body_joints' has {j.size} values, expected 25 x 3 (BODY_25)")
    j = j[:75].reshape(25, 3)
    for s, o in BODY25_TO_SMPL22.items():  # OpenPose puts pixel centres at integers, ours at half-integers
        kp[s], conf[s] = j[o, :2] + 0.5, np.clip(j[o, 2], 0.0, 1.0)
    return kp, conf


def _fit(path: Path, keys: dict[str, int]) -> dict[str, np.ndarray] | None:
    if not path.is_file():
        return None
    d = safe_load_pickle(path)
    return {k: _field(d, k, n, path) for k, n in keys.items()}


def _object_fit(frame: Path, category: str) -> dict | None:
    for name in dict.fromkeys((_FIT_NAMES.get(category, category), category)):
        fit = _fit(frame / name / "fit01" / f"{name}_fit.pkl", {"angle": 3, "trans": 3})
        if fit is not None:
            return fit
    return None


def behave_template(root: str | os.PathLike, category: str):
    """The category's template from its simplified mesh, centred at the vertex mean (as the object fits are)."""
    if category not in TEMPLATE_MESHES:
        raise ValueError(f"unknown BEHAVE object {category!r}; BEHAVE's objects: {', '.join(BEHAVE_OBJECTS)}")
    path = Path(root) / "objects" / TEMPLATE_MESHES[category]
    V, F = read_mesh(path)
    centre = V.mean(0)
    return template_from_mesh(category, V - centre, F, origin_offset=centre, source=str(path))


def _clicks(template, R_c: np.ndarray, t_c: np.ndarray, K: np.ndarray, width: int, height: int) -> np.ndarray:
    """``(P, 3)`` part-labelled points: per part, the projection of its vertex nearest its keypoint (module
    docstring); ``[nan, nan, -1]`` where it falls outside the image or behind the camera."""
    V, kp = template.vertices, template.keypoints
    out = np.full((len(template.part_names), 3), np.nan)
    out[:, 2] = -1
    for p in range(len(template.part_names)):
        idx = np.flatnonzero(template.vertex_part == p)
        if not len(idx):
            continue
        target = kp[min(p, len(kp) - 1)]
        x = V[idx[np.argmin(np.linalg.norm(V[idx] - target, axis=1))]] @ R_c.T + t_c
        if x[2] <= 1e-6:
            continue
        u, v = K[0] * x[0] / x[2] + K[2], K[1] * x[1] / x[2] + K[3]
        if 0 <= u < width and 0 <= v < height:
            out[p] = (u, v, p)
    return out


def read_behave_video(root: str | os.PathLike, category: str, video: str, split: str, template, body) -> tuple:
    """One Kinect view -> ``(frames, detections, truth)``: the frame list ``{frame_id: image path}`` and the
    columns of its detections and truth tables (module docstring). ``body`` is the SMPL+H :class:`BodyModel`."""
    import torch
    from scipy.spatial import cKDTree
    from scipy.spatial.transform import Rotation

    seq, k = _video_parts(video)
    info = sequence_info(root, seq)
    if info["cat"] != category:
        raise ValueError(f"{root}/sequences/{seq}/info.json: the object is {info['cat']!r}, not {category!r}")
    if k not in info["kinects"]:
        raise ValueError(f"{root}/sequences/{seq}/info.json: no Kinect {k} (kinects: {info['kinects']})")
    cam = kinect_camera(info, k)
    W, H, K = cam["width"], cam["height"], cam["K"]
    frames, rows, skipped = {}, [], 0
    for fid, folder in frame_folders(root, seq):
        image = folder / f"k{k}.color.jpg"
        if not image.is_file():
            continue
        person = _fit(folder / "person" / "fit02" / "person_fit.pkl", {"pose": 156, "betas": 10, "trans": 3})
        obj = _object_fit(folder, category)
        if person is None or obj is None:
            skipped += 1
            continue
        pm, _ = _mask(folder, (f"k{k}.person_mask.jpg", f"k{k}.person_mask.png"), W, H)
        names = tuple(f"k{k}.{n}.{e}" for n in ("obj_rend_mask", "obj_mask") for e in ("jpg", "png"))
        om, _ = _mask(folder, names, W, H)
        kp, conf = _openpose(folder / f"k{k}.color.json")
        frames[fid] = image
        rows.append((fid, folder.name, person, obj, pm, om, kp, conf))
    if skipped:
        log.info("%s: %d frames without a person or object fit skipped", video, skipped)
    if not rows:
        raise ValueError(f"{root}/sequences/{seq}: no frame of Kinect {k} with a colour image and both fits")
    n = len(rows)
    pose = np.stack([r[2]["pose"] for r in rows])
    R_go = Rotation.from_rotvec(pose[:, :3]).as_matrix()
    trans = np.stack([r[2]["trans"] for r in rows])
    R_o = Rotation.from_rotvec(np.stack([r[3]["angle"] for r in rows])).as_matrix()
    t_o = np.stack([r[3]["trans"] for r in rows])
    cam_R = cam["R"] @ R_go
    cam_T = trans @ cam["R"].T + cam["t"]
    obj_R = np.swapaxes(R_go, 1, 2) @ R_o
    obj_t = np.einsum("nji,nj->ni", R_go, t_o - trans)
    betas = np.stack([r[2]["betas"] for r in rows])[:, : body.num_betas]
    body_pose = pose[:, 3:66].reshape(n, NUM_BODY_POSE, 3)
    with torch.no_grad():
        out = body(torch.as_tensor(betas, dtype=torch.float32), torch.as_tensor(body_pose, dtype=torch.float32))
    verts, joints = out.vertices.double().numpy(), out.joints.double().numpy()
    V = template.vertices
    obj_kps = np.einsum("kd,ned->nke", template.keypoints, obj_R) + obj_t[:, None]
    contact = []
    for i in range(n):
        ov = V @ obj_R[i].T + obj_t[i]
        contact.append(bool(cKDTree(verts[i]).query(ov, distance_upper_bound=CONTACT_M)[0].min() < CONTACT_M))
    pts = np.concatenate([joints, obj_kps], 1)
    xc = np.einsum("nij,npj->npi", cam_R, pts) + cam_T[:, None]
    kps_2d = np.stack([K[0] * xc[..., 0] / xc[..., 2] + K[2], K[1] * xc[..., 1] / xc[..., 2] + K[3]], -1)
    R_c, t_c = cam["R"] @ R_o, t_o @ cam["R"].T + cam["t"]
    det = {
        "video": [video] * n,
        "frame_id": np.array([r[0] for r in rows], dtype=np.int64),
        "person_box": np.stack([_box(r[4]) for r in rows]),
        "object_box": np.stack([_box(r[5]) for r in rows]),
        "person_mask": [b"" if r[4] is None else pack_mask(r[4]) for r in rows],
        "object_mask": [b"" if r[5] is None else pack_mask(r[5]) for r in rows],
        "keypoints": np.stack([r[6] for r in rows]),
        "keypoint_conf": np.stack([r[7] for r in rows]),
        "object_clicks": np.stack([_clicks(template, R_c[i], t_c[i], K, W, H) for i in range(n)]),
        "correspondence": [b""] * n,
    }
    truth = {
        "video": det["video"],
        "frame_id": det["frame_id"],
        "timestamp": det["frame_id"] / SOURCE_FPS,
        "split": [split] * n,
        "interacting": np.ones(n, dtype=bool),
        "contact": np.array(contact, dtype=bool),
        "archetype": [f"{seq}@{r[1]}" for r in rows],
        "betas": betas,
        "body_pose": body_pose,
        "cam_R": cam_R,
        "cam_T": cam_T,
        "K": np.tile(K, (n, 1)),
        "obj_R": obj_R,
        "obj_t": obj_t,
        "obj_scale": np.ones(n),
        "obj_articulation": np.zeros((n, 1)),
        "joints_3d": joints,
        "obj_kps_3d": obj_kps,
        "kps_2d": kps_2d,
        "width": np.full(n, W, dtype=np.int64),
        "height": np.full(n, H, dtype=np.int64),
        "visible_object_px": np.array([0 if r[5] is None else int(r[5].sum()) for r in rows], dtype=np.int64),
    }
    return frames, det, truth


def write_frame_list(path: str | os.PathLike, frames: Mapping[int, Path]) -> None:
    """A video as a list of frame images: CSV ``frame_id,path`` (absolute paths; the name must end in
    ``.frames.csv``), read by the frames stage (:func:`hoi.frames.video.extract_image_list`)."""
    lines = ["frame_id,path"] + [f"{fid},{Path(p).resolve()}" for fid, p in sorted(frames.items())]
    write_bytes(path, ("\n".join(lines) + "\n").encode())


def write_behave_contract(
    root: str | os.PathLike,
    category: str,
    videos: Mapping[str, str],
    body,
    frame_lists: Mapping[str, str | os.PathLike],
    detections: Mapping[str, str | os.PathLike],
    truth: Mapping[str, str | os.PathLike],
    template_path: str | os.PathLike,
) -> dict[str, int]:
    """Convert a category's videos ``{video: split}``: its template file, each video's frame list
    (``frame_lists[video]``), and per split one detections and one truth table. Every video is read before
    anything is written. Returns the frames written per table."""
    template = behave_template(root, category)
    read = {v: read_behave_video(root, category, v, s, template, body) for v, s in videos.items()}
    counts = {}
    for split in ("train", "test"):
        vids = [v for v, s in videos.items() if s == split]
        if not vids:
            raise ValueError(f"{root}/split.json: no {split} sequence of {category}")
        meta = {"category": category, "source": "behave", "split": split}
        write_table(
            detections[split], concat_columns([read[v][1] for v in vids]), det_table.SCHEMA, det_table.VERSION, meta
        )
        write_table(
            truth[split], concat_columns([read[v][2] for v in vids]), truth_table.SCHEMA, truth_table.VERSION, meta
        )
        counts[split] = sum(len(read[v][1]["frame_id"]) for v in vids)
    for v, (frames, _, _) in read.items():
        write_frame_list(frame_lists[v], frames)
    save_template(template, template_path)
    return counts


__all__ = [
    "BEHAVE_OBJECTS",
    "BODY25_TO_SMPL22",
    "TEMPLATE_MESHES",
    "behave_template",
    "behave_videos",
    "kinect_camera",
    "read_behave_video",
    "read_split",
    "sequence_info",
    "write_behave_contract",
    "write_frame_list",
]
