"""Simulated annotator clicks for the part-labelled object 6D pose annotation (paper, supp.
"Object Keypoint Set"): the annotator clicks points on the visible outline of each object part
and labels every click with its part.

:func:`simulate_part_clicks` reads a render (:class:`hoi.render.Fragments`), finds the visible
pixel set of every part of one mesh (``face_part[face_id]`` where ``instance_id == obj_index``),
and picks clicks on the *edges* of each part's visible region: region pixels with at least one
4-neighbour outside the region (another part, another mesh or the background). Region borders
that are only the image border do not count as edges (an annotator does not click the frame).
Clicks are spread along the edge by farthest-point sampling from a random start and placed at
pixel centres (``u = col + 0.5``, ``v = row + 0.5``, the renderer's convention), plus isotropic
Gaussian pixel noise.

The output is the fixed-size array that :func:`hoi.annotate.object_pose.solve_object_pose`
reads: ``(max_clicks, 3)`` rows ``[u, v, part]``, padded with ``[nan, nan, -1]``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["edge_pixels", "part_label_map", "simulate_part_clicks"]


def part_label_map(fragments, obj_index: int, face_part: np.ndarray) -> np.ndarray:
    """``(H, W)`` int64: the part index of mesh ``obj_index`` visible at every pixel, ``-1`` elsewhere."""
    face_part = np.asarray(face_part, dtype=np.int64)
    mask = fragments.mask(obj_index)
    fid = fragments.face_id
    if mask.any() and int(fid[mask].max()) >= len(face_part):
        raise ValueError(
            f"face_part has {len(face_part)} entries but mesh {obj_index} has visible face {int(fid[mask].max())}"
        )
    out = np.full(mask.shape, -1, dtype=np.int64)
    out[mask] = face_part[fid[mask]]
    return out


def edge_pixels(region: np.ndarray) -> np.ndarray:
    """``(H, W)`` bool: pixels of ``region`` with a 4-neighbour outside it (the image border is not an edge)."""
    r = np.asarray(region, dtype=bool)
    p = np.pad(r, 1, mode="edge")  # outside the image counts as "same as the border pixel"
    interior = p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:]
    return r & ~interior


def _farthest_points(pts: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``k`` points of ``pts (n, 2)`` by farthest-point sampling from a random start."""
    n = len(pts)
    k = min(k, n)
    order = [int(rng.integers(n))]
    d = np.linalg.norm(pts - pts[order[0]], axis=1)
    for _ in range(k - 1):
        j = int(np.argmax(d))
        if d[j] <= 0:
            break
        order.append(j)
        d = np.minimum(d, np.linalg.norm(pts - pts[j], axis=1))
    return np.asarray(order, dtype=np.int64)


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
    areas = np.bincount(labels[labels >= 0], minlength=n_parts)

    cand = []  # (rank within part, -area, part, u, v)
    for p in range(n_parts):
        if areas[p] < max(int(min_part_px), 1):
            continue
        rows, cols = np.nonzero(edge_pixels(labels == p))
        if len(rows) == 0:
            continue
        pts = np.stack([cols + 0.5, rows + 0.5], axis=1)
        for rank, j in enumerate(_farthest_points(pts, per_part, rng)):
            cand.append((rank, -int(areas[p]), p, pts[j, 0], pts[j, 1]))
    cand.sort(key=lambda c: (c[0], c[1], c[2]))
    cand = cand[:max_clicks]
    cand.sort(key=lambda c: (c[2], c[0]))

    out = np.full((max_clicks, 3), np.nan)
    out[:, 2] = -1.0
    n = len(cand)
    if n:
        arr = np.asarray([[c[3], c[4], c[2]] for c in cand], dtype=np.float64)
        noise = rng.standard_normal((n, 2)) * float(noise_px)
        arr[:, 0] = np.clip(arr[:, 0] + noise[:, 0], 0.0, W)
        arr[:, 1] = np.clip(arr[:, 1] + noise[:, 1], 0.0, H)
        out[:n] = arr
    return out
