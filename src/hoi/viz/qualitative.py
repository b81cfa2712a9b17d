"""Qualitative figures of fits (the paper's qualitative comparisons): per test frame, the input image, the fit
overlaid on it, and side and top views of the fit and of the truth.

The side and top views share one virtual camera per frame (looking at the true scene's centre, in the body
frame), so a misplaced object shows up as a shift between the "fit" and "truth" tiles.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from hoi.render import rasterize, shade
from hoi.viz.contact_sheet import contact_sheet, write_png

BODY_COLOUR = (0.62, 0.72, 0.88)
OBJECT_COLOUR = (0.95, 0.55, 0.25)
_VIEWS = {
    "side": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])),
    "top": (np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, -1.0])),
}


def view_camera(
    direction: np.ndarray, up: np.ndarray, centre: np.ndarray, radius: float, size: int, fov_deg: float = 40.0
):
    """Body-frame -> camera ``(R (3, 3), T (3,))`` and focal of a camera on ``direction`` framing a sphere."""
    z = -direction / np.linalg.norm(direction)
    y = -(up - np.dot(up, z) * z)
    y /= np.linalg.norm(y)
    R = np.stack([np.cross(y, z), y, z])
    dist = 1.1 * radius / np.sin(np.radians(fov_deg) / 2)
    T = -R @ centre + np.array([0.0, 0.0, dist])
    f = 0.5 * size / np.tan(np.radians(fov_deg) / 2)
    return R, T, f


def render_scene(
    body_vertices: np.ndarray,
    body_faces: np.ndarray,
    obj_vertices: np.ndarray,
    obj_faces: np.ndarray,
    R: np.ndarray,
    T: np.ndarray,
    K,
    width: int,
    height: int,
    background=None,
) -> np.ndarray:
    """Shade body and object (body frame, ``(Vb, 3)`` and ``(Vo, 3)``) seen by ``X_cam = R X + T`` with
    intrinsics ``K = (fx, fy, cx, cy)``; returns ``(height, width, 3)`` uint8."""
    meshes = [(body_vertices @ R.T + T, body_faces), (obj_vertices @ R.T + T, obj_faces)]
    frags = rasterize(meshes, *K, width, height)
    return shade(frags, meshes, [BODY_COLOUR, OBJECT_COLOUR], background=background)


def overlay(image: np.ndarray, render: np.ndarray, covered: np.ndarray, alpha: float = 0.6) -> np.ndarray:
    """Blend ``render`` over ``image`` (both ``(H, W, 3)`` uint8) where ``covered (H, W)``."""
    out = image.astype(np.float64)
    out[covered] = (1 - alpha) * out[covered] + alpha * render[covered]
    return out.astype(np.uint8)


def frame_tiles(
    image: np.ndarray, fit: dict, truth: dict, body_faces: np.ndarray, obj_faces: np.ndarray, size: int = 192
) -> tuple[list[np.ndarray], list[str]]:
    """Six tiles for one frame: input, fit overlaid, fit side, truth side, fit top, truth top.

    Args:
        image: ``(H, W, 3)`` uint8 frame.
        fit, truth: dicts with ``body (Vb, 3)``, ``object (Vo, 3)`` vertices in the body frame; ``fit`` also holds
            the fitting camera ``cam_R (3, 3)``, ``cam_T (3,)`` and ``K (4,)``.
    """
    H, W = image.shape[:2]
    cam = fit["cam_R"], fit["cam_T"]
    meshes = [(fit["body"] @ cam[0].T + cam[1], body_faces), (fit["object"] @ cam[0].T + cam[1], obj_faces)]
    frags = rasterize(meshes, *fit["K"], W, H)
    rendered = shade(frags, meshes, [BODY_COLOUR, OBJECT_COLOUR], background=image)
    tiles, labels = [image, overlay(image, rendered, frags.face_id >= 0)], ["input", "fit overlaid"]
    pts = np.concatenate([truth["body"], truth["object"]])
    centre = 0.5 * (pts.min(0) + pts.max(0))
    radius = float(np.linalg.norm(np.concatenate([pts, fit["body"], fit["object"]]) - centre, axis=1).max())
    for view, (direction, up) in _VIEWS.items():
        R, T, f = view_camera(direction, up, centre, radius, size)
        for name, scene in (("fit", fit), ("truth", truth)):
            tiles.append(
                render_scene(
                    scene["body"], body_faces, scene["object"], obj_faces, R, T, (f, f, size / 2, size / 2), size, size
                )
            )
            labels.append(f"{name} {view}")
    return tiles, labels


def write_qualitative_figure(
    path: str | os.PathLike,
    rows: Sequence[tuple[np.ndarray, dict, dict, str]],
    body_faces: np.ndarray,
    obj_faces: np.ndarray,
    title: str,
    tile_size: int = 160,
) -> None:
    """A PNG with one row of :func:`frame_tiles` per ``(image, fit, truth, label)``."""
    tiles, labels = [], []
    for image, fit, truth, label in rows:
        t, lab = frame_tiles(image, fit, truth, body_faces, obj_faces)
        tiles += t
        labels += [f"{label} {x}" if i == 0 else x for i, x in enumerate(lab)]
    write_png(path, contact_sheet(tiles, labels, columns=6, tile_size=tile_size, title=title))
