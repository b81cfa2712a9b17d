"""An HMR tool's body estimates of one video -> the detections table's ``est_*`` columns (:mod:`hoi.tables.detections`).

An HMR tool (4D-Humans / HMR2.0, SMPLer-X, ...) gives per frame SMPL or SMPL-X parameters and a camera: the
body's global orientation and pose (axis-angle or rotation matrices), its shape ``betas``, and a translation at the
tool's focal length (or, for 4D-Humans, its weak-perspective crop camera ``pred_cam``). This module converts them to
the contract's body estimate and writes it into the video's detections table (the one the manifest lists, e.g. made
by :mod:`hoi.data.coco`), the six columns ``est_betas, est_body_pose, est_cam_R, est_cam_T, est_focal,
est_princpt`` together. The annotation's body refit then starts from it instead of the mean shape facing the camera.

Input (one ``.npz`` or ``.json`` file per video; JSON: an object of arrays, or a list of one object per frame)
    ==================  ==========================  =========================================================
    key                 shape                       meaning
    ==================  ==========================  =========================================================
    ``frame_id``        ``(N,)`` int                the frames (0-based decoded frames, as the table's)
    ``global_orient``   ``(N, 3)`` / ``(N, 3, 3)``  the root's rotation, axis-angle or matrix (``(N, 1, ...)``
                                                    too) ...
    ``body_pose``       ``(N, 21|23, 3[, 3])``      ... and the body joints' (SMPL's 23 or SMPL-X's 21; ``(N,
                                                    63|69)`` flat axis-angle too); or instead of both:
    ``pose``            ``(N, J, 3[, 3])``          the full pose, joint 0 the root (J = 22, 24 SMPL, 52 SMPL+H,
                                                    55 SMPL-X; ``(N, 3 J)`` flat axis-angle too)
    ``betas``           ``(N, nb)`` or ``(nb,)``    the shape
    ``transl``          ``(N, 3)``                  the model's translation in the tool's camera (4D-Humans:
                                                    ``pred_cam_t_full``; SMPLer-X: ``transl``, its ``cam_trans``)
    ``focal``           ``()``, ``(N,)``, ``(N, 2)``  the focal length in pixels the translation is at (or
                                                    ``--focal``); ``(N, 2)``: ``fx, fy`` per frame
    ``princpt``         ``(2,)`` or ``(N, 2)``      the principal point (or ``--princpt``; default: the image
                                                    centre of ``img_size`` / ``--image-size``)
    ``img_size``        ``(2,)`` or ``(N, 2)``      ``W, H`` pixels (or ``--image-size``)
    ``pelvis``          ``(N, 3)``                  optional: the model's pelvis joint as the model outputs it
                                                    without translation (joint 0; the same for every pose)
    ``pred_cam``        ``(N, 3)``                  with ``--pred-cam``, instead of ``transl``: 4D-Humans'
                                                    ``(s, tx, ty)`` crop camera ...
    ``box_center``,     ``(N, 2)``, ``(N,)``        ... and its crop's box (pixels; without them the crop is the
    ``box_size``                                    whole image: its centre and its longer side)
    ==================  ==========================  =========================================================

Conversion (docs/conventions.md)
    ``est_body_pose`` is the axis-angle of the 21 body joints 1..21 in SMPL order (SMPL's hand joints 22, 23 and
    SMPL-X's jaw, eyes and fingers are dropped). The tool's model gives camera-frame points ``V = R_g (X0 - J0) + J0
    + t`` for rest-frame points ``X0`` posed with zero global orientation, ``R_g`` the global orientation, ``J0`` the
    pelvis joint (which depends on ``betas``) and ``t`` the translation; the contract's body frame puts the pelvis at
    the origin, ``X = X0 - J0``, so ``est_cam_R = F R_g`` and ``est_cam_T = F (t + J0)``, the pelvis in the camera,
    with ``F = I`` for an OpenCV camera (x right, y down, z forward: 4D-Humans', SMPLer-X's) and ``F = diag(1, -1,
    -1)`` for an OpenGL one (``--camera opengl``). ``J0`` comes from the file's ``pelvis``, else from the tool's
    model file (``--model-file``: ``J_regressor[0] @ (v_template + shapedirs @ betas)``), else ``--translation
    pelvis`` says the translation is already the pelvis's (``J0 = 0``); without any of them the conversion stops.
    ``est_focal``, ``est_princpt`` are the tool's camera: the annotation moves the translation to its own camera
    keeping where the pelvis projects (:func:`hoi.tables.detections.rescale_camera`).

    4D-Humans' weak-perspective camera (``--pred-cam``; ``hmr2.utils.renderer.cam_crop_to_full``): for a crop box
    of centre ``(bx, by)`` and size ``b`` in a ``W x H`` image and ``pred_cam = (s, tx, ty)``, the translation is
    ``t = (tx + 2 (bx - W/2) / (s b), ty + 2 (by - H/2) / (s b), 2 f / (s b))`` with the principal point at the
    image centre and ``f`` its focal length, by default the demo's ``5000 / 256 * max(W, H)`` (``--focal`` to
    change). For a crop that is the whole image this is ``t = (tx, ty, 2 f / (s max(W, H)))``.

Tools
    4D-Humans (HMR2.0, SMPL): ``pred_smpl_params``' ``global_orient`` ``(N, 1, 3, 3)``, ``body_pose`` ``(N, 23, 3,
    3)`` and ``betas``, with either the demo's ``pred_cam_t_full`` as ``transl``, its ``scaled_focal_length`` as
    ``focal`` and ``img_size``, or ``pred_cam`` with the batch's ``box_center``, ``box_size``, ``img_size`` and
    ``--pred-cam``; ``--model-file`` its ``SMPL_NEUTRAL.pkl``. SMPLer-X (SMPL-X): its inference npz's
    ``global_orient``, ``body_pose`` ``(21, 3)``, ``betas`` and ``transl``, one file per frame and person, stacked
    with their ``frame_id``; ``focal`` and ``princpt`` per frame ``(N, 2)`` as its inference script renders the mesh
    (``cfg.focal / cfg.input_body_shape[::-1] * box[2:]`` and ``cfg.princpt / cfg.input_body_shape[::-1] * box[2:] +
    box[:2]`` for its processed box ``x, y, w, h``); ``--model smplx --model-file SMPLX_NEUTRAL.npz``.

Body models (``--model``, the tool's; ``--body``, the run's ``body.kind``)
    The pose means the same for every body of this project (SMPL's joint order and axes: :mod:`hoi.body`), so it is
    kept. The shape is kept only where the tool's model is the run's (SMPL's betas for an SMPL run, the first
    ``num_betas`` = 10, zero-padded); for another run body (the default Anny, or SMPL for an SMPL-X tool) the
    betas are its mean shape (zeros of its size) and the annotation's refit fits the shape to the keypoints from
    the tool's pose and camera. ``J0`` is always the tool's model's (it says where the tool's translation puts the
    pelvis), which is why a tool's model file, or its pelvis joint, is needed unless the translation is the
    pelvis's.

Frames of the table without an estimate (and other videos' rows of a shared table) keep what they have, or where
the table has no body estimate yet the start the annotation gives a frame without one
(:func:`hoi.tables.detections.default_body_estimate`, at the estimates' camera: the same start after the
annotation's rescaling). Estimates of frames the table lacks are skipped (counted in the summary). Errors are
ValueError naming the file and the key.

Command line: ``python -m hoi.data.hmr estimates.npz detections.parquet --video serve_01 --body anny
--model-file SMPL_NEUTRAL.pkl`` (the table is rewritten in place unless ``--out`` names another).
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from hoi.io import read_table, write_table
from hoi.tables import detections as det_table
from hoi.tables.detections import default_body_estimate
from hoi.tables.joints import NUM_BODY_POSE

#: the tools' body models (``--model``) and the run's (``--body``, ``body.kind``)
MODELS = ("smpl", "smplh", "smplx")
BODIES = ("anny", *MODELS)
#: the SMPL family's shape size in this project's runs (:func:`hoi.body.build_body_model`'s ``num_betas``)
SMPL_NUM_BETAS = 10
#: joints of a full pose: SMPL-X's body (no hands), SMPL, SMPL+H, SMPL-X
FULL_POSE_JOINTS = (22, 24, 52, 55)
#: joints of a body pose: SMPL-X's / SMPL+H's body, SMPL's (with its two hand joints)
BODY_POSE_JOINTS = (21, 23)
#: 4D-Humans' demo focal length: ``EXTRA.FOCAL_LENGTH / MODEL.IMAGE_SIZE`` times the image's longer side
HMR2_FOCAL_PER_PIXEL = 5000.0 / 256.0
#: ``X_opencv = OPENGL_TO_OPENCV @ X_opengl``
OPENGL_TO_OPENCV = np.diag([1.0, -1.0, -1.0])


def run_num_betas(body: str) -> int:
    """The run body's shape size (Anny's 6 phenotypes; the SMPL family's 10)."""
    if body not in BODIES:
        raise ValueError(f"unknown body {body!r}; expected one of {BODIES}")
    if body == "anny":
        from hoi.body.anny_body import AnnyBody

        return AnnyBody.num_betas
    return SMPL_NUM_BETAS


def read_estimates(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """An estimates file (module docstring) -> ``{key: array}``, the values as given (float64, ``frame_id`` int)."""
    path = Path(path)
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                raw = {k: z[k] for k in z.files}
        except (OSError, ValueError) as e:
            raise ValueError(f"{path}: not a readable .npz of arrays ({e})") from None
    elif path.suffix == ".json":
        try:
            doc = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise ValueError(f"{path}: not a readable JSON file ({e})") from None
        if isinstance(doc, list):  # one object per frame
            if not doc or not all(isinstance(r, Mapping) for r in doc):
                raise ValueError(f"{path}: a JSON list must hold one object per frame")
            keys = set(doc[0])
            if bad := [i for i, r in enumerate(doc) if set(r) != keys]:
                raise ValueError(f"{path}: frame record {bad[0]} has other keys than the first ({sorted(keys)})")
            doc = {k: [r[k] for r in doc] for k in keys}
        if not isinstance(doc, Mapping):
            raise ValueError(f"{path}: expected an object of arrays or a list of per-frame objects")
        raw = dict(doc)
    else:
        raise ValueError(f"{path}: unknown estimates format {path.suffix!r} (expected .npz or .json)")
    out = {}
    for k, v in raw.items():
        try:
            a = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{path}: {k!r} is not an array of numbers") from None
        if not np.isfinite(a).all():
            raise ValueError(f"{path}: {k!r} holds NaN or infinite values")
        out[k] = a
    return out


def _rotations(a: np.ndarray, where: str) -> np.ndarray:
    """``(..., 3)`` axis-angle or ``(..., 3, 3)`` matrices -> rotation matrices (a tool's matrices checked, and
    made exact rotations: the nearest one, by SVD)."""
    import torch

    from hoi.geometry import axis_angle_to_matrix

    if a.shape[-2:] == (3, 3):
        RtR = np.swapaxes(a, -1, -2) @ a
        if np.abs(RtR - np.eye(3)).max() > 1e-3 or (np.linalg.det(a) <= 0).any():
            raise ValueError(f"{where}: rotation matrices that are not rotations (R^T R != I or det <= 0)")
        u, _, vt = np.linalg.svd(a)  # the nearest rotation (float32 round-off of a tool's output)
        return u @ vt
    return axis_angle_to_matrix(torch.as_tensor(a, dtype=torch.float64)).numpy()


def _axis_angle(R: np.ndarray) -> np.ndarray:
    import torch

    from hoi.geometry import matrix_to_axis_angle

    return matrix_to_axis_angle(torch.as_tensor(R, dtype=torch.float64)).numpy()


def _joint_rotations(est: dict, key: str, joints: tuple[int, ...], n: int, path: Path) -> np.ndarray:
    """``est[key]`` as ``(n, J, 3)`` axis-angle or ``(n, J, 3, 3)`` matrices, ``J`` one of ``joints`` (``(n, 3 J)``
    flat axis-angle reshaped); ValueError naming the file and the key otherwise."""
    a = est[key]
    if a.ndim == 2 and a.shape[0] == n and a.shape[1] % 3 == 0:
        a = a.reshape(n, -1, 3)
    if a.ndim in (3, 4) and a.shape[0] == n and a.shape[1] in joints and a.shape[2:] in ((3,), (3, 3)):
        return a
    raise ValueError(
        f"{path}: {key!r} must be (N, J, 3) axis-angle, (N, J, 3, 3) matrices or (N, 3 J) axis-angle, with N = {n}"
        f" frames and J one of {joints}, got {est[key].shape}"
    )


def _pose(est: dict, n: int, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(R_g (N, 3, 3), body_pose (N, 21, 3) axis-angle)`` from ``pose`` or ``global_orient`` + ``body_pose``."""
    if "pose" in est:
        R = _rotations(_joint_rotations(est, "pose", FULL_POSE_JOINTS, n, path)[:, :22], f"{path}: 'pose'")
        return R[:, 0], _axis_angle(R[:, 1:])
    if missing := [k for k in ("global_orient", "body_pose") if k not in est]:
        raise ValueError(f"{path}: no 'pose', and no {missing} (the body's rotations)")
    if est["global_orient"].shape == (n, 3, 3):  # one matrix per frame
        est = {**est, "global_orient": est["global_orient"][:, None]}
    R_g = _rotations(_joint_rotations(est, "global_orient", (1,), n, path)[:, 0], f"{path}: 'global_orient'")
    body = _joint_rotations(est, "body_pose", BODY_POSE_JOINTS, n, path)[:, :NUM_BODY_POSE]
    return R_g, _axis_angle(_rotations(body, f"{path}: 'body_pose'"))


def _per_frame(est: dict, key: str, n: int, path: Path, given=None) -> np.ndarray | None:
    """``est[key]`` (or the command line's ``given``) as ``(n, 2)``: ``(2,)`` for all frames or ``(n, 2)``; a focal
    length also ``()`` or ``(n,)`` (``fx = fy``). None where absent."""
    a = est.get(key) if given is None else np.asarray(given, dtype=np.float64)
    if a is None:
        return None
    if key == "focal" and a.size == 1:
        return np.full((n, 2), float(a.reshape(())))
    if key == "focal" and a.shape == (n,):  # one focal length per frame
        return np.stack([a, a], 1)
    if a.shape == (n, 2):
        return a.copy()
    if a.shape == (2,):
        return np.tile(a, (n, 1))
    what = f"{key!r}" if given is None else f"--{key.replace('_', '-')}"
    shapes = "(), (N,), (N, 2)" if key == "focal" else "(2,) or (N, 2)"
    raise ValueError(f"{path}: {what} must be {shapes} with N = {n} frames, got {a.shape}")


def _pelvis_rest(est: dict, betas: np.ndarray, n: int, path: Path, model_file, translation: str) -> np.ndarray:
    """``(n, 3)`` J0, the tool's model's pelvis without translation (module docstring)."""
    if translation == "pelvis":
        return np.zeros((n, 3))
    if "pelvis" in est:
        p = est["pelvis"]
        if p.shape != (n, 3):
            raise ValueError(f"{path}: 'pelvis' must be (N, 3) with N = {n} frames, got {p.shape}")
        return p
    if model_file is None:
        raise ValueError(
            f"{path}: where the translation puts the pelvis depends on the model's shape: give the tool's model "
            "file (--model-file, e.g. SMPL_NEUTRAL.pkl), its pelvis joint (key 'pelvis'), or say the translation is "
            "the pelvis's (--translation pelvis)"
        )
    from hoi.body.smpl_body import load_model_arrays

    m = load_model_arrays(model_file)
    dirs = np.asarray(m["shapedirs"], np.float64)
    if betas.shape[1] > dirs.shape[-1]:
        raise ValueError(f"{model_file}: {betas.shape[1]} betas but the model has {dirs.shape[-1]} shape components")
    reg = np.asarray(m["J_regressor"], np.float64)[0]  # the pelvis's row
    v = np.asarray(m["v_template"], np.float64)[None] + np.einsum("vcb,nb->nvc", dirs[..., : betas.shape[1]], betas)
    return np.einsum("v,nvc->nc", reg, v)


def convert_estimates(
    est: dict[str, np.ndarray],
    path: str | os.PathLike,
    model: str = "smpl",
    body: str = "anny",
    model_file: str | os.PathLike | None = None,
    translation: str = "model",
    camera: str = "opencv",
    pred_cam: bool = False,
    focal: float | None = None,
    princpt: Sequence[float] | None = None,
    image_size: Sequence[float] | None = None,
) -> dict[str, np.ndarray]:
    """An HMR tool's estimates (:func:`read_estimates`) -> ``frame_id`` and the six ``est_*`` columns of the run's
    ``body`` (module docstring); ``path`` names the file in errors."""
    path = Path(path)
    if model not in MODELS or body not in BODIES:
        raise ValueError(f"--model must be one of {MODELS} and --body one of {BODIES}, got {model!r}, {body!r}")
    if translation not in ("model", "pelvis") or camera not in ("opencv", "opengl"):
        raise ValueError(f"--translation model|pelvis and --camera opencv|opengl, got {translation!r}, {camera!r}")
    if "frame_id" not in est:
        raise ValueError(f"{path}: no 'frame_id' (the frames the estimates are of)")
    fid = est["frame_id"]
    if fid.ndim != 1 or (fid != np.round(fid)).any() or (fid < 0).any():
        raise ValueError(f"{path}: 'frame_id' must be (N,) whole numbers >= 0")
    frame_id = fid.astype(np.int64)
    n = len(frame_id)
    if n == 0:
        raise ValueError(f"{path}: no frames")
    if len(np.unique(frame_id)) != n:
        dup = sorted({int(f) for f in frame_id if (frame_id == f).sum() > 1})
        raise ValueError(f"{path}: frames {dup[:5]} have several estimates (one person per frame)")
    R_g, body_pose = _pose(est, n, path)
    if "betas" not in est:
        raise ValueError(f"{path}: no 'betas' (the shape)")
    betas = est["betas"]
    betas = np.tile(betas, (n, 1)) if betas.ndim == 1 else betas
    if betas.ndim != 2 or betas.shape[0] != n or betas.shape[1] < 1:
        raise ValueError(f"{path}: 'betas' must be (N, nb) or (nb,) with N = {n} frames, got {est['betas'].shape}")
    size = (
        _per_frame(est, "img_size", n, path)
        if image_size is None
        else _per_frame(est, "image_size", n, path, image_size)
    )
    if size is not None and (size <= 0).any():
        raise ValueError(f"{path}: the image size must be positive, got {size[0].tolist()}")
    if pred_cam:
        if "pred_cam" not in est:
            raise ValueError(f"{path}: --pred-cam but no 'pred_cam' (4D-Humans' (s, tx, ty))")
        if size is None:
            raise ValueError(f"{path}: --pred-cam needs the image size ('img_size' or --image-size W H)")
        t = _crop_to_full(est, size, n, path, focal)
        f = np.full((n, 2), float(focal)) if focal is not None else HMR2_FOCAL_PER_PIXEL * size.max(1, keepdims=True)
        f = np.broadcast_to(f, (n, 2)).copy()
        c = size / 2
    else:
        if "transl" not in est:
            raise ValueError(
                f"{path}: no 'transl' (the model's translation in the camera; 4D-Humans' pred_cam: --pred-cam)"
            )
        t = est["transl"]
        if t.shape != (n, 3):
            raise ValueError(f"{path}: 'transl' must be (N, 3) with N = {n} frames, got {t.shape}")
        f = _per_frame(est, "focal", n, path) if focal is None else _per_frame(est, "focal", n, path, focal)
        if f is None:
            raise ValueError(f"{path}: no focal length ('focal' or --focal) for the translation")
        c = _per_frame(est, "princpt", n, path) if princpt is None else _per_frame(est, "princpt", n, path, princpt)
        if c is None and size is None:
            raise ValueError(f"{path}: no principal point ('princpt' or --princpt) and no image size for its centre")
        c = size / 2 if c is None else c
    if (f <= 0).any():
        raise ValueError(f"{path}: focal lengths must be positive, got {f[0].tolist()}")
    J0 = _pelvis_rest(est, betas, n, path, model_file, translation)
    F = OPENGL_TO_OPENCV if camera == "opengl" else np.eye(3)
    nb = run_num_betas(body)
    if model == body:  # the tool's shape space is the run's: kept (the first nb, zero-padded)
        run_betas = np.zeros((n, nb))
        run_betas[:, : min(nb, betas.shape[1])] = betas[:, :nb]
    else:  # another body: its mean shape, refit by the annotation
        run_betas = np.zeros((n, nb))
    return {
        "frame_id": frame_id,
        "est_betas": run_betas,
        "est_body_pose": body_pose,
        "est_cam_R": F @ R_g,
        "est_cam_T": (t + J0) @ F.T,
        "est_focal": f,
        "est_princpt": c,
    }


def _crop_to_full(est: dict, size: np.ndarray, n: int, path: Path, focal: float | None) -> np.ndarray:
    """4D-Humans' ``cam_crop_to_full``: ``pred_cam (s, tx, ty)`` of a crop box -> the full image's translation."""
    cam = est["pred_cam"]
    if cam.shape != (n, 3):
        raise ValueError(f"{path}: 'pred_cam' must be (N, 3) (s, tx, ty) with N = {n} frames, got {cam.shape}")
    if (cam[:, 0] <= 0).any():
        raise ValueError(f"{path}: 'pred_cam' scales s must be positive")
    W, H = size[:, 0], size[:, 1]
    if ("box_center" in est) != ("box_size" in est):
        raise ValueError(f"{path}: 'box_center' and 'box_size' go together (the crop's box)")
    if "box_center" in est:
        centre, b = est["box_center"], est["box_size"].reshape(-1)
        if centre.shape != (n, 2) or b.shape != (n,) or (b <= 0).any():
            raise ValueError(f"{path}: 'box_center' must be (N, 2) and 'box_size' (N,) > 0 with N = {n} frames")
    else:  # the whole image
        centre, b = size / 2, size.max(1)
    f = float(focal) if focal is not None else HMR2_FOCAL_PER_PIXEL * size.max(1)
    bs = b * cam[:, 0]
    return np.stack(
        [cam[:, 1] + 2 * (centre[:, 0] - W / 2) / bs, cam[:, 2] + 2 * (centre[:, 1] - H / 2) / bs, 2 * f / bs], 1
    )


def merge_estimates(
    detections: str | os.PathLike,
    video: str,
    est: dict[str, np.ndarray],
    out: str | os.PathLike | None = None,
    source: str = "hmr",
) -> dict[str, int]:
    """Write ``est`` (:func:`convert_estimates`) into the rows of ``video`` of the detections table ``detections``
    (module docstring: the other rows), to ``out`` (default: in place). Returns ``{"frames", "estimated",
    "skipped"}``: the video's frames in the table, those given an estimate, the estimates of frames it lacks."""
    det, meta = read_table(detections, det_table.SCHEMA, det_table.VERSION)
    have = [k for k in det_table.BODY_ESTIMATE if k in det]
    if have and len(have) != len(det_table.BODY_ESTIMATE):
        raise ValueError(f"{detections}: has {have} of the body estimate but not the rest")
    rows = [i for i, v in enumerate(det["video"]) if v == video]
    if not rows:
        raise ValueError(f"{detections}: no rows of video {video!r} (videos: {sorted(set(det['video']))[:10]})")
    row_of = {int(det["frame_id"][i]): i for i in rows}
    pairs = [(j, row_of[int(f)]) for j, f in enumerate(est["frame_id"]) if int(f) in row_of]
    if not pairs:
        raise ValueError(
            f"{detections}: none of the estimates' frames ({est['frame_id'][:5].tolist()}...) are frames of {video!r}"
            f" in the table ({sorted(row_of)[:5]}...): frame_id counts the decoded frames from 0"
        )
    nb = est["est_betas"].shape[1]
    if have:
        cols = {k: np.array(det[k], dtype=np.float64) for k in det_table.BODY_ESTIMATE}
        if cols["est_betas"].shape[1] != nb:
            raise ValueError(
                f"{detections}: its body estimate has {cols['est_betas'].shape[1]} betas, the new one {nb} "
                "(another run body: --body)"
            )
    else:  # the start of a frame without an estimate, at the estimates' camera (the same after rescaling)
        K = np.concatenate([np.median(est["est_focal"], 0), np.median(est["est_princpt"], 0)])
        cols = default_body_estimate(det["person_box"], K, nb, det["keypoints"], det["keypoint_conf"])
    src, dst = (np.array(x, dtype=np.int64) for x in zip(*pairs))
    for k in det_table.BODY_ESTIMATE:
        cols[k][dst] = est[k][src]
    extra = {k: v for k, v in meta.items() if k not in ("schema", "version", "shapes")}
    extra["body_estimates"] = {**extra.get("body_estimates", {}), video: source}
    write_table(out or detections, {**det, **cols}, det_table.SCHEMA, det_table.VERSION, extra)
    return {"frames": len(rows), "estimated": len(pairs), "skipped": len(est["frame_id"]) - len(pairs)}


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m hoi.data.hmr", description=__doc__.splitlines()[0])
    ap.add_argument("estimates", help="the video's estimates (.npz or .json; keys in the module docstring)")
    ap.add_argument("detections", help="the video's detections table (.parquet), e.g. from python -m hoi.data.coco")
    ap.add_argument("--video", required=True, help="the video's id in the manifest and the table")
    ap.add_argument("--out", help="write the table here instead of in place")
    ap.add_argument("--model", default="smpl", choices=MODELS, help="the tool's body model (default smpl)")
    ap.add_argument("--body", default="anny", choices=BODIES, help="the run's body.kind (default anny)")
    ap.add_argument("--model-file", help="the tool's model file (.pkl/.npz), for its pelvis position")
    ap.add_argument(
        "--translation",
        default="model",
        choices=("model", "pelvis"),
        help="what the translation places: the model's origin (SMPL's transl, default) or the pelvis",
    )
    ap.add_argument("--camera", default="opencv", choices=("opencv", "opengl"), help="the tool's camera axes")
    ap.add_argument("--pred-cam", action="store_true", help="4D-Humans' crop camera pred_cam instead of transl")
    ap.add_argument("--focal", type=float, help="focal length in pixels (with --pred-cam: default 5000/256*max(W,H))")
    ap.add_argument("--princpt", type=float, nargs=2, metavar=("CX", "CY"), help="principal point in pixels")
    ap.add_argument("--image-size", type=float, nargs=2, metavar=("W", "H"), help="the frames' size in pixels")
    a = ap.parse_args(argv)
    try:
        est = convert_estimates(
            read_estimates(a.estimates),
            a.estimates,
            a.model,
            a.body,
            a.model_file,
            a.translation,
            a.camera,
            a.pred_cam,
            a.focal,
            a.princpt,
            a.image_size,
        )
        n = merge_estimates(a.detections, a.video, est, a.out, f"hmr:{Path(a.estimates).name}")
    except (ValueError, FileNotFoundError) as e:  # the file and the problem, without a traceback
        ap.exit(2, f"{ap.prog}: error: {e}\n")
    print(
        f"{a.out or a.detections}: body estimates for {n['estimated']} of the {n['frames']} frames of {a.video}"
        + (f" ({n['skipped']} estimates of frames the table lacks skipped)" if n["skipped"] else "")
    )


if __name__ == "__main__":
    main()
