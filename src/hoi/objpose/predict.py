"""The object pose model on a frame: its correspondence map, a pose by RANSAC-PnP, a confidence score and the
part-outline clicks it proposes for review (the paper's step "let the model annotate the rest").

For each frame (``K`` the annotation camera, scale 1 as everywhere in ``hoi``):

1. the model sees the object's crop window (:func:`hoi.objpose.crop.object_window`) and predicts normalised
   template coordinates and a mask logit per output pixel (its grid: the window at the output's resolution);
2. the **correspondences** are the output pixels that the detected object mask covers, at their image positions,
   with their coordinates in metres (with ``use_mask_logit``, only those whose mask probability is also over 0.5:
   off by default, as the threshold left too few points on small objects: 25-45% of skateboard frames failed);
3. the **pose** is ``cv2.solvePnPRansac`` (EPnP minimal sets, ``ransac_px`` reprojection threshold, as the
   authors' defaults but for the threshold, which is in this image's pixels) refined by Levenberg-Marquardt on the
   inliers (``ransac`` off: EPnP on every point, then LM on every point, the inlier share counted at
   ``ransac_px``);
4. the **score** in ``[0, 1]``: the IoU of the object rendered at that pose, less the pixels the detected person
   covers, with the detected object mask, times the inlier share. It is what a reviewer sees (does the drawn
   outline fit the object?) and what "Uncertainty sampling" sorts by; the authors have no score (their reviewers
   look at every frame);
5. the **clicks**, the proposal a reviewer accepts or corrects, in the annotator's form (the click protocol,
   :mod:`hoi.objpose.protocol`): with ``keypoints`` (the paper's) the protocol's keypoints that the render at that
   pose shows inside the detected object mask, at their projections; with ``outline`` (or no protocol)
   :func:`hoi.objpose.outline.outline_clicks` of the part label map of that render where the detected object mask
   sees it;
6. the **correspondence map** at image resolution (:mod:`hoi.tables.correspondence`): the predicted coordinates
   of step 2, each image pixel taking its nearest crop pixel's.

A frame with fewer than ``min_points`` correspondences, or where PnP fails, gets a NaN pose, score 0, no clicks
and an empty map.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch

from hoi.objects import ObjectTemplate
from hoi.objpose.crop import frame_channels, object_window
from hoi.objpose.model import ObjectPoseNet
from hoi.objpose.outline import outline_clicks, part_label_map
from hoi.objpose.protocol import ClickProtocol, pose_keypoint_clicks
from hoi.objpose.targets import CoordinateFrame
from hoi.render import rasterize
from hoi.tables.correspondence import encode_correspondence


@dataclass(frozen=True)
class PredictSettings:
    """How predictions become poses (every one changes results)."""

    crop_size: int = 64
    crop_scale: float = 1.5
    ransac_px: float = 3.0
    ransac_iters: int = 200
    min_points: int = 12
    per_part: int = 4
    max_clicks: int = 24
    min_part_px: int = 12
    seed: int = 0
    #: keep only the crop pixels whose predicted mask probability is over 0.5 (False: every detected-mask pixel)
    use_mask_logit: bool = False
    #: RANSAC-EPnP before the LM refinement (False: EPnP on every point, then LM)
    ransac: bool = True


@dataclass
class FramePrediction:
    """The model's output for one frame (module docstring).

    Attributes:
        R, t: ``(3, 3)``, ``(3,)`` camera-frame pose ``X = V R^T + t`` (NaN where none).
        score: ``[0, 1]`` confidence; iou, inlier_share: its two factors; points: correspondences used.
        clicks: ``(max_clicks, 3)`` ``[u, v, part]`` padded with ``[nan, nan, -1]``.
        correspondence: the :mod:`hoi.tables.correspondence` bytes (``b""`` where none).
    """

    R: np.ndarray
    t: np.ndarray
    score: float
    iou: float
    inlier_share: float
    points: int
    clicks: np.ndarray
    correspondence: bytes


def _failed(max_clicks: int, points: int = 0) -> FramePrediction:
    clicks = np.full((max_clicks, 3), np.nan)
    clicks[:, 2] = -1
    return FramePrediction(np.full((3, 3), np.nan), np.full(3, np.nan), 0.0, 0.0, 0.0, points, clicks, b"")


def render_object(template: ObjectTemplate, R: np.ndarray, t: np.ndarray, K, width: int, height: int):
    """The object alone rendered at camera-frame pose ``(R, t)`` with ``K (4,)``: :class:`hoi.render.Fragments`."""
    V = np.asarray(template.vertices, dtype=np.float64)
    return rasterize([(V @ np.asarray(R).T + np.asarray(t), template.faces)], *np.asarray(K, float), width, height)


def render_labels(template: ObjectTemplate, R: np.ndarray, t: np.ndarray, K, width: int, height: int) -> np.ndarray:
    """``(H, W)`` the part index the object shows at each pixel at camera-frame pose ``(R, t)``, ``-1`` elsewhere."""
    return part_label_map(render_object(template, R, t, K, width, height), 0, template.face_part)


def pose_from_correspondences(
    px: np.ndarray, xyz: np.ndarray, K, settings: PredictSettings
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """RANSAC-EPnP then LM on the inliers: ``px (N, 2)`` image points, ``xyz (N, 3)`` template points (metres).
    Returns ``(R (3, 3), t (3,), inlier share)`` or None where it fails."""
    if len(px) < max(settings.min_points, 6):
        return None
    fx, fy, cx, cy = np.asarray(K, float)
    Kmat = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    # OpenCV's pixel centres are at integers: docs/conventions.md puts them at +0.5
    img = np.ascontiguousarray(px - 0.5, dtype=np.float64)
    obj = np.ascontiguousarray(xyz, dtype=np.float64)
    cv2.setRNGSeed(int(settings.seed))
    if not settings.ransac:
        ok, rvec, tvec = cv2.solvePnP(obj, img, Kmat, None, flags=cv2.SOLVEPNP_EPNP)
        if not ok:
            return None
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, Kmat, None, rvec, tvec)
        proj = cv2.projectPoints(obj, rvec, tvec, Kmat, None)[0][:, 0]
        share = float(np.mean(np.linalg.norm(proj - img, axis=1) < settings.ransac_px))
        R, _ = cv2.Rodrigues(rvec)
        t = tvec[:, 0]
        if not (np.isfinite(R).all() and np.isfinite(t).all()) or t[2] <= 0:
            return None
        return R, t, share
    ok, rvec, tvec, inl = cv2.solvePnPRansac(
        obj,
        img,
        Kmat,
        None,
        iterationsCount=int(settings.ransac_iters),
        reprojectionError=float(settings.ransac_px),
        confidence=0.99,
        flags=cv2.SOLVEPNP_EPNP,
    )
    if not ok or inl is None or len(inl) < 6:
        return None
    inl = inl[:, 0]
    rvec, tvec = cv2.solvePnPRefineLM(obj[inl], img[inl], Kmat, None, rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    t = tvec[:, 0]
    if not (np.isfinite(R).all() and np.isfinite(t).all()) or t[2] <= 0:
        return None
    return R, t, len(inl) / len(px)


@torch.no_grad()
def predict_frames(
    model: ObjectPoseNet,
    template: ObjectTemplate,
    frame: CoordinateFrame,
    images: list[np.ndarray],
    object_masks: list[np.ndarray],
    person_masks: list[np.ndarray],
    keypoints: np.ndarray,
    keypoint_conf: np.ndarray,
    boxes: np.ndarray,
    K: np.ndarray,
    settings: PredictSettings,
    batch: int = 32,
    protocol: ClickProtocol | None = None,
) -> list[FramePrediction]:
    """The model's :class:`FramePrediction` for each of ``N`` frames: ``images`` ``(H, W, 3)`` uint8, masks
    ``(H, W)`` bool, ``keypoints (N, J, 2)``, ``keypoint_conf (N, J)``, ``boxes (N, 4)``, ``K (N, 4)``;
    ``protocol``: the form of the proposed clicks (None: outline clicks of ``settings``)."""
    S = settings.crop_size
    out: list[FramePrediction] = []
    model.eval()
    for lo in range(0, len(images), batch):
        idx = range(lo, min(lo + batch, len(images)))
        wins = [object_window(boxes[i], S, settings.crop_scale) for i in idx]
        x = np.stack(
            [
                frame_channels(w, images[i], object_masks[i], person_masks[i], keypoints[i], keypoint_conf[i])
                for w, i in zip(wins, idx)
            ]
        )
        y = model(torch.from_numpy(x)).numpy()
        for w, i, yi in zip(wins, idx, y):
            out.append(
                _one_frame(
                    template, frame, w, yi, images[i], object_masks[i], person_masks[i], K[i], settings, protocol
                )
            )
    return out


def _one_frame(template, frame, win, y, image, object_mask, person_mask, K, settings, protocol=None):
    H, W = image.shape[:2]
    win = win.resized(y.shape[-1])  # the model's output grid (crop_size / out_stride)
    obj_mask = np.asarray(object_mask, bool)
    det = win.warp(obj_mask.astype(np.uint8), nearest=True) > 0
    keep = ((y[3] > 0) & det) if settings.use_mask_logit else det  # sigmoid > 0.5
    rows, cols = np.nonzero(keep)
    px = win.to_image(np.stack([cols + 0.5, rows + 0.5], 1))
    xyz = frame.denormalise(y[:3, rows, cols].T)
    inside = (px[:, 0] >= 0) & (px[:, 0] < W) & (px[:, 1] >= 0) & (px[:, 1] < H)
    px, xyz = px[inside], xyz[inside]
    pose = pose_from_correspondences(px, xyz, K, settings)
    if pose is None:
        return _failed(settings.max_clicks, len(px))
    R, t, share = pose
    frag = render_object(template, R, t, K, W, H)
    labels = part_label_map(frag, 0, template.face_part)
    person = np.asarray(person_mask, bool) if np.asarray(person_mask).size else np.zeros((H, W), bool)
    drawn = (labels >= 0) & ~person
    union = (drawn | obj_mask).sum()
    iou = float((drawn & obj_mask).sum() / union) if union else 0.0
    if protocol is not None:
        protocol = protocol.for_template(template)
    if protocol is not None and protocol.kind == "keypoints":
        if protocol.max_clicks != settings.max_clicks:
            raise ValueError(
                f"click protocol max_clicks {protocol.max_clicks} != predict max_clicks {settings.max_clicks}"
            )
        # the keypoints the drawn pose shows where the detected object mask sees the object (not the person)
        clicks = pose_keypoint_clicks(template, R, t, 1.0, K, np.where(obj_mask, frag.depth, -np.inf), protocol)
    else:
        seen = np.where(obj_mask, labels, -1)
        clicks = outline_clicks(
            seen, len(template.part_names), settings.per_part, settings.max_clicks, settings.min_part_px
        )
    # the map at image resolution: each image pixel of the detected mask takes its nearest crop pixel's prediction
    back = win.affine()  # crop index -> image index: warpAffine maps it forward (no WARP_INVERSE_MAP)
    coords = cv2.warpAffine(
        np.ascontiguousarray(frame.denormalise(y[:3].transpose(1, 2, 0)).astype(np.float32)),
        back,
        (W, H),
        flags=cv2.INTER_NEAREST,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )
    on = cv2.warpAffine(keep.astype(np.uint8), back, (W, H), flags=cv2.INTER_NEAREST, borderValue=0) > 0
    on &= obj_mask
    corr = encode_correspondence(on, coords) if on.sum() >= 4 else b""
    return FramePrediction(R, t, iou * share, iou, share, len(px), clicks, corr)
