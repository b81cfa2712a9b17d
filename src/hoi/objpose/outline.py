"""Part outlines in an image: which part of an object each pixel shows, the edges of each part's region, and
clicks spread along them. What an annotator clicks (paper, supplementary "Object Keypoint Set": points on the
outline of each part, each labelled with its part) and what the pose model proposes for review share these rules.

An **edge pixel** of a region is a region pixel with a 4-neighbour outside it; the image border is not an edge
(an annotator does not click the frame). Clicks are placed at pixel centres (``u = col + 0.5``,
``v = row + 0.5``, docs/conventions.md) and returned as the fixed-size array the click solver reads
(:func:`hoi.objpose.clicks.solve_object_poses`): ``(max_clicks, 3)`` rows ``[u, v, part]`` padded with
``[nan, nan, -1]``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["edge_pixels", "farthest_points", "outline_clicks", "part_label_map"]


def part_label_map(fragments, obj_index: int, face_part: np.ndarray) -> np.ndarray:
    """``(H, W)`` int64: the part index of mesh ``obj_index`` visible at every pixel of a render
    (:class:`hoi.render.Fragments`), ``-1`` elsewhere."""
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


def farthest_points(pts: np.ndarray, k: int, start: int) -> np.ndarray:
    """Indices of up to ``k`` points of ``pts (n, 2)`` by farthest-point sampling from ``pts[start]`` (fewer where
    the points run out of distinct positions)."""
    n = len(pts)
    k = min(k, n)
    order = [int(start)]
    d = np.linalg.norm(pts - pts[order[0]], axis=1)
    for _ in range(k - 1):
        j = int(np.argmax(d))
        if d[j] <= 0:
            break
        order.append(j)
        d = np.minimum(d, np.linalg.norm(pts - pts[j], axis=1))
    return np.asarray(order, dtype=np.int64)


def outline_clicks(
    labels: np.ndarray,
    n_parts: int,
    per_part: int = 4,
    max_clicks: int = 24,
    min_part_px: int = 12,
    start=None,
) -> np.ndarray:
    """Clicks on the outline of each visible part of a part label map.

    Args:
        labels: ``(H, W)`` int part index per pixel, ``-1`` where the object is not seen (:func:`part_label_map`).
        n_parts: labels are ``0 .. n_parts - 1``.
        per_part: clicks per visible part (fewer where its edge has fewer pixels).
        max_clicks: output rows; where the parts ask for more, clicks are taken round-robin over the parts (the
            largest visible area first), so every part keeps its most spread-out clicks.
        min_part_px: parts with fewer visible pixels are not clicked.
        start: where each part's farthest-point sampling starts: ``None`` at its first edge pixel in row-major
            order (deterministic, the pose model's proposal), or a ``numpy.random.Generator`` drawing it (an
            annotator's).
    Returns:
        ``(max_clicks, 3)`` float64 rows ``[u, v, part]`` at pixel centres, sorted by part, padded with
        ``[nan, nan, -1]``.
    """
    if per_part < 1 or max_clicks < 1:
        raise ValueError(f"per_part and max_clicks must be >= 1, got {per_part}, {max_clicks}")
    labels = np.asarray(labels)
    areas = np.bincount(labels[labels >= 0].astype(np.int64), minlength=n_parts)
    cand = []  # (rank within part, -area, part, u, v)
    for p in range(n_parts):
        if areas[p] < max(int(min_part_px), 1):
            continue
        rows, cols = np.nonzero(edge_pixels(labels == p))
        if len(rows) == 0:
            continue
        pts = np.stack([cols + 0.5, rows + 0.5], axis=1)
        first = 0 if start is None else int(start.integers(len(pts)))
        for rank, j in enumerate(farthest_points(pts, per_part, first)):
            cand.append((rank, -int(areas[p]), p, pts[j, 0], pts[j, 1]))
    cand.sort(key=lambda c: (c[0], c[1], c[2]))
    cand = cand[:max_clicks]
    cand.sort(key=lambda c: (c[2], c[0]))
    out = np.full((max_clicks, 3), np.nan)
    out[:, 2] = -1.0
    if cand:
        out[: len(cand)] = np.asarray([[c[3], c[4], c[2]] for c in cand], dtype=np.float64)
    return out
