"""The paper's figure "Mean occlusion maps for each object": heat colours (white -> red) on the body and the
object, two views each, rendered with :func:`hoi.render.rasterize` / :func:`hoi.render.shade`."""

from __future__ import annotations

import os

import cv2
import numpy as np

from hoi.render import rasterize, shade
from hoi.viz import write_png

from . import _checks
from .mean import MeanOcclusion

_FOV_DEG = 30.0
_WHITE = np.array([1.0, 1.0, 1.0])
_RED = np.array([0.85, 0.05, 0.05])


def heat_colours(values, vmax: float | None = None) -> np.ndarray:
    """``(V,)`` values in [0, 1] -> ``(V, 3)`` RGB in [0, 1], white at 0 and red at ``vmax`` (default: the max)."""
    v = np.asarray(values, dtype=np.float64)
    top = float(v.max()) if vmax is None and v.size else float(vmax or 0.0)
    t = np.clip(v / top, 0.0, 1.0) if top > 0 else np.zeros_like(v)
    return _WHITE[None, :] * (1.0 - t[:, None]) + _RED[None, :] * t[:, None]


def _view_rotation(direction, up) -> np.ndarray:
    """World -> OpenCV camera rotation for a camera on ``direction`` (from the centre) looking at the centre."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    z = -d
    y = -(np.asarray(up, dtype=np.float64) - np.dot(up, z) * z)
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    return np.stack([x, y, z])


def _render_view(verts, faces, colours, R, size: int) -> np.ndarray:
    c = 0.5 * (verts.min(0) + verts.max(0))
    p = (verts - c) @ R.T
    radius = float(np.linalg.norm(p, axis=1).max()) or 1.0
    half = np.tan(np.radians(_FOV_DEG) / 2)
    dist = 1.08 * radius / np.sin(np.radians(_FOV_DEG) / 2)
    p = p + [0.0, 0.0, dist]
    f = 0.5 * size / half
    frags = rasterize([(p, faces)], f, f, size / 2, size / 2, size, size)
    return shade(frags, [(p, faces)], [colours], light_dir=(-0.3, -0.5, -1.0), ambient=0.45)


def _object_views(verts) -> list[tuple[np.ndarray, np.ndarray]]:
    """Two opposite views along the object's thinnest bounding-box axis (so the broad side shows), 20 deg up."""
    ext = verts.max(0) - verts.min(0)
    thin = int(np.argmin(ext))
    e = np.eye(3)[thin]
    up = np.array([0.0, 1.0, 0.0]) if thin != 1 else np.array([0.0, 0.0, 1.0])
    el = np.radians(20.0)
    return [(np.cos(el) * e + np.sin(el) * up, up), (-np.cos(el) * e + np.sin(el) * up, up)]


def mean_occlusion_figure(
    mean: MeanOcclusion,
    body_vertices,
    body_faces,
    obj_vertices,
    obj_faces,
    *,
    category: str | None = None,
    size: int = 320,
) -> np.ndarray:
    """The mean maps of one category as an ``(H, W, 3)`` uint8 RGB figure.

    Four panels: the body from the front and from the back (body frame: y up, facing +z; e.g. the rest-pose
    template ``body.v_template_rest``), and the object from both sides of its thinnest axis (template frame).
    Each mesh is coloured white (0) -> red (its own maximum, printed under the panel). The title names the
    category and the number of frames averaged.
    """
    if not isinstance(mean, MeanOcclusion):
        raise ValueError(f"mean must be a MeanOcclusion, got {type(mean).__name__}")
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 32:
        raise ValueError(f"size must be an integer >= 32, got {size!r}")
    bv = _checks.vertices(body_vertices, "body_vertices")
    bf = _checks.faces(body_faces, len(bv), "body_faces")
    ov = _checks.vertices(obj_vertices, "obj_vertices")
    of = _checks.faces(obj_faces, len(ov), "obj_faces")
    if len(mean.body) != len(bv) or len(mean.object) != len(ov):
        raise ValueError(
            f"mean maps have {len(mean.body)} body / {len(mean.object)} object values, meshes "
            f"{len(bv)} / {len(ov)} vertices"
        )
    category = category or mean.category or "?"
    el = np.radians(10.0)
    up = np.array([0.0, 1.0, 0.0])
    body_views = [(np.array([0.0, np.sin(el), np.cos(el)]), up), (np.array([0.0, np.sin(el), -np.cos(el)]), up)]
    bcol, ocol = heat_colours(mean.body), heat_colours(mean.object)
    panels = [_render_view(bv, bf, bcol, _view_rotation(d, u), size) for d, u in body_views]
    panels += [_render_view(ov, of, ocol, _view_rotation(d, u), size) for d, u in _object_views(ov)]
    labels = [
        f"body front (max {mean.body.max(initial=0):.2f})",
        f"body back (max {mean.body.max(initial=0):.2f})",
        f"object side A (max {mean.object.max(initial=0):.2f})",
        f"object side B (max {mean.object.max(initial=0):.2f})",
    ]
    header, footer = 34, 22
    fig = np.full((header + size + footer, 4 * size, 3), 255, np.uint8)
    for k, (p, lab) in enumerate(zip(panels, labels)):
        fig[header : header + size, k * size : (k + 1) * size] = p
        cv2.putText(
            fig, lab, (k * size + 6, header + size + 15), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 1, cv2.LINE_AA
        )
    title = f"{category}: mean occlusion maps over {mean.n_frames} frames (white = 0, red = max)"
    cv2.putText(fig, title, (8, 23), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    return fig


def write_mean_occlusion_figure(
    path: str | os.PathLike,
    mean: MeanOcclusion,
    body_vertices,
    body_faces,
    obj_vertices,
    obj_faces,
    *,
    category: str | None = None,
    size: int = 320,
) -> None:
    """:func:`mean_occlusion_figure` written as a PNG, atomically."""
    write_png(
        path,
        mean_occlusion_figure(mean, body_vertices, body_faces, obj_vertices, obj_faces, category=category, size=size),
    )
