"""Synthetic 2.5D items with known structure, for tests and the benchmark.

Archetypes are random 3D layouts of ``n`` keypoints in a person-sized box (body frame, metres);
each item is one archetype with Gaussian keypoint jitter, seen from a random camera on a shell
around the body (random direction with elevation in [-30, 60] degrees, distance 2-6 m), via
:func:`hoi.geometry.points_to_25d`. Items of one archetype are "other views of the same
interaction": their rays nearly meet, so they are each other's nearest neighbours.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from hoi.geometry.rays import points_to_25d

__all__ = ["SyntheticItems", "synthetic_items"]


@dataclass
class SyntheticItems:
    """``items (N, n + 1, 3)`` float64, ``layouts (N, n, 3)`` the jittered 3D keypoints, ``archetype (N,)``,
    ``video (N,)`` (consecutive runs of ``frames_per_video`` items of one archetype), ``t_cam (N, 3)``."""

    items: np.ndarray
    layouts: np.ndarray
    archetype: np.ndarray
    video: np.ndarray
    t_cam: np.ndarray


def synthetic_items(
    N: int, n: int = 25, per_archetype: int = 100, jitter: float = 0.02, frames_per_video: int = 1, seed: int = 0
) -> SyntheticItems:
    """``N`` items from ``max(1, N // per_archetype)`` archetypes of ``n`` keypoints (see module doc).

    With ``frames_per_video > 1``, each video is ``frames_per_video`` items of one archetype whose
    cameras are a small random walk (5 cm steps), like frames of one clip.
    """
    r = np.random.default_rng(seed)
    A = max(1, N // max(1, per_archetype))
    base = r.uniform([-0.4, -0.9, -0.3], [0.4, 0.9, 0.3], size=(A, n, 3))
    n_vid = -(-N // frames_per_video)
    vid_arch = r.integers(0, A, n_vid)
    video = np.repeat(np.arange(n_vid), frames_per_video)[:N]
    arch = vid_arch[video]
    layouts = base[arch] + r.normal(scale=jitter, size=(N, n, 3))
    az = r.uniform(-np.pi, np.pi, n_vid)
    el = r.uniform(np.radians(-30), np.radians(60), n_vid)
    dist = r.uniform(2.0, 6.0, n_vid)
    c = np.stack([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)], -1) * dist[:, None]
    t = c[video].copy()
    if frames_per_video > 1:  # a random walk of the camera, restarted per video
        start = np.flatnonzero(np.r_[True, video[1:] != video[:-1]])
        walk = np.cumsum(r.normal(scale=0.05, size=(N, 3)), 0)
        walk -= np.repeat(walk[start], np.diff(np.r_[start, N]), axis=0)
        t = t + walk
    items = points_to_25d(torch.from_numpy(layouts), torch.from_numpy(t)).numpy()
    return SyntheticItems(items, layouts, arch.astype(np.int64), video.astype(np.int64), t)
