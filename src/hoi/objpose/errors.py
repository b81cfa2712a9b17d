"""How far an object pose is from the truth, as a person sees it in an overlay and as the metrics score it.

- the **rotation error**: symmetry-aware (:func:`hoi.objects.rotation_error_deg`), camera frame;
- the **outline error**: the mean distance between the outline drawn at the pose and the object's true outline,
  both ways (:func:`outline_distance_px`). Depth along the camera ray does not show in an overlay.
"""

from __future__ import annotations

import cv2
import numpy as np

from hoi.objects import ObjectTemplate, rotation_error_deg
from hoi.objpose.outline import edge_pixels
from hoi.render import rasterize


def silhouette(template: ObjectTemplate, R, t, scale, K, W, H) -> np.ndarray:
    """``(H, W)`` bool: the template at camera-frame pose ``X = s V R^T + t`` seen with ``K (4,)``."""
    V = float(scale) * np.asarray(template.vertices) @ np.asarray(R).T + np.asarray(t)
    return rasterize([(V, template.faces)], *np.asarray(K, float), W, H).mask(0)


def outline_distance_px(a: np.ndarray, b: np.ndarray) -> float:
    """The mean distance (pixels) between the outlines of two ``(H, W)`` silhouettes, both ways: each edge pixel of
    one to the nearest edge pixel of the other, averaged over both sets. ``inf`` when one is empty."""
    ea, eb = edge_pixels(a), edge_pixels(b)
    if not ea.any() or not eb.any():
        return float("inf")
    da = cv2.distanceTransform((~eb).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)  # distance to b's outline
    db = cv2.distanceTransform((~ea).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return float(0.5 * (da[ea].mean() + db[eb].mean()))


def true_camera_poses(truth: dict) -> tuple[np.ndarray, np.ndarray]:
    """The true camera-frame object poses of truth rows: ``R_c = cam_R obj_R``, ``t_c = cam_R obj_t + cam_T``."""
    cam_R, cam_T = np.asarray(truth["cam_R"], float), np.asarray(truth["cam_T"], float)
    R = cam_R @ np.asarray(truth["obj_R"], float)
    t = np.einsum("nij,nj->ni", cam_R, np.asarray(truth["obj_t"], float)) + cam_T
    return R, t


def pose_errors(template: ObjectTemplate, R, t, K, truth_row: dict, W: int, H: int) -> tuple[float, float]:
    """``(rotation error deg, outline distance px)`` of a camera-frame pose ``(R, t)`` drawn with ``K`` against a
    frame's truth (module docstring)."""
    Rt, tt = true_camera_poses({k: np.asarray(truth_row[k])[None] for k in ("cam_R", "cam_T", "obj_R", "obj_t")})
    if not (np.isfinite(R).all() and np.isfinite(t).all()):
        return float("inf"), float("inf")
    rot = float(rotation_error_deg(np.asarray(R), Rt[0], template.symmetry))
    true_sil = silhouette(template, Rt[0], tt[0], truth_row["obj_scale"], truth_row["K"], W, H)
    drawn = silhouette(template, R, t, 1.0, K, W, H)
    return rot, outline_distance_px(drawn, true_sil)
