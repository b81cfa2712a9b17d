"""Simulated annotator clicks for the part-labelled object 6D pose annotation (paper, supp.
"Object Keypoint Set"), in either click protocol (:mod:`hoi.objpose.protocol`): :func:`simulate_clicks`.

With ``keypoints`` (the paper's, the default) the annotator clicks each visible predefined keypoint of each
part at its projection, plus pixel noise, and labels it with its part; visibility is read from the frame's
render, so the person hides what it covers (:func:`hoi.objpose.protocol.keypoint_clicks`).

With ``outline`` the annotator clicks points on the visible outline of each object part and labels every click
with its part:

:func:`simulate_part_clicks` reads a render (:class:`hoi.render.Fragments`), finds the visible
pixel set of every part of one mesh (``face_part[face_id]`` where ``instance_id == obj_index``),
and picks clicks on the *edges* of each part's visible region: region pixels with at least one
4-neighbour outside the region (another part, another mesh or the background). Region borders
that are only the image border do not count as edges (an annotator does not click the frame).
Clicks are spread along the edge by farthest-point sampling from a random start and placed at
pixel centres (``u = col + 0.5``, ``v = row + 0.5``, the renderer's convention), plus isotropic
Gaussian pixel noise.

The output is the fixed-size array that :func:`hoi.objpose.clicks.solve_object_pose`
reads: ``(max_clicks, 3)`` rows ``[u, v, part]``, padded with ``[nan, nan, -1]``.
"""

from __future__ import annotations

import numpy as np

from hoi.objpose.outline import edge_pixels, outline_clicks, part_label_map
from hoi.objpose.protocol import ClickProtocol, annotation_keypoint_vertices, keypoint_clicks

__all__ = ["edge_pixels", "part_label_map", "simulate_clicks", "simulate_part_clicks"]


def simulate_clicks(
    protocol: ClickProtocol,
    fragments,
    obj_index: int,
    template,
    object_vertices_cam,
    scale: float,
    K,
    rng: np.random.Generator,
    noise_px: float = 1.5,
) -> np.ndarray:
    """The simulated annotator's clicks on one frame, in ``protocol``: ``(protocol.max_clicks, 3)`` rows
    ``[u, v, part]`` padded with ``[nan, nan, -1]``.

    Args:
        protocol: what the annotator is asked to click.
        fragments: :class:`hoi.render.Fragments` of the frame's render (person and object).
        obj_index: the object's mesh in that render.
        template: the category's :class:`~hoi.objects.ObjectTemplate`.
        object_vertices_cam: ``(V, 3)`` the object's vertices in the camera frame as rendered (articulated and
            scaled), in the template's vertex order (``keypoints``: the keypoints are vertices of it).
        scale: the object's relative scale (the visibility tolerance is a fraction of its size).
        K: ``(4,)`` the render's ``(fx, fy, cx, cy)``.
        rng: the clicks' noise (and, with ``outline``, where each part's clicks start).
        noise_px: std of the isotropic Gaussian click noise, pixels.
    """
    protocol = protocol.for_template(template)
    if protocol.kind == "outline":
        return simulate_part_clicks(
            fragments,
            obj_index,
            template.face_part,
            len(template.part_names),
            rng,
            per_part=protocol.per_part,
            max_clicks=protocol.max_clicks,
            noise_px=noise_px,
        )
    if noise_px < 0:
        raise ValueError(f"noise_px must be >= 0, got {noise_px}")
    index, part = annotation_keypoint_vertices(template, protocol.per_part)
    tol = protocol.visibility_tol * float(template.typical_size) * float(scale)
    pts = np.asarray(object_vertices_cam, dtype=np.float64)[index]
    return keypoint_clicks(pts, part, K, fragments.depth, tol, protocol.max_clicks, rng, noise_px)


def simulate_part_clicks(
    fragments,
    obj_index: int,
    face_part,
    n_parts: int,
    rng: np.random.Generator,
    per_part: int = 4,
    max_clicks: int = 24,
    noise_px: float = 1.5,
    min_part_px: int = 12,
) -> np.ndarray:
    """Part-labelled clicks an annotator would place on the visible outline of an object.

    Args:
        fragments: :class:`hoi.render.Fragments` of a render containing the object.
        obj_index: index of the object's mesh in that render.
        face_part: ``(F,)`` part index of every face of that mesh (``template.face_part``).
        n_parts: number of parts (``len(template.part_names)``); labels are ``0 .. n_parts-1``.
        rng: numpy Generator; the clicks are a deterministic function of its state.
        per_part: clicks per visible part (fewer where the part's edge has fewer pixels).
        max_clicks: output rows; when the visible parts ask for more, clicks are taken
            round-robin over the parts (largest visible area first) so every part keeps its
            most spread-out clicks.
        noise_px: std of the isotropic Gaussian click noise, pixels (0: exact pixel centres).
        min_part_px: parts with fewer visible pixels are not clicked.

    Returns:
        ``(max_clicks, 3)`` float64 rows ``[u, v, part]`` sorted by part, padded with
        ``[nan, nan, -1]``. Noisy clicks are clipped to the image ``[0, W] x [0, H]``.
    """
    if per_part < 1 or max_clicks < 1:
        raise ValueError(f"per_part and max_clicks must be >= 1, got {per_part}, {max_clicks}")
    if noise_px < 0:
        raise ValueError(f"noise_px must be >= 0, got {noise_px}")
    face_part = np.asarray(face_part, dtype=np.int64)
    if face_part.size and (face_part.min() < 0 or face_part.max() >= n_parts):
        raise ValueError(f"face_part values must lie in [0, {n_parts}), got [{face_part.min()}, {face_part.max()}]")
    labels = part_label_map(fragments, obj_index, face_part)
    H, W = labels.shape
    out = outline_clicks(labels, n_parts, per_part, max_clicks, min_part_px, start=rng)
    valid = out[:, 2] >= 0
    n = int(valid.sum())
    if n:
        noise = rng.standard_normal((n, 2)) * float(noise_px)
        out[:n, 0] = np.clip(out[:n, 0] + noise[:, 0], 0.0, W)
        out[:n, 1] = np.clip(out[:n, 1] + noise[:, 1], 0.0, H)
    return out
