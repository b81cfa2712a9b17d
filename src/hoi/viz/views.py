"""Views of a reconstruction for the human evaluation (:mod:`hoi.metrics.human_eval_round`): the frame with the
reconstruction drawn over it, and the reconstruction alone from other viewpoints, with cameras that two methods
share.

**Where the cameras go** (:func:`shared_cameras`): from the **fitted bodies** of every reconstruction shown for the
frame (both methods'), never from truth, and the same for every method whatever their order:

- the centre is the centre of the box around the fitted bodies' vertices, in the image camera's frame (each body
  placed by its fit's ``cam_R``, ``cam_T``, docs/conventions.md);
- the up axis is the normalised mean of the fitted bodies' up axes (each fit's ``cam_R @ (0, 1, 0)``: the body
  frame is y-up);
- the bearing is the image camera's: the direction from the centre to the camera's centre (the origin), made
  horizontal (orthogonal to the up axis);
- each view's camera looks at the centre from a direction turned about the up axis from the bearing
  (:data:`VIEWS`): ``right`` a quarter turn to the image camera's right, ``left`` to its left, ``back`` half a
  turn, ``top`` from above along the up axis (the image camera's side at the bottom of the view);
- its distance frames a sphere about the centre holding every vertex of every reconstruction (bodies and objects:
  a misplaced object stays in view), at a 40 degree field of view.

Both methods are drawn in the same colours (:data:`hoi.viz.qualitative.BODY_COLOUR`, ``OBJECT_COLOUR``).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from hoi.render import rasterize, shade
from hoi.viz.qualitative import BODY_COLOUR, OBJECT_COLOUR, overlay, render_scene, view_camera

__all__ = ["FOV_DEG", "VIEWS", "ViewCamera", "reconstruction_image", "shared_cameras", "to_camera"]

#: the views: (turn about the up axis from the image camera's bearing, in degrees; from above)
VIEWS = {"right": (90.0, False), "left": (-90.0, False), "back": (180.0, False), "top": (0.0, True)}
FOV_DEG = 40.0

#: a view's camera: ``X_view = R @ X_cam + T`` for image-camera-frame points ``X_cam``; intrinsics ``K`` (fx, fy,
#: cx, cy) of a ``size x size`` image
ViewCamera = tuple[np.ndarray, np.ndarray, tuple[float, float, float, float]]


def to_camera(vertices: np.ndarray, cam_R: np.ndarray, cam_T: np.ndarray) -> np.ndarray:
    """Body-frame vertices ``(V, 3)`` in the image camera's frame, ``X @ cam_R.T + cam_T``."""
    return np.asarray(vertices, np.float64) @ np.asarray(cam_R, np.float64).T + np.asarray(cam_T, np.float64)


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n < 1e-9:
        raise ValueError(f"the views' {what} is undefined (a zero or non-finite vector)")
    return v / n


def shared_cameras(
    cam_R: Sequence[np.ndarray],
    bodies: Sequence[np.ndarray],
    objects: Sequence[np.ndarray],
    views: Sequence[str],
    size: int,
) -> list[ViewCamera]:
    """The cameras of ``views`` (names of :data:`VIEWS`) for one frame, placed from the fitted bodies (module
    docstring); the same whatever the order of the reconstructions.

    Args:
        cam_R: each reconstruction's body-frame -> image-camera rotation ``(3, 3)`` (one per method).
        bodies: each reconstruction's body vertices in the image camera's frame, ``(Vb, 3)``.
        objects: each reconstruction's object vertices in the image camera's frame, ``(Vo, 3)`` (they are framed,
            they do not place the cameras).
        views: the views' names.
        size: the views' side in pixels.
    """
    unknown = [v for v in views if v not in VIEWS]
    if unknown:
        raise ValueError(f"unknown views {unknown}; expected names of {list(VIEWS)}")
    if not len(cam_R) or len(cam_R) != len(bodies):
        raise ValueError(f"shared_cameras needs one cam_R per body, got {len(cam_R)} and {len(bodies)}")
    body_pts = np.concatenate([np.asarray(b, np.float64).reshape(-1, 3) for b in bodies])
    centre = 0.5 * (body_pts.min(0) + body_pts.max(0))
    up = _unit(np.mean([np.asarray(R, np.float64)[:, 1] for R in cam_R], axis=0), "up axis")
    to_camera_centre = -centre
    bearing = _unit(to_camera_centre - (to_camera_centre @ up) * up, "bearing (the camera is above the bodies)")
    side = np.cross(up, bearing)  # the image camera's right, horizontal
    pts = np.concatenate([body_pts, *(np.asarray(o, np.float64).reshape(-1, 3) for o in objects)])
    radius = max(float(np.linalg.norm(pts - centre, axis=1).max()), 1e-3)
    cameras = []
    for name in views:
        turn, above = VIEWS[name]
        a = np.radians(turn)
        direction, view_up = (up, -bearing) if above else (np.cos(a) * bearing + np.sin(a) * side, up)
        R, T, f = view_camera(direction, view_up, centre, radius, size, FOV_DEG)
        cameras.append((R, T, (f, f, size / 2, size / 2)))
    return cameras


def reconstruction_image(
    image: np.ndarray,
    body: np.ndarray,
    body_faces: np.ndarray,
    obj: np.ndarray,
    obj_faces: np.ndarray,
    K: Sequence[float],
    cameras: Sequence[ViewCamera],
    size: int,
) -> np.ndarray:
    """One reconstruction's image: on top, the frame with the reconstruction drawn over it (scaled to the width of
    the views, the frame's aspect kept); below, the reconstruction alone from each of ``cameras``, ``size x size``
    each, side by side.

    Args:
        image: ``(H, W, 3)`` uint8 RGB frame.
        body, obj: the body's and the object's vertices in the image camera's frame (:func:`to_camera`).
        K: the image camera's ``(fx, fy, cx, cy)`` at the frame's size.
        cameras: :func:`shared_cameras`.
    """
    H, W = image.shape[:2]
    width = size * max(1, len(cameras))
    s = width / W
    height = max(1, round(H * s))
    frame = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR)
    fx, fy, cx, cy = (float(k) for k in K)
    meshes = [(np.asarray(body, np.float64), body_faces), (np.asarray(obj, np.float64), obj_faces)]
    frags = rasterize(meshes, fx * s, fy * height / H, cx * s, cy * height / H, width, height)
    drawn = overlay(frame, shade(frags, meshes, [BODY_COLOUR, OBJECT_COLOUR], background=frame), frags.covered)
    tiles = [render_scene(body, body_faces, obj, obj_faces, R, T, K_v, size, size) for R, T, K_v in cameras]
    return np.concatenate([drawn, np.concatenate(tiles, axis=1)], axis=0) if tiles else drawn
